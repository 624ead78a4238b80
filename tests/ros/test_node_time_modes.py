"""Sim-time mode (/clock, stamps on sim time, real-time factor) and lockstep determinism."""

from __future__ import annotations

import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray

from flutter_ros.bag import iter_messages
from tests.ros.rosharness import RELIABLE, RosHarness, harness_fixture, wait_until

ros = harness_fixture()


def ns(t) -> int:
    return t.sec * 1_000_000_000 + t.nanosec


def test_sim_time_publishes_clock_and_stamps_on_it(ros: RosHarness, tmp_path) -> None:
    clock = ros.collect(Clock, "/clock", QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT))
    joints = ros.collect(JointState, "/fin/joint_states", RELIABLE)
    diags = ros.collect(DiagnosticArray, "/diagnostics", RELIABLE)
    node = ros.sim(**{"time.mode": "sim_time", "time.real_time_factor": 2.0, "qos.state.reliability": "reliable",
                      "record.enabled": True, "record.folder": str(tmp_path), "record.run_name": "run"})
    wait_until(lambda: len(joints) > 50 and len(clock) > 200, 10.0, "clock and states")
    schedule = node.runner.schedule
    wall0, sim0, overruns0 = time.monotonic(), node.sim.sim_ns, schedule.overruns
    time.sleep(1.0)
    wall1, sim1, overruns1 = time.monotonic(), node.sim.sim_ns, schedule.overruns
    wait_until(lambda: len(diags) >= 2, 5.0, "diagnostics")
    ros.stop_sim(node)
    end_ns = node.sim.sim_ns

    # the clock QoS a use_sim_time subscriber requests (best effort, keep last) is what is offered
    ticks = np.array([ns(c.clock) for c in clock])
    assert np.all(np.diff(ticks) > 0)
    assert np.all(np.diff(ticks) % 1_000_000 == 0)  # whole 1 ms physics steps of sim time
    # every state stamp is a /clock time (sim time), starting from 0 rather than the wall clock. Best
    # effort loses some /clock messages on a loaded machine, so the whole stream is taken from the bag,
    # which has every message the node published (the received ones are among them)
    assert node.recorder.dropped == 0
    recorded = {"/clock": [], "/fin/joint_states": []}
    for m in iter_messages(tmp_path / "run", topics=list(recorded)):
        recorded[m.topic].append(ns(m.msg.clock) if m.topic == "/clock" else ns(m.msg.header.stamp))
    all_ticks, all_stamps = set(recorded["/clock"]), recorded["/fin/joint_states"]
    assert set(ticks) <= all_ticks and {ns(m.header.stamp) for m in joints} <= set(all_stamps)
    assert set(all_stamps) <= all_ticks
    assert min(all_stamps) < 60e9
    # real-time factor 2: the sim clock runs at twice the wall's, or slower and says so. A loaded machine
    # (other suites beside this one) may not keep it up: the node then counts overruns (a lag of more than
    # 50 steps restarts its schedule), and it never runs faster than asked
    factor = (sim1 - sim0) * 1e-9 / (wall1 - wall0)
    assert factor < 2.1, factor
    if overruns1 == overruns0:
        assert factor > 1.9, factor  # no overrun: a lag under 50 steps (25 ms of wall time) throughout
    # diagnostics stamped on sim time as well (not the wall clock's ~1.8e18 ns)
    assert 0 < ns(diags[-1].header.stamp) <= end_ns


def _lockstep_run(ros: RosHarness, commands: list[tuple[str, float]]) -> list[tuple]:
    joints = ros.collect(JointState, "/fin/joint_states", RELIABLE)
    node = ros.sim(**{"time.mode": "lockstep", "qos.state.reliability": "reliable", "flight.speed": 140.0})
    speed = ros.publisher(Float64, "/fin/speed_cmd")
    offset = ros.publisher(Float64, "/fin/offset_cmd")
    forward = ros.publisher(Float64MultiArray, "/fin_controller/commands")
    wait_until(lambda: len(joints) == 1, 5.0, "the t = 0 state")
    for i, (kind, value) in enumerate(commands):
        n = len(joints)
        if kind == "speed":  # a condition of the next step: applied, nothing published
            speed.publish(Float64(data=value))
            wait_until(lambda v=value: abs(node.sim.airspeed_mps - v) < 1e-9, 5.0, f"speed command {i} applied")
            continue
        if kind == "offset":
            offset.publish(Float64(data=value))
        else:
            forward.publish(Float64MultiArray(data=[value]))
        wait_until(lambda n=n: len(joints) > n, 5.0, f"the state after command {i}")  # the controller waits
    ros.stop_sim(node)
    for pub in (speed, offset, forward):
        ros.destroy_publisher(pub)
    return [(ns(m.header.stamp), *m.position, *m.velocity, *m.effort) for m in joints]


def test_lockstep_is_deterministic(ros: RosHarness) -> None:
    """Each offset command advances one control period (a speed command none); the same command stream
    gives the same states, bit for bit."""
    rng = np.random.default_rng(3)
    commands = [("speed", float(u)) for u in rng.uniform(100.0, 300.0, 20)]
    commands += [("offset", float(x)) for x in rng.uniform(-0.01, 0.01, 20)]
    commands += [("forward", float(x)) for x in rng.uniform(-0.01, 0.01, 20)]
    rng.shuffle(commands)
    first = _lockstep_run(ros, commands)
    second = _lockstep_run(ros, commands)
    steps = sum(kind != "speed" for kind, _ in commands)
    assert len(first) == steps + 1  # the t = 0 state and one per step
    assert first == second
    stamps = [s[0] for s in first]
    assert stamps == [10_000_000 * i for i in range(steps + 1)]  # one 10 ms period each
    assert len({s[1:] for s in first}) == len(first)  # the states do move
