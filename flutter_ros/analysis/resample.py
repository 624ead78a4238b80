"""Resampling of non-uniformly sampled records onto a uniform grid, and the transient-discard rule.

ROS receive times (and even message stamps after drops) are not uniform, while every spectral
estimate here assumes a uniform grid: resample with :func:`resample_uniform` before any FFT.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt
from scipy.interpolate import CubicSpline

from flutter_ros.analysis._util import as_1d, readonly

__all__ = [
    "InterpolationMethod",
    "ResampledSeries",
    "SampleSpacing",
    "TransientRule",
    "distinct_samples",
    "discard_transient",
    "interpolate",
    "interpolation_error_bound",
    "resample_uniform",
    "uniform_grid",
]

InterpolationMethod = Literal["linear", "cubic"]


def interpolation_error_bound(max_gap: float, derivative_bound: float, method: InterpolationMethod) -> float:
    """Bound on the interpolation error of :func:`resample_uniform` for a smooth signal.

    Parameters
    ----------
    max_gap : float
        Largest spacing h between consecutive source samples [time units].
    derivative_bound : float
        For ``"linear"``: M2 = max |x''|; for ``"cubic"``: M4 = max |x''''| over the record
        [units of x per time unit squared / to the fourth].
    method : {"linear", "cubic"}
        Interpolation method.

    Returns
    -------
    float
        ``h**2 / 8 * M2`` for piecewise-linear interpolation (sharp, holds everywhere), or
        ``5 / 384 * h**4 * M4`` for the cubic spline (Hall & Meyer 1976, sharp for the complete
        spline; for the not-a-knot spline used here it holds away from the first and last three
        source intervals, where the error is of the same order with a constant up to about 2x).
    """
    if method == "linear":
        return max_gap**2 / 8.0 * derivative_bound
    if method == "cubic":
        return 5.0 / 384.0 * max_gap**4 * derivative_bound
    raise ValueError(f"method must be 'linear' or 'cubic', got {method!r}")


@dataclass(frozen=True)
class SampleSpacing:
    """The spacing of a record's sample times once sorted, the first of repeated stamps kept: what bounds the
    error of resampling it (:func:`interpolation_error_bound`).

    Attributes
    ----------
    max_gap : float
        Largest spacing of the samples [time units]: the h of :func:`interpolation_error_bound`; a large value
        flags dropped messages.
    median_interval : float
        Median spacing of the samples [time units].
    n_source : int
        Number of distinct sample times.
    """

    max_gap: float
    median_interval: float
    n_source: int


def distinct_samples(t: npt.ArrayLike) -> tuple[np.ndarray, SampleSpacing]:
    """The indices that put ``t`` in time order (stable sort; of samples sharing one stamp the first), and the
    spacing of those samples.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times [any time unit], finite, at least two distinct values.

    Returns
    -------
    order : ndarray of int, shape (m,)
        ``t[order]`` is strictly increasing.
    spacing : SampleSpacing
    """
    tt = as_1d("t", t, min_size=2)
    order = np.argsort(tt, kind="stable")
    keep = np.concatenate(([True], np.diff(tt[order]) > 0.0))
    order = order[keep]
    if order.size < 2:
        raise ValueError("t needs at least two distinct time stamps")
    gaps = np.diff(tt[order])
    return order, SampleSpacing(float(gaps.max()), float(np.median(gaps)), int(order.size))


def uniform_grid(t: np.ndarray, spacing: SampleSpacing, dt: float | None = None, t_start: float | None = None,
                 t_stop: float | None = None) -> np.ndarray:
    """The uniform grid ``t_start + k dt`` within the span of the sorted sample times ``t`` (no extrapolation).

    Parameters
    ----------
    t : ndarray, shape (m,)
        Strictly increasing sample times [time units] (see :func:`distinct_samples`).
    spacing : SampleSpacing
        Their spacing; its median is the default step.
    dt : float, optional
        Grid step [time units].
    t_start, t_stop : float, optional
        Grid limits [time units], default the first and last sample times; clipped to them.

    Returns
    -------
    ndarray, shape (k,)
    """
    step = spacing.median_interval if dt is None else float(dt)
    if not (np.isfinite(step) and step > 0.0):
        raise ValueError(f"dt must be positive and finite, got {dt!r}")
    lo = t[0] if t_start is None else max(float(t_start), t[0])
    hi = t[-1] if t_stop is None else min(float(t_stop), t[-1])
    if not hi > lo:
        raise ValueError(f"empty grid: t_start = {lo!r} >= t_stop = {hi!r}")
    m = int(np.floor((hi - lo) / step * (1.0 + 1e-12))) + 1
    return np.asarray(lo + step * np.arange(m))


def interpolate(t: np.ndarray, x: np.ndarray, grid: np.ndarray, method: InterpolationMethod = "cubic") -> np.ndarray:
    """The samples ``x`` at the times ``t`` interpolated onto ``grid``.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Strictly increasing sample times [time units].
    x : ndarray, shape (n,) or (n, k)
        Finite values, one column per channel (non-finite values: linear interpolation keeps them local).
    grid : ndarray, shape (m,)
        Times within ``[t[0], t[-1]]`` [time units].
    method : {"cubic", "linear"}
        ``"cubic"``: not-a-knot cubic spline (:class:`scipy.interpolate.CubicSpline`), error O(h**4);
        ``"linear"``: piecewise linear, error O(h**2) (:func:`interpolation_error_bound`).

    Returns
    -------
    ndarray, shape (m,) or (m, k)
    """
    if method == "cubic":
        return np.asarray(CubicSpline(t, x, axis=0, bc_type="not-a-knot")(grid))
    if method == "linear":
        if x.ndim == 1:
            return np.interp(grid, t, x)
        return np.column_stack([np.interp(grid, t, x[:, j]) for j in range(x.shape[1])])
    raise ValueError(f"method must be 'linear' or 'cubic', got {method!r}")


@dataclass(frozen=True, eq=False)
class ResampledSeries:
    """A record on a uniform time grid, with what is needed to bound the interpolation error.

    Attributes
    ----------
    t : ndarray, shape (m,)
        Uniform time grid ``t_start + k * dt`` [time units of the input].
    x : ndarray, shape (m,) or (m, k)
        Interpolated values (same units as the input), one column per channel.
    dt : float
        Grid step [time units].
    method : {"linear", "cubic"}
        Interpolation used.
    max_gap : float
        Largest spacing of the (sorted, de-duplicated) source samples [time units]: the h of
        :func:`interpolation_error_bound`; a large value flags dropped messages.
    median_interval : float
        Median spacing of the source samples [time units].
    n_source : int
        Number of source samples used (after removing repeated time stamps).
    """

    t: np.ndarray
    x: np.ndarray
    dt: float
    method: InterpolationMethod
    max_gap: float
    median_interval: float
    n_source: int

    def error_bound(self, derivative_bound: float) -> float:
        """:func:`interpolation_error_bound` for this record's largest source gap."""
        return interpolation_error_bound(self.max_gap, derivative_bound, self.method)


def resample_uniform(
    t: npt.ArrayLike,
    x: npt.ArrayLike,
    *,
    dt: float | None = None,
    method: InterpolationMethod = "cubic",
    t_start: float | None = None,
    t_stop: float | None = None,
) -> ResampledSeries:
    """Interpolate a non-uniformly sampled record onto a uniform grid.

    Samples are first sorted by time (stable sort); of samples sharing one time stamp, the first
    is kept. No extrapolation: the grid lies within the source time span. A
    :class:`~flutter_ros.analysis.trajectory.Trajectory` resamples itself the same way
    (:meth:`~flutter_ros.analysis.trajectory.Trajectory.resample`).

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times [any time unit], finite, at least two distinct values.
    x : array_like, shape (n,) or (n, k)
        Finite sample values, one column per channel.
    dt : float, optional
        Grid step [time units]; default the median source spacing.
    method : {"cubic", "linear"}, optional
        ``"cubic"`` (default): not-a-knot cubic spline (:class:`scipy.interpolate.CubicSpline`),
        error O(h**4); ``"linear"``: piecewise linear, error O(h**2).
        See :func:`interpolation_error_bound` for the bounds.
    t_start, t_stop : float, optional
        Grid limits [time units], default the first and last source times; clipped to them.

    Returns
    -------
    ResampledSeries
    """
    tt = as_1d("t", t, min_size=2)
    xx = np.asarray(x, dtype=float)
    if xx.ndim not in (1, 2) or xx.shape[0] != tt.size:
        raise ValueError(f"x must have shape (n,) or (n, k) with n = len(t) = {tt.size}, got {xx.shape}")
    if not np.all(np.isfinite(xx)):
        raise ValueError("x must contain only finite values")
    if method not in ("cubic", "linear"):
        raise ValueError(f"method must be 'linear' or 'cubic', got {method!r}")
    order, spacing = distinct_samples(tt)
    tt, xx = tt[order], xx[order]
    grid = uniform_grid(tt, spacing, dt, t_start, t_stop)
    return ResampledSeries(
        t=readonly(grid),
        x=readonly(interpolate(tt, xx, grid, method)),
        dt=spacing.median_interval if dt is None else float(dt),
        method=method,
        max_gap=spacing.max_gap,
        median_interval=spacing.median_interval,
        n_source=spacing.n_source,
    )


@dataclass(frozen=True)
class TransientRule:
    """Which initial part of a record is transient, to be dropped before steady-state analysis.

    The transient is the first ``min(max(fraction * T, n_periods * P), max_fraction * T)`` of a
    record of duration T, where P is the slowest period present (the inverse of the lowest
    characteristic frequency, see :func:`flutter_ros.analysis.peaks.slowest_period`); without
    P it is ``fraction * T``.

    Attributes
    ----------
    fraction : float
        Minimum share of the record dropped (default 0.2).
    n_periods : float
        Minimum number of slowest periods dropped (default 5).
    max_fraction : float
        Never drop more than this share of the record (default 0.5).
    """

    fraction: float = 0.2
    n_periods: float = 5.0
    max_fraction: float = 0.5

    def __post_init__(self) -> None:
        if not 0.0 <= self.fraction <= self.max_fraction < 1.0:
            raise ValueError("TransientRule needs 0 <= fraction <= max_fraction < 1")
        if not self.n_periods >= 0.0:
            raise ValueError("TransientRule.n_periods must be >= 0")

    def duration(self, record_duration: float, slowest_period: float | None = None) -> float:
        """Length of the transient [time units].

        Parameters
        ----------
        record_duration : float
            Duration T of the record [time units].
        slowest_period : float, optional
            Slowest period P present [time units]; ignored when None or not finite.

        Returns
        -------
        float
        """
        d = self.fraction * record_duration
        if slowest_period is not None and np.isfinite(slowest_period):
            d = max(d, self.n_periods * slowest_period)
        return min(d, self.max_fraction * record_duration)

    def start_index(self, t: npt.ArrayLike, slowest_period: float | None = None) -> int:
        """Index of the first sample after the transient.

        Parameters
        ----------
        t : array_like, shape (n,)
            Increasing sample times [time units].
        slowest_period : float, optional
            Slowest period present [time units].

        Returns
        -------
        int
        """
        tt = as_1d("t", t, min_size=1)
        cut = tt[0] + self.duration(float(tt[-1] - tt[0]), slowest_period)
        return int(np.searchsorted(tt, cut, side="left"))


def discard_transient(
    t: npt.ArrayLike,
    *series: npt.ArrayLike,
    rule: TransientRule | None = None,
    slowest_period: float | None = None,
) -> tuple[np.ndarray, ...]:
    """Drop the transient (see :class:`TransientRule`) from ``t`` and arrays sampled at ``t``.

    Parameters
    ----------
    t : array_like, shape (n,)
        Increasing sample times [time units].
    *series : array_like, shape (n, ...)
        Arrays sampled at ``t``.
    rule : TransientRule, optional
        Default ``TransientRule()``.
    slowest_period : float, optional
        Slowest period present [time units].

    Returns
    -------
    tuple of ndarray
        ``(t[i0:], s1[i0:], s2[i0:], ...)``.
    """
    tt = as_1d("t", t)
    i0 = (rule or TransientRule()).start_index(tt, slowest_period)
    out = [tt[i0:]]
    for k, s in enumerate(series):
        a = np.asarray(s)
        if a.shape[:1] != tt.shape:
            raise ValueError(f"series {k} has length {a.shape[:1]}, expected {tt.size}")
        out.append(a[i0:])
    return tuple(out)
