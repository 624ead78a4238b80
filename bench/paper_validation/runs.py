"""What is integrated for docs/validation.md: the paper's transcribed numbers, the plan (full or smoke),
the sweeps, continuations and response maps computed into a cache folder, and reading them back."""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flutter_ros.model.config import FinConfig
from flutter_ros.model.mass_models import identify_static_unbalance
from flutter_ros.studies.maps import MapSettings, ResponseMap, response_map
from flutter_ros.studies.sweep import SweepResult, SweepSettings, SweepTable, sweep

#: the paper's Figs. 5-11: speed -> (regime as described in the text, characteristic frequencies of the caption)
PAPER_POINTS: dict[float, tuple[str, str, list[float]]] = {
    2.0: ("damped", "damped", [0.42, 13.25]),
    13.0: ("limit_cycle", "limit cycle (closed orbit around +0.1°)", [0.727, 1.453, 2.177, 3.630, 4.360]),
    14.0: ("chaotic", "chaotic (no characteristic frequency)", []),
    25.0: ("limit_cycle", "LCO₁ (two closed orbits, jumps ±0.1°)", [1.300, 3.900, 6.507, 11.707]),
    50.0: ("chaotic", "chaotic (no characteristic frequency)", []),
    60.0: ("limit_cycle", "LCO₂ (double oscillations around +0.1°)", [3.340, 6.680, 10.020, 13.370]),
    115.0: ("divergent", "linear flutter (divergent above)", [8.800]),
}

#: the paper's regime bands along speed (section 6 and Fig. 4): (regime, label, from, to)
PAPER_BANDS: list[tuple[str, str, float, float]] = [
    ("damped", "damped", 0.0, 13.0),
    ("limit_cycle", "LCO (closed orbit about +0.1°)", 13.0, 13.5),
    ("chaotic", "chaos", 13.5, 15.0),
    ("limit_cycle", "LCO₁", 15.0, 49.0),
    ("chaotic", "chaos", 49.0, 51.0),
    ("limit_cycle", "LCO₂ … LCO₅", 51.0, 115.0),
    ("divergent", "divergent", 115.0, 120.0),
]

PAPER_FLUTTER_SPEED = 115.0

PAPER_FLUTTER_FREQUENCY = 8.8

PAPER_F_ALPHA = 0.42

PAPER_ALPHA0_THRESHOLD_DEG = 0.15

#: the sustained-chaos test used throughout: positive largest Lyapunov exponent and 0-1 test K near 1
CHAOS_LAMBDA_MIN = 1e-3

CHAOS_K_MIN = 0.8

#: the forward wing: one root chord (0.2 L) ahead, chord and hinge fraction kept (on the cylinder, x ≥ 0.5)
FORWARD_SHIFT = 0.2

#: the response maps (section 9): speed × α(0) at a 0.25 speed step (half the Fig. 4 sweep's), α(0) from 0 to twice the
#: paper's threshold at half the α(0) table's step; the map classifier's settings (flutter_ros.studies.maps)
MAP_SPEEDS = (1.0, 120.0, 477)

MAP_ALPHAS_DEG = (0.0, 0.3, 25)

MAP_NAMES = ("alpha_rear", "alpha_forward")

@dataclass(frozen=True)
class Plan:
    """What is integrated: the full generation, or the smoke run's handful of points (same code paths)."""

    speeds: tuple[float, ...] = tuple(np.round(np.arange(1.0, 120.0 + 1e-9, 0.5), 6).tolist())
    duration: float = 400.0  #: units of ω0·t per sweep point
    long_duration: float = 1000.0  #: the sustained-chaos re-runs
    alphas_deg: tuple[float, ...] = tuple(np.round(np.arange(0.0, 0.3 + 1e-9, 0.025), 4).tolist())
    betas_deg: tuple[float, ...] = (-0.1, -0.05, 0.05, 0.1, 0.15, 0.2)
    map_speeds: tuple[float, float, int] = MAP_SPEEDS
    map_alphas_deg: tuple[float, float, int] = MAP_ALPHAS_DEG
    map_settings: MapSettings = MapSettings()

#: ``--smoke``: seconds, not minutes; the speeds keep one point of each regime the rendering needs
SMOKE_PLAN = Plan(speeds=(2.0, 13.0, 14.0, 15.5, 25.0, 47.0, 50.0, 60.0, 118.0), duration=100.0, long_duration=150.0,
                  alphas_deg=(0.0, 0.3), betas_deg=(0.1,), map_speeds=(6.0, 118.0, 2), map_alphas_deg=(0.0, 0.3, 2),
                  map_settings=MapSettings(duration=60.0))

def _forward_configs(cfg: FinConfig, s_beta_rear: float) -> dict[str, FinConfig]:
    w = cfg.wing
    moved = {"wing.x_leading": w.x_leading - FORWARD_SHIFT, "wing.x_trailing": w.x_trailing - FORWARD_SHIFT}
    return {
        "same_fin": cfg.replace_dotted(**moved, **{"mass.model": "in_vacuo_frequencies",
                                                   "mass.fin_static_unbalance": s_beta_rear}),
        "reidentified": cfg.replace_dotted(**moved),
    }

# ---------------------------------------------------------------- computation
def compute(cache: Path, workers: int | None, continuation_duration: float,
            continuation_range: tuple[float, float], plan: Plan = Plan()) -> dict[str, Any]:
    """Integrate everything; each table is written to ``cache`` as soon as it exists and reused from
    there on a later call (delete the directory to start afresh)."""
    cache.mkdir(parents=True, exist_ok=True)
    cfg = FinConfig()
    run_file = cache / "run.json"
    meta: dict[str, Any] = json.loads(run_file.read_text()) if run_file.exists() else {"timings": {}}
    meta.update(continuation_duration=continuation_duration, continuation_range=list(continuation_range),
                workers=workers or os.cpu_count())
    speeds = np.asarray(plan.speeds)
    long = SweepSettings(duration=plan.duration)

    def table(name: str, fn) -> SweepTable:
        path = cache / f"{name}.json"
        if path.exists():
            return SweepTable.from_json(path)
        t0 = time.perf_counter()
        out = fn()
        meta["timings"][name] = time.perf_counter() - t0
        out.to_json(path)
        run_file.write_text(json.dumps(meta, indent=1))
        print(f"{name}: {meta['timings'][name]:.0f} s", file=sys.stderr)
        return out

    table("points", lambda: sweep(cfg, list(PAPER_POINTS), settings=SweepSettings(duration=plan.duration, dt=0.01),
                                  workers=workers))
    fig4 = table("fig4", lambda: sweep(cfg, speeds, settings=long, workers=workers))
    bands = _chaotic_bands(fig4)
    # sustained? the middle point of each chaotic band, 1000 units
    mids = [b[len(b) // 2] for b in bands]
    if mids:
        table("chaos_long", lambda: sweep(cfg, mids, settings=SweepSettings(
            duration=plan.long_duration, lyapunov_transient=0.3 * plan.long_duration),
                                          workers=workers))
    # alpha(0): at the paper's V = 50 and in the middle of the model's own second chaotic band
    second = [b for b in bands if b[0] > 30.0]
    v_band = second[0][len(second[0]) // 2] if second else 50.0
    meta["v_band"] = v_band
    alphas = np.radians(plan.alphas_deg)
    betas = np.radians(plan.betas_deg)
    for name, v in (("V50", 50.0), ("band", v_band)):
        table(f"alpha_{name}", lambda v=v: sweep(cfg, [v], parameter="initial.alpha", values=alphas, settings=long,
                                                 workers=workers))
        table(f"beta_{name}", lambda v=v: sweep(cfg, [v], parameter="initial.beta", values=betas, settings=long,
                                                workers=workers))
    ident = identify_static_unbalance(cfg)
    for name, fcfg in _forward_configs(cfg, ident.static_unbalance).items():
        table(f"forward_{name}", lambda fcfg=fcfg: sweep(fcfg, speeds, settings=long, workers=workers))
    lo, hi = continuation_range
    on_path = speeds[(speeds >= lo) & (speeds <= hi)]
    table("continuation", lambda: sweep(cfg, on_path, directions=("up", "down"),
                                        settings=SweepSettings(duration=continuation_duration), workers=workers))
    compute_maps(cache, workers, plan.map_speeds, plan.map_alphas_deg, plan.map_settings, meta)
    meta["elapsed"] = sum(meta["timings"].values())
    run_file.write_text(json.dumps(meta, indent=1))
    return meta

def _map_configs(cfg: FinConfig) -> dict[str, FinConfig]:
    """The rear wing (the default) and the forward wing with the same fin (section 6)."""
    return {"alpha_rear": cfg, "alpha_forward": _forward_configs(cfg, identify_static_unbalance(cfg).static_unbalance)
            ["same_fin"]}

def _grid(spec: tuple[float, float, int]) -> np.ndarray:
    return np.round(np.linspace(spec[0], spec[1], int(spec[2])), 9)

def compute_maps(cache: Path, workers: int | None, speeds: tuple[float, float, int],
                 alphas_deg: tuple[float, float, int], settings: MapSettings, meta: dict[str, Any]) -> None:
    """The two speed × α(0) maps, each written to ``cache``/maps/NAME.json (reused when present)."""
    folder = cache / "maps"
    folder.mkdir(parents=True, exist_ok=True)
    meta["maps"] = {"speeds": list(speeds), "alphas_deg": list(alphas_deg), "duration": settings.duration,
                    "dt": settings.dt, "chaos_exponent": settings.chaos_exponent}
    for name, mcfg in _map_configs(FinConfig()).items():
        path = folder / f"{name}.json"
        if path.exists():
            continue
        t0 = time.perf_counter()
        load = os.getloadavg()[0]
        out = response_map(mcfg, _grid(speeds), "initial.alpha", np.radians(_grid(alphas_deg)), settings=settings,
                           workers=workers, progress=sys.stderr.isatty())
        out.metadata["elapsed_s"] = time.perf_counter() - t0
        out.metadata["load_average_at_start"] = load
        out.to_json(path)
        meta["timings"][f"map_{name}"] = out.metadata["elapsed_s"]
        (cache / "run.json").write_text(json.dumps(meta, indent=1))
        print(f"map {name}: {out.metadata['elapsed_s']:.0f} s (load {load:.1f})", file=sys.stderr)

def load_map(path: Path) -> ResponseMap:
    """A map back from its JSON table (flutter_ros.studies.maps.ResponseMap.to_json)."""
    return ResponseMap.from_json(path)

def _chaotic(r: SweepResult) -> bool:
    lam, k = r.lyapunov, r.k_01
    return r.regime == "chaotic" and lam is not None and lam > CHAOS_LAMBDA_MIN and k is not None \
        and k > CHAOS_K_MIN

def _chaotic_bands(results: Iterable[SweepResult]) -> list[list[float]]:
    """Runs of consecutive chaotic speeds (λ > 0 and K near 1) on the sweep grid."""
    rows = sorted(results, key=lambda r: r.speed)
    out: list[list[float]] = []
    prev = False
    for r in rows:
        c = _chaotic(r)
        if c:
            if prev:
                out[-1].append(r.speed)
            else:
                out.append([r.speed])
        prev = c
    return out
