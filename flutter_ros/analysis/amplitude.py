"""Limit-cycle amplitude of the steady part of a record (half peak-to-peak with interpolated extrema, RMS)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from flutter_ros.analysis._util import as_1d, increasing_t, same_length
from flutter_ros.analysis.resample import TransientRule
from flutter_ros.analysis.sections import poincare_section

__all__ = ["Amplitude", "lco_amplitude"]


@dataclass(frozen=True)
class Amplitude:
    """Oscillation amplitude of the steady part of a record.

    Attributes
    ----------
    half_peak_to_peak : float
        ``(maximum - minimum) / 2`` [x units]: the LCO amplitude.
    rms : float
        Root mean square of ``x - mean`` over the steady samples [x units] (A / sqrt(2) for a
        sinusoid of amplitude A).
    mean : float
        Mean of x over the steady samples [x units].
    maximum, minimum : float
        Extreme values, including the cubic-interpolated extrema between samples [x units].
    t_start : float
        Start of the steady part [time units].
    """

    half_peak_to_peak: float
    rms: float
    mean: float
    maximum: float
    minimum: float
    t_start: float


def lco_amplitude(
    t: npt.ArrayLike,
    x: npt.ArrayLike,
    *,
    xdot: npt.ArrayLike | None = None,
    transient: TransientRule | None = None,
    slowest_period: float | None = None,
) -> Amplitude:
    """LCO amplitude after the transient: half peak-to-peak (with interpolated extrema) and RMS.

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing sample times [time units], n >= 4.
    x : array_like, shape (n,)
        Signal [x units].
    xdot : array_like, shape (n,), optional
        Recorded derivative, used by the extremum interpolation.
    transient : TransientRule, optional
        Part dropped first; default ``TransientRule()``. Pass ``TransientRule(0, 0, 0)`` to keep
        the whole record.
    slowest_period : float, optional
        Slowest period present [time units], for the transient rule.

    Returns
    -------
    Amplitude
    """
    tt = increasing_t(t)
    xx = as_1d("x", x)
    xd = None if xdot is None else as_1d("xdot", xdot)
    same_length(t=tt, x=xx, xdot=xd)
    i0 = (transient or TransientRule()).start_index(tt, slowest_period)
    i0 = min(i0, tt.size - 4)
    ts, xs = tt[i0:], xx[i0:]
    ext = poincare_section(ts, xs, None if xd is None else xd[i0:], direction="both")
    return amplitude_from_extrema(ts, xs, ext.x)


def amplitude_from_extrema(ts: np.ndarray, xs: np.ndarray, extrema: np.ndarray) -> Amplitude:
    """:class:`Amplitude` of the steady samples ``xs`` (times ``ts``) and the interpolated extrema of x
    between them (the ``x`` of their ``direction="both"`` Poincaré section), checked inputs: the step
    :func:`lco_amplitude` and :func:`~flutter_ros.analysis.regime.classify_response` share.

    Parameters
    ----------
    ts, xs : ndarray, shape (n,)
        Steady-part times [time units] and samples [x units].
    extrema : ndarray, shape (k,)
        Values of x at the zeros of ẋ of the interpolant [x units].

    Returns
    -------
    Amplitude
    """
    hi, lo = float(xs.max()), float(xs.min())
    if extrema.size:
        hi, lo = max(hi, float(extrema.max())), min(lo, float(extrema.min()))
    mean = float(xs.mean())
    return Amplitude(
        half_peak_to_peak=0.5 * (hi - lo),
        rms=float(np.sqrt(np.mean((xs - mean) ** 2))),
        mean=mean,
        maximum=hi,
        minimum=lo,
        t_start=float(ts[0]),
    )

