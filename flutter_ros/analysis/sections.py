"""Poincaré sections of a scalar record: x at ẋ = 0, ẋ at a level of x, stroboscopic; period multiples."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np
import numpy.typing as npt

from flutter_ros.analysis._hermite import hermite_extrema, hermite_level_crossings, unique_sorted
from flutter_ros.analysis._util import as_1d, get_axes, increasing_t, interpolant, readonly, same_length
from flutter_ros.analysis.resample import InterpolationMethod

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = [
    "SectionDirection",
    "PoincareSection",
    "poincare_section",
    "level_crossing_section",
    "stroboscopic_section",
    "period_multiple",
]

#: direction in which ẋ crosses zero: "decreasing" (+ to -) picks the maxima of x,
#: "increasing" (- to +) the minima, "both" all extrema
SectionDirection = Literal["decreasing", "increasing", "both"]


@dataclass(frozen=True, eq=False)
class PoincareSection:
    """Points of a Poincaré section of a scalar record.

    Attributes
    ----------
    t : ndarray, shape (k,)
        Section times [time units].
    x : ndarray, shape (k,)
        x at the section [x units].
    xdot : ndarray, shape (k,)
        ẋ at the section [x units per time unit] (zero for the ẋ = 0 section).
    kind : {"xdot=0", "level", "stroboscopic"}
        ẋ = 0 crossings (extrema of x), crossings of x through :attr:`level`, or samples at
        ``t0 + j * period``.
    direction : {"decreasing", "increasing", "both"} or None
        Crossing direction of ẋ through 0 ("xdot=0") or of x through the level ("level"); None
        for stroboscopic sections.
    method : {"linear", "cubic"}
        Interpolation of the crossing points.
    period : float or None
        Strobe period [time units] (stroboscopic sections only).
    level : float or None
        Crossing level [x units] ("level" sections only).
    """

    t: np.ndarray
    x: np.ndarray
    xdot: np.ndarray
    kind: Literal["xdot=0", "level", "stroboscopic"]
    direction: SectionDirection | None
    method: InterpolationMethod
    period: float | None = None
    level: float | None = None

    @property
    def n_points(self) -> int:
        """Number of section points."""
        return int(self.t.size)

    def period_multiple(self, tolerance: float, *, max_period: int = 16, min_repeats: int = 2) -> int | None:
        """:func:`period_multiple` of the transverse coordinate: ẋ for "level" sections, x otherwise.

        Parameters
        ----------
        tolerance : float
            Absolute clustering tolerance [units of the coordinate].
        max_period, min_repeats : int
            As in :func:`period_multiple`.

        Returns
        -------
        int or None
        """
        points = self.xdot if self.kind == "level" else self.x
        return period_multiple(points, tolerance=tolerance, max_period=max_period, min_repeats=min_repeats)

    def plot(self, ax: Axes | None = None, *, label: str = "x", color: str = "C3") -> Axes:
        """Plot the first-return map p_{k+1} against p_k of the transverse coordinate p.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Default: the current pyplot axes.
        label : str
            Label of the transverse coordinate with unit: x (e.g. ``"β [deg]"``), or ẋ for a
            "level" section.
        color : str
            Marker colour.

        Returns
        -------
        matplotlib Axes
        """
        ax = get_axes(ax)
        p = self.xdot if self.kind == "level" else self.x
        ax.plot(p[:-1], p[1:], ".", color=color, ms=3)
        ax.set_xlabel(f"{label}, point k")
        ax.set_ylabel(f"{label}, point k+1")
        ax.grid(True, alpha=0.3)
        return ax


def extrema(t: np.ndarray, x: np.ndarray, xdot: np.ndarray | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Zeros of the derivative of the cubic interpolant of :func:`poincare_section` (``method="cubic"``):
    times, values and second derivatives (checked inputs; private to the analysis package)."""
    if xdot is not None:
        return hermite_extrema(t, x, xdot)
    pp = interpolant(t, x, None)
    roots = unique_sorted(pp.derivative().roots(discontinuity=False, extrapolate=False), t[-1] - t[0])
    roots = roots[(roots >= t[0]) & (roots <= t[-1])]
    return roots, pp(roots), pp.derivative(2)(roots)


def poincare_section(
    t: npt.ArrayLike,
    x: npt.ArrayLike,
    xdot: npt.ArrayLike | None = None,
    *,
    direction: SectionDirection = "decreasing",
    method: InterpolationMethod = "cubic",
) -> PoincareSection:
    """Values of x where ẋ crosses zero in ``direction`` (the local maxima and/or minima of x).

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing sample times [time units], n >= 4.
    x : array_like, shape (n,)
        Signal [x units].
    xdot : array_like, shape (n,), optional
        Recorded derivative [x units per time unit].
    direction : {"decreasing", "increasing", "both"}
        ``"decreasing"`` (default): ẋ from + to -, the maxima of x; ``"increasing"``: minima.
    method : {"cubic", "linear"}
        ``"cubic"`` (default): crossings are the roots of the derivative of the C1 cubic Hermite
        interpolant of (x, ẋ) when ẋ is given, of the not-a-knot cubic spline of x otherwise, and
        x is that interpolant at the root; the error in x is bounded by the interpolation error,
        h**4 / 384 * max|x''''| (Hermite) or 5 h**4 / 384 * max|x''''| (spline, interior).
        ``"linear"``: the crossing time interpolates ẋ (given, or ``numpy.gradient``) linearly
        between the two samples around the sign change and x is interpolated linearly there; O(h**2).

    Returns
    -------
    PoincareSection
    """
    tt = increasing_t(t)
    xx = as_1d("x", x)
    xd = None if xdot is None else as_1d("xdot", xdot)
    same_length(t=tt, x=xx, xdot=xd)
    if direction not in ("decreasing", "increasing", "both"):
        raise ValueError(f"direction must be 'decreasing', 'increasing' or 'both', got {direction!r}")
    if method == "cubic":
        roots, values, curvature = extrema(tt, xx, xd)
        if direction == "decreasing":
            sel = curvature < 0.0
        elif direction == "increasing":
            sel = curvature > 0.0
        else:
            sel = curvature != 0.0
        tc, xc = roots[sel], values[sel]
    elif method == "linear":
        v = np.gradient(xx, tt) if xd is None else xd
        a, b = v[:-1], v[1:]
        down = (a > 0.0) & (b <= 0.0)
        up = (a < 0.0) & (b >= 0.0)
        sel = down if direction == "decreasing" else up if direction == "increasing" else down | up
        i = np.flatnonzero(sel)
        frac = a[i] / (a[i] - b[i])
        tc = tt[i] + frac * (tt[i + 1] - tt[i])
        xc = xx[i] + frac * (xx[i + 1] - xx[i])
    else:
        raise ValueError(f"method must be 'linear' or 'cubic', got {method!r}")
    return PoincareSection(
        t=readonly(tc),
        x=readonly(xc),
        xdot=readonly(np.zeros_like(tc)),
        kind="xdot=0",
        direction=direction,
        method=method,
    )


def level_crossing_section(
    t: npt.ArrayLike,
    x: npt.ArrayLike,
    xdot: npt.ArrayLike | None = None,
    *,
    level: float | None = None,
    direction: SectionDirection = "increasing",
    method: InterpolationMethod = "cubic",
) -> PoincareSection:
    """Poincaré section {x = level}: times and ẋ where x crosses ``level`` in ``direction``.

    Unlike the ẋ = 0 section, which a period-1 orbit with several local maxima crosses several
    times per period, a level through the middle of the orbit (default: the mean of x) is crossed
    upward once per loop by a simple oscillation; the ẋ values at the crossings then separate
    period-m orbits into m clusters.

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing sample times [time units], n >= 4.
    x : array_like, shape (n,)
        Signal [x units].
    xdot : array_like, shape (n,), optional
        Recorded derivative [x units per time unit].
    level : float, optional
        Section level [x units]; default ``mean(x)``.
    direction : {"increasing", "decreasing", "both"}
        Crossing direction of x; default upward.
    method : {"cubic", "linear"}
        ``"cubic"``: roots of the interpolant of :func:`poincare_section` minus the level, with ẋ
        its derivative there; ``"linear"``: linear interpolation of x and ẋ (``numpy.gradient``
        when not recorded) between the two samples around the crossing.

    Returns
    -------
    PoincareSection
    """
    tt = increasing_t(t)
    xx = as_1d("x", x)
    xd = None if xdot is None else as_1d("xdot", xdot)
    same_length(t=tt, x=xx, xdot=xd)
    return level_section(tt, xx, xd, level=level, direction=direction, method=method)


def level_section(tt: np.ndarray, xx: np.ndarray, xd: np.ndarray | None, *, level: float | None,
                  direction: SectionDirection, method: InterpolationMethod) -> PoincareSection:
    """:func:`level_crossing_section` of checked inputs (private to the analysis package)."""
    if direction not in ("decreasing", "increasing", "both"):
        raise ValueError(f"direction must be 'decreasing', 'increasing' or 'both', got {direction!r}")
    y = float(np.mean(xx)) if level is None else float(level)
    if method == "cubic" and xd is not None:
        tc, vc = hermite_level_crossings(tt, xx, xd, y)
    elif method == "cubic":
        pp = interpolant(tt, xx, xd)
        roots = unique_sorted(pp.solve(y, discontinuity=False, extrapolate=False), tt[-1] - tt[0])
        tc = roots[(roots >= tt[0]) & (roots <= tt[-1])]
        vc = pp.derivative()(tc)
    elif method == "linear":
        v = np.gradient(xx, tt) if xd is None else xd
        a, b = xx[:-1] - y, xx[1:] - y
        i = np.flatnonzero(((a < 0.0) & (b >= 0.0)) | ((a > 0.0) & (b <= 0.0)))
        frac = a[i] / (a[i] - b[i])
        tc = tt[i] + frac * (tt[i + 1] - tt[i])
        vc = v[i] + frac * (v[i + 1] - v[i])
    else:
        raise ValueError(f"method must be 'linear' or 'cubic', got {method!r}")
    sel = vc > 0.0 if direction == "increasing" else vc < 0.0 if direction == "decreasing" else vc != 0.0
    return PoincareSection(
        t=readonly(tc[sel]),
        x=readonly(np.full(int(np.count_nonzero(sel)), y)),
        xdot=readonly(vc[sel]),
        kind="level",
        direction=direction,
        method=method,
        level=y,
    )


def stroboscopic_section(
    t: npt.ArrayLike,
    x: npt.ArrayLike,
    period: float,
    *,
    t0: float | None = None,
    xdot: npt.ArrayLike | None = None,
    method: InterpolationMethod = "cubic",
) -> PoincareSection:
    """Stroboscopic section: (x, ẋ) sampled at ``t0 + j * period`` within the record.

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing sample times [time units], n >= 4.
    x : array_like, shape (n,)
        Signal [x units].
    period : float
        Strobe period [time units], e.g. the forcing or fundamental period.
    t0 : float, optional
        First strobe time [time units]; default ``t[0]``.
    xdot : array_like, shape (n,), optional
        Recorded derivative [x units per time unit].
    method : {"cubic", "linear"}
        ``"cubic"``: values of the interpolant of :func:`poincare_section` (ẋ from its
        derivative when not recorded); ``"linear"``: linear interpolation of x and ẋ (ẋ from
        ``numpy.gradient`` when not recorded).

    Returns
    -------
    PoincareSection
    """
    tt = increasing_t(t)
    xx = as_1d("x", x)
    xd = None if xdot is None else as_1d("xdot", xdot)
    same_length(t=tt, x=xx, xdot=xd)
    if not (np.isfinite(period) and period > 0.0):
        raise ValueError(f"period must be positive and finite, got {period!r}")
    start = tt[0] if t0 is None else float(t0)
    j0 = int(np.ceil((tt[0] - start) / period - 1e-12))
    j1 = int(np.floor((tt[-1] - start) / period + 1e-12))
    ts = start + period * np.arange(j0, j1 + 1)
    ts = ts[(ts >= tt[0]) & (ts <= tt[-1])]
    if method == "cubic":
        pp = interpolant(tt, xx, xd)
        xs, vs = pp(ts), pp.derivative()(ts)
    elif method == "linear":
        v = np.gradient(xx, tt) if xd is None else xd
        xs, vs = np.interp(ts, tt, xx), np.interp(ts, tt, v)
    else:
        raise ValueError(f"method must be 'linear' or 'cubic', got {method!r}")
    return PoincareSection(
        t=readonly(ts),
        x=readonly(xs),
        xdot=readonly(vs),
        kind="stroboscopic",
        direction=None,
        method=method,
        period=float(period),
    )


def period_multiple(
    points: npt.ArrayLike, *, tolerance: float, max_period: int = 16, min_repeats: int = 2
) -> int | None:
    """Number of distinct clusters of Poincaré points: m for a period-m orbit, None if aperiodic.

    The sorted points are split wherever consecutive values differ by more than ``tolerance``
    (single linkage). The record is period-m if that gives m <= ``max_period`` clusters, each no
    wider than ``tolerance`` and holding at least ``min_repeats`` points; otherwise (a continuum of
    points, as for chaos or quasi-periodicity, or too few points) the result is None.

    Parameters
    ----------
    points : array_like, shape (k,)
        Section values (e.g. :attr:`PoincareSection.x`, or the iterates of a map) [x units].
    tolerance : float
        Absolute clustering tolerance [x units], e.g. 1 % of the signal's peak-to-peak range.
    max_period : int
        Largest period multiple reported; default 16.
    min_repeats : int
        Points needed in every cluster; default 2.

    Returns
    -------
    int or None
    """
    p = np.sort(as_1d("points", points, min_size=0, finite=False))
    p = p[np.isfinite(p)]
    if p.size == 0 or not tolerance >= 0.0:
        return None
    breaks = np.flatnonzero(np.diff(p) > tolerance) + 1
    if breaks.size + 1 > max_period:
        return None
    first = np.concatenate(([0], breaks))
    last = np.concatenate((breaks, [p.size])) - 1
    if np.any(p[last] - p[first] > tolerance) or np.any(last - first + 1 < min_repeats):
        return None
    return int(breaks.size + 1)

