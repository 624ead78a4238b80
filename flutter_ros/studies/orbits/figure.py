"""The periodic-orbit diagram as a figure: max |β| and the frequency of every branch against the parameter,
stable solid and unstable dashed, a marker per bifurcation kind, simulated points on top.
matplotlib is imported only when the figure is drawn."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from flutter_ros.extras import require
from flutter_ros.model.config import DEG_PER_RAD
from flutter_ros.studies.orbits.diagram import Diagram
from flutter_ros.studies.orbits.problem import SPEED
from flutter_ros.studies.orbits.records import BifurcationKind

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["SimulatedPoint", "diagram_figure", "KIND_MARKERS"]

#: marker and colour of each bifurcation kind
KIND_MARKERS: dict[BifurcationKind, tuple[str, str]] = {
    BifurcationKind.FOLD: ("o", "k"),
    BifurcationKind.PERIOD_DOUBLING: ("s", "C3"),
    BifurcationKind.NEIMARK_SACKER: ("^", "C2"),
    BifurcationKind.PITCHFORK: ("D", "C4"),
    BifurcationKind.GRAZING: ("x", "C1"),
    BifurcationKind.SHRINK: ("v", "C5"),
    BifurcationKind.FLUTTER: ("*", "C0"),
}


@dataclass(frozen=True)
class SimulatedPoint:
    """A point a simulation reached, drawn over the branches.

    Attributes
    ----------
    value : float
        Speed (or parameter value).
    amplitude_beta_deg : float
        max |β| over the steady response [deg].
    frequency : float
        Its fundamental [cycles per unit ω0·t] (NaN: not drawn in the frequency panel).
    label : str
        Legend entry of its group (e.g. ``sweep up``).
    """

    value: float
    amplitude_beta_deg: float
    frequency: float
    label: str


def diagram_figure(diagram: Diagram, *, simulated: Sequence[SimulatedPoint] = (), title: str | None = None,
                   ) -> Figure:
    """max |β| [deg] (log scale) and frequency of each branch's continuation points against the parameter.

    Parameters
    ----------
    diagram : Diagram
        The computed diagram.
    simulated : sequence of SimulatedPoint
        Points from simulations (sweeps up and down) drawn on top, one marker per label.
    title : str, optional
        Figure title.
    """
    require("matplotlib", extra="plot", purpose="drawing the periodic-orbit diagram")
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    fig = Figure(figsize=(12.0, 9.0), layout="constrained")
    amp_ax, freq_ax = fig.subplots(2, 1, sharex=True, height_ratios=(3, 2))
    colors = [f"C{k}" for k in range(10)]
    for b in diagram.branches:
        x = np.array([p.orbit.parameter for p in b.points])
        amp = np.array([p.orbit.amplitude_beta for p in b.points]) * DEG_PER_RAD
        freq = np.array([p.orbit.frequency for p in b.points])
        stable = np.array([p.orbit.stable for p in b.points])
        color = colors[b.index % len(colors)]
        _draw(amp_ax, x, amp, stable, color)
        _draw(freq_ax, x, freq, stable, color)
    for kind, (marker, color) in KIND_MARKERS.items():
        pts = [(bf.parameter, bf.orbit.amplitude_beta * DEG_PER_RAD, bf.orbit.frequency)
               for bf in diagram.bifurcations if bf.kind is kind and bf.orbit is not None]
        if kind is BifurcationKind.FLUTTER:
            continue
        if pts:
            arr = np.array(pts)
            amp_ax.plot(arr[:, 0], arr[:, 1], marker, color=color, ms=6, mfc="none", mew=1.3, ls="none", zorder=5)
            freq_ax.plot(arr[:, 0], arr[:, 2], marker, color=color, ms=6, mfc="none", mew=1.3, ls="none", zorder=5)
    labels = list(dict.fromkeys(p.label for p in simulated))
    sim_markers = ["^", "v", "o", "P"]
    for k, label in enumerate(labels):
        pts_s = [p for p in simulated if p.label == label]
        mk = sim_markers[k % len(sim_markers)]
        amp_ax.plot([p.value for p in pts_s], [p.amplitude_beta_deg for p in pts_s], mk, ms=4, color="0.15",
                    mfc="none", mew=0.8, ls="none", zorder=6, label=label)
        freq_ax.plot([p.value for p in pts_s], [p.frequency for p in pts_s], mk, ms=4, color="0.15", mfc="none",
                     mew=0.8, ls="none", zorder=6)
    if diagram.parameter == SPEED and math.isfinite(diagram.flutter_speed):
        for ax in (amp_ax, freq_ax):
            ax.axvline(diagram.flutter_speed, color="C0", lw=1.0, ls="-.", zorder=1)
        amp_ax.text(diagram.flutter_speed, 0.98, " linear flutter", transform=amp_ax.get_xaxis_transform(),
                    rotation=90, va="top", ha="right", fontsize=8, color="C0")
    handles = [Line2D([], [], color="0.2", lw=1.8, label="stable orbit"),
               Line2D([], [], color="0.2", lw=0.9, ls="--", label="unstable orbit")]
    present = {bf.kind for bf in diagram.bifurcations if bf.orbit is not None}
    handles += [Line2D([], [], marker=m, color=c, mfc="none", ls="none", label=k.value.replace("_", " "))
                for k, (m, c) in KIND_MARKERS.items() if k in present and k is not BifurcationKind.FLUTTER]
    sim_handles, _ = amp_ax.get_legend_handles_labels()
    amp_ax.legend(handles=handles + sim_handles, loc="upper left", fontsize=8, ncol=2)
    amp_ax.set_yscale("log")
    amp_ax.set_ylabel("max |\u03b2| over the orbit [deg]")
    freq_ax.set_ylabel("frequency 1/T [cycles per unit \u03c90 t]")
    name = "non-dimensional speed U\u221e/(\u03c90 L)" if diagram.parameter == SPEED else diagram.parameter
    freq_ax.set_xlabel(name)
    lo, hi = float(np.min(diagram.values)), float(np.max(diagram.values))
    span = hi - lo if hi > lo else 1.0
    right = max(hi, diagram.flutter_speed) if math.isfinite(diagram.flutter_speed) else hi
    freq_ax.set_xlim(lo - 0.01 * span, right + 0.01 * span)
    amps = [p.orbit.amplitude_beta * DEG_PER_RAD for b in diagram.branches for p in b.points]
    if amps:
        amp_ax.set_ylim(0.9 * min(amps), min(max(amps) * 1.2, 30.0))
    for ax in (amp_ax, freq_ax):
        ax.grid(True, alpha=0.25, which="both")
    amp_ax.set_title(title or f"Periodic orbits: {len(diagram.branches)} branches, "
                     f"{sum(1 for b in diagram.bifurcations if b.orbit is not None)} special points")
    return fig


def _draw(ax: Axes, x: np.ndarray, y: np.ndarray, stable: np.ndarray, color: str) -> None:
    """One branch, split into runs of equal stability (stable solid, unstable dashed)."""
    start = 0
    for k in range(1, len(x) + 1):
        if k == len(x) or stable[k] != stable[start]:
            stop = min(k + 1, len(x))
            if stable[start]:
                ax.plot(x[start:stop], y[start:stop], "-", color=color, lw=1.8, zorder=3)
            else:
                ax.plot(x[start:stop], y[start:stop], "--", color=color, lw=0.8, zorder=2)
            start = k
