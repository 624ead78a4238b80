"""Regenerate docs/validation.md and its figures: the paper's results against this model, side by side.

Everything is computed here from the default configuration (the paper's Table 1 with the readings of
docs/model.md; the fin's static unbalance S_β identified from the paper's linear flutter speed 115,
the one published number that depends on it). No other input is adjusted to match the paper. The
paper's numbers are transcribed from its text and figure captions (Figs. 4-11).

    OPENBLAS_NUM_THREADS=1 .venv/bin/python bench/validate_paper.py [--cache DIR] [--render-only]
    OPENBLAS_NUM_THREADS=1 .venv/bin/python bench/validate_paper.py --maps-only [--cache DIR]
    OPENBLAS_NUM_THREADS=1 .venv/bin/python bench/validate_paper.py --smoke [--output FILE]

About 12 minutes on 2 free cores, plus the two response maps of section 9 (speed × α(0) for the rear and
the forward wing, 25 × 477 points each: a few minutes each on 2 free cores). ``--cache DIR`` keeps the raw
sweep tables and maps (JSON) there, and ``--render-only`` rewrites the markdown and the figures from them
without integrating again. ``--maps-only`` computes (or reuses from ``--cache``) just the maps, draws their
figures and replaces section 9 of the existing markdown in place. ``--smoke`` runs the whole generation on
a handful of points (seconds of CPU) into bench/results/validate_paper_smoke/ (or ``--output``), never
into docs/, and checks what it wrote.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from flutter_ros.model.config import FinConfig  # noqa: E402
from flutter_ros.model.mass_models import identify_static_unbalance  # noqa: E402
from flutter_ros.model.structure import in_vacuo_frequencies  # noqa: E402
from flutter_ros.model.system import AeroelasticSystem  # noqa: E402
from flutter_ros.studies.figures import frequency_speed_figure, save  # noqa: E402
from flutter_ros.studies.flutter import flutter_point  # noqa: E402
from flutter_ros.studies.maps import REGIMES, MapSettings, ResponseMap, response_map  # noqa: E402
from flutter_ros.studies.sweep import SweepSettings, SweepTable, sweep  # noqa: E402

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
    data = json.loads(path.read_text())
    meta = data["metadata"]
    values, speeds = np.asarray(meta["values"], float), np.asarray(meta["speeds"], float)
    shape = (values.size, speeds.size)
    arrays = {"regime": np.zeros(shape, np.int64), "lyapunov": np.full(shape, np.nan),
              "beta_amplitude_deg": np.full(shape, np.nan), "beta_mean_deg": np.full(shape, np.nan),
              "period_multiple": np.zeros(shape, np.int64), "frequency": np.full(shape, np.nan),
              "switch_count": np.zeros(shape, np.int64), "diverged": np.zeros(shape, bool)}
    for row in data["rows"]:
        i, k = row["value_index"], row["speed_index"]
        arrays["regime"][i, k] = REGIMES.index(row["regime"])
        for name in arrays:
            if name != "regime" and row[name] is not None:
                arrays[name][i, k] = row[name]
    flutter = np.array([math.nan if v is None else v for v in meta["flutter_speed"]])
    return ResponseMap(parameter=meta["parameter"], values=values, speeds=speeds, flutter_speed=flutter,
                       metadata=meta, **arrays)


def _chaotic(r: dict[str, Any]) -> bool:
    lam, k = r["lyapunov"], r["k_01"]
    return r["regime"] == "chaotic" and lam is not None and lam > CHAOS_LAMBDA_MIN and k is not None \
        and k > CHAOS_K_MIN


def _chaotic_bands(table: SweepTable) -> list[list[float]]:
    """Runs of consecutive chaotic speeds (λ > 0 and K near 1) on the sweep grid."""
    rows = sorted(table.rows, key=lambda r: r["speed"])
    out: list[list[float]] = []
    prev = False
    for r in rows:
        c = _chaotic(r)
        if c:
            if prev:
                out[-1].append(r["speed"])
            else:
                out.append([r["speed"]])
        prev = c
    return out


# ---------------------------------------------------------------- rendering
def _label(r: dict[str, Any]) -> str:
    if r["regime"] == "chaotic" and not _chaotic(r):
        return "irregular"
    if r["regime"] == "limit_cycle":
        pm = r["period_multiple"]
        return f"LCO period-{pm}" if pm else "LCO (aperiodic section)"
    return r["regime"].replace("_", " ")


def _model_bands(table: SweepTable) -> list[tuple[str, float, float, int]]:
    out: list[tuple[str, float, float, int]] = []
    for r in sorted(table.rows, key=lambda r: r["speed"]):
        lab = _label(r)
        if out and out[-1][0] == lab:
            out[-1] = (lab, out[-1][1], r["speed"], out[-1][3] + 1)
        else:
            out.append((lab, r["speed"], r["speed"], 1))
    return out


def _regime_runs(table: SweepTable) -> list[tuple[str, float, float]]:
    """Runs of one regime (limit cycles of any period together)."""
    out: list[tuple[str, float, float]] = []
    for r in sorted(table.rows, key=lambda r: r["speed"]):
        reg = "chaotic" if _chaotic(r) else ("irregular" if r["regime"] == "chaotic" else r["regime"])
        if out and out[-1][0] == reg:
            out[-1] = (reg, out[-1][1], r["speed"])
        else:
            out.append((reg, r["speed"], r["speed"]))
    return out


def _num(v: Any, fmt: str = ".3g") -> str:
    return "–" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, fmt)


def _lam(v: Any) -> str:
    return "–" if v is None or not math.isfinite(v) else f"{v:+.1e}"


def _freqs(values: list[float], limit: int = 5) -> str:
    if not values:
        return "none"
    text = ", ".join(f"{v:.3f}" for v in values[:limit])
    return text + (f", … ({len(values)})" if len(values) > limit else "")


def _fundamental(r: dict[str, Any]) -> float | None:
    if r["fundamental"] is not None:
        return r["fundamental"]
    ch = r["characteristic_frequencies"]
    return min(ch) if ch else None


def _span_text(speeds: list[float]) -> str:
    return f"{speeds[0]:g}–{speeds[-1]:g}" if len(speeds) > 1 else f"{speeds[0]:g}"


def _bands_text(bands: list[list[float]]) -> str:
    return ", ".join(_span_text(b) for b in bands) if bands else "none"


def fig4_figure(table: SweepTable, cfg: FinConfig, title: str, paper_points: bool):
    """Fig. 4 of the paper from this model, the paper's bands drawn as reference bars on top."""
    from matplotlib.patches import Patch, Rectangle

    from flutter_ros.studies.figures import REGIME_COLORS

    fig = frequency_speed_figure(table, config=cfg, title=title, max_multiple=30)
    ax = fig.axes[0]
    ax.set_xlim(0.0, 120.0)
    # the scale of the sustained responses and of the paper's points; a damped point's decaying fin mode
    # (about 13.2) falls off it
    sustained = [r["dominant_frequency"] for r in table.rows
                 if r["regime"] in ("limit_cycle", "chaotic") and r["dominant_frequency"]]
    y0, top = 0.0, 1.3 * max(sustained + ([PAPER_FLUTTER_FREQUENCY] if paper_points else []))
    ax.set_ylim(y0, top)
    for label in list(ax.texts):  # the n·f_α labels above the new scale
        if label.get_position()[1] > 0.93 * top:
            label.remove()
    h = 0.06 * (top - y0)
    for regime, label, lo, hi in PAPER_BANDS:
        ax.add_patch(Rectangle((lo, top - h), hi - lo, h, facecolor=REGIME_COLORS[regime], edgecolor="k", lw=0.6,
                               zorder=4))
        if hi - lo >= 8:
            ax.text(0.5 * (lo + hi), top - 0.5 * h, f"paper: {label}", ha="center", va="center", fontsize=7,
                    zorder=5)
    ax.text(0.5, top - 1.35 * h, "paper: chaos 13.5–15 and 49–51 (narrow bars)", fontsize=7, va="center", zorder=5)
    handles, labels = ax.get_legend_handles_labels()
    if paper_points:
        xs = [v for v, (_, _, f) in PAPER_POINTS.items() if f]
        ys = [f[0] for v, (_, _, f) in PAPER_POINTS.items() if f]
        pts = ax.plot(xs, ys, "k*", ms=10, zorder=6, label="paper: first frequency of Figs. 5, 6, 8, 10, 11")
        handles.append(pts[0])
    present = dict.fromkeys(r["regime"] for r in table.rows)
    handles = [hd for hd in handles if not isinstance(hd, Patch)]
    handles += [Patch(color=REGIME_COLORS.get(k, "white"), label=f"model: {k.replace('_', ' ')}") for k in present]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(0.0, 0.88), fontsize=8, framealpha=0.9)
    return fig


def render(cache: Path, output: Path, figures: Path) -> None:
    meta = json.loads((cache / "run.json").read_text())
    tab = {p.stem: SweepTable.from_json(p) for p in cache.glob("*.json") if p.stem != "run"}  # maps/ apart
    cfg = FinConfig()
    ident = identify_static_unbalance(cfg)
    system = AeroelasticSystem(cfg)
    fp = flutter_point(system)
    f_vac = in_vacuo_frequencies(cfg)
    fwd_cfgs = _forward_configs(cfg, ident.static_unbalance)
    fwd_lin = {}
    for name, c in fwd_cfgs.items():
        s = AeroelasticSystem(c)
        p = flutter_point(s)
        fwd_lin[name] = (p, float(s.inertia[0, 1] - s.inertia[1, 1]) / (c.wing.hinge - c.body.pitch_axis),
                         s.inertia)
    figures.mkdir(parents=True, exist_ok=True)
    fig_main = figures / "fig4_frequency_speed.png"
    save(fig4_figure(tab["fig4"], cfg, "Model (Table 1 start, 400 units per point) against the paper's "
                     "Fig. 4 bands (bars on top)", True), fig_main)
    fig_fwd = figures / "fig4_forward_wing.png"
    save(fig4_figure(tab["forward_same_fin"], fwd_cfgs["same_fin"],
                     f"Forward wing (x0 = {fwd_cfgs['same_fin'].wing.x_leading:g}, same fin); bars on top: the "
                     "paper's rear-wing bands", False), fig_fwd)
    md = _markdown(meta, tab, cfg, ident, fp, f_vac, fwd_cfgs, fwd_lin, output, fig_main, fig_fwd)
    if (cache / "maps").is_dir():
        md = splice_maps_section(md, render_maps(cache, output, figures))
    output.write_text(md)
    print(f"wrote {output}, {fig_main}, {fig_fwd}", file=sys.stderr)


MAPS_BEGIN = "<!-- section 9 (response maps): generated by bench/validate_paper.py --maps-only -->"
MAPS_END = "<!-- end of section 9 -->"
MAPS_DISCUSSION = """In words:

- **Reproduced in kind: the α(0) threshold of the second chaotic band.** At α(0) = 0 the model's second band
  is chaotic; as α(0) grows the chaos gives way to limit cycles, and above about 0.11° only a few scattered
  cells are chaotic. The paper: at V = 50 chaos for α(0) < 0.15°, a limit cycle above. The model's threshold
  is about a quarter lower and sits at the model's band speeds (45–49, a few units below the paper's 49–51:
  section 8), so the number is not claimed as agreement; the behaviour — one band whose chaos an initial
  pitch of about a tenth of a degree removes — is the paper's.
- **Reproduced: divergence does not depend on α(0)** — every row diverges at the linear flutter speed (the
  paper: 'above the same flight speed than the equivalent linear system').
- **Reproduced qualitatively: the forward wing's chaotic bands move** to other speeds, as the paper says.
- **Not in the paper, shown by the maps:** the first band (just above the onset) keeps chaotic cells up to
  α(0) = 0.3° — thinner, but not removed — so in the model the α(0) threshold belongs to the second band,
  not to chaos in general; and the onset of sustained motion falls from V ≈ 13 to ≈ 9 as α(0) grows to
  0.3°: the onset is an amplitude threshold (section 4), and a larger initial pitch crosses it at lower
  speeds. The paper's Fig. 4 is at α(0) = 0 only, where the model's onset agrees (section 8).
- **Differences (open):** the forward wing is not 'similar' to the rear wing as the paper puts it: it has
  more and wider chaotic bands (the list above: about three times the rear wing's share of the speeds
  below flutter), and none of them reacts to α(0) the way the rear wing's second band does. The forward
  position and mass of the paper's test are unpublished (section 6), so this compares one plausible
  forward wing, not the paper's.
- **Caveat of the map classifier:** 400 units per cell. At V ≤ 1.5 the aerodynamic damping (proportional to
  V) is so small that the forward wing's response to α(0) ≥ 0.05° has not decayed by then and its exponent
  is positive: those cells are marked chaotic or sustained, but the motion is a long transient (V = 1,
  α(0) = 0.2°, forward wing: damped after 2000 units). Isolated chaotic cells elsewhere (e.g. near V = 85 on
  the rear wing) are single runs with λ just above the threshold; the bands are the contiguous patches.
"""
CHAOTIC_CODE = REGIMES.index("chaotic")
SUSTAINED_CODES = (REGIMES.index("limit_cycle"), CHAOTIC_CODE)


def map_picture(response: ResponseMap, title: str, paper_marks: bool):
    """The map's regime picture with α(0) in degrees, and the paper's observations drawn on the rear wing's."""
    from dataclasses import replace

    from flutter_ros.studies.map_figure import map_figure

    shown = replace(response, parameter="α(0) = initial.alpha", values=np.degrees(response.values),
                    metadata=dict(response.metadata, parameter_units="deg"))
    fig = map_figure(shown, title=title)
    ax = fig.axes[0]
    if paper_marks:
        y0 = ax.get_ylim()[0]
        for lo, hi in ((13.5, 15.0), (49.0, 51.0)):
            ax.plot([lo, hi], [y0, y0], color="magenta", lw=6, solid_capstyle="butt", clip_on=False, zorder=5)
        ax.plot([], [], color="magenta", lw=6, label="paper: chaotic bands at α(0) = 0 (Fig. 4)")
        ax.vlines(50.0, 0.0, PAPER_ALPHA0_THRESHOLD_DEG, colors="magenta", lw=2.5, zorder=5,
                  label=f"paper: chaos at V = 50 for α(0) < {PAPER_ALPHA0_THRESHOLD_DEG}°")
        ax.plot([50.0], [PAPER_ALPHA0_THRESHOLD_DEG], marker="_", color="magenta", ms=14, mew=2.5, zorder=5)
        fig.legends[0].remove()
        handles, _ = ax.get_legend_handles_labels()
        from matplotlib.patches import Patch

        from flutter_ros.studies.map_figure import _COLORS

        patches = [Patch(color=_COLORS[name], label=name.replace("_", " ")) for name in REGIMES]
        fig.legend(handles=patches + handles, loc="outside right upper", fontsize=8)
    return fig


def _runs(speeds: np.ndarray, mask: np.ndarray) -> list[tuple[float, float]]:
    """Runs of consecutive grid speeds where ``mask`` holds: (first, last)."""
    out: list[tuple[float, float]] = []
    prev = False
    for v, m in zip(speeds.tolist(), mask.tolist()):
        if m and prev:
            out[-1] = (out[-1][0], v)
        elif m:
            out.append((v, v))
        prev = m
    return out


def _runs_text(runs: list[tuple[float, float]]) -> str:
    return ", ".join(f"{a:g}–{b:g}" if b > a else f"{a:g}" for a, b in runs) if runs else "none"


def _bands(m: ResponseMap, row: int = 0, bridge: bool = True) -> list[tuple[float, float]]:
    """Chaotic runs of one row, two grid speeds at least; ``bridge``: over single non-chaotic speeds inside
    runs of two or more (the bands at α(0) = 0), never between isolated cells."""
    mask = m.regime[row] == CHAOTIC_CODE
    if bridge:
        runs = [(a, b) for a, b in _runs(m.speeds, mask) if b > a]
        merged: list[tuple[float, float]] = []
        step = float(m.speeds[1] - m.speeds[0]) if m.speeds.size > 1 else 1.0
        for a, b in runs:
            if merged and a - merged[-1][1] <= 2 * step + 1e-9:
                merged[-1] = (merged[-1][0], b)
            else:
                merged.append((a, b))
        return merged
    return [(a, b) for a, b in _runs(m.speeds, mask) if b > a]


def _band_text(m: ResponseMap, lo: float, hi: float) -> str:
    top, share0, below, above = _band_alpha_limit(m, lo, hi)
    cols = (m.speeds >= lo) & (m.speeds <= hi)
    alphas = np.degrees(m.values)
    share = (m.regime[:, cols] == CHAOTIC_CODE).mean(axis=1)
    first_quiet = next((float(a) for a, sh in zip(alphas, share) if sh < 1 / 3 and np.all(share[alphas >= a] < 1 / 3)),
                       math.nan)
    return (f"{lo:g}–{hi:g}: chaotic at {100 * share0:.0f} % of its speeds at α(0) = 0; "
            + (f"chaos in less than a third of its speeds for every α(0) ≥ {first_quiet:.4g}°"
               if math.isfinite(first_quiet) else f"chaos in a third of its speeds or more up to α(0) = {top:.4g}°")
            + f"; chaotic cells: {below} below the paper's {PAPER_ALPHA0_THRESHOLD_DEG}°, {above} above")


def _band_alpha_limit(m: ResponseMap, lo: float, hi: float) -> tuple[float, float, int, int]:
    """Within speeds [lo, hi]: the largest α(0) [deg] of a row with chaos in at least a third of the band's
    speeds, and the chaotic cells below / above the paper's 0.15°."""
    cols = (m.speeds >= lo) & (m.speeds <= hi)
    alphas = np.degrees(m.values)
    chaotic = m.regime[:, cols] == CHAOTIC_CODE
    share = chaotic.mean(axis=1)
    rows = alphas[share >= 1 / 3]
    below = int(chaotic[alphas < PAPER_ALPHA0_THRESHOLD_DEG - 1e-9].sum())
    above = int(chaotic[alphas > PAPER_ALPHA0_THRESHOLD_DEG + 1e-9].sum())
    return (float(rows.max()) if rows.size else math.nan, float(share[0]), below, above)


def settings_duration(m: ResponseMap) -> float:
    return float(m.metadata["settings"]["duration"])


def render_maps(cache: Path, output: Path, figures: Path) -> str:
    """Draw the two map figures and return section 9 of the markdown (between its markers)."""
    maps = {name: load_map(cache / "maps" / f"{name}.json") for name in MAP_NAMES}
    figures.mkdir(parents=True, exist_ok=True)
    rear, fwd = maps["alpha_rear"], maps["alpha_forward"]
    cfgs = _map_configs(FinConfig())
    n_v, n_s = rear.values.size, rear.speeds.size
    paths = {"alpha_rear": figures / "map_alpha0_rear_wing.png",
             "alpha_forward": figures / "map_alpha0_forward_wing.png"}
    fw = cfgs["alpha_forward"].wing
    runs_text = f"{n_v} × {n_s} runs of {settings_duration(rear):g} units"
    titles = {"alpha_rear": f"Rear wing (x0 = {cfgs['alpha_rear'].wing.x_leading:g}): speed × α(0), {runs_text}",
              "alpha_forward": f"Forward wing (x0 = {fw.x_leading:g}, same fin): speed × α(0), {runs_text}"}
    for name, m in maps.items():
        save(map_picture(m, titles[name], name == "alpha_rear"), paths[name], dpi=90)
    settings = rear.metadata["settings"]
    step = float(rear.speeds[1] - rear.speeds[0]) if n_s > 1 else 1.0
    alphas = np.degrees(rear.values)
    a_step = float(alphas[1] - alphas[0]) if n_v > 1 else 0.0
    sb = cfgs["alpha_forward"].mass.fin_static_unbalance
    out: list[str] = []
    w = out.append
    w(MAPS_BEGIN)
    w("## 9. Response maps: speed × α(0), rear and forward wing")
    w("")
    w("The paper's two sensitivity observations as maps (`flutter-ros map`, `flutter_ros.studies.maps`): every")
    w(f"cell one run of {settings['duration']:g} units from α(0) on the axis and the rest of Table 1's start "
      f"(β(0) = 0.1°), speeds {rear.speeds[0]:g}–{rear.speeds[-1]:g} at a {step:g} step, α(0) = "
      f"{alphas[0]:g}–{alphas[-1]:g}° at a {a_step:g}° step. The map")
    w("classifier (not the sweep's `classify_response` of sections 2–6): divergent past the bound; damped when β's")
    w("half peak-to-peak over the last quarter is below 1e-4° or still falling; otherwise **chaotic** when the")
    w(f"largest Lyapunov exponent exceeds {settings['chaos_exponent']:g} (black dots), else a limit cycle. The "
      "black line is the linear")
    w("flutter speed V_F. The same maps from the command line (the forward wing: the position and mass model of")
    w("section 6):")
    w("")
    w("```")
    speeds_arg = f"{rear.speeds[0]:g}:{rear.speeds[-1]:g}:{n_s}"
    values_arg = f"{alphas[0]:g}:{alphas[-1]:g}:{n_v}"
    w(f"flutter-ros map --speeds {speeds_arg} --param initial.alpha --values {values_arg} --values-deg -o map_rear")
    w(f"flutter-ros map --speeds {speeds_arg} --param initial.alpha --values {values_arg} --values-deg "
      "-o map_forward \\")
    w(f"    --set wing.x_leading={fw.x_leading:g} --set wing.x_trailing={fw.x_trailing:g} "
      f"--set mass.model=in_vacuo_frequencies --set mass.fin_static_unbalance={sb!r}")
    w("```")
    w("")
    elapsed = ", ".join(f"{name.split('_')[1]} {m.metadata.get('elapsed_s', math.nan):.0f} s (load average "
                        f"{m.metadata.get('load_average_at_start', math.nan):.1f} at start)"
                        for name, m in maps.items())
    w(f"Time on this machine's 2 cores, shared with other jobs: {elapsed}.")
    w("")
    w(f"![speed × α(0) map, rear wing]({_rel(paths['alpha_rear'], output)})")
    w("")
    w("Rear wing. Magenta: the paper's observations — its chaotic bands at α(0) = 0 (Fig. 4, bars under the")
    w(f"axis) and its α(0) experiment at V = 50 (chaos below {PAPER_ALPHA0_THRESHOLD_DEG}°, a limit cycle above).")
    w("")
    w(f"![speed × α(0) map, forward wing]({_rel(paths['alpha_forward'], output)})")
    w("")
    w("Forward wing, same fin (section 6). The paper publishes no numbers for it.")
    w("")
    w("Chaotic speeds row by row (every other row of the maps; runs of two grid speeds or more, so isolated "
      "cells are left out):")
    w("")
    w("| α(0) [deg] | rear: chaotic speeds | rear: sustained from V = | forward: chaotic speeds | "
      "forward: sustained from V = |")
    w("|---|---|---|---|---|")
    for i, a in enumerate(alphas):
        if i % 2:
            continue
        cells = []
        for m in (rear, fwd):
            sustained = np.isin(m.regime[i], SUSTAINED_CODES)
            first = m.speeds[sustained]
            cells += [_runs_text(_bands(m, i, bridge=False)),
                      f"{first[0]:g}" if first.size else "–"]
        w(f"| {a:.4g} | " + " | ".join(cells) + " |")
    w("")
    # the findings, from the numbers: bands at α(0) = 0 (gaps of one grid speed bridged, two points at least)
    rear_bands, fwd_bands = _bands(rear), _bands(fwd)
    w("What the maps show against the paper (generated from the maps):")
    w("")
    lines = [f"- At α(0) = 0 the rear wing's chaotic bands are {_runs_text(rear_bands)} (paper: 13.5–15 and "
             "49–51; section 3's sweep, with its own classifier, finds the same two bands)."]
    for lo, hi in rear_bands:
        lines.append("- Rear band " + _band_text(rear, lo, hi) + ".")
    k50 = int(np.argmin(np.abs(rear.speeds - 50.0)))
    reg50 = sorted({REGIMES[r] for r in rear.regime[:, k50]})
    lines.append(f"- V = 50 itself: {', '.join(r.replace('_', ' ') for r in reg50)} for every α(0), as in section 5: "
                 "the paper's experiment is compared in the model's own second band.")
    onset = [float(m.speeds[np.isin(m.regime[i], SUSTAINED_CODES)][0]) if np.any(np.isin(m.regime[i],
             SUSTAINED_CODES)) else math.nan for m in (rear,) for i in range(n_v)]
    lines.append(f"- The onset of sustained motion (rear) falls as α(0) grows: V = {onset[0]:g} at α(0) = 0, "
                 f"{onset[n_v // 2]:g} at {alphas[n_v // 2]:.4g}°, {onset[-1]:g} at {alphas[-1]:.4g}°.")
    for name, m in (("rear", rear), ("forward", fwd)):
        vf = float(np.nanmax(m.flutter_speed))
        div = m.speeds[np.all(m.regime == REGIMES.index("divergent"), axis=0)]
        if div.size:
            below = int(round((vf - div[0]) / step))
            lines.append(f"- {name.capitalize()} wing: divergent for every α(0) from V = {div[0]:g}, linear V_F = "
                         f"{vf:.2f}" + (f" ({below} grid step{'s' if below > 1 else ''} below V_F: the limit cycle "
                                        f"there already exceeds the {settings['divergence_bound_deg']:g}° bound)"
                                        if below > 0 else "")
                         + ".")
    sub = rear.speeds < np.nanmax(rear.flutter_speed)
    sub_f = fwd.speeds < np.nanmax(fwd.flutter_speed)
    lines.append(f"- Forward wing at α(0) = 0: chaotic bands {_runs_text(fwd_bands)} — "
                 f"{100 * np.mean(fwd.regime[0, sub_f] == CHAOTIC_CODE):.0f} % of its speeds below flutter, against "
                 f"{100 * np.mean(rear.regime[0, sub] == CHAOTIC_CODE):.0f} % for the rear wing.")
    for lo, hi in fwd_bands:
        lines.append("- Forward band " + _band_text(fwd, lo, hi) + ".")
    w("\n".join(lines))
    w("")
    w(MAPS_DISCUSSION)
    w(MAPS_END)
    return "\n".join(out) + "\n"


def splice_maps_section(text: str, section: str) -> str:
    """``text`` with section 9 replaced by ``section`` (or inserted before the appendix, or appended)."""
    if MAPS_BEGIN in text and MAPS_END in text:
        head, rest = text.split(MAPS_BEGIN, 1)
        tail = rest.split(MAPS_END, 1)[1].lstrip("\n")
        return head + section + "\n" + tail
    marker = "## Appendix"
    if marker in text:
        head, tail = text.split(marker, 1)
        return head + section + "\n" + marker + tail
    return text + ("\n" if text and not text.endswith("\n") else "") + section


def _rel(path: Path, start: Path) -> str:
    return os.path.relpath(path, start.parent)


def _markdown(meta, tab, cfg, ident, fp, f_vac, fwd_cfgs, fwd_lin, output, fig_main, fig_fwd) -> str:
    out: list[str] = []
    w = out.append
    fig4 = tab["fig4"]
    rows = sorted(fig4.rows, key=lambda r: r["speed"])
    by_v = {r["speed"]: r for r in rows}
    bands = _chaotic_bands(fig4)
    runs = _regime_runs(fig4)
    first_sustained = next(r["speed"] for r in rows if r["regime"] in ("limit_cycle", "chaotic"))
    last_damped = max(r["speed"] for r in rows if r["regime"] == "damped" and r["speed"] < first_sustained)
    first_div = next(r["speed"] for r in rows if r["regime"] == "divergent")
    nondiv_above = [r["speed"] for r in rows if r["speed"] > first_div and r["regime"] != "divergent"]
    w("# Validation: the paper's results against this model")
    w("")
    w("Generated by `OPENBLAS_NUM_THREADS=1 .venv/bin/python bench/validate_paper.py` "
      f"({meta.get('elapsed', math.nan) / 60:.0f} min on {meta['workers']} worker processes, machine shared with "
      "other jobs); do not edit by hand.")
    w("The figure: [Fig. 4 from the model against the paper's bands](" + _rel(fig_main, output) + ").")
    w("Section 9 (the speed × α(0) maps) is regenerated alone by `bench/validate_paper.py --maps-only`.")
    w("")
    w("**Configuration**: the defaults — Table 1 with the readings of `docs/model.md` (stiffness parameters")
    w("K̂ = diag(1, 4), μ = 1, sweep from the body axis), the in-vacuo frequencies pinned on the paper's 0.42")
    w("and 13.25, and the fin's static unbalance S_β identified from the paper's linear flutter speed")
    w(f"(`mass.model = flutter_speed`, `mass.flutter_speed = {cfg.mass.flutter_speed:g}`): S_β = "
      f"{ident.static_unbalance:.6g} m0 L², Ĵ = [[{ident.inertia[0, 0]:.6g}, {ident.inertia[0, 1]:.6g}], "
      f"[{ident.inertia[1, 0]:.6g}, {ident.inertia[1, 1]:.6g}]] m0 L³.")
    w("The flutter speed is therefore an input, not a result; **every other number below is a prediction**:")
    w("no other output of the paper was used to choose any input. Units: V = U∞/(ω0 L), frequencies in cycles")
    w("per unit ω0·t, angles in degrees, Lyapunov exponents λ per unit ω0·t.")
    w("")
    w("**Methods**: exact piecewise-linear integration (`BatchStepper`); regime and characteristic frequencies")
    w("from `flutter_ros.analysis.classify_response` on β (transient rule, PSD peaks, Poincaré clustering of")
    w("the maxima of β, 0–1 test K); the largest Lyapunov exponent from the tangent flow with the switching")
    w("saltation (`flutter_ros.studies.lyapunov`, fitted after a quarter of the record). A point counts as")
    w(f"**chaotic** when classified chaotic with λ > {CHAOS_LAMBDA_MIN:g} and K > {CHAOS_K_MIN:g} (both tests agree).")
    w("Unless stated, each point runs 400 units of ω0·t from Table 1's initial conditions α(0) = α̇(0) =")
    w("β̇(0) = 0, β(0) = 0.1° (one edge of the ±0.1° freeplay band), output step 0.025.")
    w("")
    # 1 ---------------------------------------------------------------
    w("## 1. Linear flutter and the in-vacuo frequencies")
    w("")
    w("| quantity | paper | this model | status |")
    w("|---|---|---|---|")
    w(f"| linear flutter speed V_F | ≈ {PAPER_FLUTTER_SPEED:g} (Figs. 4, 11) | {fp.speed:.4f} | "
      "input (identifies S_β) |")
    w(f"| flutter frequency f_F | {PAPER_FLUTTER_FREQUENCY} (Fig. 11) | {fp.frequency:.3f} | prediction, "
      f"{100 * (fp.frequency / PAPER_FLUTTER_FREQUENCY - 1):+.1f} % — open (section 8) |")
    w(f"| in-vacuo pitch frequency f_α | {PAPER_F_ALPHA} | {f_vac[0]:.4f} | pinned |")
    w(f"| in-vacuo fin frequency | 13.25 (Fig. 5) | {f_vac[1]:.4f} | pinned |")
    w("")
    w("Frequencies are cycles per unit ω0·t throughout (docs/model.md §4 gives the evidence for that unit).")
    w("")
    # 2 ---------------------------------------------------------------
    w("## 2. The paper's speeds (Figs. 5–11)")
    w("")
    w("400 units at output step 0.01 (finer than the sweep, for the spectra), from Table 1's start.")
    w("")
    w("| V | paper: regime | paper: characteristic frequencies | model: regime | model: characteristic "
      "frequencies | first frequency vs paper | λ | K | agrees? |")
    w("|---|---|---|---|---|---|---|---|---|")
    for r in sorted(tab["points"].rows, key=lambda r: r["speed"]):
        v = r["speed"]
        preg, ptxt, pf = PAPER_POINTS[v]
        mreg = "chaotic" if _chaotic(r) else r["regime"]
        f1 = _fundamental(r)
        if v == PAPER_FLUTTER_SPEED:
            cmp_txt = f"f_F {fp.frequency:.3f} vs {pf[0]} ({100 * (fp.frequency / pf[0] - 1):+.1f} %)"
        elif pf and f1:
            cmp_txt = f"{f1:.4f} vs {pf[0]} ({100 * (f1 / pf[0] - 1):+.1f} %)"
        else:
            cmp_txt = "–"
        if v == PAPER_FLUTTER_SPEED:
            ok = "the flutter point: speed by construction, frequency open"
        elif mreg == preg:
            ok = "regime yes" + (", frequency yes" if pf and f1 and abs(f1 / pf[0] - 1) < 0.02 else "")
        else:
            ok = "**no** (open)"
        w(f"| {v:g} | {ptxt} | {_freqs(pf)} | {_label(r) if mreg != 'chaotic' else 'chaotic'} | "
          f"{_freqs(r['characteristic_frequencies'])} | {cmp_txt} | {_lam(r['lyapunov'])} | {_num(r['k_01'], '.2f')} | "
          f"{ok} |")
    w("")
    w("At V = 115 the model sits exactly on its linear flutter point (zero growth rate), so the response is")
    w("classified from a 400-unit record of neutral oscillation; the sweep (section 3) has every point from")
    w(f"V = {first_div:g} divergent.")
    w("")
    # 3 ---------------------------------------------------------------
    w("## 3. Regime bands along speed (Fig. 4)")
    w("")
    w(f"{len(rows)} speeds, V = 1 to 120 at a 0.5 step, each from Table 1's initial conditions.")
    w("")
    w("| paper: regime | paper: speeds | model: regime | model: speeds |")
    w("|---|---|---|---|")
    names = {"damped": "damped", "limit_cycle": "limit cycles", "chaotic": "chaos (λ > 0, K ≈ 1)",
             "divergent": "divergent", "irregular": "irregular (classified chaotic, λ or K short of the test)"}
    for k in range(max(len(PAPER_BANDS), len(runs))):
        p = PAPER_BANDS[k] if k < len(PAPER_BANDS) else None
        m = runs[k] if k < len(runs) else None
        ptxt = f"{p[1]} | {p[2]:g} – {p[3]:g}" if p else " | "
        if p and p[0] == "divergent":
            ptxt = f"{p[1]} | above ≈ {p[2]:g}"
        mtxt = f"{names.get(m[0], m[0])} | {m[1]:g} – {m[2]:g}" if m else " | "
        w(f"| {ptxt} | {mtxt} |")
    w("")
    w("The limit-cycle runs in detail (period of the Poincaré section of β's maxima):")
    w("")
    w("| model: regime | speeds | points |")
    w("|---|---|---|")
    for lab, lo, hi, n in _model_bands(fig4):
        w(f"| {lab} | {lo:g} – {hi:g} | {n} |")
    w("")
    lam = np.array([r["lyapunov"] for r in rows if r["lyapunov"] is not None and r["regime"] == "limit_cycle"
                    and r["period_multiple"]])
    odd = [r for r in rows if r["regime"] == "limit_cycle" and r["lyapunov"] is not None
           and r["lyapunov"] > CHAOS_LAMBDA_MIN]
    f_alpha = float(in_vacuo_frequencies(FinConfig())[0])
    w(f"Chaotic bands of the model: **{_bands_text(bands)}** (paper: 13.5–15 and 49–51). Each band in units of")
    w("f_α = 0.42, the dominant frequency at its first and last point: "
      + "; ".join(f"{b[0]:g}–{b[-1]:g}: {by_v[b[0]]['dominant_frequency'] / f_alpha:.2f} f_α → "
                  f"{by_v[b[-1]]['dominant_frequency'] / f_alpha:.2f} f_α" for b in bands) + ".")
    w(f"Over the periodic limit-cycle points |λ| ≤ {np.abs(lam).max():.1e} (zero to the accuracy of the fit)"
      + ("; limit cycles with an aperiodic section and λ > 1e-3 (irregular, K small): "
         + ", ".join(f"V = {r['speed']:g} (λ = {r['lyapunov']:.2g}, K = {_num(r['k_01'], '.2f')})" for r in odd)
         if odd else "") + "; over the chaotic points λ = "
      + (f"{min(by_v[v]['lyapunov'] for b in bands for v in b):.2f} … "
         f"{max(by_v[v]['lyapunov'] for b in bands for v in b):.2f}" if bands else "–")
      + ". The full per-point table is in the appendix.")
    w("")
    if "chaos_long" in tab:
        w("Is the chaos sustained? The middle point of each chaotic band run again for 1000 units (λ fitted")
        w("after t = 300):")
        w("")
        w("| V | 400 units: λ, K | 1000 units: regime, λ, K | sustained |")
        w("|---|---|---|---|")
        for r in tab["chaos_long"].rows:
            s = by_v[r["speed"]]
            w(f"| {r['speed']:g} | {_lam(s['lyapunov'])}, {_num(s['k_01'], '.2f')} | {_label(r)}, "
              f"{_lam(r['lyapunov'])}, {_num(r['k_01'], '.2f')} | {'yes' if _chaotic(r) else 'no (transient chaos)'} |")
        w("")
    # 4 ---------------------------------------------------------------
    w("## 4. Continuation up and down in speed (hysteresis)")
    w("")
    if "continuation" not in tab:
        w("Not run in this generation (the continuation table was missing from the cache).")
        w("")
    else:
        _continuation(w, tab["continuation"], meta, last_damped, bands, first_div)
    # 5 ---------------------------------------------------------------
    v_band = meta["v_band"]
    w("## 5. The α(0) experiment")
    w("")
    w(f"The paper: at V = 50 chaos is sustained for all β(0) when α(0) < {PAPER_ALPHA0_THRESHOLD_DEG}°, and "
      "replaced by a")
    w(f"limit cycle when α(0) > {PAPER_ALPHA0_THRESHOLD_DEG}°. Repeated at V = 50 and at V = {v_band:g}, the "
      "middle of the")
    w("model's own second chaotic band; β(0) = 0.1°, α̇(0) = β̇(0) = 0, 400 units each.")
    w("")
    w(f"| α(0) [deg] | V = 50: regime, f, λ, K | V = {v_band:g}: regime, f, λ, K |")
    w("|---|---|---|")
    a50, ab = tab["alpha_V50"].rows, tab["alpha_band"].rows

    def cell(r):
        reg = "**chaotic**" if _chaotic(r) else _label(r)
        return f"{reg}, {_num(r['dominant_frequency'])}, {_lam(r['lyapunov'])}, {_num(r['k_01'], '.2f')}"

    for r1, r2 in zip(a50, ab):
        w(f"| {math.degrees(r1['value']):.3g} | {cell(r1)} | {cell(r2)} |")
    w("")
    w("β(0) at α(0) = 0 (the paper: chaos 'for all initial β(0)'):")
    w("")
    w(f"| β(0) [deg] | V = 50 | V = {v_band:g} |")
    w("|---|---|---|")
    for r1, r2 in zip(tab["beta_V50"].rows, tab["beta_band"].rows):
        w(f"| {math.degrees(r1['value']):.3g} | {cell(r1)} | {cell(r2)} |")
    w("")
    w(_alpha_summary(a50, ab, v_band))
    w("")
    w("The same experiment over every speed, as a map (speed × α(0)): section 9.")
    w("")
    # 6 ---------------------------------------------------------------
    same = fwd_cfgs["same_fin"]
    w("## 6. The forward-wing experiment")
    w("")
    w("The paper: 'Other wing/body configuration with the wing in a forward position has been tested. The")
    w("response pattern appears to be similar to that observed in Fig. 4 for wing in the rear position, except")
    w("that the chaotic bands are changed to other non-dimensional speed ranges.' It gives neither the position")
    w("nor the flutter speed of that configuration.")
    w("")
    w(f"**Position.** The wing moved forward by one root chord ({FORWARD_SHIFT:g} L): x0 = {same.wing.x_leading:g}, "
      f"xf = {same.wing.x_trailing:g}, hinge at")
    w(f"{same.wing.hinge:g} (the same ¾-chord fraction), same chord, sweep and span law. This is the largest")
    w("whole-chord move that keeps the whole wing on the cylindrical part of the body (x ≥ 0.5), so every")
    w("cross-section of the wing/body combination — and with it the slender-body interference — is the same")
    w("as for the rear wing; only the positions relative to the pitch axis (0.5) change (hinge lever 0.4 → 0.2).")
    w("")
    w("**Mass model.** The paper's text describes the same fin tested in another position. The fin's static")
    w("moment about its own hinge, S_β, is a property of the fin alone, so the defensible model keeps it at the")
    w(f"rear-wing identified value (`mass.model = in_vacuo_frequencies`, `mass.fin_static_unbalance = "
      f"{ident.static_unbalance:.6g}`),")
    w("with the in-vacuo frequencies still pinned on 0.42 and 13.25 as for the rear wing (the paper gives no")
    w("other frequencies for the forward wing). Re-identifying S_β from V_F = 115 would assume that the moved")
    w("wing flutters at the same speed, which the paper does not say; it is shown as a second variant only.")
    w("")
    w("| configuration | S_β [m0 L²] | J_αβ [m0 L³] | linear V_F | f_F | chaotic bands (λ > 0, K ≈ 1) | "
      "damped up to | first divergent |")
    w("|---|---|---|---|---|---|---|---|")

    def summary_row(name, table, p, s_beta, inertia):
        pr = sorted(table.rows, key=lambda r: r["speed"])
        fs = next((r["speed"] for r in pr if r["regime"] in ("limit_cycle", "chaotic")), math.nan)
        ld = max((r["speed"] for r in pr if r["regime"] == "damped" and r["speed"] < fs), default=math.nan)
        fd = next((r["speed"] for r in pr if r["regime"] == "divergent"), math.nan)
        w(f"| {name} | {s_beta:.5g} | {inertia[0, 1]:.5g} | {p.speed:.2f} | {p.frequency:.3f} | "
          f"{_bands_text(_chaotic_bands(table))} | {ld:g} | {_num(fd, 'g')} |")

    summary_row("rear wing (default)", fig4, fp, ident.static_unbalance, ident.inertia)
    p_s, sb_s, j_s = fwd_lin["same_fin"]
    summary_row("forward wing, same fin (S_β kept)", tab["forward_same_fin"], p_s, sb_s, j_s)
    p_r, sb_r, j_r = fwd_lin["reidentified"]
    if "forward_reidentified" in tab:
        summary_row("forward wing, S_β re-identified to V_F = 115", tab["forward_reidentified"], p_r, sb_r, j_r)
    w("")
    w("Dominant frequency of the forward wing (same fin): [figure](" + _rel(fig_fwd, output) + ").")
    w("")
    w(_forward_summary(fig4, tab["forward_same_fin"], tab.get("forward_reidentified")))
    w("")
    w("The forward wing over speed × α(0), beside the rear wing: section 9.")
    w("")
    # 7 ---------------------------------------------------------------
    w("## 7. The figure")
    w("")
    w(f"![Fig. 4 from the model]({_rel(fig_main, output)})")
    w("")
    w("Dominant frequency of β against speed, the model's regimes shaded (Table 1 start, 400 units per point),")
    w("the multiples n·f_α of the in-vacuo pitch frequency dashed, the paper's regime bands as bars along the")
    w("top (chaos 13.5–15 and 49–51 are the two narrow red bars), and the first characteristic frequency of the")
    w("paper's Figs. 5, 6, 8, 10 and 11 as black stars (Fig. 11's star is the flutter frequency 8.80 at 115).")
    w("Damped points show the frequency of their decaying transient (the spike near V = 8 is the fin mode,")
    w("about 13.2, off the scale).")
    w("")
    # 8 ---------------------------------------------------------------
    w("## 8. Agreement, differences and open points")
    w("")
    w(_discussion(tab, fp, bands, by_v, last_damped, first_sustained, first_div, nondiv_above, v_band))
    w("")
    # appendix --------------------------------------------------------
    w("## Appendix: every point of the Fig. 4 sweep")
    w("")
    w("| V | regime | dominant frequency | fundamental | β amplitude [deg] | α amplitude [deg] | λ | K |")
    w("|---|---|---|---|---|---|---|---|")
    for r in rows:
        reg = "chaotic" if _chaotic(r) else _label(r)
        w(f"| {r['speed']:g} | {reg} | {_num(r['dominant_frequency'], '.4g')} | {_num(r['fundamental'], '.4g')} | "
          f"{_num(r['beta_amplitude_deg'])} | {_num(r['alpha_amplitude_deg'])} | {_lam(r['lyapunov'])} | "
          f"{_num(r['k_01'], '.2f')} |")
    return "\n".join(out) + "\n"


def _continuation(w, cont: SweepTable, meta, last_damped, bands, first_div) -> None:
    up = {r["speed"]: r for r in cont.select(direction="up").rows}
    down = {r["speed"]: r for r in cont.select(direction="down").rows}
    lo, hi = meta.get("continuation_range", (1.0, 120.0))
    w(f"The 0.5 grid over V = {lo:g}–{hi:g} (the onset and both chaotic bands), {meta['continuation_duration']:g} "
      "units per point; on each path a point starts from the")
    w("previous point's final state (after a divergent point the path restarts from Table 1's start).")
    w("")
    w("| path | damped up to | chaotic bands (λ > 0, K ≈ 1) | first divergent |")
    w("|---|---|---|---|")
    w(f"| independent (section 3), all speeds | {last_damped:g} | {_bands_text(bands)} | {first_div:g} |")
    for name, path in (("up", up), ("down", down)):
        t = SweepTable(list(path.values()))
        pr = sorted(t.rows, key=lambda r: r["speed"])
        fs = next((r["speed"] for r in pr if r["regime"] in ("limit_cycle", "chaotic")), math.nan)
        ld = max((r["speed"] for r in pr if r["regime"] == "damped" and r["speed"] < fs), default=math.nan)
        fd = next((r["speed"] for r in pr if r["regime"] == "divergent"), math.nan)
        w(f"| {name} | {_num(ld, 'g')} | {_bands_text(_chaotic_bands(t))} | {_num(fd, 'g') if fd < hi else 'none'} |")
    w("")
    diff = [v for v in sorted(up) if ("chaotic" if _chaotic(up[v]) else up[v]["regime"])
            != ("chaotic" if _chaotic(down[v]) else down[v]["regime"])]
    summary = []
    for name, path in (("up", up), ("down", down)):
        pr = sorted(path.values(), key=lambda r: r["speed"])
        fs = next((r["speed"] for r in pr if r["regime"] in ("limit_cycle", "chaotic")), math.nan)
        damped = [r["speed"] for r in pr if r["regime"] == "damped" and r["speed"] < fs]
        chaos = {v for b in _chaotic_bands(SweepTable(pr)) for v in b}
        found = [b for b in bands if lo <= b[0] <= hi and set(b) & chaos]
        missing = [b for b in bands if lo <= b[0] <= hi and not set(b) & chaos]
        summary.append(f"on the {name} path sustained motion starts at V = {fs:g}"
                       + (f" (damped up to {max(damped):g})" if damped else " (no damped point on the path)")
                       + (f", chaos in the independent band(s) {_bands_text(found)}" if found else "")
                       + (f", no chaos in the independent band(s) {_bands_text(missing)}" if missing else ""))
    w("In words: " + "; ".join(summary) + ". The onset from Table 1's start is an amplitude threshold (limit "
      "cycles coexist with a stable rest state below it), and the chaotic attractors coexist with limit "
      "cycles: which one a run reaches depends on its initial state, as the paper's α(0) experiment says.")
    w("")
    w(f"The up and down paths differ in regime at {len(diff)} of {len(up)} speeds"
      + (f": {', '.join(f'{v:g}' for v in diff[:40])}" + (" …" if len(diff) > 40 else "") + "." if diff else "."))
    w("")


def _attractor(r: dict[str, Any]) -> str:
    return "chaos" if _chaotic(r) else f"{_label(r)} at f = {_num(r['dominant_frequency'], '.4g')}"


def _alpha_summary(a50, ab, v_band) -> str:
    """Where the outcome changes with α(0): chaos ↔ regular, or one limit cycle to another (f by > 1 %)."""
    lines = []
    for v, rs in ((50.0, a50), (v_band, ab)):
        alphas = [math.degrees(r["value"]) for r in rs]
        changes = []
        for (a0, r0), (a1, r1) in zip(zip(alphas, rs), zip(alphas[1:], rs[1:])):
            f0, f1 = r0["dominant_frequency"], r1["dominant_frequency"]
            if _chaotic(r0) != _chaotic(r1) or (not _chaotic(r0) and (
                    r0["regime"] != r1["regime"] or (f0 and f1 and abs(f1 / f0 - 1) > 0.01))):
                changes.append((a0, a1, r0, r1))
        if not changes:
            lines.append(f"- V = {v:g}: the same attractor for every α(0) in 0–0.3° ({_attractor(rs[0])}): "
                         "no threshold.")
        else:
            parts = [f"between α(0) = {a0:.3g}° and {a1:.3g}° from {_attractor(r0)} to {_attractor(r1)}"
                     for a0, a1, r0, r1 in changes]
            kind = "a single threshold" if len(changes) == 1 else f"{len(changes)} changes (interleaved basins)"
            lines.append(f"- V = {v:g}: {kind}: " + "; ".join(parts) + f" (paper, at V = 50: chaos below "
                         f"{PAPER_ALPHA0_THRESHOLD_DEG}°, a limit cycle above).")
    return "\n".join(lines)


def _forward_summary(rear, fwd, reid) -> str:
    rb, fb = _chaotic_bands(rear), _chaotic_bands(fwd)
    rib = _chaotic_bands(reid) if reid is not None else []
    lines = [f"- Rear wing: chaotic bands {_bands_text(rb)}; forward wing (same fin): {_bands_text(fb)}; forward "
             f"wing, S_β re-identified: {_bands_text(rib)}."]
    if fb and rb:
        moved = [b for b in fb if not any(set(b) & set(c) for c in rb)]
        lines.append("- The forward wing keeps chaotic bands below its flutter speed, "
                     + ("at other speeds than the rear wing's: the paper's observation is reproduced qualitatively."
                        if moved else "but at the rear wing's speeds: the paper's 'bands moved' is not reproduced."))
    elif rb and not fb:
        lines.append("- The forward wing has no chaotic band: the paper's 'similar pattern, bands moved' is not "
                     "reproduced with this position and mass model (open).")
    return "\n".join(lines)


def _discussion(tab, fp, bands, by_v, last_damped, first_sustained, first_div, nondiv_above, v_band) -> str:
    f25, f60 = _fundamental(by_v[25.0]), _fundamental(by_v[60.0])
    pts = {r["speed"]: r for r in tab["points"].rows}
    f_alpha = float(in_vacuo_frequencies(FinConfig())[0])
    b1 = bands[0] if bands else [math.nan]
    b2 = bands[1] if len(bands) > 1 else [math.nan]
    top1 = by_v[b1[-1]]["dominant_frequency"] / f_alpha if bands else math.nan
    top2 = by_v[b2[-1]]["dominant_frequency"] / f_alpha if len(bands) > 1 else math.nan
    # the paper's own frequency at its first band's top edge (V = 15), interpolated between Figs. 6 and 8
    f15_paper = 0.727 + (1.300 - 0.727) * (15.0 - 13.0) / (25.0 - 13.0)
    a_band = tab["alpha_band"].rows
    chaos_a = [math.degrees(r["value"]) for r in a_band if _chaotic(r)]
    lco_a = [math.degrees(r["value"]) for r in a_band if r["regime"] == "limit_cycle" and r["period_multiple"]]
    first_lco_a = min((a for a in lco_a if a > max(chaos_a, default=-1.0)), default=math.nan)
    beta_all_chaotic = all(_chaotic(r) for r in tab["beta_band"].rows)
    f_same = _chaotic_bands(tab["forward_same_fin"])
    a50 = tab["alpha_V50"].rows
    jumps = [(math.degrees(r0["value"]), math.degrees(r1["value"])) for r0, r1 in zip(a50, a50[1:])
             if r0["dominant_frequency"] and r1["dominant_frequency"]
             and abs(r1["dominant_frequency"] / r0["dominant_frequency"] - 1) > 0.01]
    v50_change = ("the attractor changes from one limit cycle to another between α(0) = "
                  + "; ".join(f"{a:.3g}° and {b:.3g}°" for a, b in jumps)
                  + ", near the paper's number, which is not claimed as agreement (no chaos is involved)."
                  if jumps else "no α(0) changes the attractor.")
    lines = [
        "**Reproduced**, and pinned as literature-derived regression tests in `tests/studies/test_paper_regimes.py`",
        "(tolerances justified there from the paper's own numbers):",
        "",
        f"- Damped response up to the onset: damped to V = {last_damped:g}, sustained from {first_sustained:g} "
        "(paper: damped below 13, limit cycle at 13): the onset within one step of the paper's 0.5 grid.",
        f"- V = 2 (Fig. 5): damped, with the spectral lines {_freqs(pts[2.0]['characteristic_frequencies'], 2)} "
        "(caption: 0.42, 13.25).",
        f"- A chaotic band right after the onset, {_span_text(b1)}, overlapping the paper's 13.5–15, with λ > 0 and",
        "  K ≈ 1, sustained over 1000 units, β jumping between the band edges as the paper describes (Fig. 7).",
        f"- LCO₁ at V = 25 (Fig. 8): fundamental {f25:.4f} against 1.300, with odd harmonics only (3, 5, 9 × as the",
        "  caption's 3.900, 6.507, 11.707: a cycle symmetric about β = 0, jumping between ±0.1°), and at V = 60",
        f"  (Fig. 10) a limit cycle at {f60:.4f} against 3.340 with the caption's even harmonics (2, 3, 4 ×: not",
        "  symmetric). Between them the dominant frequency rises almost linearly with speed, as in Fig. 4.",
        f"- A second chaotic band, {_span_text(b2)} (paper: 49–51), inside the window the flutter-frequency error",
        "  allows (the slow test: 49–51 scaled by 1 ± 12.5 %).",
        f"- The α(0) experiment in that band (V = {v_band:g}): chaos for α(0) = "
        f"{', '.join(f'{a:.3g}°' for a in chaos_a)} and a period-1 limit cycle from α(0) = {first_lco_a:.3g}° on "
        "(paper at its V = 50: chaos below 0.15°, a limit cycle above); "
        + ("chaos for every β(0) tried at α(0) = 0, as the paper says ('for all initial β(0)'). "
           if beta_all_chaotic else "")
        + "The slow test pins the limit cycle at α(0) = 0.3° (twice the paper's threshold).",
        f"- Divergence from V = {first_div:g}, the linear flutter speed, and bounded limit cycles up to it"
        + (": the freeplay neither lowers nor raises the divergence boundary, as the paper finds ('divergent "
           "oscillations are obtained above the same flight speed than the equivalent linear system')."
           if not nondiv_above else f" (but bounded again at {nondiv_above})."),
        "",
        "**Differences, explained:**",
        "",
        "- The chaotic bands sit where the paper's narrative puts its pattern changes — where the response",
        "  frequency crosses multiples of f_α: the model's first band ends at "
        f"{top1:.2f} f_α and its second at {top2:.2f} f_α. The paper's",
        "  own frequency at its first band's top edge (V = 15), interpolated between Fig. 6 (0.727 at 13) and",
        f"  Fig. 8 (1.300 at 25), is {f15_paper:.3f} = {f15_paper / f_alpha:.2f} f_α: the same crossing. The model's",
        "  frequency is a few per cent below the paper's just above the onset, so it reaches 2 f_α half a unit",
        "  to one unit of V later, which shifts the first band from 13.5–15 to "
        f"{_span_text(b1)}. V = 14 (Fig. 7) is therefore a period-2 limit",
        "  cycle in the model — the period doubling on the way into its band — not yet chaos.",
        f"- V = 13 (Fig. 6): the model is still damped (onset {first_sustained:g}); from Table 1's band-edge start",
        "  the onset is an amplitude threshold (section 4: on a continuation path the limit cycles persist to",
        "  lower speeds), sensitive to small model differences.",
        "",
        "**Open** (not reproduced, or not compared; not pinned by tests):",
        "",
        f"- The linear flutter frequency, {fp.frequency:.2f} against Fig. 11's 8.80 "
        f"({100 * (fp.frequency / PAPER_FLUTTER_FREQUENCY - 1):+.1f} %). The mass-balanced fin",
        "  gave 8.74 at V_F = 89.4 (docs/model.md, sensitivity evidence): identifying S_β from the flutter",
        "  speed trades the speed gap for a frequency gap, and no S_β gives both. The unpublished mass",
        "  distribution (beyond the one coupling identified) and the paper's undescribed trailing-edge and",
        "  afterbody treatment are the candidates; nothing here decides between them.",
        f"- The second band's position: {_span_text(b2)} against 49–51. It ends where the model's frequency reaches",
        f"  {top2:.2f} f_α, but the paper's frequency near V = 50 is not published (Fig. 9 is chaotic), so whether",
        "  the paper's band ends at the same crossing cannot be checked. V = 50 (Fig. 9) is therefore a",
        "  limit cycle in the model.",
        "- The α(0) threshold value: between "
        f"{max(chaos_a, default=math.nan):.3g}° and {first_lco_a:.3g}° at V = {v_band:g} against the paper's 0.15° at "
        "V = 50; at the model's V = 50 (a limit cycle for every α(0)) " + v50_change + " α(0) = 0.05° at V = "
        f"{v_band:g} is ambiguous (λ > 0 but K small: intermittent or a long transient).",
        "- The paper's LCO₂ … LCO₅ sequence (double oscillations about +0.1°, sinusoidal, about −0.1°, sinusoidal):",
        "  the model's limit cycles between its second band and flutter have periods 1 and 2 and stretches with",
        "  an aperiodic Poincaré section and λ ≈ 0 (quasi-periodic), section 3; their shapes were not compared",
        "  with the paper's descriptions, which give no speeds for the individual LCOs.",
        "- The forward wing (section 6): its position is not published. With the chosen position and the same",
        f"  fin the chaotic bands move ({_bands_text(f_same)}), as the paper says, but there are more of",
        "  them than for the rear wing, where the paper calls the pattern similar.",
        "- The speed × α(0) maps of both wings (section 9) compare the α(0) threshold over every speed and",
        "  list what they reproduce and what not.",
    ]
    return "\n".join(lines)


def maps_only(cache: Path | None, output: Path, figures: Path, workers: int | None,
              speeds: tuple[float, float, int], alphas_deg: tuple[float, float, int], settings: MapSettings) -> int:
    """Compute the maps (into ``cache``, or a temporary directory) and splice section 9 into ``output``."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        folder = cache or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        run_file = folder / "run.json"
        meta: dict[str, Any] = json.loads(run_file.read_text()) if run_file.exists() else {"timings": {}}
        meta.setdefault("timings", {})
        compute_maps(folder, workers, speeds, alphas_deg, settings, meta)
        section = render_maps(folder, output, figures)
    text = output.read_text() if output.exists() else ""
    output.parent.mkdir(parents=True, exist_ok=True)
    output.write_text(splice_maps_section(text, section))
    print(f"wrote section 9 of {output}", file=sys.stderr)
    return 0


def _smoke_check(output: Path, figures: Path, cache: Path) -> list[str]:
    """What the smoke run must have produced: every section, the four figures, the regimes physics fixes."""
    problems = []
    md = output.read_text()
    for head in [f"## {k}. " for k in range(1, 10)] + ["## Appendix", MAPS_BEGIN, MAPS_END]:
        if head not in md:
            problems.append(f"{output} lacks {head!r}")
    for name in ("fig4_frequency_speed.png", "fig4_forward_wing.png", "map_alpha0_rear_wing.png",
                 "map_alpha0_forward_wing.png"):
        path = figures / name
        if not path.exists() or path.read_bytes()[:8] != b"\x89PNG\r\n\x1a\n":
            problems.append(f"{path} is not a PNG")
    rows = {r["speed"]: r["regime"] for r in SweepTable.from_json(cache / "fig4.json").rows}
    rear = load_map(cache / "maps" / "alpha_rear.json")
    # far below the onset the freeplay response decays; above the linear flutter speed it diverges
    if rows.get(2.0) != "damped" or rows.get(118.0) != "divergent":
        problems.append(f"sweep: V = 2 {rows.get(2.0)}, V = 118 {rows.get(118.0)} (expected damped, divergent)")
    first, last = rear.regime[:, 0], rear.regime[:, -1]
    if not (np.all(first == REGIMES.index("damped")) and np.all(last == REGIMES.index("divergent"))):
        problems.append(f"map: V = {rear.speeds[0]:g} {first.tolist()}, V = {rear.speeds[-1]:g} {last.tolist()} "
                        "(expected all damped, all divergent)")
    return problems


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("-o", "--output", default=None,
                        help="markdown file written [docs/validation.md; --smoke: bench/results/validate_paper_smoke/]")
    parser.add_argument("--figures", default=None,
                        help="directory of the PNG figures [docs/figures; --smoke: beside the markdown]")
    parser.add_argument("--smoke", action="store_true",
                        help="a handful of points and two tiny maps through the same code (seconds); writes only "
                        "under bench/results/ or --output, never docs/")
    parser.add_argument("--cache", default=None, help="keep the raw sweep tables (JSON) here [a temporary directory]")
    parser.add_argument("--render-only", action="store_true", help="render from --cache without integrating")
    parser.add_argument("--maps-only", action="store_true",
                        help="compute (or reuse from --cache) only the two speed × α(0) maps, draw their figures "
                        "and replace section 9 of the existing --output in place")
    parser.add_argument("--workers", type=int, default=None, help="sweep worker processes [CPU count]")
    parser.add_argument("--continuation-duration", type=float, default=100.0,
                        help="units of ω0·t per point on the up/down paths [100]")
    parser.add_argument("--continuation-range", type=float, nargs=2, default=(10.0, 60.0), metavar=("LO", "HI"),
                        help="speeds of the up/down paths, on the 0.5 grid [10 60: the onset and both chaotic bands]")
    args = parser.parse_args()
    if args.render_only and not args.cache:
        parser.error("--render-only needs --cache")
    if args.smoke:
        return smoke(args)
    output = Path(args.output or REPO / "docs" / "validation.md")
    figures = Path(args.figures or REPO / "docs" / "figures")
    if args.maps_only:
        return maps_only(Path(args.cache) if args.cache else None, output, figures, args.workers, MAP_SPEEDS,
                         MAP_ALPHAS_DEG, MapSettings())
    if args.cache:
        cache = Path(args.cache)
        if not args.render_only:
            compute(cache, args.workers, args.continuation_duration, tuple(args.continuation_range))
        render(cache, output, figures)
    else:
        import tempfile

        with tempfile.TemporaryDirectory() as tmp:
            compute(Path(tmp), args.workers, args.continuation_duration, tuple(args.continuation_range))
            render(Path(tmp), output, figures)
    return 0


def smoke(args: argparse.Namespace) -> int:
    """The whole generation on :data:`SMOKE_PLAN`, into bench/results/ (or --output), then checked."""
    import shutil
    import tempfile

    output = Path(args.output or REPO / "bench" / "results" / "validate_paper_smoke" / "validation.md").resolve()
    figures = Path(args.figures or output.parent / "figures").resolve()
    docs = (REPO / "docs").resolve()
    if docs in (output.parent, *output.parents) or docs in (figures, *figures.parents):
        raise SystemExit("validate_paper.py --smoke: refusing to write under docs/ (give --output elsewhere)")
    t0 = time.perf_counter()
    cache = Path(args.cache) if args.cache else Path(tempfile.mkdtemp(prefix="validate_paper_smoke_"))
    try:
        compute(cache, args.workers or 1, 40.0, (13.0, 16.0), SMOKE_PLAN)
        output.parent.mkdir(parents=True, exist_ok=True)
        render(cache, output, figures)
        problems = _smoke_check(output, figures, cache)
    finally:
        if not args.cache:
            shutil.rmtree(cache, ignore_errors=True)
    for p in problems:
        print(f"validate_paper smoke: {p}", file=sys.stderr)
    print(f"validate_paper smoke: {'ok' if not problems else 'FAILED'} in {time.perf_counter() - t0:.0f} s, wrote "
          f"{output} and {figures}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
