"""Resampling onto a uniform grid against the closed-form interpolation error bounds, and the transient rule."""

import numpy as np
import pytest

from flutter_ros.analysis.resample import (
    TransientRule,
    discard_transient,
    interpolation_error_bound,
    resample_uniform,
)

A, F, PHASE = 1.3, 0.7, 0.3
W = 2.0 * np.pi * F


def exact(t):
    return A * np.sin(W * t + PHASE)


@pytest.fixture(params=[0.05, 0.3, 0.45], ids=lambda j: f"jitter{j}")
def jittered_times(request):
    """ROS-like receive times: a 0.05 s grid with uniform jitter of +-jitter * step."""
    rng = np.random.default_rng(7)
    step = 0.05
    return np.sort(step * np.arange(400) + rng.uniform(-request.param, request.param, 400) * step)


def test_linear_within_h2_over_8_bound(jittered_times):
    t = jittered_times
    res = resample_uniform(t, exact(t), method="linear", dt=0.01)
    bound = res.error_bound(A * W**2)  # max|x''| = A w^2
    assert bound == pytest.approx(np.diff(t).max() ** 2 / 8.0 * A * W**2)
    assert np.max(np.abs(res.x - exact(res.t))) <= bound


def test_cubic_within_hall_meyer_bound(jittered_times):
    t = jittered_times
    res = resample_uniform(t, exact(t), method="cubic", dt=0.01)
    bound = res.error_bound(A * W**4)  # max|x''''| = A w^4
    err = np.abs(res.x - exact(res.t))
    interior = (res.t >= t[3]) & (res.t <= t[-4])
    assert np.max(err[interior]) <= bound
    assert np.max(err) <= 2.0 * bound  # not-a-knot end intervals, as documented


def test_grid_is_uniform_and_inside_the_record():
    t = np.array([0.0, 0.11, 0.19, 0.32, 0.4, 0.52])
    res = resample_uniform(t, exact(t), dt=0.1)
    np.testing.assert_allclose(np.diff(res.t), 0.1, rtol=0, atol=1e-15)
    assert res.t[0] == 0.0 and res.t[-1] <= t[-1]
    assert res.t.size == 6
    assert res.n_source == 6 and res.max_gap == pytest.approx(0.13)


def test_unsorted_and_repeated_stamps():
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 10.0, 201)
    order = rng.permutation(t.size)
    t_shuffled = np.concatenate([t[order], t[:5]])  # five stamps received twice
    x_shuffled = np.concatenate([exact(t[order]), exact(t[:5])])
    a = resample_uniform(t, exact(t), dt=0.05)
    b = resample_uniform(t_shuffled, x_shuffled, dt=0.05)
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_allclose(a.x, b.x, rtol=0, atol=1e-14)
    assert b.n_source == t.size


def test_multichannel_columns_match_single_channel():
    t = np.sort(np.random.default_rng(1).uniform(0.0, 5.0, 300))
    x = np.column_stack([exact(t), np.cos(W * t)])
    both = resample_uniform(t, x, dt=0.02)
    first = resample_uniform(t, x[:, 0], dt=0.02)
    assert both.x.shape == (both.t.size, 2)
    np.testing.assert_allclose(both.x[:, 0], first.x, rtol=0, atol=1e-14)


def test_rejects_bad_input():
    with pytest.raises(ValueError):
        resample_uniform([0.0, 1.0, 2.0], [0.0, np.nan, 1.0])
    with pytest.raises(ValueError):
        resample_uniform([0.0, 1.0, 2.0], [0.0, 1.0])
    with pytest.raises(ValueError):
        resample_uniform([1.0, 1.0], [0.0, 1.0])
    with pytest.raises(ValueError):
        interpolation_error_bound(0.1, 1.0, "quadratic")


def test_transient_rule_duration():
    rule = TransientRule(fraction=0.2, n_periods=5.0, max_fraction=0.5)
    assert rule.duration(100.0) == pytest.approx(20.0)  # 20 % of the record
    assert rule.duration(100.0, slowest_period=2.0) == pytest.approx(20.0)  # 5 periods = 10 < 20
    assert rule.duration(100.0, slowest_period=6.0) == pytest.approx(30.0)  # 5 periods = 30
    assert rule.duration(100.0, slowest_period=40.0) == pytest.approx(50.0)  # capped at 50 %
    assert rule.duration(100.0, slowest_period=float("nan")) == pytest.approx(20.0)
    with pytest.raises(ValueError):
        TransientRule(fraction=0.6, max_fraction=0.5)


def test_discard_transient_slices_every_series():
    t = np.arange(0.0, 10.0, 0.1)
    x = np.sin(t)
    y = np.column_stack([t, t])
    t2, x2, y2 = discard_transient(t, x, y, rule=TransientRule(fraction=0.3, n_periods=0.0, max_fraction=0.5))
    assert t2[0] >= 0.3 * (t[-1] - t[0]) - 1e-12 and t2[0] - 0.1 < 0.3 * (t[-1] - t[0])
    assert x2.size == t2.size == y2.shape[0]
    np.testing.assert_array_equal(y2[:, 0], t2)
