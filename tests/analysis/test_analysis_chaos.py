"""0-1 test for chaos on the logistic map (K -> 1 chaotic, K -> 0 periodic) and the Lyapunov line fit."""

import numpy as np
import pytest

from flutter_ros.analysis.chaos import lyapunov_from_separation, zero_one_stride, zero_one_test


def logistic(r, n, x0=0.2, burn=1000):
    x = x0
    for _ in range(burn):
        x = r * x * (1 - x)
    out = np.empty(n)
    for i in range(n):
        x = r * x * (1 - x)
        out[i] = x
    return out


def test_logistic_map_chaotic_at_r4():
    res = zero_one_test(logistic(4.0, 5000))
    assert res.k > 0.9
    assert res.k_c.shape == res.c.shape == (100,)
    assert np.all((res.c > np.pi / 5) & (res.c < 4 * np.pi / 5))
    assert res.n_cut == 500 and res.n_samples == 5000


@pytest.mark.parametrize("r", [3.2, 3.5])  # period-2 and period-4 cycles
def test_logistic_map_periodic(r):
    assert abs(zero_one_test(logistic(r, 5000)).k) < 0.1


def test_deterministic_with_seed():
    x = logistic(3.9, 2000)
    a, b = zero_one_test(x, seed=5), zero_one_test(x, seed=5)
    assert a.k == b.k and np.array_equal(a.c, b.c)
    assert not np.array_equal(a.c, zero_one_test(x, seed=6).c)


def test_constant_series_is_regular():
    assert zero_one_test(np.full(500, 0.3)).k == 0.0


def test_rejects_short_series():
    with pytest.raises(ValueError):
        zero_one_test(np.arange(50.0))


def test_stride_for_an_oversampled_sinusoid():
    """P samples per period and one maximum per period: stride floor(P / 8), limited by min_samples."""
    p = 100
    x = np.sin(2 * np.pi * np.arange(100 * p) / p)
    assert zero_one_stride(x, samples_per_oscillation=8) == p // 8
    assert zero_one_stride(x, samples_per_oscillation=8, min_samples=5000) == 2
    assert zero_one_stride(np.arange(100.0)) == 1  # no maxima


def test_lyapunov_fit_of_an_exact_line():
    t = np.linspace(0.0, 10.0, 101)
    fit = lyapunov_from_separation(0.9 * t - 2.0, t)
    assert fit.exponent == pytest.approx(0.9, abs=1e-12)
    assert fit.intercept == pytest.approx(-2.0, abs=1e-12)
    assert fit.stderr == pytest.approx(0.0, abs=1e-12)
    saturating = np.minimum(0.9 * t - 2.0, 3.0)  # separation saturates at the attractor size
    assert lyapunov_from_separation(saturating, t, t_max=5.0).exponent == pytest.approx(0.9, abs=1e-12)


def test_lyapunov_of_the_logistic_map_is_ln2():
    """At r = 4 the Lyapunov exponent is ln 2; log growth = running sum of log|f'(x_n)| = log|4 - 8 x_n|."""
    x = logistic(4.0, 20000)
    growth = np.cumsum(np.log(np.abs(4.0 - 8.0 * x)))
    fit = lyapunov_from_separation(growth, np.arange(1, x.size + 1, dtype=float))
    assert fit.exponent == pytest.approx(np.log(2.0), abs=0.02)
