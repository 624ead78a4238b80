"""The paper's figures from this model: Fig. 4 (dominant frequency against speed), a bifurcation diagram,
and the three panels of Figs. 5-11 at one speed. matplotlib is imported only when a figure is drawn.

Frequencies are in cycles per unit of ω0·t, speeds V = U∞/(ω0 L), angles in degrees.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from flutter_ros.analysis import RegimeCriteria, RegimeResult
from flutter_ros.analysis.portrait import PhasePortrait, phase_portrait
from flutter_ros.analysis.trajectory import Trajectory
from flutter_ros.extras import require
from flutter_ros.integrate.methods import make_batch
from flutter_ros.model.config import DEG_PER_RAD, FinConfig
from flutter_ros.model.structure import in_vacuo_frequencies
from flutter_ros.studies.sweep_table import SweepTable, hold_start

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "REGIME_COLORS",
    "regime_label",
    "response_regime",
    "response_summary",
    "simulate_response",
    "frequency_speed_figure",
    "bifurcation_figure",
    "response_figure",
    "exact_portrait",
    "save",
]


#: the phase diagram of :func:`response_figure` is drawn exact between the samples over at most this much of
#: the end of the steady part [units of ω0·t]
EXACT_PORTRAIT_SPAN = 50.0

#: shading of the regimes in the sweep figures
REGIME_COLORS: dict[str, str] = {
    "damped": "#d9ead3",
    "limit_cycle": "#cfe2f3",
    "chaotic": "#f4cccc",
    "divergent": "#d9d9d9",
}
_DIRECTION_MARKERS = {"independent": ("o", "C0"), "up": ("^", "C3"), "down": ("v", "C2")}


def _new_figure(width: float, height: float) -> Figure:
    require("matplotlib", extra="plot", purpose="drawing a figure")
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), layout="constrained")


def _regime_spans(speeds: np.ndarray, regimes: Sequence[str]) -> list[tuple[float, float, str]]:
    """Contiguous speed intervals of one regime, split half-way between neighbouring points."""
    order = np.argsort(speeds)
    s = speeds[order]
    r = [regimes[i] for i in order]
    edges = np.concatenate([[s[0]], 0.5 * (s[1:] + s[:-1]), [s[-1]]])
    spans: list[tuple[float, float, str]] = []
    start = 0
    for k in range(1, len(s) + 1):
        if k == len(s) or r[k] != r[start]:
            spans.append((float(edges[start]), float(edges[k]), r[start]))
            start = k
    return spans


def frequency_speed_figure(table: SweepTable, *, pitch_frequency: float | None = None, config: FinConfig | None = None,
                           max_multiple: int = 30, title: str | None = None) -> Figure:
    """Dominant frequency of β against speed (paper Fig. 4), regimes shaded, multiples n·f_α drawn.

    Parameters
    ----------
    table : SweepTable
        A speed sweep; with several directions each gets its own marker and the shading follows
        the first direction in the table.
    pitch_frequency : float, optional
        f_α [cycles per unit ω0·t]; default the in-vacuo pitch frequency of ``config`` (or of the
        table's configuration, :attr:`SweepTable.config`).
    config : FinConfig, optional
        Configuration whose pitch frequency is used when ``pitch_frequency`` is not given.
    max_multiple : int
        Highest multiple of f_α drawn.
    title : str, optional
        Figure title.
    """
    results = table.results
    if not results:
        raise ValueError("empty sweep table")
    if pitch_frequency is None:
        pitch_frequency = float(in_vacuo_frequencies(config or table.config)[0])
    fig = _new_figure(10.0, 6.0)
    ax = fig.add_subplot()
    directions = list(dict.fromkeys(r.direction for r in results))
    shade = [r for r in results if r.direction == directions[0]]
    speeds = np.array([r.speed for r in shade])
    for lo, hi, regime in _regime_spans(speeds, [r.regime for r in shade]):
        ax.axvspan(lo, hi, color=REGIME_COLORS.get(regime, "white"), zorder=0, lw=0)
    f_all = table.column("dominant_frequency")
    f_top = np.nanmax(f_all) if np.isfinite(f_all).any() else 1.0
    for n in range(1, max_multiple + 1):
        f = n * pitch_frequency
        if f > 1.15 * f_top:
            break
        ax.axhline(f, color="0.5", lw=0.6, ls="--", zorder=1)
        ax.text(speeds.max(), f, f" {n}f\u03b1", va="center", ha="left", fontsize=7, color="0.35")
    for d in directions:
        sel = table.select(direction=d)
        marker, color = _DIRECTION_MARKERS.get(d, ("o", "k"))
        ax.plot(sel.column("speed"), sel.column("dominant_frequency"), marker=marker, ms=3, lw=0.6, color=color,
                label=f"{d} (dominant frequency of \u03b2)", zorder=3)
    from matplotlib.patches import Patch

    handles, _ = ax.get_legend_handles_labels()
    present = dict.fromkeys(r.regime for r in shade)
    handles += [Patch(color=REGIME_COLORS.get(k, "white"), label=k.replace("_", " ")) for k in present]
    ax.legend(handles=handles, loc="upper left", fontsize=8)
    ax.set_xlabel("non-dimensional speed U\u221e/(\u03c90 L)")
    ax.set_ylabel("dominant frequency of \u03b2 [cycles per unit \u03c90 t]")
    ax.set_ylim(0.0, 1.15 * f_top)
    ax.set_xlim(float(speeds.min()), float(speeds.max()))
    ax.set_title(title or f"Dominant frequency of \u03b2 against speed (f\u03b1 = {pitch_frequency:.3g})")
    ax.grid(True, alpha=0.2)
    return fig


def bifurcation_figure(table: SweepTable, *, title: str | None = None, linthresh_deg: float = 0.3) -> Figure:
    """Poincaré points of β (its maxima, deg) against speed, regimes shaded as in Fig. 4.

    The β axis is linear within ±``linthresh_deg`` (the freeplay band and its limit cycles) and
    logarithmic beyond (the growing limit cycles near flutter).

    Parameters
    ----------
    table : SweepTable
        A speed sweep with Poincaré points (``poincare_beta_deg``).
    title : str, optional
        Figure title.
    linthresh_deg : float
        Half width of the linear part of the β axis [deg].
    """
    results = table.results
    if not results:
        raise ValueError("empty sweep table")
    fig = _new_figure(10.0, 6.0)
    ax = fig.add_subplot()
    directions = list(dict.fromkeys(r.direction for r in results))
    shade = [r for r in results if r.direction == directions[0]]
    for lo, hi, regime in _regime_spans(np.array([r.speed for r in shade]), [r.regime for r in shade]):
        ax.axvspan(lo, hi, color=REGIME_COLORS.get(regime, "white"), zorder=0, lw=0)
    for d in directions:
        xs: list[float] = []
        ys: list[float] = []
        for r in results:
            if r.direction == d:
                xs.extend([r.speed] * len(r.poincare_beta_deg))
                ys.extend(r.poincare_beta_deg)
        _, color = _DIRECTION_MARKERS.get(d, ("o", "k"))
        ax.scatter(xs, ys, s=1.5, color=color, lw=0, alpha=0.7, zorder=3, label=f"{d}: maxima of \u03b2")
    # linear across the freeplay band, logarithmic for the large limit cycles near flutter
    ax.set_yscale("symlog", linthresh=linthresh_deg, linscale=2.0)
    ax.set_xlabel("non-dimensional speed U\u221e/(\u03c90 L)")
    ax.set_ylabel("\u03b2 at its maxima (Poincar\u00e9 section d\u03b2/dt = 0) [deg]")
    ax.set_title(title or "Bifurcation diagram of the fin deflection \u03b2")
    ax.legend(loc="upper left", fontsize=8, markerscale=4)
    ax.grid(True, alpha=0.2)
    return fig


def simulate_response(config: FinConfig, speed_nd: float, *, duration: float = 400.0, dt: float = 0.01,
                      divergence_bound_deg: float = 20.0, method: str = "compiled") -> Trajectory:
    """Integrate exactly from the configuration's initial conditions (non-dimensional record).

    A divergent run is kept up to the sample from which the stepper held it (the last state inside
    the divergence bound). ``metadata["divergence_bound_deg"]`` carries the bound for
    :func:`response_regime`.

    Parameters
    ----------
    config : FinConfig
        Model and initial conditions.
    speed_nd : float
        Non-dimensional speed V = U∞/(ω0 L).
    duration, dt : float
        Length of the run and sample spacing (t̂ = ω0 t).
    divergence_bound_deg : float
        |α| or |β| past which the run is declared divergent [deg].
    method : str
        The stepper (:func:`~flutter_ros.integrate.methods.make_batch`): "compiled", "exact" or "henon".
    """
    stepper = make_batch(method, config, [speed_nd], divergence_bound=math.radians(divergence_bound_deg), threads=1)
    run = stepper.run(int(round(duration / dt)), dt)
    names = stepper.mode_names
    states = run.states[:, 0, :]
    t = run.t
    diverged = bool(run.diverged[0])
    if diverged:
        k = max(64, hold_start(states[:, names.index("alpha")] * DEG_PER_RAD,
                                states[:, names.index("beta")] * DEG_PER_RAD))
        t, states = t[:k], states[:k]
    return Trajectory(t, states, names, units="nondim", speed_nd=np.full(t.size, float(speed_nd)),
                      diverged=diverged, switch_count=int(run.switch_count[0]),
                      metadata={"divergence_bound_deg": float(divergence_bound_deg), "config": config.to_flat_dict()})


def exact_portrait(trajectory: Trajectory, config: FinConfig, *, start: float, subdivisions: int = 12,
                   signal: str = "beta") -> PhasePortrait:
    """The phase portrait of ``signal`` [deg, deg per unit ω0·t] from ``start`` on, exact between the samples:
    from each sample the exact stepper's dense output (the closed form of each region crossed) at
    ``subdivisions`` points of the interval, so that a mode sampled a few times a cycle draws as a curve.

    Parameters
    ----------
    trajectory : Trajectory
        A non-dimensional record from :func:`simulate_response`.
    config : FinConfig
        Its model.
    start : float
        First sample time drawn [ω0·t].
    subdivisions : int
        Points per sample interval.
    signal : str
        A degree of freedom of the model (``beta``, ``alpha``).
    """
    from flutter_ros.integrate.exact import ExactStepper

    speed = float(trajectory.speed_nd[0]) if trajectory.speed_nd is not None else 0.0
    stepper = ExactStepper(config, speed)
    names = list(trajectory.mode_names)
    index, n = names.index(signal), len(names)
    t = trajectory.t
    k0 = int(np.searchsorted(t, start))
    fractions = np.arange(subdivisions) / subdivisions
    times, values, rates = [], [], []
    for k in range(k0, t.size - 1):
        dt = float(t[k + 1] - t[k])
        stepper.set_state(trajectory.states[k], float(t[k]))
        stepper.step(dt)
        dense = stepper.dense_output()
        for f in fractions:
            x = dense(float(t[k]) + f * dt)
            times.append(float(t[k]) + f * dt)
            values.append(x[index])
            rates.append(x[n + index])
    times.append(float(t[-1]))
    values.append(trajectory.states[-1, index])
    rates.append(trajectory.states[-1, n + index])
    return phase_portrait(np.array(times), np.array(values) * DEG_PER_RAD, np.array(rates) * DEG_PER_RAD)


def response_regime(trajectory: Trajectory) -> RegimeResult:
    """The regime of β in degrees (divergence bound from ``metadata["divergence_bound_deg"]``, default 20)."""
    bound = float(trajectory.metadata.get("divergence_bound_deg", 20.0))
    return trajectory.analysis("beta", angle_unit="deg").regime(criteria=RegimeCriteria(divergence_bound=bound))


def regime_label(trajectory: Trajectory, regime: RegimeResult | None = None) -> str:
    """The regime label; "divergent" whenever the stepper declared divergence.

    Parameters
    ----------
    trajectory : Trajectory
        A record from :func:`simulate_response`.
    regime : RegimeResult, optional
        Its regime if already computed (default :func:`response_regime`).
    """
    return "divergent" if trajectory.diverged else (regime or response_regime(trajectory)).label


def response_summary(trajectory: Trajectory, regime: RegimeResult | None = None) -> dict[str, Any]:
    """Speed, regime and characteristic frequencies, JSON-ready (regime "divergent" if the run diverged).

    Parameters
    ----------
    trajectory : Trajectory
        A record from :func:`simulate_response`.
    regime : RegimeResult, optional
        Its regime if already computed (default :func:`response_regime`).
    """
    regime = regime or response_regime(trajectory)
    speed = float(trajectory.speed_nd[0]) if trajectory.speed_nd is not None else math.nan
    out: dict[str, Any] = {"speed": speed, "diverged": trajectory.diverged, "switch_count": trajectory.switch_count}
    out.update(regime.as_dict())
    if trajectory.diverged:
        out["regime"] = "divergent"
    return out


def response_figure(trajectory: Trajectory, *, f_max: float | None = None, title: str | None = None,
                    regime: RegimeResult | None = None) -> Figure:
    """The three panels of the paper's Figs. 5-11 at one speed: β time history, phase diagram, PSD
    with its characteristic frequencies listed (β in degrees).

    Parameters
    ----------
    trajectory : Trajectory
        A record from :func:`simulate_response`.
    f_max : float, optional
        Upper frequency of the PSD panel [cycles per unit t̂].
    title : str, optional
        Figure title; default the speed and the regime.
    regime : RegimeResult, optional
        Its regime if already computed (default :func:`response_regime`).
    """
    regime = regime or response_regime(trajectory)
    fig = _new_figure(15.0, 5.4)
    axes = fig.subplots(1, 3)
    speed = float(trajectory.speed_nd[0]) if trajectory.speed_nd is not None else math.nan
    head = title or (f"Non-dimensional velocity {speed:.2f}: " + regime_label(trajectory, regime)
                     + (" (record up to the divergence hold)" if trajectory.diverged else ""))
    trajectory.plot("beta", list(axes), angle_unit="deg", regime=regime, f_max=f_max, title=head)
    flat = trajectory.metadata.get("config")
    if flat is not None and trajectory.units == "nondim" and not trajectory.diverged:
        # the phase diagram exact between the samples (the fin mode gets a handful of samples a cycle)
        config = FinConfig.from_flat_dict(flat)
        steady = float(regime.transient_time) if math.isfinite(regime.transient_time) else float(trajectory.t[0])
        start = max(steady, float(trajectory.t[-1]) - EXACT_PORTRAIT_SPAN)
        ax = axes[1]
        labels = (ax.get_xlabel(), ax.get_ylabel())
        ax.cla()
        sampled = trajectory.analysis("beta", angle_unit="deg").phase_portrait()
        k = int(np.searchsorted(sampled.t, steady))
        if k > 0:
            ax.plot(sampled.x[: k + 1], sampled.xdot[: k + 1], color="0.7", lw=0.6, label="transient (samples)")
        exact = exact_portrait(trajectory, config, start=start)
        ax.plot(exact.x, exact.xdot, color="C0", lw=0.8,
                label=f"last {float(trajectory.t[-1]) - start:.4g} units (exact between samples)")
        ax.set_xlabel(labels[0])
        ax.set_ylabel(labels[1])
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(True, alpha=0.3)
        ax.set_title("(b) phase diagram", fontsize=10)
    return fig


def save(fig: Figure, path: str | Path, dpi: int = 130) -> Path:
    """Write a figure (PNG, PDF or SVG by the suffix); returns the path.

    Parameters
    ----------
    fig : matplotlib Figure
        The figure.
    path : str or Path
        Output file.
    dpi : int
        Resolution of raster formats.
    """
    path = Path(path)
    fig.savefig(path, dpi=dpi)
    return path
