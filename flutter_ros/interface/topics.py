"""The fin's ROS interface, declared once: one :class:`Topic` per topic (name, type, direction, QoS role, recorded
or not, its fields and the run reader's series they fill).

The node's publishers, subscriptions and ``topics.*`` parameters, the recorder's and the Foxglove server's topic
lists, the run reader, the layouts, msg_config/sim.yaml and the topic table of docs/node.md are derived from
these declarations. No rclpy here: the run reader and the layout generator read them without ROS.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

__all__ = [
    "ACTUATED_JOINT",
    "ACTUATOR_JOINT",
    "ACTUATOR_STATES",
    "CLOCK",
    "COMMANDS",
    "DIAGNOSTICS",
    "DISTURBANCE",
    "Direction",
    "FLIGHT_CONDITION",
    "Field",
    "HINGE_MOMENT",
    "INPUTS",
    "JOINT_COMMANDS",
    "JOINT_NAMES",
    "JOINT_STATES",
    "MARKERS",
    "OFFSET_CMD",
    "OUTPUTS",
    "QosRole",
    "RESPONSE",
    "ROBOT_DESCRIPTION",
    "SPEED_CMD",
    "STATE_TOPICS",
    "TOPICS",
    "Topic",
]

#: The joints of the state's JointState, in this order: body pitch α, fin rotation β [rad].
JOINT_NAMES = ("alpha", "beta")
#: The joint whose position command is the actuator command (the offset, centre of the freeplay band).
ACTUATED_JOINT = "beta"
#: The actuator's joint in :data:`ACTUATOR_STATES` (ros2_control: an actuator state beside the joints' states).
ACTUATOR_JOINT = "fin_actuator"

Direction = Literal["out", "in"]
#: How a topic's QoS is chosen (flutter_ros.ros.qos maps a role to its profile; docs/node.md, QoS): ``state``
#: and ``commands`` from the ``qos.state.*`` / ``qos.commands.*`` parameters, the others fixed.
QosRole = Literal["state", "commands", "diagnostics", "clock", "markers", "latched"]


@dataclass(frozen=True)
class Field:
    """One field of a topic's message.

    Attributes:
        path: where it is in the message: ``vector.x``, ``data[0]``, or ``position[beta]`` (a JointState array
            entry by joint name).
        units: its units (``-``: none).
        meaning: what it is, in a few words.
        series: the run reader's series it fills (:mod:`flutter_ros.runs.reader`); empty: not read back.
    """

    path: str
    units: str
    meaning: str
    series: str = ""


@dataclass(frozen=True, eq=False)
class Topic:
    """One topic of the fin's interface (compared and hashed by identity: each is declared once, here).

    Attributes:
        key: its name in the code; the parameter that renames it is ``topics.<key>``.
        name: default name (``~/x`` is relative to the node).
        type: ROS type, ``package/msg/Name``.
        direction: ``"out"`` (published) or ``"in"`` (the sim subscribes).
        qos: its QoS role (:data:`QosRole`).
        description: one line: the ``topics.<key>`` parameter's description, the comment in msg_config/sim.yaml.
        doc: its row in the topic table of docs/node.md (markdown).
        fields: the message fields plots and the run reader use.
        renamable: a ``topics.<key>`` parameter renames it (else its name is fixed).
        recorded: the sim's recorder writes it to the bag.
        node: the node that publishes (``out``) or subscribes (``in``): ``sim`` or ``monitor`` (the response monitor).
        modes: the time modes it exists in (empty: every mode).
    """

    key: str
    name: str
    type: str
    direction: Direction
    qos: QosRole
    description: str
    doc: str
    fields: tuple[Field, ...] = ()
    renamable: bool = True
    recorded: bool = True
    node: Literal["sim", "monitor"] = "sim"
    modes: tuple[str, ...] = ()

    @property
    def parameter(self) -> str:
        """The sim parameter that renames it (empty: a fixed name)."""
        return f"topics.{self.key}" if self.renamable else ""

    def field(self, path: str) -> Field:
        """The field at ``path`` (``KeyError`` if the topic declares none there)."""
        for f in self.fields:
            if f.path == path:
                return f
        raise KeyError(f"{self.name} declares no field {path!r}")

    def exists_in(self, mode: str) -> bool:
        """Whether the topic exists in time mode ``mode`` (``/clock``: not in real time)."""
        return not self.modes or mode in self.modes


def _joint_fields(joint: str, position: str, velocity: str, effort: str,
                  series: tuple[str, str, str] = ("", "", "")) -> tuple[Field, ...]:
    return (Field(f"position[{joint}]", "rad", position, series[0]),
            Field(f"velocity[{joint}]", "rad/s", velocity, series[1]),
            Field(f"effort[{joint}]", "N m", effort, series[2]))


_ALPHA = _joint_fields("alpha", "body pitch alpha", "pitch rate", "pitch-support moment",
                       ("alpha", "alpha_rate", ""))
_BETA = _joint_fields("beta", "fin rotation beta", "fin rate", "hinge moment", ("beta", "beta_rate", "hinge_moment"))

JOINT_STATES = Topic(
    "joint_states", "/fin/joint_states", "sensor_msgs/msg/JointState", "out", "state",
    "state topic (sensor_msgs/JointState: joints alpha, beta)",
    "joints `alpha`, `beta`: position [rad], velocity [rad/s], effort [N·m] (alpha: pitch-support moment, beta: "
    "hinge moment); `header.stamp` = sim time of the state; frame `fin_body`",
    (_ALPHA[0], _BETA[0], _ALPHA[1], _BETA[1], _ALPHA[2], _BETA[2]))
HINGE_MOMENT = Topic(
    "hinge_moment", "/fin/hinge_moment", "geometry_msgs/msg/WrenchStamped", "out", "state",
    "hinge moment topic (geometry_msgs/WrenchStamped, torque.y)",
    "`torque.y` = hinge moment [N·m] (definition below); force and torque.x/z are 0; frame `fin_hinge`",
    (Field("wrench.torque.y", "N m", "structural hinge moment through the actuator", "hinge_moment"),))
FLIGHT_CONDITION = Topic(
    "flight_condition", "/fin/flight_condition", "geometry_msgs/msg/Vector3Stamped", "out", "state",
    "flight condition topic (geometry_msgs/Vector3Stamped: U m/s, V, offset rad)",
    "`x` = flight speed U∞ [m/s], `y` = V = U∞/(ω0 L), `z` = actuator offset [rad]",
    (Field("vector.x", "m/s", "flight speed U", "airspeed_mps"),
     Field("vector.y", "-", "V = U/(omega0 L)", "speed_nd"),
     Field("vector.z", "rad", "actuator offset (band centre)", "offset")))
#: The actuator's actual state, with the fin's: joint ``fin_actuator``, position = the band centre [rad],
#: velocity = its rate [rad/s], effort = the hinge moment it carries [N·m].
ACTUATOR_STATES = Topic(
    "actuator_states", "/fin/actuator/joint_states", "sensor_msgs/msg/JointState", "out", "state",
    "actuator state topic (sensor_msgs/JointState: joint fin_actuator, position rad, velocity rad/s, effort N m)",
    "the actuator's actual state, joint `fin_actuator` (ros2_control: an actuator state beside the joints'): "
    "position = its position, the band centre [rad] (= `z` above), velocity = its rate [rad/s] (0 for the ideal "
    "actuator), effort = the hinge moment it carries [N·m]; same stamp as the state; frame `fin_body`",
    _joint_fields(ACTUATOR_JOINT, "actuator position (band centre)", "actuator rate", "hinge moment it carries",
                  ("actuator", "actuator_rate", "")))
SPEED_CMD = Topic(
    "speed_cmd", "/fin/speed_cmd", "std_msgs/msg/Float64", "in", "commands",
    "speed command topic (std_msgs/Float64, m/s)",
    "commanded flight speed U∞ [m/s]",
    (Field("data", "m/s", "commanded flight speed", "speed_cmd"),))
OFFSET_CMD = Topic(
    "offset_cmd", "/fin/offset_cmd", "std_msgs/msg/Float64", "in", "commands",
    "actuator offset command topic (std_msgs/Float64, rad)",
    "commanded actuator offset [rad]: the fin angle the actuator holds, the centre of the freeplay band",
    (Field("data", "rad", "commanded actuator offset", "offset_cmd"),))
COMMANDS = Topic(
    "commands", "/fin_controller/commands", "std_msgs/msg/Float64MultiArray", "in", "commands",
    "ros2_control forward_command_controller topic (std_msgs/Float64MultiArray, [offset rad])",
    "ros2_control convention (below): `data = [offset rad]`",
    (Field("data[0]", "rad", "commanded actuator offset", "offset_cmd"),))
JOINT_COMMANDS = Topic(
    "joint_commands", "/fin/joint_commands", "sensor_msgs/msg/JointState", "in", "commands",
    "ros2_control joint_state_topic_hardware_interface command topic (sensor_msgs/JointState, subscribed): "
    "position of joint beta = offset rad",
    "ros2_control's `joint_state_topic_hardware_interface` (below): `name = [beta]`, `position = [actuator position "
    "rad]`",
    (Field(f"position[{ACTUATED_JOINT}]", "rad", "commanded actuator offset"),))
DISTURBANCE = Topic(
    "disturbance", "~/disturbance", "std_msgs/msg/Float64MultiArray", "in", "commands",
    "disturbance topic (std_msgs/Float64MultiArray, subscribed): [delta alpha_dot, delta beta_dot] rad/s, rate jumps "
    "applied at the current sim time",
    "a disturbance (below): `data = [Δα̇, Δβ̇]` [rad/s], rate jumps applied at the current sim time",
    (Field("data[0]", "rad/s", "pitch rate jump"), Field("data[1]", "rad/s", "fin rate jump")))
DIAGNOSTICS = Topic(
    "diagnostics", "/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", "out", "diagnostics",
    "the node's status: timing, model, commands, recording",
    "every `diagnostics.period` (1 s)", renamable=False)
CLOCK = Topic(
    "clock", "/clock", "rosgraph_msgs/msg/Clock", "out", "clock",
    "sim time, one message per physics step",
    "sim-time and lockstep modes only, one message per physics step",
    (Field("clock", "s", "sim time"),), renamable=False, modes=("sim_time", "lockstep"))
#: The response monitor's classification (flutter_ros.ros.monitor_node): JSON in std_msgs/String.
RESPONSE = Topic(
    "response", "/fin/response", "std_msgs/msg/String", "out", "latched",
    "the response monitor's classification of the last window (JSON)",
    "the live classification as JSON, about 1 Hz, transient local (below); published by the response monitor",
    (Field("data", "-", "the classification, JSON"),), renamable=False, recorded=False, node="monitor")
#: The body and the fin for a 3-D view (RViz, Foxglove's 3D panel), rotated by alpha and beta in frame ``world``.
MARKERS = Topic(
    "markers", "/fin/markers", "visualization_msgs/msg/MarkerArray", "out", "markers",
    "3-D display topic (visualization_msgs/MarkerArray: the body and the fin in frame world, rotated by alpha and "
    "beta)",
    "the body and the fin in 3-D at `display.rate` (30 Hz), frame `world`, rotated by α and β (below, \"The fin in "
    "3-D\")", recorded=False)
#: The fin's URDF (urdf/flutter_fin.urdf.xacro, expanded), transient local: what robot_state_publisher offers and
#: what Jazzy's controller_manager waits for (it subscribes to ``robot_description``, not a parameter).
ROBOT_DESCRIPTION = Topic(
    "robot_description", "/robot_description", "std_msgs/msg/String", "out", "latched",
    "the fin's URDF with the node's topic names",
    "the fin's URDF (`urdf/flutter_fin.urdf.xacro` with the node's topic names), once, reliable and transient "
    "local: what Jazzy's controller_manager waits for",
    (Field("data", "-", "the URDF"),), renamable=False, recorded=False)

#: Every topic of the interface, in the order of the parameters and the docs' table.
TOPICS: tuple[Topic, ...] = (JOINT_STATES, HINGE_MOMENT, FLIGHT_CONDITION, ACTUATOR_STATES, SPEED_CMD, OFFSET_CMD,
                             COMMANDS, JOINT_COMMANDS, DISTURBANCE, DIAGNOSTICS, CLOCK, RESPONSE, MARKERS,
                             ROBOT_DESCRIPTION)
#: What the nodes publish.
OUTPUTS = tuple(t for t in TOPICS if t.direction == "out")
#: What the sim subscribes to: its commands.
INPUTS = tuple(t for t in TOPICS if t.direction == "in")
#: The states the sim publishes together at each publication (one stamp).
STATE_TOPICS = tuple(t for t in OUTPUTS if t.qos == "state")

