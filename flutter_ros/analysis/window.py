"""A sliding window of a response and what it is doing: the live response monitor's core.

:class:`ResponseWindow` keeps the last ``window_s`` seconds of (t, α, β, β̇) samples in a ring buffer
(appending is O(1), for a subscription callback); :meth:`ResponseWindow.classify` resamples them onto a
uniform grid (cubic Hermite with the measured β̇) and classifies β with
:func:`flutter_ros.analysis.classify_response` (damped, limit cycle, chaotic, divergent;
docs/analysis.md), giving the dominant frequency with its resolution, the amplitude and the envelope's
growth rate. ``flutter_ros.ros.monitor_node`` publishes it about once a second.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from scipy.interpolate import CubicHermiteSpline

from flutter_ros.analysis.regime import RegimeCriteria, classify_response

__all__ = ["ResponseSummary", "ResponseWindow"]


@dataclass(frozen=True)
class ResponseSummary:
    """The classification of one window (SI units, radians; NaN where not defined).

    Attributes:
        regime: ``damped``, ``limit_cycle``, ``chaotic`` or ``divergent``.
        label: e.g. ``limit cycle (period-2)``.
        reason: the classifier's one-sentence reason.
        dominant_frequency_hz: strongest spectral peak of β [Hz].
        frequency_resolution_hz: the spectrum's bin resolution [Hz]: the frequency is known to about this.
        beta_amplitude_rad: half peak-to-peak of β over the steady part [rad].
        alpha_amplitude_rad: half peak-to-peak of α over the window [rad].
        growth_rate_per_s: slope of log(envelope of β) [1/s] (< 0 decaying, > 0 growing).
        growth_rate_stderr_per_s: its standard error [1/s].
        window_start_s, window_end_s: sim time span of the window [s].
        samples: state samples in the window.
        max_gap_s: the longest interval between two of them [s]: lost messages show here. The
            interpolant fills gaps, but the Poincaré clustering that tells a limit cycle from a
            quasi-periodic or chaotic response is sensitive to them: trust ``chaotic`` only without gaps.
    """

    regime: str
    label: str
    reason: str
    dominant_frequency_hz: float
    frequency_resolution_hz: float
    beta_amplitude_rad: float
    alpha_amplitude_rad: float
    growth_rate_per_s: float
    growth_rate_stderr_per_s: float
    window_start_s: float
    window_end_s: float
    samples: int
    max_gap_s: float

    def to_json(self) -> str:
        """One JSON object; NaN as null."""
        return json.dumps({k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                           for k, v in asdict(self).items()})

    @classmethod
    def from_json(cls, text: str) -> ResponseSummary:
        """The summary :meth:`to_json` wrote to ``text`` (null back to NaN)."""
        values: dict[str, Any] = json.loads(text)
        restored: dict[str, Any] = {k: (math.nan if v is None else v) for k, v in values.items()}
        return cls(**restored)


def _hermite_grid(t: np.ndarray, x: np.ndarray, xdot: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x and ẋ on a uniform grid at the median spacing, by the cubic Hermite interpolant of (x, ẋ).

    A best-effort state topic loses messages under load; with the measured rate in the interpolant the
    gaps cost O(h⁴) instead of the O(h²) of straight lines, whose kinks a chaos test reads as
    irregularity (a limit cycle with 45 % of its samples lost, linearly interpolated, tests as chaotic).
    """
    keep = np.concatenate(([True], np.diff(t) > 0))  # duplicate stamps: the first one
    t, x, xdot = t[keep], x[keep], xdot[keep]
    dt = float(np.median(np.diff(t)))
    grid = t[0] + dt * np.arange(int(np.floor((t[-1] - t[0]) / dt)) + 1)
    spline = CubicHermiteSpline(t, x, xdot)
    return grid, spline(grid), spline(grid, 1)


class ResponseWindow:
    """The last ``window_s`` seconds of state, at most ``capacity`` samples.

    Parameters
    ----------
    window_s : float
        Length of the window in sim time [s], > 0; :meth:`classify` waits for half of it.
    capacity : int
        Ring-buffer size [samples], ≥ 16; at a higher sample rate than ``capacity / window_s`` the window
        is the last ``capacity`` samples instead.
    divergence_bound : float
        |β| beyond this [rad] classifies as divergent (the monitor node's ``divergence_bound``; ``inf``: only
        non-finite values do).

    Raises
    ------
    ValueError
        If ``window_s`` ≤ 0 or ``capacity`` < 16.
    """

    def __init__(self, window_s: float, capacity: int = 20_000, divergence_bound: float = math.inf) -> None:
        if not window_s > 0 or capacity < 16:
            raise ValueError("window_s must be positive and capacity at least 16")
        self.window_s = window_s
        self.divergence_bound = divergence_bound
        self._data = np.empty((capacity, 4))
        self._next = 0
        self._count = 0

    def add(self, t_s: float, alpha: float, beta: float, beta_rate: float) -> None:
        """One state sample: ``t_s`` sim time [s], ``alpha``, ``beta`` [rad], ``beta_rate`` β̇ [rad/s].
        A time going back (reset, replay loop) starts a new window."""
        if self._count and t_s < self._data[(self._next - 1) % len(self._data), 0]:
            self.clear()
        self._data[self._next] = (t_s, alpha, beta, beta_rate)
        self._next = (self._next + 1) % len(self._data)
        self._count = min(self._count + 1, len(self._data))

    def clear(self) -> None:
        """Forget every sample (the next one starts a new window)."""
        self._next = self._count = 0

    def samples(self) -> np.ndarray:
        """The window's samples, oldest first: columns t, α, β, β̇."""
        n, cap = self._count, len(self._data)
        rows = self._data[:n] if n < cap else np.roll(self._data, -self._next, axis=0)
        return rows[rows[:, 0] >= rows[-1, 0] - self.window_s] if n else rows

    def classify(self, min_samples: int = 64) -> ResponseSummary | None:
        """The window's regime, or None while it holds fewer than ``min_samples`` samples or under half a window."""
        rows = self.samples()
        if len(rows) < min_samples or rows[-1, 0] - rows[0, 0] < 0.5 * self.window_s:
            return None
        t, alpha = rows[:, 0], rows[:, 1]
        finite = bool(np.isfinite(rows).all())
        if finite:
            t_u, beta, beta_rate = _hermite_grid(t, rows[:, 2], rows[:, 3])
        else:
            t_u, beta, beta_rate = t, rows[:, 2], rows[:, 3]
        criteria = RegimeCriteria(divergence_bound=self.divergence_bound)
        result = classify_response(t_u, beta, beta_rate, criteria=criteria)
        env, amp, spectrum = result.envelope, result.amplitude, result.characteristic
        return ResponseSummary(
            regime=result.regime, label=result.label, reason=result.reason,
            dominant_frequency_hz=float(result.dominant_frequency),
            frequency_resolution_hz=math.nan if spectrum is None else float(spectrum.resolution),
            beta_amplitude_rad=math.nan if amp is None else float(amp.half_peak_to_peak),
            alpha_amplitude_rad=float(0.5 * (alpha.max() - alpha.min())) if finite else math.nan,
            growth_rate_per_s=math.nan if env is None else float(env.growth_rate),
            growth_rate_stderr_per_s=math.nan if env is None else float(env.growth_rate_stderr),
            window_start_s=float(t[0]), window_end_s=float(t[-1]), samples=len(rows),
            max_gap_s=float(np.diff(t).max()))
