"""Sim-time mode (/clock, stamps on sim time, real-time factor) and lockstep determinism."""

from __future__ import annotations

import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from rosharness import RELIABLE, RosHarness, harness_fixture, wait_until
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray

ros = harness_fixture(65)


def ns(t) -> int:
    return t.sec * 1_000_000_000 + t.nanosec


def test_sim_time_publishes_clock_and_stamps_on_it(ros: RosHarness) -> None:
    clock = ros.collect(Clock, "/clock", QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT))
    joints = ros.collect(JointState, "/fin/joint_states", RELIABLE)
    diags = ros.collect(DiagnosticArray, "/diagnostics", RELIABLE)
    node = ros.sim(**{"time.mode": "sim_time", "time.real_time_factor": 2.0, "qos.state.reliability": "reliable"})
    wait_until(lambda: len(joints) > 50 and len(clock) > 200, 10.0, "clock and states")
    wall0, sim0 = time.monotonic(), ns(clock[-1].clock)
    time.sleep(1.0)
    wall1, sim1 = time.monotonic(), ns(clock[-1].clock)
    wait_until(lambda: len(diags) >= 2, 5.0, "diagnostics")
    ros.stop_sim(node)
    end_ns = node.sim.sim_ns

    # the clock QoS a use_sim_time subscriber requests (best effort, keep last) is what is offered
    ticks = np.array([ns(c.clock) for c in clock])
    assert np.all(np.diff(ticks) > 0)
    assert np.all(np.diff(ticks) % 1_000_000 == 0)  # whole 1 ms physics steps of sim time
    # every state stamp is a /clock time (sim time), starting from 0 rather than the wall clock
    stamps = np.array([ns(m.header.stamp) for m in joints])
    assert set(stamps[: len(stamps) // 2]) <= set(ticks)
    assert stamps[0] < 60e9
    # real-time factor 2: sim time runs faster than the wall but never faster than asked (the machine is
    # shared with other suites, so a loaded run may fall behind: that shows as lag, not as a faster clock)
    assert 1.0 < (sim1 - sim0) * 1e-9 / (wall1 - wall0) < 2.0 * 1.1
    # diagnostics stamped on sim time as well (not the wall clock's ~1.8e18 ns)
    assert 0 < ns(diags[-1].header.stamp) <= end_ns


def _lockstep_run(ros: RosHarness, commands: list[tuple[str, float]]) -> list[tuple]:
    joints = ros.collect(JointState, "/fin/joint_states", RELIABLE)
    node = ros.sim(**{"time.mode": "lockstep", "qos.state.reliability": "reliable", "flight.speed": 140.0})
    speed = ros.publisher(Float64, "/fin/speed_cmd")
    offset = ros.publisher(Float64, "/fin/offset_cmd")
    forward = ros.publisher(Float64MultiArray, "/fin_controller/commands")
    for i, (kind, value) in enumerate(commands):
        if kind == "speed":
            speed.publish(Float64(data=value))
        elif kind == "offset":
            offset.publish(Float64(data=value))
        else:
            forward.publish(Float64MultiArray(data=[value]))
        wait_until(lambda i=i: len(joints) > i, 5.0, f"the state after command {i}")  # the controller waits
    ros.stop_sim(node)
    for pub in (speed, offset, forward):
        ros.probe.destroy_publisher(pub)
    return [(ns(m.header.stamp), *m.position, *m.velocity, *m.effort) for m in joints]


def test_lockstep_is_deterministic(ros: RosHarness) -> None:
    """Each command advances one control period; the same command stream gives the same states, bit for bit."""
    rng = np.random.default_rng(3)
    commands = [("speed", float(u)) for u in rng.uniform(100.0, 300.0, 20)]
    commands += [("offset", float(x)) for x in rng.uniform(-0.01, 0.01, 20)]
    commands += [("forward", float(x)) for x in rng.uniform(-0.01, 0.01, 20)]
    rng.shuffle(commands)
    first = _lockstep_run(ros, commands)
    second = _lockstep_run(ros, commands)
    assert len(first) == len(commands)
    assert first == second
    stamps = [s[0] for s in first]
    assert stamps == [10_000_000 * (i + 1) for i in range(len(commands))]  # one 10 ms period each
    assert len({s[1:] for s in first}) == len(first)  # the states do move
