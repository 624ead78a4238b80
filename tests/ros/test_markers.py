"""The fin in 3-D: the markers' planform from the model's geometry (Table 1 in closed form), the per-frame bytes
equal to rclpy's serialization of the same poses, and over ROS the markers at the display rate and the robot
description on /robot_description as Jazzy's controller_manager subscribes to it (a late subscriber gets it)."""

from __future__ import annotations

import math
import random
from xml.etree import ElementTree

import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from flutter_ros.model.config import FinConfig
from flutter_ros.ros.markers import FRAME, FinMarkers, fin_panel_points
from tests.ros.rosharness import RosHarness, harness_fixture, wait_until

ros = harness_fixture()


def test_fin_panels_are_the_table_1_planform() -> None:
    # Table 1: x0 = 0.75, xf = 0.95, hinge at 3/4 of the root chord (0.9), body radius tau/2 = 0.05 aft of the
    # ogive's shoulder, leading edge swept 30 deg from the body axis: tip semi-span 0.05 + 0.2 tan 30 deg
    points = fin_panel_points(FinConfig())
    tip = 0.05 + 0.2 * math.tan(math.radians(30.0))
    expected = [(0.15, 0.05, 0.0), (-0.05, 0.05, 0.0), (-0.05, tip, 0.0)]
    expected += [(x, -y, z) for x, y, z in expected]
    assert [c for p in points for c in p] == pytest.approx([c for p in expected for c in p])


def test_rendered_bytes_are_rclpys_serialization_of_the_posed_markers() -> None:
    markers = FinMarkers(FinConfig())
    rng = random.Random(3)
    for _ in range(20):
        alpha, beta = rng.uniform(-0.35, 0.35), rng.uniform(-0.35, 0.35)
        stamp = rng.randrange(0, 2**31 * 10**9)  # builtin_interfaces/Time: int32 seconds
        message = deserialize_message(markers.render(alpha, beta, stamp), MarkerArray)
        body, fin = message.markers
        for marker in (body, fin):
            assert marker.header.frame_id == FRAME
            assert marker.header.stamp.sec * 10**9 + marker.header.stamp.nanosec == stamp
        # world is z up, the sim's frames z down: a half turn about x, then the pitch (and the fin's rotation)
        # about the sim's y. The cylinder's centre sits on the body axis 0 L from the pitch axis (x_alpha =
        # 0.5 L, body 0..1 L); the hinge 0.4 L aft of it, pitched by alpha: (-0.4 cos a, 0, -0.4 sin a) up.
        assert (body.pose.position.x, body.pose.position.z) == pytest.approx((0.0, 0.0), abs=1e-15)
        assert (fin.pose.position.x, fin.pose.position.y, fin.pose.position.z) == pytest.approx(
            (-0.4 * math.cos(alpha), 0.0, -0.4 * math.sin(alpha)))
        half = (alpha + beta) / 2.0
        q = fin.pose.orientation
        assert (q.x, q.y, q.z, q.w) == pytest.approx((math.cos(half), 0.0, math.sin(half), 0.0))
        # bit for bit what rclpy writes for that message
        assert serialize_message(message) == markers.render(alpha, beta, stamp)


def test_markers_and_the_robot_description_over_ros(ros: RosHarness) -> None:
    node = ros.sim(**{"display.rate": 20.0})
    markers = ros.collect(MarkerArray, "/fin/markers")
    wait_until(lambda: len(markers) >= 10, 10.0, "markers")
    # what controller_manager (ros2_control 4.14, controller_manager.cpp init_controller_manager) subscribes
    # with: "robot_description", rclcpp::QoS(1).transient_local() (reliable), std_msgs/String; this one comes
    # after the sim published it
    qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    description = ros.collect(String, "/robot_description", qos)
    wait_until(lambda: len(description) == 1, 10.0, "the robot description")
    robot = ElementTree.fromstring(description[0].data)
    assert [j.get("name") for j in robot.iter("joint") if j.get("type") == "revolute"] == ["alpha", "beta"]
    control = robot.find("ros2_control")
    params = {p.get("name"): p.text for p in control.find("hardware").findall("param")}
    assert params["joint_commands_topic"] == "/fin/joint_commands"  # the node's own topic names
    assert params["joint_states_topic"] == "/fin/joint_states"
    limits = {p.get("name"): float(p.text) for p in control.find("joint").find("command_interface").findall("param")}
    assert limits == {"min": -0.1, "max": 0.1}  # limits.max_offset
    assert node.display.frames >= 10
    ros.stop_sim(node)
