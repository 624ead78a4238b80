"""Phase portraits (x, ẋ) of a scalar record."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
from scipy.interpolate import CubicSpline

from flutter_ros.analysis._util import as_1d, derivative_label, get_axes, increasing_t, readonly, same_length

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = ["PhasePortrait", "phase_portrait", "exact_between_samples"]


@dataclass(frozen=True, eq=False)
class PhasePortrait:
    """Trajectory in the (x, ẋ) plane.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Sample times [time units].
    x : ndarray, shape (n,)
        Signal [x units].
    xdot : ndarray, shape (n,)
        Its time derivative [x units per time unit], recorded or estimated.
    xdot_estimated : bool
        True if ẋ was estimated as the derivative of the not-a-knot cubic spline of x.
    """

    t: np.ndarray
    x: np.ndarray
    xdot: np.ndarray
    xdot_estimated: bool

    def plot(
        self,
        ax: Axes | None = None,
        *,
        x_label: str = "x",
        xdot_label: str | None = None,
        time_label: str = "t",
        transient_time: float | None = None,
        color: str = "C0",
    ) -> Axes:
        """Plot ẋ against x; samples before ``transient_time`` are drawn thin and grey.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Default: the current pyplot axes.
        x_label : str
            x-axis label with unit, e.g. ``"β [deg]"``.
        xdot_label : str, optional
            y-axis label; default built from ``x_label`` and ``time_label``.
        time_label : str
            Label of the time axis, used for the default ``xdot_label``.
        transient_time : float, optional
            Start of the steady part [time units].
        color : str
            Colour of the steady part.

        Returns
        -------
        matplotlib Axes
        """
        from matplotlib.ticker import MaxNLocator, ScalarFormatter

        ax = get_axes(ax)
        i0 = 0 if transient_time is None else int(np.searchsorted(self.t, transient_time))
        if i0 > 0:
            ax.plot(self.x[: i0 + 1], self.xdot[: i0 + 1], color="0.7", lw=0.6, label="transient")
        ax.plot(self.x[i0:], self.xdot[i0:], color=color, lw=0.8, label="steady" if i0 > 0 else None)
        if i0 > 0:
            ax.legend(loc="upper right", fontsize=8)
        ax.xaxis.set_major_locator(MaxNLocator(nbins=6))
        formatter = ax.xaxis.get_major_formatter()
        if isinstance(formatter, ScalarFormatter):
            formatter.set_useOffset(False)
        ax.set_xlabel(x_label)
        ax.set_ylabel(xdot_label or derivative_label(x_label, time_label))
        ax.grid(True, alpha=0.3)
        return ax


def phase_portrait(t: npt.ArrayLike, x: npt.ArrayLike, xdot: npt.ArrayLike | None = None) -> PhasePortrait:
    """Phase-portrait data (x, ẋ).

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing sample times [time units], n >= 4.
    x : array_like, shape (n,)
        Signal [x units].
    xdot : array_like, shape (n,), optional
        Recorded derivative [x units per time unit]; if omitted it is the derivative of the
        not-a-knot cubic spline of x (error O(h**3) for smooth x).

    Returns
    -------
    PhasePortrait
    """
    tt = increasing_t(t)
    xx = as_1d("x", x)
    xd = None if xdot is None else as_1d("xdot", xdot)
    same_length(t=tt, x=xx, xdot=xd)
    estimated = xd is None
    if xd is None:
        xd = CubicSpline(tt, xx, bc_type="not-a-knot").derivative()(tt)
    return PhasePortrait(t=readonly(tt), x=readonly(xx), xdot=readonly(xd), xdot_estimated=estimated)



def exact_between_samples(
    t: npt.ArrayLike,
    states: npt.ArrayLike,
    flow: Callable[[np.ndarray, float, np.ndarray], np.ndarray],
    subdivisions: int = 12,
    tolerance: float = 1e-6,
    time_resolution: float = 0.0,
) -> tuple[np.ndarray, np.ndarray] | None:
    """A sampled trajectory of a known flow, exact between its samples: from each sample, the flow at
    ``subdivisions`` points of the interval to the next one (for the fin, the exact stepper's closed form),
    so that a mode sampled a few times a cycle draws as a curve, not as a polygon.

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing sample times [time units].
    states : array_like, shape (n, m)
        The samples.
    flow : callable
        ``flow(x, t0, taus)``: the states (len(taus), m) at ``t0 + taus`` of the trajectory through ``x`` at
        ``t0`` (taus in [0, the interval]).
    subdivisions : int
        Points per interval, >= 1.
    tolerance : float
        Largest difference between the flow from a sample and the next sample, relative to the largest
        state: beyond it the samples are not one free trajectory of ``flow`` (inputs acted between them)
        and None is returned.
    time_resolution : float
        How far each sample time may be from the true one [time units] (stamps of a wall clock held as
        float seconds since the epoch are 2.4e-7 s apart): twice it times the flow's largest rate over the
        interval is allowed on top of ``tolerance``.

    Returns
    -------
    (t, states) or None
        The dense times and states, the last sample included.
    """
    tt = increasing_t(t)
    xs = np.asarray(states, dtype=float)
    if xs.ndim != 2 or xs.shape[0] != tt.size or subdivisions < 1:
        raise ValueError("states must be (n, m) with one row per time, subdivisions >= 1")
    scale = float(np.max(np.abs(xs))) or 1.0
    fractions = np.arange(subdivisions + 1) / subdivisions
    times, rows = [], []
    for k in range(tt.size - 1):
        dt = float(tt[k + 1] - tt[k])
        dense = np.asarray(flow(xs[k], float(tt[k]), fractions * dt), dtype=float)
        # the fastest the flow moves over the interval (a time error there moves the next sample that much)
        rate = np.max(np.abs(np.diff(dense, axis=0)), axis=0) * subdivisions / dt if dt > 0 else 0.0
        if np.any(np.abs(dense[-1] - xs[k + 1]) > tolerance * scale + 2.0 * time_resolution * rate):
            return None
        times.append(tt[k] + fractions[:-1] * dt)
        rows.append(dense[:-1])
    times.append(tt[-1:])
    rows.append(xs[-1:])
    return np.concatenate(times), np.vstack(rows)
