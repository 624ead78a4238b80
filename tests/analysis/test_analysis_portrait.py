"""Phase portraits, Poincaré sections and amplitudes against closed forms (sinusoids, the logistic map)."""

import numpy as np
import pytest

from flutter_ros.analysis.amplitude import lco_amplitude
from flutter_ros.analysis.portrait import phase_portrait
from flutter_ros.analysis.resample import TransientRule
from flutter_ros.analysis.sections import (
    level_crossing_section,
    period_multiple,
    poincare_section,
    stroboscopic_section,
)

A, F, PHASE = 0.7, 0.9, 0.4
W = 2.0 * np.pi * F
N_PER_PERIOD = 500
H = 1.0 / (F * N_PER_PERIOD)
T = np.arange(0.0, 20.0 / F, H)
X = A * np.sin(W * T + PHASE)
XDOT = A * W * np.cos(W * T + PHASE)
#: maxima of A sin(w t + phase): w t + phase = pi/2 + 2 pi k
T_MAX = (np.pi / 2 - PHASE + 2 * np.pi * np.arange(20)) / W


def test_maxima_at_the_amplitude_with_cubic_spline():
    sec = poincare_section(T, X, direction="decreasing", method="cubic")
    bound = 5.0 / 384.0 * H**4 * A * W**4  # spline interpolation bound, max|x''''| = A w^4
    assert bound < 1e-9
    assert sec.n_points == T_MAX.size
    np.testing.assert_allclose(sec.x, A, rtol=0, atol=bound)
    np.testing.assert_allclose(sec.t, T_MAX, rtol=0, atol=1e-7)
    assert sec.kind == "xdot=0" and np.all(sec.xdot == 0.0)


def test_maxima_with_recorded_derivative_use_hermite_bound():
    sec = poincare_section(T, X, XDOT, method="cubic")
    bound = H**4 / 384.0 * A * W**4  # cubic Hermite interpolation bound
    np.testing.assert_allclose(sec.x, A, rtol=0, atol=bound)


def test_minima_and_both_directions():
    low = poincare_section(T, X, direction="increasing")
    np.testing.assert_allclose(low.x, -A, rtol=0, atol=1e-9)
    both = poincare_section(T, X, direction="both")
    assert both.n_points == low.n_points + T_MAX.size
    assert np.all(np.diff(both.t) > 0)


def test_linear_crossings_within_chord_bound():
    sec = poincare_section(T, X, XDOT, method="linear")
    # both samples around a maximum lie within h of it, so x >= A cos(w h) >= A - A (w h)^2 / 2
    np.testing.assert_allclose(sec.x, A, rtol=0, atol=A * (W * H) ** 2 / 2)
    np.testing.assert_allclose(sec.t, T_MAX, rtol=0, atol=H)


def test_mean_level_crossings_of_a_sinusoid():
    """Upward crossings of 0: w t + phase = 2 pi k, where xdot = A w."""
    up = level_crossing_section(T, X, level=0.0)
    t_up = (2 * np.pi * np.arange(1, 21) - PHASE) / W
    np.testing.assert_allclose(up.t, t_up, rtol=0, atol=1e-9)
    np.testing.assert_allclose(up.xdot, A * W, rtol=1e-8)
    assert up.kind == "level" and up.level == 0.0 and np.all(up.x == 0.0)
    assert up.period_multiple(1e-6 * A * W) == 1
    down = level_crossing_section(T, X, XDOT, level=0.0, direction="decreasing", method="linear")
    np.testing.assert_allclose(down.xdot, -A * W, rtol=(W * H) ** 2)
    assert level_crossing_section(T, X).level == pytest.approx(np.mean(X))


def test_stroboscopic_section_at_the_period_and_half_period():
    period = 1.0 / F
    one = stroboscopic_section(T, X, period)
    np.testing.assert_allclose(one.x, A * np.sin(PHASE), rtol=0, atol=1e-9)
    np.testing.assert_allclose(one.xdot, A * W * np.cos(PHASE), rtol=0, atol=1e-6)
    assert period_multiple(one.x, tolerance=1e-6) == 1
    half = stroboscopic_section(T, X, period / 2)
    assert period_multiple(half.x, tolerance=1e-6) == 2  # x alternates between +-A sin(phase)
    assert one.kind == "stroboscopic" and one.period == period


def test_phase_portrait_estimated_derivative():
    pp = phase_portrait(T, X)
    assert pp.xdot_estimated
    # spline derivative error (Hall & Meyer 1976): (sqrt(3)/216 + 1/24) h^3 max|x''''| in the interior
    bound = (np.sqrt(3) / 216 + 1 / 24) * H**3 * A * W**4
    np.testing.assert_allclose(pp.xdot[5:-5], XDOT[5:-5], rtol=0, atol=bound)
    recorded = phase_portrait(T, X, XDOT)
    assert not recorded.xdot_estimated and np.array_equal(recorded.xdot, XDOT)


def logistic(r, n, x0=0.2, burn=2000):
    x = x0
    for _ in range(burn):
        x = r * x * (1 - x)
    out = np.empty(n)
    for i in range(n):
        x = r * x * (1 - x)
        out[i] = x
    return out


def test_logistic_map_period_two_and_four():
    r = 3.2  # 3 < r < 1 + sqrt(6): stable 2-cycle
    iterates = logistic(r, 400)
    assert period_multiple(iterates, tolerance=1e-6) == 2
    cycle = (r + 1 + np.array([-1, 1]) * np.sqrt((r - 3) * (r + 1))) / (2 * r)
    np.testing.assert_allclose(np.unique(np.round(iterates, 9)), cycle, atol=1e-9)
    assert period_multiple(logistic(3.5, 400), tolerance=1e-6) == 4  # 1 + sqrt(6) < r < 3.544
    assert period_multiple(logistic(4.0, 400), tolerance=1e-3) is None  # chaos: a continuum


def test_period_multiple_limits():
    assert period_multiple([1.0, 2.0, 1.0], tolerance=1e-3) is None  # the 2.0 cluster is seen once
    assert period_multiple(np.tile(np.arange(20.0), 3), tolerance=1e-3) is None  # above max_period
    assert period_multiple(np.tile(np.arange(20.0), 3), tolerance=1e-3, max_period=32) == 20
    assert period_multiple([], tolerance=1.0) is None


def test_lco_amplitude_of_a_harmonic_signal():
    """x = cos th + 0.2 cos 2th + 0.1 cos 3th: max 1.3 at th = 0, min -0.9 at th = pi, so 1/2 p-p = 1.1."""
    f = 1.25
    t = np.arange(0.0, 40.0, 0.01)  # 80 samples per period; the kept 32 s are 40 whole periods
    th = 2 * np.pi * f * t
    x = np.cos(th) + 0.2 * np.cos(2 * th) + 0.1 * np.cos(3 * th)
    amp = lco_amplitude(t, x, transient=TransientRule(fraction=0.2, n_periods=0.0, max_fraction=0.5))
    assert amp.t_start == pytest.approx(8.0)
    assert amp.half_peak_to_peak == pytest.approx(1.1, abs=1e-6)
    assert amp.maximum == pytest.approx(1.3, abs=1e-6) and amp.minimum == pytest.approx(-0.9, abs=1e-6)
    assert amp.rms == pytest.approx(np.sqrt((1 + 0.2**2 + 0.1**2) / 2), rel=1e-9)
    assert amp.mean == pytest.approx(0.0, abs=1e-12)


def test_rejects_bad_input():
    with pytest.raises(ValueError):
        poincare_section(T[::-1], X)
    with pytest.raises(ValueError):
        poincare_section(T, X, direction="up")
    with pytest.raises(ValueError):
        stroboscopic_section(T, X, 0.0)
