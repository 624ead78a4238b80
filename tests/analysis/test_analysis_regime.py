"""Regime classification and the response record against closed-form responses."""

import json

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from flutter_ros.analysis import RegimeCriteria, ResponseAnalysis, Trajectory, classify_response

DT = 0.01
T = np.arange(0.0, 40.0, DT)


def test_damped_linear_oscillator():
    """x = exp(-zeta w t) cos(w sqrt(1 - zeta^2) t): decay rate zeta w, damped frequency w sqrt(1 - zeta^2)."""
    zeta, w = 0.05, 2 * np.pi * 1.0
    wd = w * np.sqrt(1 - zeta**2)
    x = np.exp(-zeta * w * T) * np.cos(wd * T)
    xdot = -zeta * w * x - wd * np.exp(-zeta * w * T) * np.sin(wd * T)
    res = classify_response(T, x, xdot)
    assert res.regime == "damped"
    assert res.period_multiple is None
    assert res.envelope.growth_rate == pytest.approx(-zeta * w, rel=0.03)
    assert res.dominant_frequency == pytest.approx(wd / (2 * np.pi), abs=res.characteristic.resolution)


def test_sinusoid_with_harmonics_is_a_period_one_lco():
    """cos th + 0.2 cos 2th + 0.1 cos 3th: one maximum per period, 1/2 p-p = 1.1, harmonics 1, 2, 3."""
    f = 1.25
    th = 2 * np.pi * f * T
    x = np.cos(th) + 0.2 * np.cos(2 * th) + 0.1 * np.cos(3 * th)
    res = classify_response(T, x)
    assert res.regime == "limit_cycle" and res.period_multiple == 1
    peaks = res.characteristic
    np.testing.assert_allclose(peaks.frequency, [f, 2 * f, 3 * f], atol=peaks.resolution / 2)
    np.testing.assert_array_equal(peaks.harmonic_number, [1, 2, 3])
    assert res.dominant_frequency == pytest.approx(f, abs=peaks.resolution / 2)
    assert res.amplitude.half_peak_to_peak == pytest.approx(1.1, abs=1e-6)
    assert res.amplitude.rms == pytest.approx(np.sqrt((1 + 0.04 + 0.01) / 2), rel=1e-3)
    assert abs(res.k_01) < 0.2


def test_subharmonic_signal_is_period_two():
    """cos th + 0.5 cos(th / 2): maxima alternate 1.5 and 0.5; min at cos(th/2) = -1/8: 1/2 p-p = 81/64."""
    th = 2 * np.pi * 1.25 * T
    res = classify_response(T, np.cos(th) + 0.5 * np.cos(th / 2))
    assert res.regime == "limit_cycle" and res.period_multiple == 2
    np.testing.assert_allclose(np.unique(np.round(res.maxima.x, 6)), [0.5, 1.5], atol=1e-6)
    assert res.maxima_clusters == 2
    assert res.amplitude.half_peak_to_peak == pytest.approx(81 / 64, abs=1e-6)
    assert res.characteristic.fundamental == pytest.approx(1.25 / 2, abs=res.characteristic.resolution / 2)


def test_quasi_periodic_signal_has_no_period():
    t = np.arange(0.0, 400.0, 0.05)
    res = classify_response(t, np.cos(t) + 0.6 * np.cos(np.sqrt(2) * t))
    assert res.regime == "limit_cycle" and res.period_multiple is None
    assert res.k_01 < 0.5


@pytest.fixture(scope="module")
def lorenz():
    def rhs(_t, y, s=10.0, r=28.0, b=8.0 / 3.0):
        return [s * (y[1] - y[0]), y[0] * (r - y[2]) - y[1], y[0] * y[1] - b * y[2]]

    t = np.arange(0.0, 150.0, DT)
    sol = solve_ivp(rhs, (t[0], t[-1]), [1.0, 1.0, 1.0], t_eval=t, method="LSODA", rtol=1e-8, atol=1e-9)
    return t, sol.y, np.array(rhs(0.0, sol.y))


@pytest.mark.slow
@pytest.mark.parametrize("component", [0, 2])
def test_lorenz_is_chaotic(lorenz, component):
    t, y, dy = lorenz
    res = classify_response(t, y[component], dy[component])
    assert res.regime == "chaotic"
    assert res.k_01 > 0.8
    assert res.period_multiple is None


def test_growing_sinusoid_is_divergent():
    sigma = 0.05
    x = np.exp(sigma * T) * np.sin(2 * np.pi * 0.8 * T)
    res = classify_response(T, x)
    assert res.regime == "divergent"
    assert res.envelope.growth_rate == pytest.approx(sigma, rel=0.05)


def test_growth_that_saturates_is_a_limit_cycle():
    """Envelope tanh growth to a constant amplitude within the transient: not divergent."""
    x = np.tanh(0.5 * T) * np.sin(2 * np.pi * 2.0 * T)
    assert classify_response(T, x).regime == "limit_cycle"


def test_non_finite_and_bounded_divergence():
    x = np.sin(2 * np.pi * T)
    x[-10:] = np.inf
    assert classify_response(T, x).regime == "divergent"
    big = classify_response(T, 5.0 * np.sin(2 * np.pi * T), criteria=RegimeCriteria(divergence_bound=2.0))
    assert big.regime == "divergent" and "bound" in big.reason


def test_constant_signal_is_damped():
    assert classify_response(T, np.full(T.size, 0.1)).regime == "damped"


def test_requires_uniform_sampling():
    t = T + 0.3 * DT * np.sin(T)
    with pytest.raises(ValueError, match="resample"):
        classify_response(t, np.sin(t))


def test_summary_is_json():
    res = classify_response(T, np.sin(2 * np.pi * T))
    text = json.dumps(res.as_dict(), allow_nan=False)
    assert json.loads(text)["regime"] == "limit_cycle"


def test_response_analysis_record_and_figure():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    f = 1.25
    th = 2 * np.pi * f * T
    beta_deg = np.cos(th) + 0.2 * np.cos(2 * th)
    not_recorded = np.full(T.size, np.nan)  # no rate: ẋ from a cubic spline of x
    run = Trajectory(T, np.column_stack([np.radians(beta_deg), not_recorded]), ("beta",), units="nondim")
    rec = run.analysis("beta", angle_unit="deg")
    assert isinstance(rec, ResponseAnalysis) and rec.xdot is None
    assert rec.x_label == "β [deg]" and rec.time_label == "t ω0"
    assert np.shares_memory(rec.t, run.t)  # a view of the record, not a copy
    assert np.shares_memory(run.analysis("beta").x, run.states) and not rec.t.flags.writeable
    peaks = rec.characteristic_frequencies()
    np.testing.assert_allclose(peaks.frequency, [f, 2 * f], atol=peaks.resolution / 2)
    assert rec.regime().period_multiple == 1
    assert rec.poincare().x == pytest.approx(1.2, abs=1e-6)
    assert rec.amplitude().half_peak_to_peak == pytest.approx((1.2 + 0.8) / 2, abs=1e-6)  # min -0.8 at th = pi
    axes = rec.plot(regime=rec.regime())
    assert [ax.get_xlabel() for ax in axes] == ["t ω0", "β [deg]", "f [cycles per unit t ω0]"]
    assert axes[1].get_ylabel() == "dβ/d(t ω0) [deg]"
    assert "characteristic frequencies:\n1.25, 2.5" in axes[2].get_title()
    plt.close("all")
    # a bare signal, in its own units: the same analyses
    bare = ResponseAnalysis.from_signal(T, beta_deg, x_label="β [deg]", units="nondim")
    assert bare.time_label == "t ω0" and bare.xdot is None and bare.x_label == "β [deg]"
    assert bare.poincare().x == pytest.approx(1.2, abs=1e-6)
    assert bare.amplitude().half_peak_to_peak == pytest.approx(1.0, abs=1e-6)
    with pytest.raises(ValueError, match="at least 64"):
        Trajectory(T[:10], np.zeros((10, 2)), ("beta",)).analysis("beta")
