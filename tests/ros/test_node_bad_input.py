"""What a controller must not be able to do: every bad command is refused with a warning that names
the value (on /rosout), counted in /diagnostics, and the state is left as it was."""

from __future__ import annotations

import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64, Float64MultiArray

from tests.ros.rosharness import RELIABLE, RosHarness, harness_fixture, wait_until

ros = harness_fixture()


@pytest.fixture(scope="module")
def sim(ros: RosHarness):
    log = ros.rosout()
    diags = ros.collect(DiagnosticArray, "/diagnostics", RELIABLE)
    node = ros.sim()
    pubs = {
        "/fin/speed_cmd": ros.publisher(Float64, "/fin/speed_cmd"),
        "/fin/offset_cmd": ros.publisher(Float64, "/fin/offset_cmd"),
        "/fin_controller/commands": ros.publisher(Float64MultiArray, "/fin_controller/commands"),
        "/flutter_sim/disturbance": ros.publisher(Float64MultiArray, "/flutter_sim/disturbance"),
    }
    yield node, log, diags, pubs
    ros.stop_sim(node)


def _warnings(log, topic: str) -> list[str]:
    return [m.msg for m in list(log) if m.name == "flutter_sim" and m.msg.startswith(topic)]


@pytest.mark.parametrize(("topic", "message", "named"), [
    ("/fin/speed_cmd", Float64(data=float("nan")), "nan"),
    ("/fin/speed_cmd", Float64(data=float("inf")), "inf"),
    ("/fin/speed_cmd", Float64(data=-50.0), "-50.0"),
    ("/fin/speed_cmd", Float64(data=1e6), "1000000.0"),
    ("/fin/offset_cmd", Float64(data=0.3), "0.3"),
    ("/fin/offset_cmd", Float64(data=float("-inf")), "-inf"),
    ("/fin_controller/commands", Float64MultiArray(data=[0.01, 0.02]), "[0.01, 0.02]"),
    ("/fin_controller/commands", Float64MultiArray(data=[]), "[]"),
    ("/fin_controller/commands", Float64MultiArray(data=[0.5]), "0.5"),
    ("/flutter_sim/disturbance", Float64MultiArray(data=[float("nan"), 0.0]), "nan"),
    ("/flutter_sim/disturbance", Float64MultiArray(data=[0.0, float("-inf")]), "-inf"),
    ("/flutter_sim/disturbance", Float64MultiArray(data=[0.01]), "[0.01]"),
    ("/flutter_sim/disturbance", Float64MultiArray(data=[0.0, 50.0]), "50.0"),
])
def test_bad_command_is_refused_and_named(sim, topic, message, named) -> None:
    node, log, _, pubs = sim
    before = (node.sim.airspeed_mps, node.sim.offset)
    seen = len(_warnings(log, topic))
    refused = sum(node.diagnostics.stats.rejected.values())
    pubs[topic].publish(message)
    wait_until(lambda: sum(node.diagnostics.stats.rejected.values()) > refused, 5.0, "the refusal")
    assert (node.sim.airspeed_mps, node.sim.offset) == before
    assert not node.sim.diverged
    # warnings are throttled to one per second per kind (nan and inf are one kind): send again until it shows
    deadline = time.monotonic() + 5.0
    while len(_warnings(log, topic)) <= seen and time.monotonic() < deadline:
        time.sleep(0.3)
        pubs[topic].publish(message)
    assert (node.sim.airspeed_mps, node.sim.offset) == before
    text = _warnings(log, topic)[-1]
    assert named in text and "refused" in text and "state unchanged" in text


def test_warnings_are_throttled_but_every_refusal_counted(sim) -> None:
    node, log, diags, pubs = sim
    refused = node.diagnostics.stats.rejected.get("speed negative", 0)
    seen = len(_warnings(log, "/fin/speed_cmd"))
    for _ in range(50):
        pubs["/fin/speed_cmd"].publish(Float64(data=-1.0))
        time.sleep(0.005)
    wait_until(lambda: node.diagnostics.stats.rejected.get("speed negative", 0) >= refused + 50, 5.0, "50 refusals")
    assert len(_warnings(log, "/fin/speed_cmd")) - seen <= 1
    wait_until(lambda: any(kv.key == "rejected: speed negative" for s in diags[-1].status for kv in s.values),
               5.0, "the count in /diagnostics")


def test_command_on_the_wrong_qos_is_reported(ros: RosHarness, sim) -> None:
    """A best-effort speed publisher cannot reach the reliable subscription: named, never silently starved."""
    node, log, diags, _ = sim
    before = node.sim.airspeed_mps
    pub = ros.probe.create_publisher(Float64, "/fin/speed_cmd",
                                     QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
    wait_until(lambda: "/fin/speed_cmd" in node.diagnostics.stats.incompatible_qos, 10.0, "the QoS event")
    assert node.diagnostics.stats.incompatible_qos["/fin/speed_cmd"] == "RELIABILITY"
    for _ in range(5):
        pub.publish(Float64(data=200.0))
    wait_until(lambda: any("incompatible QoS (RELIABILITY)" in t for t in _warnings(log, "/fin/speed_cmd")), 5.0,
               "the warning")
    wait_until(lambda: any(s.name.endswith("commands") and s.level == b"\x01" for s in diags[-1].status), 5.0,
               "a WARN in /diagnostics")
    assert node.sim.airspeed_mps == before
    ros.destroy_publisher(pub)
