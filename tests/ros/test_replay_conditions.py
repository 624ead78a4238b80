"""A real recording with a live speed change: the fin run reader gives the speed as a step function of
time at the change, and the replay node applies the recorded conditions to a live sim at their times."""

from __future__ import annotations

import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from flutter_ros.runs.reader import read_fin_run
from tests.bag.bag_helpers import python, subprocess_env
from tests.ros.rosharness import RosHarness, harness_fixture

pytestmark = [pytest.mark.ros, pytest.mark.slow]

ros = harness_fixture()

START_SPEED, COMMANDED_SPEED = 250.0, 200.0  # m/s


@pytest.fixture
def speed_change_bag(ros: RosHarness, tmp_path: Path) -> Path:
    """A run of the sim at 250 m/s with a speed command of 200 m/s once it has published 200 states."""
    return ros.record_speed_change(tmp_path, "speed_change", START_SPEED, COMMANDED_SPEED, 200)


def test_reader_gives_the_recorded_speed_change_as_a_step_function(speed_change_bag: Path) -> None:
    run = read_fin_run(speed_change_bag)
    parameter = run.conditions["flight.speed"]  # the live parameter, from the start record and the events
    assert parameter.initial == START_SPEED
    assert [value for _t, value in parameter.changes] == [COMMANDED_SPEED]
    t_change = parameter.changes[0][0]
    assert run.t[0] < t_change < run.t[-1]
    # the flight condition on the state stamps says the same, from the first state after the change on
    airspeed = run.conditions["airspeed_mps"]
    assert airspeed.initial == START_SPEED and [v for _t, v in airspeed.changes] == [COMMANDED_SPEED]
    assert airspeed.changes[0][0] >= t_change
    np.testing.assert_array_equal(run.airspeed_mps, np.where(run.t >= airspeed.changes[0][0], COMMANDED_SPEED,
                                                             START_SPEED))
    assert run.conditions.at(t_change)["flight.speed"] == COMMANDED_SPEED
    assert run.conditions.at(run.t[0])["flight.speed"] == START_SPEED
    # the command itself, on its receive time
    assert run.signal("speed_cmd")[1].tolist() == [COMMANDED_SPEED]


def test_replay_applies_the_recorded_conditions_to_a_live_sim(ros: RosHarness, speed_change_bag: Path) -> None:
    run = read_fin_run(speed_change_bag)
    t_change = run.conditions["flight.speed"].changes[0][0]
    recorded_gap = t_change - float(run.t[0])
    live = ros.sim(**{"flight.speed": 300.0})
    seen: list[tuple[float, float]] = []  # (wall time, live speed) whenever the speed differs from the last
    process = subprocess.Popen(
        [python(), "-m", "flutter_ros.ros.replay_node", str(speed_change_bag), "--topics", "/not/replayed",
         "--apply-conditions", "/flutter_sim", "--delay", "0.5"],
        env=subprocess_env(ros.domain_id), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )
    try:
        deadline = time.monotonic() + 30.0
        while process.poll() is None and time.monotonic() < deadline:
            speed = live.sim.airspeed_mps
            if not seen or seen[-1][1] != speed:
                seen.append((time.monotonic(), speed))
            time.sleep(0.002)
        code = process.wait(timeout=10)
    finally:
        if process.poll() is None:
            process.kill()
        ros.stop_sim(live)
    output = process.stdout.read() if process.stdout else ""
    assert code == 0, output
    assert [speed for _t, speed in seen] == [300.0, START_SPEED, COMMANDED_SPEED], output
    assert "applied 2 condition change(s)" in output
    # the change comes the recorded time after the start value (paced at rate 1; generous bounds under load)
    gap = seen[2][0] - seen[1][0]
    assert 0.5 * recorded_gap < gap < recorded_gap + 2.0
