"""ros2_control through ``joint_state_topic_hardware_interface``: the sim against a client that behaves like
the plugin (tests/ros/topic_system.py): QoS that match, commands by joint name applied as the actuator
offset, the sim's JointState read into the state interfaces, bad JointState commands refused."""

from __future__ import annotations

import math
import time

import pytest
from geometry_msgs.msg import Vector3Stamped
from sensor_msgs.msg import JointState

from flutter_ros.interface import topics
from tests.ros.rosharness import BEST_EFFORT, RosHarness, harness_fixture, wait_until
from tests.ros.topic_system import HardwareJoint, TopicSystem

ros = harness_fixture()

#: The share/flutter_ros/urdf/flutter_fin.ros2_control.xacro set-up: the fin joint, position command.
FIN = [HardwareJoint(topics.ACTUATED_JOINT)]


def test_lockstep_joint_command_advances_one_period(ros: RosHarness) -> None:
    """Runs first (before the module's real-time sim), on topics of its own."""
    commands, states_topic = "/lockstep/joint_commands", "/lockstep/joint_states"
    node = ros.sim(**{"time.mode": "lockstep", "topics.joint_commands": commands,
                      "topics.joint_states": states_topic})
    try:
        states = ros.collect(JointState, states_topic, BEST_EFFORT)
        system = TopicSystem(ros.probe, FIN, commands, states_topic)
        wait_until(lambda: system.publisher.get_subscription_count() >= 1, 10.0, "the match")
        before = node.sim.sim_ns
        system.command["beta/position"] = 0.01
        assert system.write()
        period_ns = round(node.settings.time.lockstep_period * 1e9)
        wait_until(lambda: node.sim.sim_ns == before + period_ns, 5.0, "one lockstep period")
        assert node.sim.offset == 0.01
        wait_until(lambda: any(s.header.stamp.sec * 10**9 + s.header.stamp.nanosec == before + period_ns
                               for s in states), 5.0, "the state of that step")
    finally:
        ros.stop_sim(node)


@pytest.fixture(scope="module")
def sim(ros: RosHarness):
    log = ros.rosout()
    node = ros.sim()
    flight = ros.collect(Vector3Stamped, topics.FLIGHT_CONDITION.name, BEST_EFFORT)
    system = TopicSystem(ros.probe, FIN, topics.JOINT_COMMANDS.name, topics.JOINT_STATES.name)
    wait_until(lambda: system.publisher.get_subscription_count() >= 1, 10.0, "the sim's joint command subscription")
    yield node, system, flight, log
    ros.stop_sim(node)


def _refusals(node) -> int:
    return sum(node.diagnostics.stats.rejected.values())


def test_qos_of_the_plugin_match_the_sim(sim) -> None:
    node, system, _, _ = sim
    # the plugin's SensorDataQoS subscription matches the sim's state publisher, its QoS(1) publisher the
    # sim's reliable command subscription; an incompatible pair would never match and raise the QoS event
    wait_until(lambda: node._pubs[topics.JOINT_STATES].get_subscription_count() >= 1, 10.0, "the plugin's state match")
    assert system.publisher.get_subscription_count() == 1
    assert topics.JOINT_COMMANDS.name not in node.diagnostics.stats.incompatible_qos
    assert topics.JOINT_STATES.name not in node.diagnostics.stats.incompatible_qos


def test_read_fills_the_state_interfaces_from_the_sim(sim) -> None:
    node, system, _, _ = sim
    wait_until(lambda: topics.ACTUATED_JOINT in system.latest.name, 10.0, "a state from the sim")
    system.read()
    latest = system.latest
    i = list(latest.name).index(topics.ACTUATED_JOINT)
    for interface in ("position", "velocity", "effort"):
        assert system.state[f"beta/{interface}"] == getattr(latest, interface)[i]
    assert abs(system.state["beta/position"]) < node.settings.limits.divergence_bound


def test_position_command_is_the_actuator_offset(sim) -> None:
    node, system, flight, _ = sim
    for target in (0.02, -0.015):
        system.command["beta/position"] = target
        system.read()
        assert system.write()  # |β − target| is above the 1e-5 threshold: the plugin sends
        sent = system.sent[-1]
        assert list(sent.name) == ["beta"] and list(sent.position) == [target]
        assert not sent.velocity and not sent.effort and sent.header.frame_id == ""
        wait_until(lambda: node.sim.offset == target, 5.0, "the offset")  # noqa: B023
        wait_until(lambda: flight and flight[-1].vector.z == target, 5.0, "the offset on the flight condition")  # noqa: B023


def test_command_within_the_threshold_is_not_sent(sim) -> None:
    _, system, _, _ = sim
    system.read()
    system.command["beta/position"] = system.state["beta/position"]
    assert not system.write()


def _send(system: TopicSystem, msg: JointState) -> None:
    system.publisher.publish(msg)


@pytest.mark.parametrize(("message", "named"), [
    (JointState(name=["alpha"], position=[0.01]), "['alpha']"),
    (JointState(name=["elevator"], position=[0.01]), "['elevator']"),
    (JointState(name=["beta", "beta"], position=[0.01, 0.01]), "['beta', 'beta']"),
    (JointState(name=["beta"], position=[]), "0 positions"),
    (JointState(name=["beta"], position=[0.01, 0.02]), "2 positions"),
    (JointState(name=["beta"], position=[float("nan")]), "nan"),
    (JointState(name=["beta"], position=[0.3]), "0.3"),
    (JointState(name=["beta"], position=[0.01], velocity=[0.5]), "velocity [0.5]"),
])
def test_bad_joint_command_is_refused_and_named(sim, message: JointState, named: str) -> None:
    node, system, _, log = sim
    before = node.sim.offset
    refused = sum(node.diagnostics.stats.rejected.values())
    _send(system, message)
    wait_until(lambda: sum(node.diagnostics.stats.rejected.values()) > refused, 5.0, "the refusal")
    assert node.sim.offset == before
    deadline = time.monotonic() + 5.0  # warnings are throttled per kind: send again until this one shows
    while time.monotonic() < deadline:
        texts = [m.msg for m in list(log) if m.name == "flutter_sim" and m.msg.startswith(topics.JOINT_COMMANDS.name)]
        if texts and named in texts[-1]:
            break
        time.sleep(0.3)
        _send(system, message)
    assert named in texts[-1] and "refused" in texts[-1]
    assert node.sim.offset == before


def test_plugin_with_a_state_only_joint_is_refused(ros: RosHarness, sim) -> None:
    """A <ros2_control> tag that also lists alpha (state interfaces only) makes the plugin send two names and
    one position: the sim cannot tell whose position it is, and refuses (docs/node.md: list beta only)."""
    node, _, _, _ = sim
    both = TopicSystem(ros.probe, [HardwareJoint("beta"), HardwareJoint("alpha", command_interfaces=())],
                       topics.JOINT_COMMANDS.name, topics.JOINT_STATES.name)
    wait_until(lambda: both.publisher.get_subscription_count() >= 1, 10.0, "the match")
    before, refused = node.sim.offset, _refusals(node)
    both.command["beta/position"] = 0.01
    assert both.write()
    assert list(both.sent[-1].name) == ["beta", "alpha"] and list(both.sent[-1].position) == [0.01]
    wait_until(lambda: _refusals(node) > refused, 5.0, "the refusal")
    assert node.sim.offset == before


def test_unset_command_is_nan_and_refused(sim) -> None:
    """Before a controller writes, ros2_control's command interfaces hold NaN, and the plugin sends them."""
    node, system, _, _ = sim
    before, refused = node.sim.offset, _refusals(node)
    system.command["beta/position"] = math.nan
    assert system.write()
    wait_until(lambda: _refusals(node) > refused, 5.0, "the refusal")
    assert node.sim.offset == before
