"""The sim's ROS interface by name: the one place its topic names, joint names and message fields are
spelled out. The node's ``topics.*`` parameter defaults, the bag reader, the test kit, the controllers,
the replay, the launch files' checks and the Foxglove / PlotJuggler layouts all take them from here.

No rclpy here: the fin's names, read by the core (the command gate, the fin-run reader) and by the layout
generator without ROS. docs/node.md and docs/INTERFACES.md describe the same interface for people.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "ACTUATED_JOINT",
    "ACTUATOR_JOINT",
    "ACTUATOR_STATES",
    "CLOCK",
    "COMMANDS",
    "DIAGNOSTICS",
    "DISTURBANCE",
    "FLIGHT_CONDITION",
    "HINGE_MOMENT",
    "JOINT_COMMANDS",
    "JOINT_NAMES",
    "JOINT_STATES",
    "MARKERS",
    "OFFSET_CMD",
    "RESPONSE",
    "ROBOT_DESCRIPTION",
    "SPEED_CMD",
    "TOPICS",
    "Topic",
]

#: The joints of the state's JointState, in this order: body pitch α, fin rotation β [rad].
JOINT_NAMES = ("alpha", "beta")
#: The joint whose position command is the actuator command (the offset, centre of the freeplay band).
ACTUATED_JOINT = "beta"
#: The actuator's joint in :data:`ACTUATOR_STATES` (ros2_control: an actuator state beside the joints' states).
ACTUATOR_JOINT = "fin_actuator"


@dataclass(frozen=True)
class Topic:
    """One topic of the sim's interface.

    Attributes:
        name: default name (what the ``parameter`` defaults to); ``~/x`` is relative to the node.
        type: ROS type, ``package/msg/Name``.
        direction: ``"out"`` (the sim publishes) or ``"in"`` (the sim subscribes).
        parameter: the sim parameter that renames it (empty: fixed name).
        fields: the message fields a plot may use, as paths into the message (``vector.x``,
            ``position[beta]`` for a JointState entry by joint name).
    """

    name: str
    type: str
    direction: str
    parameter: str = ""
    fields: tuple[str, ...] = ()


def _joint_fields() -> tuple[str, ...]:
    return tuple(f"{array}[{joint}]" for array in ("position", "velocity", "effort") for joint in JOINT_NAMES)


JOINT_STATES = Topic("/fin/joint_states", "sensor_msgs/msg/JointState", "out", "topics.joint_states",
                     _joint_fields())
HINGE_MOMENT = Topic("/fin/hinge_moment", "geometry_msgs/msg/WrenchStamped", "out", "topics.hinge_moment",
                     ("wrench.torque.y",))
FLIGHT_CONDITION = Topic("/fin/flight_condition", "geometry_msgs/msg/Vector3Stamped", "out",
                         "topics.flight_condition", ("vector.x", "vector.y", "vector.z"))
#: The actuator's actual state, with the fin's: joint ``fin_actuator``, position = the band centre [rad],
#: velocity = its rate [rad/s], effort = the hinge moment it carries [N·m].
ACTUATOR_STATES = Topic("/fin/actuator/joint_states", "sensor_msgs/msg/JointState", "out", "topics.actuator_states",
                        tuple(f"{array}[{ACTUATOR_JOINT}]" for array in ("position", "velocity", "effort")))
SPEED_CMD = Topic("/fin/speed_cmd", "std_msgs/msg/Float64", "in", "topics.speed_cmd", ("data",))
OFFSET_CMD = Topic("/fin/offset_cmd", "std_msgs/msg/Float64", "in", "topics.offset_cmd", ("data",))
COMMANDS = Topic("/fin_controller/commands", "std_msgs/msg/Float64MultiArray", "in", "topics.commands",
                 ("data[0]",))
JOINT_COMMANDS = Topic("/fin/joint_commands", "sensor_msgs/msg/JointState", "in", "topics.joint_commands",
                       (f"position[{ACTUATED_JOINT}]",))
DISTURBANCE = Topic("~/disturbance", "std_msgs/msg/Float64MultiArray", "in", "topics.disturbance",
                    ("data[0]", "data[1]"))
DIAGNOSTICS = Topic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", "out")
CLOCK = Topic("/clock", "rosgraph_msgs/msg/Clock", "out", "", ("clock",))
#: The response monitor's classification (flutter_ros.ros.monitor_node): JSON in std_msgs/String.
RESPONSE = Topic("/fin/response", "std_msgs/msg/String", "out", "", ("data",))

#: The body and the fin for a 3-D view (RViz, Foxglove's 3D panel), rotated by alpha and beta in frame ``world``.
MARKERS = Topic("/fin/markers", "visualization_msgs/msg/MarkerArray", "out", "topics.markers")
#: The fin's URDF (urdf/flutter_fin.urdf.xacro, expanded), transient local: what robot_state_publisher offers and
#: what Jazzy's controller_manager waits for (it subscribes to ``robot_description``, not a parameter).
ROBOT_DESCRIPTION = Topic("/robot_description", "std_msgs/msg/String", "out", "", ("data",))

#: Every topic of the interface, by the key the node uses for it.
TOPICS: dict[str, Topic] = {
    "joint_states": JOINT_STATES, "hinge_moment": HINGE_MOMENT, "flight_condition": FLIGHT_CONDITION,
    "actuator_states": ACTUATOR_STATES,
    "speed_cmd": SPEED_CMD, "offset_cmd": OFFSET_CMD, "commands": COMMANDS, "joint_commands": JOINT_COMMANDS,
    "disturbance": DISTURBANCE, "diagnostics": DIAGNOSTICS, "clock": CLOCK, "response": RESPONSE,
    "markers": MARKERS, "robot_description": ROBOT_DESCRIPTION,
}
