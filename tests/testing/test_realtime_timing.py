"""RealTimeTiming: what a real-time test assumes of the machine, checked on state stamps and command delays whose
figures follow from their construction (no ROS)."""

from __future__ import annotations

import math

import numpy as np

from flutter_ros.testing.realtime import DELAY_P99_PERIODS, LATE_STATE_SHARE, RealTimeTiming

PHYSICS_HZ, PUBLISH_HZ = 1000.0, 500.0  # states every 2 ms


def test_states_on_their_period_and_prompt_commands_meet_the_assumption() -> None:
    t = np.arange(1000) * 0.002
    delays = np.full(50, 0.0008)  # the next 1 kHz tick
    timing = RealTimeTiming.of(t, delays, PHYSICS_HZ, PUBLISH_HZ)
    assert timing.state_period == 0.002 and timing.physics_period == 0.001
    assert timing.late_share == 0.0 and math.isclose(timing.longest_gap, 0.002)
    assert timing.delay_p50 == timing.delay_p99 == 0.0008
    assert timing.met and timing.describe().startswith("real-time assumption met")


def test_late_states_or_slow_commands_are_a_missed_assumption_with_the_numbers() -> None:
    t = np.arange(1000) * 0.002
    late = int(2 * LATE_STATE_SHARE * (t.size - 1))  # twice the assumed share of intervals 4 ms long
    t[-late:] += 0.002 * np.arange(1, late + 1)
    timing = RealTimeTiming.of(t, np.empty(0), PHYSICS_HZ, PUBLISH_HZ)
    assert math.isclose(timing.late_share, late / (t.size - 1)) and math.isclose(timing.longest_gap, 0.004)
    assert math.isnan(timing.delay_p99) and not timing.met
    assert "MISSED" in timing.describe() and "late states (> 3 ms apart)" in timing.describe()

    slow = np.full(50, (DELAY_P99_PERIODS + 0.5) * 0.001)
    timing = RealTimeTiming.of(np.arange(1000) * 0.002, slow, PHYSICS_HZ, PUBLISH_HZ)
    assert timing.late_share == 0.0 and not timing.met
    assert "assumed p99 <= 2 ms" in timing.describe()


def test_a_command_state_between_two_ticks_is_not_late() -> None:
    """A command restarts the decimation: that state comes one tick early, an interval shorter than the period."""
    t = np.sort(np.concatenate([np.arange(500) * 0.002, [0.101, 0.501]]))
    assert RealTimeTiming.of(t, np.full(2, 0.001), PHYSICS_HZ, PUBLISH_HZ).late_share == 0.0
