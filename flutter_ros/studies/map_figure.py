"""The regime picture of a response map: regimes as colours over speed × parameter, cells with a positive
Lyapunov exponent (above the map's chaos threshold) dotted, the linear flutter boundary on top.
matplotlib is imported only when the figure is drawn (the Agg backend, no display needed)."""

from __future__ import annotations

import io
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from flutter_ros.studies.figures import REGIME_COLORS
from flutter_ros.studies.maps import REGIMES, ResponseMap, write_atomically

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["map_figure", "save_map_figure"]

#: the chaotic and divergent colours are stronger than the sweep figures' shading (a map has no line on top)
_COLORS = {**REGIME_COLORS, "chaotic": "#d62728", "divergent": "#7f7f7f"}


def _edges(axis: np.ndarray) -> np.ndarray:
    """Cell edges around the grid values (midpoints; half a step beyond the ends)."""
    if axis.size == 1:
        return np.array([axis[0] - 0.5, axis[0] + 0.5]) if axis[0] != 0 else np.array([-0.5, 0.5])
    mid = 0.5 * (axis[1:] + axis[:-1])
    return np.concatenate([[2 * axis[0] - mid[0]], mid, [2 * axis[-1] - mid[-1]]])


def map_figure(response: ResponseMap, *, title: str | None = None) -> Figure:
    """Regimes as colours, chaos (λ > threshold) as black dots, divergence grey, V_F(p) as a line.

    ``response`` is the map drawn (threshold: its settings' ``chaos_exponent``, default 0);
    ``title`` replaces the default "response map: <parameter> × speed (<n> × <m> points)".
    """
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    fig = Figure(figsize=(9.0, 5.0), layout="constrained")
    ax = fig.add_subplot()
    cmap = ListedColormap([_COLORS[name] for name in REGIMES])
    norm = BoundaryNorm(np.arange(len(REGIMES) + 1) - 0.5, len(REGIMES))
    order_v, order_s = np.argsort(response.values), np.argsort(response.speeds)
    values, speeds = response.values[order_v], response.speeds[order_s]
    regime = response.regime[np.ix_(order_v, order_s)]
    ax.pcolormesh(_edges(speeds), _edges(values), regime, cmap=cmap, norm=norm, shading="flat")
    threshold = response.settings.get("chaos_exponent", 0.0)
    lyap = response.lyapunov[np.ix_(order_v, order_s)]
    with np.errstate(invalid="ignore"):
        vi, si = np.nonzero(lyap > threshold)
    if vi.size:
        ax.plot(speeds[si], values[vi], "k.", ms=2.0, label=f"λ > {threshold:g}")
    boundary = response.flutter_speed[order_v]
    if np.any(np.isfinite(boundary)):
        # V_F(p) across each value's whole cell: a staircase through the cell edges
        edges = _edges(values)
        ax.plot(np.repeat(boundary, 2), np.column_stack([edges[:-1], edges[1:]]).ravel(), "k-", lw=1.6,
                label="linear flutter speed $V_F$")
    speed_edges, value_edges = _edges(speeds), _edges(values)
    ax.set_xlim(float(speed_edges[0]), float(speed_edges[-1]))
    ax.set_ylim(float(value_edges[0]), float(value_edges[-1]))
    units = response.parameter_units
    ax.set_xlabel("speed V = U∞/(ω0 L)")
    ax.set_ylabel(f"{response.parameter} [{units}]" if units and units != "-" else response.parameter)
    handles = [Patch(color=_COLORS[name], label=name.replace("_", " ")) for name in REGIMES]
    line_handles, _ = ax.get_legend_handles_labels()
    fig.legend(handles=handles + line_handles, loc="outside right upper", fontsize=8)
    ax.set_title(title or f"response map: {response.parameter} × speed ({values.size} × {speeds.size} points)")
    return fig


def save_map_figure(response: ResponseMap, path: str | Path, dpi: int = 130) -> Path:
    """Draw and write the picture (PNG, PDF or SVG by the suffix) through a temporary file.

    ``response`` is drawn by :func:`map_figure` and written to ``path`` (replaced at once: a reader
    never sees half a file) at ``dpi`` dots per inch (raster formats). Returns ``path`` as a Path.
    """
    path = Path(path)
    buffer = io.BytesIO()
    map_figure(response).savefig(buffer, format=path.suffix.lstrip(".") or "png", dpi=dpi)
    write_atomically(path, buffer.getvalue())
    return path
