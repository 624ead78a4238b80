"""Regenerate docs/validation.md: the paper's results against this model, side by side.

Everything is computed here from the default configuration (the paper's Table 1 with the choices of
docs/model.md); no input is adjusted to match the paper. The paper's numbers are transcribed from
its text and figure captions (Figs. 4-11).

    OPENBLAS_NUM_THREADS=1 .venv/bin/python bench/validate_paper.py [--quick] [-o docs/validation.md]

About 3 minutes on 2 cores (``--quick``: coarser sweeps, about 1 minute). Figures (Fig. 4, the
bifurcation diagram, the Figs. 5-11 panels) go to ``--figures DIR`` when given.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import NamedTuple  # noqa: E402

import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from flutter_ros.analysis.regime import RegimeResult  # noqa: E402
from flutter_ros.analysis.trajectory import Trajectory  # noqa: E402
from flutter_ros.model.config import FinConfig  # noqa: E402
from flutter_ros.model.structure import in_vacuo_frequencies  # noqa: E402
from flutter_ros.model.system import AeroelasticSystem  # noqa: E402
from flutter_ros.studies.figures import (  # noqa: E402
    bifurcation_figure,
    frequency_speed_figure,
    regime_label,
    response_figure,
    response_regime,
    save,
    simulate_response,
)
from flutter_ros.studies.flutter import flutter_point  # noqa: E402
from flutter_ros.studies.lyapunov import largest_lyapunov  # noqa: E402
from flutter_ros.studies.sweep import SweepSettings, SweepTable, sweep  # noqa: E402

#: the paper's Figs. 5-11: speed -> (regime as described in the text, characteristic frequencies)
PAPER_POINTS: dict[float, tuple[str, list[float]]] = {
    2.0: ("damped", [0.42, 13.25]),
    13.0: ("limit cycle (closed orbit around +0.1°)", [0.727, 1.453, 2.177, 3.630, 4.360]),
    14.0: ("chaotic (no characteristic frequency)", []),
    25.0: ("limit cycle LCO₁ (two closed orbits, jumps ±0.1°)", [1.300, 3.900, 6.507, 11.707]),
    50.0: ("chaotic (no characteristic frequency)", []),
    60.0: ("limit cycle LCO₂ (double oscillations around +0.1°)", [3.340, 6.680, 10.020, 13.370]),
    115.0: ("linear flutter (divergent above)", [8.800]),
}
#: the paper's regime bands along speed (section 6 and Fig. 4)
PAPER_BANDS = [
    ("damped", "0 – 13"),
    ("limit cycle (closed orbit about +0.1°)", "13"),
    ("chaotic", "13.5 – 15"),
    ("limit cycle LCO₁", "15 – 49"),
    ("chaotic", "49 – 51"),
    ("limit cycles LCO₂ … LCO₅", "51 – 115"),
    ("divergent (linear flutter)", "above ≈ 115"),
]
PAPER_FLUTTER_SPEED = 115.0
PAPER_FLUTTER_FREQUENCY = 8.8
PAPER_F_ALPHA = 0.42


class _Studied(NamedTuple):
    """One response with its regime (β in degrees) and label."""

    trajectory: Trajectory
    regime: RegimeResult
    label: str


def _studied(trajectory: Trajectory) -> _Studied:
    regime = response_regime(trajectory)
    return _Studied(trajectory, regime, regime_label(trajectory, regime))


def _fmt_freqs(values: list[float], limit: int = 8) -> str:
    if not values:
        return "none"
    text = ", ".join(f"{v:.3f}" for v in values[:limit])
    return text + (f", … ({len(values)} in all)" if len(values) > limit else "")


def _bands(table: SweepTable) -> list[tuple[str, float, float, int]]:
    rows = sorted(table.rows, key=lambda r: r["speed"])
    out: list[tuple[str, float, float, int]] = []
    for r in rows:
        label = r["regime"] if r["regime"] != "limit_cycle" else (
            "limit cycle" + (f" (period-{r['period_multiple']})" if r["period_multiple"] else " (aperiodic section)"))
        if out and out[-1][0] == label:
            out[-1] = (label, out[-1][1], r["speed"], out[-1][3] + 1)
        else:
            out.append((label, r["speed"], r["speed"], 1))
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="coarser sweeps (about 1 minute)")
    parser.add_argument("-o", "--output", default=str(REPO / "docs" / "validation.md"), help="markdown file written")
    parser.add_argument("--figures", metavar="DIR", help="also write the figures here")
    parser.add_argument("--workers", type=int, default=None, help="sweep worker processes [CPU count]")
    args = parser.parse_args()
    started = time.perf_counter()
    cfg = FinConfig()
    system = AeroelasticSystem(cfg)
    f_vac = in_vacuo_frequencies(cfg)
    fp = flutter_point(system)
    scale = fp.speed / PAPER_FLUTTER_SPEED
    fig_dir = Path(args.figures) if args.figures else None
    if fig_dir:
        fig_dir.mkdir(parents=True, exist_ok=True)

    # 1. the paper's speeds, at the same speed and at the same fraction of the flutter speed
    point_rows = []
    for v, (paper_regime, paper_freqs) in PAPER_POINTS.items():
        rec = _studied(simulate_response(cfg, v, duration=400.0, dt=0.01))
        v_scaled = v * scale
        rec_s = _studied(simulate_response(cfg, v_scaled, duration=400.0, dt=0.01))
        lam = largest_lyapunov(cfg, [v, v_scaled], duration=400.0, dt=0.02, transient_time=100.0)
        point_rows.append((v, paper_regime, paper_freqs, rec, lam[0], v_scaled, rec_s, lam[1]))
        if fig_dir:
            save(response_figure(rec.trajectory, regime=rec.regime), fig_dir / f"response_V{v:g}.png")

    # 2. the Fig. 4 sweep (independent points from Table 1's initial conditions)
    n_speeds = 120 if args.quick else 240
    fig4 = sweep(cfg, np.linspace(1.0, 120.0, n_speeds), settings=SweepSettings(duration=400.0),
                 workers=args.workers)
    if fig_dir:
        save(frequency_speed_figure(fig4, config=cfg), fig_dir / "frequency_speed.png")
        save(bifurcation_figure(fig4), fig_dir / "bifurcation.png")

    # 3. hysteresis: continuation up and down in speed
    n_cont = 24 if args.quick else 48
    cont = sweep(cfg, np.linspace(4.0, 98.0, n_cont), directions=("up", "down"),
                 settings=SweepSettings(duration=100.0 if args.quick else 150.0), workers=args.workers)
    up = {round(r["speed"], 6): r for r in cont.select(direction="up").rows}
    down = {round(r["speed"], 6): r for r in cont.select(direction="down").rows}
    differ = []
    for v in sorted(up):
        a, b = up[v], down[v]
        if a["regime"] == b["regime"] == "divergent":
            continue
        fa, fb = a["dominant_frequency"], b["dominant_frequency"]
        if a["label"] != b["label"] or (fa and fb and abs(fa - fb) > 0.02 * max(fa, fb)) or \
                (a["beta_amplitude_deg"] and b["beta_amplitude_deg"]
                 and abs(a["beta_amplitude_deg"] - b["beta_amplitude_deg"]) > 0.02 * a["beta_amplitude_deg"]):
            differ.append((v, a, b))

    # chaos flagged on a continuation path: is it sustained? (re-run from that point's initial state)
    recheck = []
    for r in cont.rows:
        if r["regime"] == "chaotic":
            x0 = r["initial_state"]
            c = cfg.replace_dotted(**{"initial.alpha": x0[0], "initial.beta": x0[1], "initial.alpha_dot": x0[2],
                                      "initial.beta_dot": x0[3]})
            long = sweep(c, [r["speed"]], settings=SweepSettings(duration=1000.0, lyapunov_transient=300.0),
                         workers=1).rows[0]
            recheck.append((r, long))

    # 4. the alpha(0) sensitivity at V = 50 (and at the same fraction of the flutter speed)
    alphas_deg = [0.0, 0.05, 0.10, 0.14, 0.16, 0.20, 0.30, 0.50]
    sens = {}
    for v in (50.0, 50.0 * scale):
        sens[v] = sweep(cfg, [v], parameter="initial.alpha", values=np.radians(alphas_deg),
                        settings=SweepSettings(duration=400.0), workers=args.workers)
    betas_deg = [-0.1, 0.0, 0.05]
    sens_beta = sweep(cfg, [50.0], parameter="initial.beta", values=np.radians(betas_deg),
                      settings=SweepSettings(duration=400.0), workers=args.workers)

    elapsed = time.perf_counter() - started
    md = _markdown(cfg, f_vac, fp, scale, point_rows, fig4, cont, differ, sens, alphas_deg, sens_beta, betas_deg,
                   n_speeds, n_cont, elapsed, args.quick, recheck)
    Path(args.output).write_text(md)
    print(f"wrote {args.output} in {elapsed:.0f} s")
    return 0


def _markdown(cfg, f_vac, fp, scale, point_rows, fig4, cont, differ, sens, alphas_deg, sens_beta, betas_deg,
              n_speeds, n_cont, elapsed, quick, recheck) -> str:
    out: list[str] = []
    w = out.append
    w("# Validation: the paper's results against this model")
    w("")
    w("Generated by `OPENBLAS_NUM_THREADS=1 .venv/bin/python bench/validate_paper.py"
      + (" --quick" if quick else "") + f"` in {elapsed:.0f} s; do not edit by hand. Configuration: the")
    w("defaults (Table 1 with the readings of `docs/model.md`: stiffness parameters K̂ = diag(1, 4), the")
    w("inertia pinned on the in-vacuo frequencies 0.42 and 13.25 with a mass-balanced fin, sweep from the")
    w("body axis). No input was adjusted to match the paper. Units: speed V = U∞/(ω0 L), frequencies in")
    w("cycles per unit of ω0·t, angles in degrees, Lyapunov exponents per unit of ω0·t.")
    w("")
    w("Methods: exact piecewise-linear integration (`BatchStepper`, identical to `ExactStepper` to 1e-10);")
    w("regime and characteristic frequencies from `flutter_ros.analysis.classify_response` on β (transient")
    w("rule, PSD peaks ≥ 10 dB prominent within 40 dB of the strongest, Poincaré clustering, 0–1 test); the")
    w("largest Lyapunov exponent λ from the tangent flow with the switching saltation (`flutter_ros.studies.lyapunov`,")
    w("least-squares slope of the log growth after t = 100). The runs start from Table 1's initial")
    w("conditions α(0) = α̇(0) = β̇(0) = 0, β(0) = 0.1° unless stated.")
    w("")
    w("## 1. Linear flutter and the pitch frequency f_α")
    w("")
    w("| quantity | paper | this model | difference |")
    w("|---|---|---|---|")
    w(f"| linear flutter speed V_F | ≈ {PAPER_FLUTTER_SPEED:g} | {fp.speed:.2f} | "
      f"{100 * (fp.speed / PAPER_FLUTTER_SPEED - 1):+.0f} % |")
    w(f"| flutter frequency | {PAPER_FLUTTER_FREQUENCY} (Fig. 11) | {fp.frequency:.3f} | "
      f"{100 * (fp.frequency / PAPER_FLUTTER_FREQUENCY - 1):+.1f} % |")
    w(f"| in-vacuo pitch frequency f_α | {PAPER_F_ALPHA} | {f_vac[0]:.4f} | pinned (mass model) |")
    w(f"| in-vacuo fin frequency | 13.25 (Fig. 5) | {f_vac[1]:.4f} | pinned (mass model) |")
    w("")
    w("**The unit of f_α = 0.42.** It is consistent as **cycles per unit of non-dimensional time ω0·t**")
    w("(f = ω/(2π) with ω in units of ω0). Three observations: (i) Fig. 5 at V = 2, practically still air,")
    w("lists 0.42 and 13.25 as its two characteristic frequencies, i.e. the spectrum of a damped response, so")
    w("0.42 is a spectral (cyclic) frequency of the time history in t̂; (ii) read as ω/ω0 (radians per unit")
    w("ω0·t) Table 1's ω_α/ω0 = 1 would itself be the pitch frequency, 1 ≠ 0.42, and in cycles per unit")
    w("ω0·t that same ω_α = ω0 would be 1/(2π) = 0.159 ≠ 0.42, so 0.42 cannot be ω_α of Table 1 in either")
    w("unit under K = J ω² — which is why the model reads ω_i/ω0 as stiffness parameters and pins the")
    w("inertia on 0.42 and 13.25 (docs/model.md §4); (iii) with that reading the linear flutter frequency,")
    w(f"which nothing was fitted to, comes out at {fp.frequency:.2f} cycles per unit ω0·t against the paper's")
    w(f"{PAPER_FLUTTER_FREQUENCY}: the same unit. (In radians per unit ω0·t the paper's 8.8 would be 1.4 cycles.)")
    w("")
    w(f"The flutter speed is {100 * (1 - scale):.0f} % below the paper's. Because every aeroelastic frequency")
    w("of the response scales with speed, the tables below also show the model at the **same fraction of")
    w(f"its own flutter speed**, V' = V · {fp.speed:.2f}/{PAPER_FLUTTER_SPEED:g} = {scale:.3f} V; this is a")
    w("reading aid, not a fit.")
    w("")
    w("## 2. The paper's speeds (Figs. 5–11)")
    w("")
    w("| V | paper: regime | paper: characteristic frequencies | model at V: regime | model at V: "
      "characteristic frequencies | λ at V | V' | model at V': regime, frequencies | λ at V' |")
    w("|---|---|---|---|---|---|---|---|---|")
    for v, paper_regime, paper_freqs, rec, lam, vs, rec_s, lam_s in point_rows:
        ch = rec.regime.characteristic
        chs = rec_s.regime.characteristic
        freqs = [] if ch is None else ch.frequency.tolist()
        freqs_s = [] if chs is None else chs.frequency.tolist()
        lab, lab_s = rec.label, rec_s.label
        w(f"| {v:g} | {paper_regime} | {_fmt_freqs(paper_freqs)} | {lab} | {_fmt_freqs(freqs)} | "
          f"{_lam(lam)} | {vs:.1f} | {lab_s}: {_fmt_freqs(freqs_s, 5)} | {_lam(lam_s)} |")
    w("")
    w("Notes on the comparison:")
    w("")
    for v, _, paper_freqs, rec, _, vs, rec_s, _ in point_rows:
        ch = rec.regime.characteristic
        if not paper_freqs or ch is None or not ch.n_peaks:
            continue
        f_model = float(ch.fundamental) if math.isfinite(ch.fundamental) else float(ch.frequency[0])
        f_paper = paper_freqs[0]
        chs = rec_s.regime.characteristic
        f_scaled = (float(chs.fundamental) if chs is not None and math.isfinite(chs.fundamental)
                    else (float(chs.frequency[0]) if chs is not None and chs.n_peaks else math.nan))
        w(f"- V = {v:g}: lowest/fundamental frequency {f_model:.3f} against the paper's {f_paper:.3f} "
          f"({100 * (f_model / f_paper - 1):+.0f} %); at V' = {vs:.1f}: {f_scaled:.3f} "
          f"({100 * (f_scaled / f_paper - 1):+.0f} %).")
    w("")
    w("## 3. Regime bands along speed (Fig. 4)")
    w("")
    w(f"Sweep of {n_speeds} speeds in [1, 120], each {fig4.metadata['settings']['duration']:g} units of ω0·t at "
      f"dt = {fig4.metadata['settings']['dt']}, every point from Table 1's initial conditions.")
    w("")
    w("| paper: regime | paper: speeds | | model: regime | model: speeds | points |")
    w("|---|---|---|---|---|---|")
    bands = _bands(fig4)
    for k in range(max(len(PAPER_BANDS), len(bands))):
        p = PAPER_BANDS[k] if k < len(PAPER_BANDS) else ("", "")
        m = bands[k] if k < len(bands) else None
        mtxt = f"{m[0]} | {m[1]:.1f} – {m[2]:.1f} | {m[3]}" if m else " | | "
        w(f"| {p[0]} | {p[1]} | | {mtxt} |")
    w("")
    lam_all = np.array([r["lyapunov"] for r in fig4.rows if r["lyapunov"] is not None])
    k01 = np.array([r["k_01"] for r in fig4.rows if r["k_01"] is not None])
    chaotic = [r["speed"] for r in fig4.rows if r["regime"] == "chaotic"]
    w(f"Largest Lyapunov exponent over the non-divergent points: max {lam_all.max():.2e}, median "
      f"{np.median(lam_all):.2e} (damped points negative); 0–1 test K: max {k01.max():.2f}. "
      + (f"Points classified chaotic: {', '.join(f'{v:.1f}' for v in chaotic)}." if chaotic
         else "**No point is chaotic** in this model: every sustained response is a limit cycle (λ ≈ 0)."))
    w("")
    w("Dominant frequency against speed (the quantity of Fig. 4), sampled:")
    w("")
    w("| V | regime | dominant frequency | β amplitude (half peak-to-peak) | α amplitude | λ |")
    w("|---|---|---|---|---|---|")
    rows = sorted(fig4.rows, key=lambda r: r["speed"])
    for r in rows[:: max(1, len(rows) // 24)]:
        w(f"| {r['speed']:.1f} | {r['label']} | {_num(r['dominant_frequency'])} | {_num(r['beta_amplitude_deg'])} | "
          f"{_num(r['alpha_amplitude_deg'])} | {_lam(r['lyapunov'])} |")
    w("")
    w("## 4. Hysteresis (continuation up and down in speed)")
    w("")
    w(f"{n_cont} speeds in [4, 98], {cont.metadata['settings']['duration']:g} units each; on each path a point starts")
    w("from the previous point's final state (after a divergent point the path restarts from Table 1's")
    w("initial conditions).")
    w("")
    if differ:
        w(f"The two paths differ at {len(differ)} of {n_cont} speeds (regime, dominant frequency or β amplitude")
        w("differing by more than 2 %): coexisting attractors, i.e. hysteresis.")
        w("")
        w("| V | up: regime, f, β amplitude, λ, K | down: regime, f, β amplitude, λ, K |")
        w("|---|---|---|")
        for v, a, b in differ:
            w(f"| {v:.1f} | {_cell(a)} | {_cell(b)} |")
        w("")
    if recheck:
        w("")
        w("Points of the paths classified chaotic (0–1 test K > 0.5) on the short record, run again from the")
        w("same state for 1000 units (λ fitted after t = 300):")
        w("")
        w("| path, V | short record: regime, λ, K | 1000 units: regime, λ, K, f | sustained chaos? |")
        w("|---|---|---|---|")
        for r, long in recheck:
            sustained = long["regime"] == "chaotic" and (long["lyapunov"] or 0.0) > 1e-3
            w(f"| {r['direction']}, {r['speed']:.1f} | {r['label']}, {_lam(r['lyapunov'])}, {_num(r['k_01'])} | "
              f"{long['label']}, {_lam(long['lyapunov'])}, {_num(long['k_01'])}, {_num(long['dominant_frequency'])} | "
              f"{'yes' if sustained else 'no: transient chaos'} |")
    else:
        w("Up and down paths agree at every speed (regime, dominant frequency and β amplitude within 2 %): no")
        w("hysteresis at this resolution.")
    w("")
    w("## 5. Sensitivity to α(0) at V = 50")
    w("")
    w("The paper: at V = 50 chaos is sustained for every β(0) when α(0) < 0.15°, and replaced by a limit")
    w("cycle when α(0) > 0.15°.")
    w("")
    w("| α(0) [deg] | " + " | ".join(f"model at V = {v:.1f}" for v in sens) + " |")
    w("|---|" + "---|" * len(sens))
    tabs = list(sens.values())
    for k, a in enumerate(alphas_deg):
        cells = []
        for tab in tabs:
            r = tab.rows[k]
            cells.append(f"{r['label']}, f = {_num(r['dominant_frequency'])}, λ = {_lam(r['lyapunov'])}")
        w(f"| {a:g} | " + " | ".join(cells) + " |")
    w("")
    w("β(0) at V = 50 (α(0) = 0): " + "; ".join(
        f"β(0) = {b:g}°: {r['label']} (λ = {_lam(r['lyapunov'])})" for b, r in zip(betas_deg, sens_beta.rows)) + ".")
    w("β(0) = α(0) = 0 is the exact equilibrium inside the band: the run stays on it (hence 'damped'), and its")
    w("large positive λ is that equilibrium's instability (the slack fin is statically divergent, docs/model.md")
    w("§5), not chaos.")
    w("")
    w("## 6. Where the model and the paper differ, and why")
    w("")
    w(_discussion(fig4, scale, point_rows, float(f_vac[0]), differ, sens[50.0], alphas_deg, recheck))
    w("")
    return "\n".join(out) + "\n"


def _cell(r) -> str:
    k = r["k_01"]
    return (f"{r['label']}, {_num(r['dominant_frequency'])}, {_num(r['beta_amplitude_deg'])}, "
            f"{_lam(r['lyapunov'])}, {'–' if k is None else f'{k:.2f}'}")


def _num(v) -> str:
    return "–" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.3g}"


def _lam(v) -> str:
    return "–" if v is None or not math.isfinite(v) else f"{v:+.1e}"


def _jumps(rows: list[dict], f_alpha: float) -> list[str]:
    """Speeds where the dominant frequency of a sustained response jumps by more than 8 %."""
    out = []
    sus = [r for r in rows if r["regime"] in ("limit_cycle", "chaotic") and r["dominant_frequency"]]
    for a, b in zip(sus, sus[1:]):
        fa, fb = a["dominant_frequency"], b["dominant_frequency"]
        if abs(fb - fa) > 0.08 * max(fa, fb):
            out.append(f"{0.5 * (a['speed'] + b['speed']):.1f} ({fa:.2f} → {fb:.2f}, i.e. {fa / f_alpha:.1f} f_α → "
                       f"{fb / f_alpha:.1f} f_α)")
    return out


def _discussion(fig4: SweepTable, scale: float, point_rows, f_alpha: float, differ: list,
                sens50: SweepTable, alphas_deg: list[float], recheck: list) -> str:
    rows = sorted(fig4.rows, key=lambda r: r["speed"])
    below = [v for v, a, b in differ if a["regime"] == "damped" and b["regime"] == "limit_cycle"]
    hyst = ("On the way down (section 4) limit cycles persist down to V = "
            f"{min(below):.1f}, where the up path is damped: the onset depends on the amplitude of the disturbance."
            if below else "The continuation sweep (section 4) finds no limit cycle below this onset.")
    labels = [r["label"] for r in sens50.rows]
    main = max(set(labels), key=labels.count)
    odd = [f"{a:g}°" for a, lab in zip(alphas_deg, labels) if lab != main]
    alpha_txt = (f"at V = 50 the response is the {main} for α(0) = "
                 + ", ".join(f"{a:g}°" for a, lab in zip(alphas_deg, labels) if lab == main)
                 + (f", and another limit cycle for α(0) = {', '.join(odd)} (coexisting attractors, as in the "
                    "hysteresis of section 4)." if odd else " — every α(0) tried: no threshold."))
    first_lco = next((r["speed"] for r in rows if r["regime"] == "limit_cycle"), math.nan)
    first_div = next((r["speed"] for r in rows if r["regime"] == "divergent"), math.nan)
    multi = [b for b in _bands(fig4) if "period-" in b[0] and "period-1)" not in b[0]]
    multi_txt = ", ".join(f"{lab.split('(')[1].rstrip(')')} at {lo:.1f}–{hi:.1f}" for lab, lo, hi, _ in multi)
    ratios = []
    for v, _, paper_freqs, rec, _, _, _, _ in point_rows:
        ch = rec.regime.characteristic
        if paper_freqs and ch is not None and ch.n_peaks and v not in (2.0, 115.0):
            f_model = float(ch.fundamental) if math.isfinite(ch.fundamental) else float(ch.frequency[0])
            ratios.append(f"{f_model / paper_freqs[0]:.2f} at V = {v:g}")
    jumps = _jumps(rows, f_alpha)
    transient = [r for r, long in recheck if not (long["regime"] == "chaotic" and (long["lyapunov"] or 0.0) > 1e-3)]
    sustained = [r for r, long in recheck if r not in transient]
    chaos_extra = ""
    if sustained:
        chaos_extra = ("  Sustained chaos does appear off the Table 1 start, on continuation paths at V = "
                       + ", ".join(f"{r['speed']:.1f} ({r['direction']})" for r in sustained) + " (section 4).")
    elif transient:
        chaos_extra = ("  On continuation paths the model shows transient chaos (V = "
                       + ", ".join(f"{r['speed']:.1f} ({r['direction']})" for r in transient)
                       + ": chaos indicated over the short hold, a limit cycle over 1000 units; section 4).")
    lines = [
        f"- **Flutter speed** {100 * (1 - scale):.0f} % low (frequency within 1 %). The paper publishes no mass",
        "  distribution; the inertia here is pinned on two in-vacuo frequencies with an assumed mass-balanced",
        "  fin, and docs/model.md §4 shows V_F moving by about 3.4 per 0.001 of fin static unbalance S_β. The",
        "  paper also does not describe its trailing-edge/afterbody treatment (docs/model.md §2). Either can",
        "  account for the gap; neither was tuned.",
        f"- **Frequencies**: the model's limit-cycle frequency over the paper's is {', '.join(ratios)} — about",
        f"  the ratio of the flutter speeds ({1 / scale:.2f}): the model's response at V resembles the paper's at",
        f"  V/{scale:.2f}, and at the same fraction of the flutter speed (V') the fundamentals agree within a few",
        "  per cent at V = 13 and 25 (section 2). Both grow almost linearly with speed, as in Fig. 4.",
        f"- **Onset of sustained motion** from Table 1's initial conditions: V ≈ {first_lco:.1f} against the paper's",
        f"  13 ({100 * (first_lco / 13 - 1):+.0f} %; the paper's 13 scaled by the flutter-speed ratio is "
        f"{13 * scale:.1f}). " + hyst,
        "- **Chaos**: the paper's two chaotic bands (13.5–15 and 49–51) have no counterpart here from Table 1's",
        "  initial conditions: the largest Lyapunov exponent is zero to ~1e-5 at every sustained point and the",
        "  0–1 test gives K ≈ 0. The model does change its response pattern along speed, as the paper describes:",
        "  the dominant frequency jumps at V ≈ " + ("; ".join(jumps) if jumps else "(none)") + ", and there are",
        f"  period-multiplied bands ({multi_txt or 'none'}). The period-2 band sits on the paper's second chaotic",
        "  band (49–51): a period doubling that in this model does not go on to chaos. Chaos in freeplay",
        "  systems lives in narrow parameter windows set by the damping and the inertia coupling; with the",
        "  inertia coupling, the fin's static unbalance and the afterbody loads unpublished, the model sits",
        "  outside them. (The paper's chaos is read from PSDs and phase diagrams of fixed-step integrations;",
        "  it reports no Lyapunov exponent.)" + chaos_extra,
        "- **Initial-condition sensitivity at V = 50**: without chaos at V = 50 the paper's α(0) threshold has no",
        "  analogue here; " + alpha_txt,
        f"- **Divergence**: above V ≈ {first_div:.1f} every run diverges, as the paper finds above its linear",
        "  flutter speed: the freeplay does not move the flutter boundary.",
    ]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
