"""The kit in the default real-time mode: the switching law refuses a loop slower than it survives, and the
freeplay preload, as a separate process over DDS with the actuator preset, cuts the limit cycle in a
statistical requirement that holds on a loaded machine (most of N runs, with a margin)."""

import math
import time

import numpy as np
import pytest
from std_msgs.msg import Float64

from flutter_ros.controllers import lco_suppressor
from flutter_ros.testing.realtime import python_module, repeat_real_time, run_real_time, timing_report
from tests.ros.rosharness import RELIABLE, RosHarness, harness_fixture, wait_until

DELTA = math.radians(0.1)
ros = harness_fixture()


def test_switching_suppressor_refuses_the_real_time_loop_with_the_numbers(ros: RosHarness) -> None:
    """Default real time: states every 2 ms, so the loop delay is at least 2 ms + the state's age, above the
    2 ms the law survives: it refuses instead of switching, and publishes nothing."""
    commands = ros.collect(Float64, "/fin/offset_cmd", RELIABLE)
    sim = ros.sim()
    node = lco_suppressor.make_node(context=ros.context)
    ros.executor.add_node(node)
    try:
        wait_until(lambda: node.refused is not None, 30.0, "the loop check")
        assert "loop delay" in node.refused and "exceeds the 2 ms" in node.refused
        time.sleep(0.2)
        assert commands == []
    finally:
        with ros._held():
            ros.executor.remove_node(node)
            node.destroy_node()
        ros.stop_sim(sim)


@pytest.mark.slow
def test_freeplay_preload_cuts_the_lco_in_real_time_over_dds(tmp_path) -> None:
    """V = 25 (the default flight speed, inside the LCO1 band), actuator preset on, default rates: the
    amplitude from 9.5 s on (the law watches 1 s and makes up to 4 approaches of 2 s first) is at most 1/5 of
    open loop in at least 2 of 3 runs."""
    options = {"speed": 250.0, "duration": 12.0, "sim_parameters": {"actuator.preset": "electromechanical"}}
    open_run = run_real_time(None, bag_folder=tmp_path, run_name="open", **options)
    open_loop = open_run.amplitude(9.5)
    assert open_loop > DELTA, timing_report([open_run])  # the limit cycle is there to cut
    runs = repeat_real_time(3, python_module("flutter_ros.controllers.freeplay_preload"),
                            bag_folder=tmp_path / "closed", **options)
    ratios = np.array([r.amplitude(9.5) / open_loop for r in runs])
    assert np.sum(ratios <= 0.2) >= 2, f"{ratios}; {timing_report(runs)}"
    for r in runs:  # the loop was measured: command-to-effect delays of the run, from its bag
        summary = r.response.delay_summary()
        assert summary["count"] > 100 and 0 < summary["p50"] < 0.05, timing_report([r])


def test_diagnostics_carry_the_command_to_effect_delay(ros: RosHarness) -> None:
    """Offset commands at ~50 Hz into the real-time sim: /diagnostics reports the delay from each command's
    arrival to the first state that reflects it."""
    from diagnostic_msgs.msg import DiagnosticArray

    diags = ros.collect(DiagnosticArray, "/diagnostics", RELIABLE)
    sim = ros.sim()
    offset = ros.publisher(Float64, "/fin/offset_cmd")
    try:
        deadline = time.monotonic() + 3.5
        k = 0
        while time.monotonic() < deadline:
            offset.publish(Float64(data=1e-4 * (k % 2)))
            k += 1
            time.sleep(0.02)
        wait_until(lambda: any("command-to-effect p50 [ms]" in {v.key for s in d.status for v in s.values}
                               for d in diags), 10.0, "a diagnostics window with commands")
    finally:
        ros.destroy_publisher(offset)
        ros.stop_sim(sim)
    values = next({v.key: v.value for s in d.status for v in s.values} for d in diags
                  if any(v.key == "command-to-effect p50 [ms]" for s in d.status for v in s.values))
    # a command is applied and shown at the sim's next tick (the decimation restarts there): within two tick
    # periods of its arrival, however late the loaded machine makes the ticks of that window
    assert 0.0 <= float(values["command-to-effect max [ms]"]) <= 2 * float(values["tick period max [ms]"]) + 0.1
    assert int(values["commands in window"]) > 10
