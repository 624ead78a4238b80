"""The sim's Foxglove server (foxglove.enabled) driven by the protocol's own client (@foxglove/ws-protocol 0.8 over
the subprotocol foxglove.sdk.v1, tests/ros/foxglove_js/client.js): the ROS schemas the bag writer writes, states
that decode as CDR, a speed command from the client through the node's command gate, the node's parameter
refusals, sim time, and bad client input refused and logged while the sim runs and records on."""

from __future__ import annotations

import math
import time

import pytest
from geometry_msgs.msg import Vector3Stamped
from rclpy.parameter import Parameter

from flutter_ros.bag.schema import message_definition
from flutter_ros.ros.markers import robot_description
from flutter_ros.ros.sim_node import FinSimNode
from tests.ros.foxglove_helpers import FoxgloveClient, client_fixture
from tests.ros.rosharness import BEST_EFFORT, RosHarness, harness_fixture, wait_until

ros = harness_fixture()
fox = client_fixture()

SERVED = {"/fin/joint_states": "sensor_msgs/msg/JointState", "/fin/hinge_moment": "geometry_msgs/msg/WrenchStamped",
          "/fin/flight_condition": "geometry_msgs/msg/Vector3Stamped",
          "/fin/actuator/joint_states": "sensor_msgs/msg/JointState",
          "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray", "/fin/markers": "visualization_msgs/msg/MarkerArray",
          "/robot_description": "std_msgs/msg/String", "/fin/response": "std_msgs/msg/String",
          "/fin/speed_cmd": "std_msgs/msg/Float64", "/fin/offset_cmd": "std_msgs/msg/Float64"}


def _url(node: FinSimNode) -> str:
    assert node.foxglove is not None, "the server did not start"
    return f"ws://127.0.0.1:{node.foxglove.server.port}"


@pytest.fixture(scope="module")
def sim(ros: RosHarness):
    flight = ros.collect(Vector3Stamped, "/fin/flight_condition", BEST_EFFORT)
    node = ros.sim(**{"foxglove.enabled": True, "foxglove.port": 0})
    wait_until(lambda: len(flight) > 5, 10.0, "the flight condition")
    yield node
    ros.stop_sim(node)


def test_server_speaks_the_sdk_subprotocol_with_the_bags_schemas(sim, fox: FoxgloveClient) -> None:
    info = fox(_url(sim), "info")
    assert info["subprotocol"] == "foxglove.sdk.v1"
    assert {"time", "clientPublish", "parameters", "parametersSubscribe"} <= set(info["capabilities"])
    assert info["supportedEncodings"] == ["cdr"]
    channels = {c["topic"]: c for c in info["channels"]}
    for topic, type_name in SERVED.items():
        channel = channels[topic]
        assert (channel["encoding"], channel["schemaName"], channel["schemaEncoding"]) == ("cdr", type_name, "ros2msg")
        assert channel["parsed"], f"@foxglove/rosmsg could not parse the schema of {topic}"
        # the text the bag writer records: a layout's message paths read a live sim as they read a bag
        assert channel["schema"] == message_definition(type_name).text


def test_states_reach_the_client_as_decodable_cdr(sim, fox: FoxgloveClient) -> None:
    got = fox(_url(sim), "states", count=20)["topics"]
    state = got["/fin/joint_states"]["last"]
    assert got["/fin/joint_states"]["count"] >= 20
    assert state["name"] == ["alpha", "beta"] and len(state["position"]) == 2
    assert all(math.isfinite(v) for v in state["position"] + state["velocity"] + state["effort"])
    flight = got["/fin/flight_condition"]["last"]["vector"]
    # U = 250 m/s at start-up and V = U/(omega0 L) with omega0 = 10 rad/s, L = 1 m
    assert flight["x"] == 250.0 and flight["y"] == pytest.approx(25.0)
    # the hinge moment is the root spring's: zero inside the band, K_beta (|beta| - delta) outside it
    assert math.isfinite(got["/fin/hinge_moment"]["last"]["wrench"]["torque"]["y"])
    statuses = [s["name"] for s in got["/diagnostics"]["last"]["status"]]
    assert "/flutter_sim: timing" in statuses
    body, fin = got["/fin/markers"]["last"]["markers"]
    for marker in (body, fin):  # in world (z up): a half turn about x, then a rotation about the sim's y
        q = marker["pose"]["orientation"]
        assert q["y"] == 0.0 and q["w"] == 0.0 and q["x"] ** 2 + q["z"] ** 2 == pytest.approx(1.0)
    # the cylinder's axis along the body: a quarter turn plus alpha (|alpha| < 0.35 rad, the divergence bound)
    turn = 2.0 * math.atan2(body["pose"]["orientation"]["z"], body["pose"]["orientation"]["x"])
    assert abs(turn - math.pi / 2) < 0.35
    expected = robot_description({"joint_commands_topic": "/fin/joint_commands",
                                  "joint_states_topic": "/fin/joint_states", "max_offset": "0.1"})
    assert got["/robot_description"]["last"]["data"] == expected  # sent to a subscriber that came later


def test_time_broadcast_is_the_node_clock(sim, fox: FoxgloveClient) -> None:
    before = time.time_ns()
    times = [int(t) for t in fox(_url(sim), "states", count=5)["times"]]
    after = time.time_ns()
    assert times == sorted(times) and all(before - 2e9 < t < after for t in times)  # real time: the ROS clock


def test_speed_from_the_publish_panel_changes_the_flight_condition(sim, fox: FoxgloveClient) -> None:
    received = sim.diagnostics.stats.received.get("/fin/speed_cmd", 0)
    result = fox(_url(sim), "publish", topic="/fin/speed_cmd", value=150.0, watch="/fin/flight_condition")
    assert result["last"]["vector"]["x"] == 150.0 and result["last"]["vector"]["y"] == pytest.approx(15.0)
    assert sim.get_parameter("flight.speed").value == 150.0  # the command set the live parameter, as ROS's does
    assert sim.diagnostics.stats.received["/fin/speed_cmd"] == received + 1
    refused = dict(sim.diagnostics.stats.rejected)
    fox(_url(sim), "publish", topic="/fin/speed_cmd", value=250.0, watch="/fin/flight_condition")
    # above limits.max_speed: the command gate's own refusal, counted under the ROS kind
    fox(_url(sim), "flood", count=1, value=3500.0)
    wait_until(lambda: sum(sim.diagnostics.stats.rejected.values()) > sum(refused.values()), 5.0, "the refusal")
    assert sim.get_parameter("flight.speed").value == 250.0


@pytest.mark.parametrize(("name", "value", "type_"), [
    ("flight.speed", -10.0, "float64"),  # below the range
    ("flight.speed", 3001.0, "float64"),  # above limits.max_speed
    ("time.physics_rate", 500.0, "float64"),  # read-only
    ("freeplay.offset", 0.2, "float64"),  # beyond limits.max_offset
    ("flight.speed", "fast", None),  # a string for a double
])
def test_parameter_refused_with_the_reason_ros2_param_set_gets(sim, fox: FoxgloveClient, name, value,
                                                                type_) -> None:
    before = sim.get_parameter(name).value
    answer = fox(_url(sim), "param", name=name, value=value, type=type_, waitMs=300)
    assert sim.get_parameter(name).value == before
    ros_reason = sim.set_parameters([Parameter(name, value=value)])[0].reason
    assert ros_reason
    assert any(ros_reason in s["message"] for s in answer["statuses"]), answer["statuses"]
    after = next(p for p in answer["parameterValues"] if p.get("id") == "after")["parameters"][0]
    assert after["value"] == before


def test_parameter_set_from_the_client_goes_through_the_node(sim, fox: FoxgloveClient) -> None:
    # a JSON number without the float64 hint is a double for a double parameter (JSON has one number type)
    answer = fox(_url(sim), "param", name="flight.speed", value=200, waitMs=300)
    assert not answer["statuses"]
    assert sim.get_parameter("flight.speed").value == 200.0
    answer = fox(_url(sim), "param", name="limits.max_offset", value=0.05, type="float64", waitMs=300)
    assert sim.gate.max_offset == 0.05  # applied by the node's own callback
    sim.set_parameters([Parameter("flight.speed", value=250.0), Parameter("limits.max_offset", value=0.1)])


def test_malformed_client_messages_are_refused_and_the_sim_runs_on(ros: RosHarness, sim,
                                                                    fox: FoxgloveClient) -> None:
    speed = sim.get_parameter("flight.speed").value
    log = ros.rosout()
    result = fox(_url(sim), "malformed")
    assert result["statesAfter"] > 20 and sim.runner.thread_error is None and sim.runner.fault is None
    statuses = " | ".join(s["message"] for s in result["statuses"])
    for refusal in ("Invalid message", "Unknown binary opcode", "Buffer too short", "Unknown channel ID: 4242",
                    "'/fin/no_such_command' is not a topic", "encoding 'json'", "type 'std_msgs/msg/String'",
                    "6 bytes are not a CDR std_msgs/msg/Float64"):
        assert refusal in statuses
    assert sim.get_parameter("flight.speed").value == speed  # the JSON speed and the cut message changed nothing
    refused = sim.foxglove.server.refused.counts
    assert {"protocol", "client topic", "client encoding", "client type", "client channel",
            "client message"} <= set(refused)
    assert sim.diagnostics.stats.rejected["foxglove client message"] >= 1
    wait_until(lambda: any("foxglove: refused: client encoding" in m.msg for m in log), 5.0, "the logged refusal")
