"""The live response monitor's core on records whose answer is known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flutter_ros.analysis.window import ResponseSummary, ResponseWindow

RATE_HZ = 200.0  # the sim's default state rate


def _fill(window: ResponseWindow, t: np.ndarray, beta: np.ndarray, beta_rate: np.ndarray) -> None:
    for ti, b, bd in zip(t, beta, beta_rate):
        window.add(float(ti), 0.1 * float(b), float(b), float(bd))


def test_sinusoid_is_a_limit_cycle_at_its_frequency_and_amplitude() -> None:
    f, a = 4.2, 0.01  # [Hz], [rad]
    t = np.arange(0, 30, 1 / RATE_HZ)
    window = ResponseWindow(10.0)
    _fill(window, t, a * np.sin(2 * math.pi * f * t), 2 * math.pi * f * a * np.cos(2 * math.pi * f * t))
    s = window.classify()
    assert s.regime == "limit_cycle" and s.label == "limit cycle (period-1)"
    assert abs(s.dominant_frequency_hz - f) <= s.frequency_resolution_hz
    assert s.beta_amplitude_rad == pytest.approx(a, rel=1e-3)
    assert s.alpha_amplitude_rad == pytest.approx(0.1 * a, rel=1e-3)
    assert abs(s.growth_rate_per_s) < 3 * s.growth_rate_stderr_per_s + 1e-3
    assert s.window_end_s - s.window_start_s == pytest.approx(10.0, abs=1 / RATE_HZ)  # only the last window


def test_decaying_oscillation_is_damped_with_its_decay_rate() -> None:
    f, sigma = 3.0, -0.5  # [Hz], envelope exp(sigma t) [1/s]
    t = np.arange(0, 10, 1 / RATE_HZ)
    w = 2 * math.pi * f
    beta = 0.01 * np.exp(sigma * t) * np.sin(w * t)
    beta_rate = 0.01 * np.exp(sigma * t) * (sigma * np.sin(w * t) + w * np.cos(w * t))
    window = ResponseWindow(10.0)
    _fill(window, t, beta, beta_rate)
    s = window.classify()
    assert s.regime == "damped"
    assert s.growth_rate_per_s == pytest.approx(sigma, rel=0.05)


def test_growing_oscillation_past_the_bound_is_divergent() -> None:
    t = np.arange(0, 10, 1 / RATE_HZ)
    beta = 1e-3 * np.exp(0.5 * t) * np.sin(2 * math.pi * 3 * t)
    window = ResponseWindow(10.0, divergence_bound=0.05)
    _fill(window, t, beta, np.gradient(beta, t))
    assert window.classify().regime == "divergent"


def test_short_window_gives_nothing_and_time_going_back_starts_again() -> None:
    window = ResponseWindow(10.0)
    _fill(window, np.arange(0, 2, 1 / RATE_HZ), np.zeros(400), np.zeros(400))
    assert window.classify() is None
    window.add(0.5, 0.0, 0.0, 0.0)  # a reset or a replay loop
    assert len(window.samples()) == 1


def test_summary_round_trips_through_json_with_nan_as_null() -> None:
    s = ResponseSummary("damped", "damped", "r", 1.0, 0.1, math.nan, 0.0, -1.0, 0.1, 0.0, 10.0, 2000, 0.005)
    assert '"beta_amplitude_rad": null' in s.to_json()
    back = ResponseSummary.from_json(s.to_json())
    assert math.isnan(back.beta_amplitude_rad) and back.samples == 2000 and back.regime == "damped"


def test_the_kit_gives_the_monitors_summary_of_a_run() -> None:
    from flutter_ros.testing.response import ClosedLoopResponse

    f, a = 4.2, 0.01
    t = np.arange(0, 20, 1 / RATE_HZ)
    beta = a * np.sin(2 * math.pi * f * t)
    zeros = np.zeros_like(t)
    run = ClosedLoopResponse(t, 0.1 * beta, beta, zeros, 2 * math.pi * f * a * np.cos(2 * math.pi * f * t), zeros,
                             zeros, zeros)
    s = run.monitor_summary(window_s=5.0)
    assert s.regime == "limit_cycle" and abs(s.dominant_frequency_hz - f) <= s.frequency_resolution_hz
    assert s.window_start_s == pytest.approx(15.0, abs=1 / RATE_HZ)


def test_lost_samples_show_as_the_longest_gap() -> None:
    f, a = 4.2, 0.01
    t = np.arange(0, 12, 1 / RATE_HZ)
    keep = np.ones(t.size, bool)
    keep[1000:1010] = False  # 10 lost messages: an 11-period gap
    window = ResponseWindow(10.0)
    w, tk = 2 * math.pi * f, t[keep]
    _fill(window, tk, a * np.sin(w * tk), w * a * np.cos(w * tk))
    s = window.classify()
    assert s.max_gap_s == pytest.approx(11 / RATE_HZ)
    assert s.regime == "limit_cycle"  # a smooth cycle: the Hermite fill is exact to O(h^4)
