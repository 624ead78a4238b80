"""The rates a live run needs, from the configured model's modes and reference scales."""

import dataclasses

import pytest

from flutter_ros.fin.sampling import PHYSICS_FACTOR, alias_frequency, check_rates, model_modes
from flutter_ros.model.config import FinConfig


def test_table1_highest_mode_is_the_papers_fin_mode_in_hz():
    """Paper Fig. 5: the fin's own mode at 13.25 cycles per unit omega0 t; at omega0 = 10 rad/s, 132.5 Hz."""
    modes = model_modes(FinConfig(), speed=2.0)
    assert modes.highest == pytest.approx(13.25, rel=0.01)
    assert modes.highest_hz == pytest.approx(13.25 * 10.0, rel=0.01)


def test_modes_in_hz_scale_with_omega0_only():
    cfg = FinConfig()
    fast = dataclasses.replace(cfg, reference=dataclasses.replace(cfg.reference, omega0=20.0, length=0.5))
    a, b = model_modes(cfg, 5.0), model_modes(fast, 5.0)
    assert b.frequencies == pytest.approx(a.frequencies, rel=1e-12)  # same V, same non-dimensional model
    assert b.highest_hz == pytest.approx(2 * a.highest_hz, rel=1e-12)


def test_check_names_the_alias_of_a_slow_publish_rate():
    modes = model_modes(FinConfig(), 2.0)
    f = modes.highest_hz
    bad = check_rates(modes, physics_rate=1000.0, publish_rate=200.0)
    assert len(bad.problems) == 1 and "publish_rate" in bad.problems[0]
    assert f"{200.0 - f:.4g} Hz" in bad.problems[0]  # 132 Hz sampled at 200 Hz shows at 200 - 132 Hz
    slow = check_rates(modes, physics_rate=PHYSICS_FACTOR * f * 0.9, publish_rate=PHYSICS_FACTOR * f * 0.9)
    assert len(slow.problems) == 1 and "physics_rate" in slow.problems[0]
    assert check_rates(modes, 1000.0, 500.0).ok  # the node's defaults


def test_alias_frequency_folds_into_the_first_nyquist_zone():
    assert alias_frequency(132.3, 200.0) == pytest.approx(67.7)
    assert alias_frequency(30.0, 200.0) == pytest.approx(30.0)
    assert alias_frequency(230.0, 200.0) == pytest.approx(30.0)
    assert alias_frequency(370.0, 200.0) == pytest.approx(30.0)
