"""The sweep tables of docs/validation.md in words: regime labels and bands, number formats, the Fig. 4-style
figure, and the summaries and discussion the markdown quotes."""

from __future__ import annotations

import math
from typing import Any

from flutter_ros.model.config import FinConfig
from flutter_ros.model.structure import in_vacuo_frequencies
from flutter_ros.studies.figures import frequency_speed_figure
from flutter_ros.studies.sweep import SweepResult, SweepTable
from paper_validation.runs import (
    CHAOS_LAMBDA_MIN,
    PAPER_ALPHA0_THRESHOLD_DEG,
    PAPER_BANDS,
    PAPER_FLUTTER_FREQUENCY,
    PAPER_POINTS,
    _chaotic,
    _chaotic_bands,
)


# ---------------------------------------------------------------- rendering
def _label(r: SweepResult) -> str:
    if r.regime == "chaotic" and not _chaotic(r):
        return "irregular"
    if r.regime == "limit_cycle":
        pm = r.period_multiple
        return f"LCO period-{pm}" if pm else "LCO (aperiodic section)"
    return r.regime.replace("_", " ")

def _model_bands(table: SweepTable) -> list[tuple[str, float, float, int]]:
    out: list[tuple[str, float, float, int]] = []
    for r in sorted(table.results, key=lambda r: r.speed):
        lab = _label(r)
        if out and out[-1][0] == lab:
            out[-1] = (lab, out[-1][1], r.speed, out[-1][3] + 1)
        else:
            out.append((lab, r.speed, r.speed, 1))
    return out

def _regime_runs(table: SweepTable) -> list[tuple[str, float, float]]:
    """Runs of one regime (limit cycles of any period together)."""
    out: list[tuple[str, float, float]] = []
    for r in sorted(table.results, key=lambda r: r.speed):
        reg = "chaotic" if _chaotic(r) else ("irregular" if r.regime == "chaotic" else r.regime)
        if out and out[-1][0] == reg:
            out[-1] = (reg, out[-1][1], r.speed)
        else:
            out.append((reg, r.speed, r.speed))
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

def _fundamental(r: SweepResult) -> float | None:
    if r.fundamental is not None:
        return r.fundamental
    ch = r.characteristic_frequencies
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
    sustained = [r.dominant_frequency for r in table.results
                 if r.regime in ("limit_cycle", "chaotic") and r.dominant_frequency]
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
    present = dict.fromkeys(r.regime for r in table.results)
    handles = [hd for hd in handles if not isinstance(hd, Patch)]
    handles += [Patch(color=REGIME_COLORS.get(k, "white"), label=f"model: {k.replace('_', ' ')}") for k in present]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(0.0, 0.88), fontsize=8, framealpha=0.9)
    return fig

def _attractor(r: SweepResult) -> str:
    return "chaos" if _chaotic(r) else f"{_label(r)} at f = {_num(r.dominant_frequency, '.4g')}"

def _alpha_summary(a50, ab, v_band) -> str:
    """Where the outcome changes with α(0): chaos ↔ regular, or one limit cycle to another (f by > 1 %)."""
    lines = []
    for v, rs in ((50.0, a50), (v_band, ab)):
        alphas = [math.degrees(r.value) for r in rs]
        changes = []
        for (a0, r0), (a1, r1) in zip(zip(alphas, rs), zip(alphas[1:], rs[1:])):
            f0, f1 = r0.dominant_frequency, r1.dominant_frequency
            if _chaotic(r0) != _chaotic(r1) or (not _chaotic(r0) and (
                    r0.regime != r1.regime or (f0 and f1 and abs(f1 / f0 - 1) > 0.01))):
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
    pts = {r.speed: r for r in tab["points"].results}
    f_alpha = float(in_vacuo_frequencies(FinConfig())[0])
    b1 = bands[0] if bands else [math.nan]
    b2 = bands[1] if len(bands) > 1 else [math.nan]
    top1 = by_v[b1[-1]].dominant_frequency / f_alpha if bands else math.nan
    top2 = by_v[b2[-1]].dominant_frequency / f_alpha if len(bands) > 1 else math.nan
    # the paper's own frequency at its first band's top edge (V = 15), interpolated between Figs. 6 and 8
    f15_paper = 0.727 + (1.300 - 0.727) * (15.0 - 13.0) / (25.0 - 13.0)
    a_band = tab["alpha_band"].results
    chaos_a = [math.degrees(r.value) for r in a_band if _chaotic(r)]
    lco_a = [math.degrees(r.value) for r in a_band if r.regime == "limit_cycle" and r.period_multiple]
    first_lco_a = min((a for a in lco_a if a > max(chaos_a, default=-1.0)), default=math.nan)
    beta_not_chaotic = [r for r in tab["beta_band"].results if not _chaotic(r)]
    ambiguous_a = [math.degrees(r.value) for r in a_band
                   if r.lyapunov is not None and r.lyapunov > CHAOS_LAMBDA_MIN and not _chaotic(r)]
    f_same = _chaotic_bands(tab["forward_same_fin"])
    a50 = tab["alpha_V50"].results
    jumps = [(math.degrees(r0.value), math.degrees(r1.value)) for r0, r1 in zip(a50, a50[1:])
             if r0.dominant_frequency and r1.dominant_frequency
             and abs(r1.dominant_frequency / r0.dominant_frequency - 1) > 0.01]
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
        f"- V = 2 (Fig. 5): damped, with the spectral lines {_freqs(pts[2.0].characteristic_frequencies, 2)} "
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
           if not beta_not_chaotic else
           "at α(0) = 0 chaos for every β(0) tried but "
           + ", ".join(f"{math.degrees(r.value):.3g}° ({_label(r)})" for r in beta_not_chaotic)
           + ", where the paper says chaos 'for all initial β(0)': the band's attractors coexist. ")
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
        "V = 50; at the model's V = 50 (a limit cycle for every α(0)) " + v50_change
        + (" α(0) = " + ", ".join(f"{a:.3g}°" for a in ambiguous_a) + f" at V = {v_band:g} "
           + ("is" if len(ambiguous_a) == 1 else "are") + " ambiguous (λ > 0 but K small: intermittent or a "
           "long transient)." if ambiguous_a else ""),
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
