"""An rclpy stand-in for ros2_control's ``joint_state_topic_hardware_interface/JointStateTopicSystem``.

It does what the plugin's public source does (ros-controls/topic_based_hardware_interfaces,
``joint_state_topic_hardware_interface/src/joint_state_topic_hardware_interface.cpp``, identical in
the 0.2.0, 1.0.0 and 1.1.0 releases and on main d115f23; the plugin was PickNik's topic_based_ros2_control
before):

- ``on_init``: a publisher of ``sensor_msgs/JointState`` on the ``joint_commands_topic`` hardware
  parameter with ``rclcpp::QoS(1)`` (keep last 1, reliable, volatile), a subscription on
  ``joint_states_topic`` with ``rclcpp::SensorDataQoS()`` (keep last 5, best effort, volatile) that keeps
  the latest message;
- ``read``: for each name of the latest message that is one of the hardware's joints, position,
  velocity and effort ``[i]`` become that joint's state interfaces when the array is not empty and the
  value finite (``.at(i)``: an array shorter than the names throws);
- ``write``: the sum over the command interfaces of |state − command|; at or below
  ``trigger_joint_command_threshold`` (default 1e-5) nothing is sent; else one JointState with every
  hardware joint's name, ``header.stamp`` = now (frame_id empty) and, joint by joint, the position /
  velocity / effort command of each command interface the joint has.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rclpy.node import Node
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from sensor_msgs.msg import JointState

__all__ = ["HardwareJoint", "TopicSystem"]

_INTERFACES = ("position", "velocity", "effort")


@dataclass(frozen=True)
class HardwareJoint:
    """A ``<joint>`` of the ``<ros2_control>`` tag: its command and state interfaces."""

    name: str
    command_interfaces: tuple[str, ...] = ("position",)
    state_interfaces: tuple[str, ...] = ("position", "velocity", "effort")


class TopicSystem:
    """``read()`` / ``write()`` as the controller manager calls them each update."""

    def __init__(self, node: Node, joints: list[HardwareJoint], joint_commands_topic: str = "/robot_joint_commands",
                 joint_states_topic: str = "/robot_joint_states", trigger_joint_command_threshold: float = 1e-5):
        self.node = node
        self.joints = joints
        self.threshold = trigger_joint_command_threshold
        self.state = {f"{j.name}/{i}": 0.0 for j in joints for i in j.state_interfaces}
        self.command = {f"{j.name}/{i}": math.nan for j in joints for i in j.command_interfaces}
        self.latest = JointState()
        self.sent: list[JointState] = []
        self.publisher = node.create_publisher(JointState, joint_commands_topic, QoSProfile(depth=1))
        self.subscription = node.create_subscription(JointState, joint_states_topic, self._on_state,
                                                     qos_profile_sensor_data)

    def _on_state(self, msg: JointState) -> None:
        self.latest = msg

    def read(self) -> None:
        msg = self.latest
        names = {j.name for j in self.joints}
        for i, name in enumerate(msg.name):
            if name not in names:
                continue
            for interface in _INTERFACES:
                values = getattr(msg, interface)
                if len(values) and math.isfinite(values[i]):  # values[i] raises like .at(i) when short
                    key = f"{name}/{interface}"
                    if key in self.state:
                        self.state[key] = float(values[i])

    def write(self) -> bool:
        """Publish the commands unless they are within the threshold of the state; True if sent."""
        diff = sum(abs(self.state.get(key, 0.0) - value) for key, value in self.command.items())
        if diff <= self.threshold:  # NaN commands (never set) compare False: sent, as in C++
            return False
        msg = JointState()
        for joint in self.joints:
            msg.name.append(joint.name)
            msg.header.stamp = self.node.get_clock().now().to_msg()
            for interface in joint.command_interfaces:
                getattr(msg, interface).append(self.command[f"{joint.name}/{interface}"])
        self.publisher.publish(msg)
        self.sent.append(msg)
        return True
