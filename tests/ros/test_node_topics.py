"""Topic types, QoS, units and stamps of the running sim (real-time mode, defaults of msg_config)."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from rclpy.qos import ReliabilityPolicy
from sensor_msgs.msg import JointState

from flutter_ros.model.config import FinConfig
from tests.ros.rosharness import BEST_EFFORT, RELIABLE, RosHarness, harness_fixture, wait_until

ros = harness_fixture()


def ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


@pytest.fixture(scope="module")
def running(ros: RosHarness):
    """The sim with default parameters, and 1.5 s of what it published."""
    joints = ros.collect(JointState, "/fin/joint_states", BEST_EFFORT)
    hinge = ros.collect(WrenchStamped, "/fin/hinge_moment", BEST_EFFORT)
    flight = ros.collect(Vector3Stamped, "/fin/flight_condition", BEST_EFFORT)
    diags = ros.collect(DiagnosticArray, "/diagnostics", RELIABLE)
    node = ros.sim()
    wait_until(lambda: len(joints) > 750 and len(diags) >= 2, 15.0, "1.5 s of states and two diagnostics")
    yield node, list(joints), list(hinge), list(flight), list(diags)
    ros.stop_sim(node)


def test_topic_types_and_qos(ros: RosHarness, running) -> None:
    names = dict(ros.probe.get_topic_names_and_types())
    assert names["/fin/joint_states"] == ["sensor_msgs/msg/JointState"]
    assert names["/fin/hinge_moment"] == ["geometry_msgs/msg/WrenchStamped"]
    assert names["/fin/flight_condition"] == ["geometry_msgs/msg/Vector3Stamped"]
    assert names["/fin/speed_cmd"] == ["std_msgs/msg/Float64"]
    assert names["/fin/offset_cmd"] == ["std_msgs/msg/Float64"]
    assert names["/fin_controller/commands"] == ["std_msgs/msg/Float64MultiArray"]
    assert names["/flutter_sim/disturbance"] == ["std_msgs/msg/Float64MultiArray"]
    assert names["/diagnostics"] == ["diagnostic_msgs/msg/DiagnosticArray"]
    assert "/clock" not in names  # real-time mode publishes no clock
    for topic in ("/fin/joint_states", "/fin/hinge_moment", "/fin/flight_condition"):
        (info,) = [i for i in ros.probe.get_publishers_info_by_topic(topic) if i.node_name == "flutter_sim"]
        assert info.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT, topic  # sensor data
    for topic in ("/fin/speed_cmd", "/fin/offset_cmd", "/fin_controller/commands", "/flutter_sim/disturbance"):
        (info,) = ros.probe.get_subscriptions_info_by_topic(topic)
        assert info.qos_profile.reliability == ReliabilityPolicy.RELIABLE, topic


def test_joint_state_content_and_units(running) -> None:
    _, joints, hinge, flight, _ = running
    j = joints[-1]
    assert list(j.name) == ["alpha", "beta"]
    assert len(j.position) == len(j.velocity) == len(j.effort) == 2
    # the velocity is in rad/s: it matches the finite difference of the positions at the 500 Hz stamps
    t = np.array([ns(m.header.stamp) for m in joints]) * 1e-9
    beta = np.array([m.position[1] for m in joints])
    beta_rate = np.array([m.velocity[1] for m in joints])
    fd = np.diff(beta) / np.diff(t)
    mid = 0.5 * (beta_rate[1:] + beta_rate[:-1])
    scale = np.max(np.abs(beta_rate))
    assert scale > 0
    assert np.median(np.abs(fd - mid)) < 0.1 * scale
    # the beta effort is the hinge moment of the WrenchStamped with the same stamp
    by_stamp = {ns(m.header.stamp): m.wrench.torque.y for m in hinge}
    common = [m for m in joints if ns(m.header.stamp) in by_stamp]
    assert len(common) > 100
    assert all(m.effort[1] == by_stamp[ns(m.header.stamp)] for m in common)
    assert any(m.effort[1] != 0.0 for m in common)
    # speed mapping U = V omega0 L (Table 1 scales: omega0 = 10 rad/s, L = 1 m; default U = 250 m/s, V = 25)
    ref = FinConfig().reference
    f = flight[-1].vector
    assert f.x == pytest.approx(250.0)
    assert f.y == pytest.approx(f.x / (ref.omega0 * ref.length))
    assert f.z == 0.0


def test_stamps_monotonic_and_on_the_node_clock(running) -> None:
    _, joints, _, _, _ = running
    t = np.array([ns(m.header.stamp) for m in joints])
    assert np.all(np.diff(t) > 0)
    # every 2nd 1 kHz tick (500 Hz: above twice the fin's 132 Hz mode): the median period is 2 ms, never
    # less; more when a loaded machine makes ticks late or the best-effort subscriber misses states
    assert 1.9e6 <= np.median(np.diff(t)) <= 10e6
    # real-time mode: the stamp is the node (system) clock time of that state
    assert abs(t[-1] * 1e-9 - time.time()) < 2.0


def test_diagnostics_report_rates_and_health(running) -> None:
    _, _, _, _, diags = running
    statuses = {s.name: s for s in diags[-1].status}
    timing = {kv.key: kv.value for kv in statuses["/flutter_sim: timing"].values}
    model = {kv.key: kv.value for kv in statuses["/flutter_sim: model"].values}
    # rates: the machine is shared (other test suites run beside this one), so what is asserted is what
    # holds under any load: the pacer never runs faster than requested, the publish rate is the step
    # rate over publish_every, and the reported median tick period agrees with the achieved step rate
    steps, publishes = float(timing["physics step rate [Hz]"]), float(timing["publish rate [Hz]"])
    assert 100.0 < steps <= 1010.0
    assert publishes == pytest.approx(steps / 2, rel=0.05)  # publish_rate 500 Hz: every 2nd tick
    assert math.isfinite(float(timing["sim-wall drift [ms]"]))
    assert abs(float(timing["sim-wall drift [ms]"])) < 1.0
    p50 = float(timing["tick period p50 [ms]"])
    assert 0.9 <= p50 <= 1.5 * 1e3 / steps  # median of the periods against their mean
    assert model["diverged"] == "false"
    assert statuses["/flutter_sim: model"].level == b"\x00"
    assert "freeplay switches per second" in model
