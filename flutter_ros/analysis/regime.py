"""Classification of a response as damped, limit cycle (period-m), chaotic or divergent."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from flutter_ros.analysis._util import as_1d, readonly, same_length, uniform_step
from flutter_ros.analysis.amplitude import Amplitude, amplitude_from_extrema
from flutter_ros.analysis.chaos import zero_one_stride, zero_one_test
from flutter_ros.analysis.peaks import characteristic_frequencies
from flutter_ros.analysis.portrait import phase_portrait
from flutter_ros.analysis.regime_records import EnvelopeFit, Regime, RegimeCriteria, RegimeResult
from flutter_ros.analysis.resample import TransientRule
from flutter_ros.analysis.sections import PoincareSection, extrema, level_section
from flutter_ros.analysis.spectral import CharacteristicFrequencies, power_spectral_density

__all__ = ["Regime", "RegimeCriteria", "EnvelopeFit", "RegimeResult", "classify_response", "envelope_fit"]

#: amplitudes are floored at this fraction of the largest one before taking logarithms
_LOG_FLOOR = 1e-300


def _line_fit(t: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Least-squares slope of y(t) and its standard error (NaN with fewer than 3 points)."""
    tc = t - t.mean()
    sxx = float(np.sum(tc**2))
    slope = float(np.sum(tc * (y - y.mean())) / sxx)
    if t.size < 3:
        return slope, float("nan")
    resid = y - y.mean() - slope * tc
    return slope, float(np.sqrt(np.sum(resid**2) / (t.size - 2) / sxx))


def envelope_fit(
    t: npt.ArrayLike,
    x: npt.ArrayLike,
    *,
    start_index: int = 0,
    n_windows: int = 10,
    min_window_samples: int = 1,
) -> EnvelopeFit:
    """Half peak-to-peak of x in consecutive equal windows of ``t[start_index:]`` and log-linear fits.

    Parameters
    ----------
    t : array_like, shape (n,)
        Increasing sample times [time units].
    x : array_like, shape (n,)
        Finite signal [x units].
    start_index : int
        First sample of the analysed span (end of the transient).
    n_windows : int
        Number of windows wanted (at least 6 are used); fewer if ``min_window_samples`` demands.
    min_window_samples : int
        Minimum window length [samples], e.g. two dominant periods.

    Returns
    -------
    EnvelopeFit
    """
    tt = as_1d("t", t, min_size=12)
    xx = as_1d("x", x)
    same_length(t=tt, x=xx)
    n_span = tt.size - start_index
    if n_span < 12:
        raise ValueError(f"the analysed span holds {n_span} samples; at least 12 are needed")
    length = max(n_span // max(int(n_windows), 6), int(min_window_samples))
    count = max(n_span // length, 6)
    length = n_span // count
    idx = start_index + length * np.arange(count)
    blocks = xx[start_index : start_index + count * length].reshape(count, length)
    amp = 0.5 * (blocks.max(axis=1) - blocks.min(axis=1))
    centres = 0.5 * (tt[idx] + tt[idx + length - 1])
    top = float(amp.max())
    logs = np.log(np.maximum(amp, _LOG_FLOOR * top)) if top > 0.0 else np.zeros_like(amp)
    s, se = _line_fit(centres, logs)
    half = max(3, count // 2)
    s2, se2 = _line_fit(centres[-half:], logs[-half:])
    first = xx[:length]
    return EnvelopeFit(
        t=readonly(centres),
        amplitude=readonly(amp),
        growth_rate=s,
        growth_rate_stderr=se,
        final_growth_rate=s2,
        final_growth_rate_stderr=se2,
        initial_amplitude=0.5 * float(first.max() - first.min()),
    )


def _significant(slope: float, stderr: float, n_sigma: float) -> bool:
    return bool(abs(slope) > n_sigma * stderr) if np.isfinite(stderr) else True


def _result(criteria: RegimeCriteria, transient: TransientRule, regime: Regime, reason: str,
            **found: Any) -> RegimeResult:
    """The :class:`RegimeResult` of a verdict: what the classification ``found`` on the way, the rest empty."""
    nan = float("nan")
    fields: dict[str, Any] = {
        "period_multiple": None, "dominant_frequency": nan, "characteristic": None, "amplitude": None,
        "k_01": nan, "zero_one": None, "zero_one_stride": 0, "envelope": None, "poincare": None,
        "maxima": None, "maxima_clusters": None, "transient_time": nan,
    }
    fields.update(found)
    return RegimeResult(regime=regime, reason=reason, criteria=criteria, transient=transient, **fields)


@dataclass(frozen=True, eq=False)
class _SteadyPart:
    """The record with its transient set aside: the whole record's spectral peaks, the steady samples, their
    envelope, and the interpolant's extrema and amplitude there."""

    whole: CharacteristicFrequencies
    t: np.ndarray
    x: np.ndarray
    xdot: np.ndarray | None
    envelope: EnvelopeFit
    extrema: tuple[np.ndarray, np.ndarray, np.ndarray]
    amplitude: Amplitude

    @property
    def found(self) -> dict[str, Any]:
        """What every verdict from here on reports."""
        return {"envelope": self.envelope, "amplitude": self.amplitude, "transient_time": float(self.t[0])}


def _steady_part(t: np.ndarray, x: np.ndarray, xdot: np.ndarray | None, dt: float, criteria: RegimeCriteria,
                 transient: TransientRule) -> _SteadyPart:
    """Step 2: the transient (slowest period from the whole-record spectrum) set aside, the envelope fitted in
    windows of at least ``min_window_periods`` dominant periods."""
    whole = characteristic_frequencies(power_spectral_density(x, dt))
    i0 = min(transient.start_index(t, whole.slowest_period), t.size - 32)
    p_dom = 1.0 / whole.dominant_frequency if whole.dominant_frequency > 0.0 else float("nan")
    min_len = int(np.ceil(criteria.min_window_periods * p_dom / dt)) if np.isfinite(p_dom) else 1
    envelope = envelope_fit(t, x, start_index=i0, n_windows=criteria.n_windows, min_window_samples=min_len)
    ts, xs = t[i0:], x[i0:]
    xds = None if xdot is None else xdot[i0:]
    # the extrema of the steady part's interpolant: its amplitude, and its maxima (the ẋ = 0 section)
    ext_t, ext_x, ext_curvature = extrema(ts, xs, xds)
    amplitude = amplitude_from_extrema(ts, xs, ext_x[ext_curvature != 0.0])
    return _SteadyPart(whole, ts, xs, xds, envelope, (ext_t, ext_x, ext_curvature), amplitude)


def _envelope_verdict(x: np.ndarray, steady: _SteadyPart, criteria: RegimeCriteria) -> tuple[Regime, str] | None:
    """Steps 1 (the bound) and 3: divergent or damped from the peak and the envelope, or None (sustained)."""
    peak = float(np.max(np.abs(x)))
    if peak > criteria.divergence_bound:
        return "divergent", f"|x| reaches {peak:g} > bound {criteria.divergence_bound:g}"
    env = steady.envelope
    ln_ratio = math.log(criteria.growth_ratio)
    s, se = env.growth_rate, env.growth_rate_stderr
    s2, se2 = env.final_growth_rate, env.final_growth_rate_stderr
    span = env.span
    sig = criteria.significance
    if s * span >= ln_ratio and _significant(s, se, sig) and s2 >= 0.5 * s and _significant(s2, se2, sig):
        return "divergent", (f"envelope grows at {s:.4g} per time unit (x{math.exp(s * span):.3g} across the analysed "
                             "span)")
    if env.initial_amplitude == 0.0 and float(env.amplitude.max()) == 0.0:
        return "damped", "the signal is constant"
    if s * span <= -ln_ratio and _significant(s, se, sig) and s2 <= 0.5 * s and _significant(s2, se2, sig):
        return "damped", (f"envelope decays at {-s:.4g} per time unit (x{math.exp(s * span):.3g} across the analysed "
                          "span)")
    if env.amplitude[-1] <= criteria.settled_ratio * env.initial_amplitude:
        return "damped", (f"final amplitude {env.amplitude[-1]:.3g} is below {criteria.settled_ratio:g} of the initial "
                          f"{env.initial_amplitude:.3g}")
    return None


def _sustained_regime(steady: _SteadyPart, dt: float, criteria: RegimeCriteria, transient: TransientRule,
                      seed: int) -> RegimeResult:
    """Step 4: a sustained response's period multiple from its mean-level section, its maxima, and the 0-1 test."""
    ts, xs, xds = steady.t, steady.x, steady.xdot
    spectrum = characteristic_frequencies(power_spectral_density(xs, dt))
    section = level_section(ts, xs, xds, level=None, direction="increasing", method="cubic")
    ext_t, ext_x, ext_curvature = steady.extrema
    top = ext_curvature < 0.0
    maxima = PoincareSection(t=readonly(ext_t[top]), x=readonly(ext_x[top]), xdot=readonly(np.zeros(int(top.sum()))),
                             kind="xdot=0", direction="decreasing", method="cubic")
    found = steady.found | {"dominant_frequency": spectrum.dominant_frequency, "characteristic": spectrum,
                            "poincare": section, "maxima": maxima}
    if section.n_points < 2:
        return _result(criteria, transient, "damped", "no sustained oscillation after the transient", **found)
    rate = phase_portrait(ts, xs, None).xdot if xds is None else xds
    tolerance = criteria.cluster_tolerance * float(np.ptp(rate))
    m = section.period_multiple(tolerance, max_period=criteria.max_period)
    found["maxima_clusters"] = maxima.period_multiple(criteria.cluster_tolerance * float(np.ptp(xs)),
                                                      max_period=criteria.max_period)
    stride = zero_one_stride(xs, samples_per_oscillation=criteria.samples_per_oscillation,
                             min_samples=criteria.zero_one_min_samples)
    sub = xs[::stride]
    if criteria.zero_one not in ("always", "aperiodic", "never"):
        raise ValueError(f"zero_one must be 'always', 'aperiodic' or 'never', got {criteria.zero_one!r}")
    wanted = criteria.zero_one == "always" or (criteria.zero_one == "aperiodic" and m is None)
    z01 = zero_one_test(sub, n_c=criteria.zero_one_n_c, seed=seed) if wanted and sub.size >= 100 else None
    k = float("nan") if z01 is None else z01.k
    found.update(k_01=k, zero_one=z01, zero_one_stride=stride if z01 is not None else 0)
    k_text = f"{k:.3f}" if z01 is not None else "not computed (record too short)" if wanted else "not computed"
    if m is not None:
        return _result(criteria, transient, "limit_cycle",
                       f"mean-level crossings form {m} cluster(s) in ẋ ({section.n_points} points, tolerance "
                       f"{tolerance:.3g}); 0-1 test K = {k_text}", period_multiple=m, **found)
    if z01 is None or k > criteria.k_threshold:
        return _result(criteria, transient, "chaotic",
                       f"mean-level crossings form no finite set of clusters; 0-1 test K = {k_text}", **found)
    return _result(criteria, transient, "limit_cycle",
                   f"mean-level crossings form no finite set of clusters (quasi-periodic or period > "
                   f"{criteria.max_period}); 0-1 test K = {k_text}", **found)


def classify_response(
    t: npt.ArrayLike,
    x: npt.ArrayLike,
    xdot: npt.ArrayLike | None = None,
    *,
    criteria: RegimeCriteria | None = None,
    transient: TransientRule | None = None,
    seed: int = 0,
) -> RegimeResult:
    """Classify a uniformly sampled response as damped, limit cycle, chaotic or divergent.

    Steps (thresholds in :class:`RegimeCriteria`):

    1. Non-finite samples, or |x| above ``divergence_bound``: **divergent**.
    2. The transient (:class:`TransientRule`, with the slowest period from the whole-record
       spectrum) is set aside; the rest is cut into windows of at least ``min_window_periods``
       dominant periods and log(half peak-to-peak) is fitted against time (:func:`envelope_fit`).
    3. **divergent** if the envelope grows by ``growth_ratio`` or more across the span, the slope
       is significant and growth continues (last-half slope >= half the overall one, significant).
       **damped** if it decays likewise, or the last window is below ``settled_ratio`` of the
       record's first window, or the signal is constant.
    4. Otherwise the response is sustained. The Poincaré section {x = mean, ẋ > 0}
       (:func:`~flutter_ros.analysis.sections.level_crossing_section`) is clustered in ẋ
       (:func:`~flutter_ros.analysis.sections.period_multiple`, tolerance ``cluster_tolerance``
       of the peak-to-peak range of ẋ). m clusters: **limit_cycle**, period-m. No finite cluster
       set: **chaotic** if the 0-1 test K (on the subsampled steady part) exceeds ``k_threshold``
       or could not be computed, else **limit_cycle** with ``period_multiple`` None
       (quasi-periodic or long period). The maxima of x (section ẋ = 0) are clustered likewise
       in x for ``maxima_clusters``.

    Parameters
    ----------
    t : array_like, shape (n,)
        Uniform sample times [time units], n >= 64 (resample with
        :func:`~flutter_ros.analysis.resample.resample_uniform` first if needed).
    x : array_like, shape (n,)
        Response [x units].
    xdot : array_like, shape (n,), optional
        Recorded derivative (improves the Poincaré points).
    criteria : RegimeCriteria, optional
    transient : TransientRule, optional
    seed : int
        Seed of the 0-1 test frequencies.

    Returns
    -------
    RegimeResult
    """
    crit = criteria or RegimeCriteria()
    rule = transient or TransientRule()
    tt = as_1d("t", t, min_size=64)
    xx = as_1d("x", x, finite=False)
    xd = None if xdot is None else as_1d("xdot", xdot, finite=False)
    same_length(t=tt, x=xx, xdot=xd)
    dt = uniform_step(tt)
    finite = np.isfinite(xx) & (np.ones_like(xx, dtype=bool) if xd is None else np.isfinite(xd))
    if not finite.all():
        return _result(crit, rule, "divergent", f"non-finite samples from t = {float(tt[np.argmin(finite)]):g}")
    steady = _steady_part(tt, xx, xd, dt, crit, rule)
    verdict = _envelope_verdict(xx, steady, crit)
    if verdict is not None:
        return _result(crit, rule, *verdict, dominant_frequency=steady.whole.dominant_frequency,
                       characteristic=steady.whole, **steady.found)
    return _sustained_regime(steady, dt, crit, rule, seed)
