"""The sim node's parameters: the model's (``flutter_ros.model.config.FIELD_SPECS``) and the node's own, with
ROS descriptors (description with units, range, read-only) and one validation used at start-up and on
every ``ros2 param set``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType

from flutter_ros.fin import topics as t
from flutter_ros.fin.envelope import DISTURBANCE_CEILING, DIVERGENCE_BOUND_CEILING, Envelope
from flutter_ros.model.config import FIELD_SPECS, ConfigError, FieldSpec, FinConfig

__all__ = [
    "LIVE_PARAMETERS",
    "NODE_PARAMETERS",
    "NodeParameter",
    "NodeSettings",
    "SPEED_PARAMETERS",
    "TIME_MODES",
    "USE_SIM_TIME",
    "all_parameter_defaults",
    "descriptor",
    "model_defaults",
    "validate_change",
]

TIME_MODES = ("real_time", "sim_time", "lockstep")
_RELIABILITY = ("best_effort", "reliable")


@dataclass(frozen=True)
class NodeParameter:
    """One node parameter: its default (which fixes its ROS type), what it means, whether it is live.

    ``spec`` gives the description, units and allowed range; ``read_only`` False means the parameter
    may be set while the node runs (taking effect from the next step).
    """

    default: Any
    spec: FieldSpec
    read_only: bool = True


def _p(default: Any, description: str, units: str = "-", minimum: float | None = None,
       maximum: float | None = None, *, min_exclusive: bool = False, choices: tuple[str, ...] | None = None,
       live: bool = False) -> NodeParameter:
    spec = FieldSpec(description, units, minimum, maximum, min_exclusive, choices)
    return NodeParameter(default, spec, read_only=not live)


#: The node's own parameters (the model's come from FinConfig). Defaults are also in msg_config/sim.yaml.
NODE_PARAMETERS: dict[str, NodeParameter] = {
    "topics.joint_states": _p(t.JOINT_STATES.name, "state topic (sensor_msgs/JointState: joints alpha, beta)"),
    "topics.hinge_moment": _p(t.HINGE_MOMENT.name, "hinge moment topic (geometry_msgs/WrenchStamped, torque.y)"),
    "topics.flight_condition": _p(t.FLIGHT_CONDITION.name,
                                  "flight condition topic (geometry_msgs/Vector3Stamped: U m/s, V, offset rad)"),
    "topics.actuator_states": _p(t.ACTUATOR_STATES.name, "actuator state topic (sensor_msgs/JointState: joint "
                                 "fin_actuator, position rad, velocity rad/s, effort N m)"),
    "topics.speed_cmd": _p(t.SPEED_CMD.name, "speed command topic (std_msgs/Float64, m/s)"),
    "topics.offset_cmd": _p(t.OFFSET_CMD.name, "actuator offset command topic (std_msgs/Float64, rad)"),
    "topics.commands": _p(t.COMMANDS.name,
                          "ros2_control forward_command_controller topic (std_msgs/Float64MultiArray, [offset rad])"),
    "topics.joint_commands": _p(t.JOINT_COMMANDS.name, "ros2_control joint_state_topic_hardware_interface command "
                                "topic (sensor_msgs/JointState, subscribed): position of joint beta = offset rad"),
    "topics.disturbance": _p(t.DISTURBANCE.name, "disturbance topic (std_msgs/Float64MultiArray, subscribed): "
                             "[delta alpha_dot, delta beta_dot] rad/s, rate jumps applied at the current sim time"),
    "topics.markers": _p(t.MARKERS.name, "3-D display topic (visualization_msgs/MarkerArray: the body and the fin "
                         "in frame world, rotated by alpha and beta)"),
    "qos.state.reliability": _p("best_effort", "reliability of the state, hinge moment and flight condition "
                                "publishers", choices=_RELIABILITY),
    "qos.state.depth": _p(10, "keep-last depth of the state publishers", "messages", 1, 10000),
    "qos.commands.reliability": _p("reliable", "reliability the command subscriptions request",
                                   choices=_RELIABILITY),
    "qos.commands.depth": _p(10, "keep-last depth of the command subscriptions", "messages", 1, 10000),
    "time.mode": _p("real_time", "clock mode: real_time (node clock), sim_time (publishes /clock), lockstep "
                    "(one control period per offset command or ~/step call)", choices=TIME_MODES),
    "time.physics_rate": _p(1000.0, "physics ticks per second (real_time; the sim-time step is 1/rate)", "Hz",
                            0.0, 20000.0, min_exclusive=True),
    "time.publish_rate": _p(500.0, "state publish rate (at most physics_rate; every k-th tick); keep it above "
                            "twice the model's highest mode (logged at start)", "Hz", 0.0, 20000.0,
                            min_exclusive=True),
    "time.real_time_factor": _p(1.0, "sim_time mode: sim seconds per wall second; 0 = as fast as possible", "-",
                                0.0, 1000.0),
    "time.lockstep_period": _p(0.01, "lockstep mode: sim time advanced per offset command or ~/step call", "s",
                               0.0, 10.0, min_exclusive=True),
    "time.lockstep_wait_matching_subscriptions": _p(
        0, "lockstep mode: the t = 0 state is published once the state topic has this many matched subscriptions "
        "(0: as soon as the node is up)", "subscriptions", 0, 1000),
    "time.realtime_priority": _p(0, "SCHED_FIFO priority of the physics thread (real_time and sim_time), so that "
                                 "no other job's thread delays its ticks; 0: the host's default policy. Needs "
                                 "CAP_SYS_NICE or an RLIMIT_RTPRIO this high: refused, it is logged and the run "
                                 "goes on at the default policy", "-", 0, 99),
    "time.overrun_tolerance": _p(0.5, "a tick later than (1 + this) periods after the previous one is an overrun",
                                 "periods", 0.0, 100.0, min_exclusive=True),
    "actuator.preset": _p("ideal", "actuator between the offset command and the band centre: ideal (the paper's) "
                          "or electromechanical (2nd order 150 rad/s, zeta 0.7, 300 deg/s, +-20 deg; "
                          "flutter_ros.fin.actuator)", choices=("ideal", "electromechanical")),
    "diagnostics.period": _p(1.0, "/diagnostics period", "s", 0.05, 60.0),
    "flight.speed": _p(250.0, "flight speed U at start-up (default: V = U/(omega0 L) = 25, the paper's Fig. 8 "
                       "limit cycle); a set changes it from the next step (as a speed command does)", "m/s", 0.0,
                       None, live=True),
    "limits.max_speed": _p(3000.0, "speed commands above this are refused", "m/s", 0.0, None, live=True),
    "limits.max_offset": _p(0.1, "offset commands with |offset| above this are refused", "rad", 0.0, 0.5,
                            live=True),
    "limits.max_disturbance": _p(10.0, "disturbance rate jumps with |delta| above this are refused", "rad/s", 0.0,
                                 DISTURBANCE_CEILING, live=True),
    "limits.divergence_bound": _p(0.35, "|alpha| or |beta| past this is divergence: state held, diagnostics "
                                  "ERROR", "rad", 0.0, DIVERGENCE_BOUND_CEILING, min_exclusive=True, live=True),
    "display.rate": _p(30.0, "rate of the 3-D markers (topics.markers) and of the Foxglove server's time "
                       "broadcast", "Hz", 0.0, 200.0, min_exclusive=True),
    "display.markers": _p(True, "publish the body and the fin as markers on topics.markers at display.rate"),
    "display.angle_scale": _p(1.0, "the markers draw alpha and beta this many times larger (the freeplay band is "
                              "+-0.1 deg: 50 makes a limit cycle visible); the published states are not scaled", "-",
                              1.0, 1000.0, live=True),
    "display.robot_description": _p(True, "publish the fin's URDF (urdf/flutter_fin.urdf.xacro with the node's topic "
                                    "names) on /robot_description, transient local, as controller_manager reads it"),
    "foxglove.enabled": _p(False, "serve the Foxglove WebSocket protocol (foxglove-sdk, subprotocol foxglove.sdk.v1): "
                           "the fin's topics, commands from the Publish panel, the parameters, the sim time"),
    "foxglove.port": _p(8765, "Foxglove WebSocket port (0: any free port, logged)", "-", 0, 65535),
    "foxglove.address": _p("127.0.0.1", "address the Foxglove server binds to (127.0.0.1: this machine only; "
                           "0.0.0.0: every interface, anyone on the network can command the sim)"),
    "record.enabled": _p(True, "record every published and received topic to an MCAP bag"),
    "record.folder": _p("bags", "folder of the bags: one <folder>/<run_name>/ per run"),
    "record.run_name": _p("", "bag directory name; empty: sim_<UTC date>_<time>"),
    "record.compression": _p("zstd", "MCAP chunk compression", choices=("zstd", "lz4", "none")),
    "record.queue_size": _p(10000, "messages the recorder may lag behind before it drops (counted)", "messages",
                            1, 10_000_000),
}

#: Model fields that a ``ros2 param set`` changes from the next step; the others need a restart.
_LIVE_MODEL_FIELDS = ("freeplay.offset", "freeplay.half_width")
LIVE_PARAMETERS = frozenset(_LIVE_MODEL_FIELDS) | {k for k, p in NODE_PARAMETERS.items() if not p.read_only}
#: Speeds [m/s] whose upper bound is the model's speed ceiling (:class:`~flutter_ros.fin.envelope.Envelope`).
SPEED_PARAMETERS = ("flight.speed", "limits.max_speed")
#: rclpy's own parameter: this node makes its time (``time.mode``), so it may only be false in real-time mode.
USE_SIM_TIME = "use_sim_time"


def model_defaults() -> dict[str, Any]:
    """Dotted model field → Table 1 default (the ROS type of each parameter follows from it)."""
    return FinConfig().to_flat_dict()


def all_parameter_defaults() -> dict[str, Any]:
    """Every parameter the node declares, with its default."""
    return {**model_defaults(), **{name: p.default for name, p in NODE_PARAMETERS.items()}}


def _spec(name: str, env: Envelope | None = None) -> FieldSpec:
    """The field's spec; the speeds get the envelope's ceiling as their maximum."""
    spec = NODE_PARAMETERS[name].spec if name in NODE_PARAMETERS else FIELD_SPECS[name]
    if env is not None and name in SPEED_PARAMETERS:
        return dataclasses.replace(spec, maximum=env.speed_ceiling,
                                   description=f"{spec.description} (at most {env.describe_speed()})")
    return spec


def _check(name: str, value: Any, env: Envelope | None = None) -> None:
    """Raise :class:`ConfigError` unless ``value`` is allowed for ``name`` (free strings: topic names, folders)."""
    spec = _spec(name, env)
    if isinstance(value, str) and spec.choices is None:
        return
    spec.check(name, value)


_ROS_TYPES = ((bool, ParameterType.PARAMETER_BOOL), (int, ParameterType.PARAMETER_INTEGER),
              (float, ParameterType.PARAMETER_DOUBLE), (str, ParameterType.PARAMETER_STRING))


def descriptor(name: str, default: Any, env: Envelope | None = None) -> ParameterDescriptor:
    """The ROS descriptor of parameter ``name``: type, description with units and range, read-only flag
    (the speeds bounded by ``env``'s ceiling when given). ``default`` is the value declared: its Python
    type (bool, int, float, str) fixes the ROS parameter type."""
    spec = _spec(name, env)
    ros_type = next(t for py_type, t in _ROS_TYPES if isinstance(default, py_type))
    live = name in LIVE_PARAMETERS
    text = spec.description if spec.units == "-" else f"{spec.description} [{spec.units}]"
    constrained = not isinstance(default, bool) and not (isinstance(default, str) and spec.choices is None)
    allowed = spec.range_text() if constrained else ""
    if allowed:
        text += f"; allowed: {allowed}"
    text += "; live (from the next step)" if live else "; read-only (restart the node to change)"
    d = ParameterDescriptor(name=name, type=ros_type, description=text, read_only=not live,
                            additional_constraints=allowed)
    bounded = spec.minimum is not None and spec.maximum is not None and not spec.min_exclusive
    if bounded and ros_type == ParameterType.PARAMETER_DOUBLE:
        d.floating_point_range = [FloatingPointRange(from_value=float(spec.minimum), to_value=float(spec.maximum))]
    elif bounded and ros_type == ParameterType.PARAMETER_INTEGER:
        d.integer_range = [IntegerRange(from_value=int(spec.minimum), to_value=int(spec.maximum), step=1)]
    return d


@dataclass(frozen=True)
class NodeSettings:
    """The node's own parameter values, checked together (see :data:`NODE_PARAMETERS` for meanings)."""

    values: Mapping[str, Any]

    @classmethod
    def from_values(cls, values: Mapping[str, Any], env: Envelope | None = None) -> NodeSettings:
        """Validate the node parameters in ``values`` (the speeds against ``env``'s ceiling); raises
        :class:`ConfigError` naming the first bad one."""
        node_values = {name: values[name] for name in NODE_PARAMETERS}
        for name, value in node_values.items():
            _check(name, value, env)
        if values.get(USE_SIM_TIME) and node_values["time.mode"] == "real_time":
            raise ConfigError(_USE_SIM_TIME_REAL_TIME)
        if node_values["time.publish_rate"] > node_values["time.physics_rate"]:
            raise ConfigError(f"time.publish_rate = {node_values['time.publish_rate']} Hz must not exceed "
                              f"time.physics_rate = {node_values['time.physics_rate']} Hz")
        if abs(values["freeplay.offset"]) > node_values["limits.max_offset"]:
            raise ConfigError(f"freeplay.offset = {values['freeplay.offset']} rad is beyond limits.max_offset = "
                              f"{node_values['limits.max_offset']} rad")
        if node_values["flight.speed"] > node_values["limits.max_speed"]:
            raise ConfigError(f"flight.speed = {node_values['flight.speed']} m/s is above limits.max_speed = "
                              f"{node_values['limits.max_speed']} m/s")
        return cls(node_values)

    def __getitem__(self, name: str) -> Any:
        return self.values[name]

    @property
    def physics_period_ns(self) -> int:
        return round(1e9 / self["time.physics_rate"])

    def sampling_rates(self) -> tuple[float, float]:
        """(physics, publish) rates [Hz] the mode runs at: lockstep steps and publishes once per period."""
        if self["time.mode"] == "lockstep":
            rate = 1.0 / self["time.lockstep_period"]
            return rate, rate
        physics = self["time.physics_rate"]
        return physics, physics / self.publish_every

    @property
    def publish_every(self) -> int:
        """Publish the state every k-th physics tick (k ≥ 1)."""
        return max(1, round(self["time.physics_rate"] / self["time.publish_rate"]))


_USE_SIM_TIME_REAL_TIME = ("use_sim_time = true stops the node clock that real_time mode steps on; this node makes "
                           "its own time: start it with -p time.mode:=sim_time (it publishes /clock) instead")


def validate_change(name: str, value: Any, current: Mapping[str, Any], env: Envelope | None = None) -> str | None:
    """Why setting ``name`` to ``value`` at run time is refused (``None``: accepted), given the ``current``
    values (the speeds against ``env``'s ceiling)."""
    if name == USE_SIM_TIME:
        if value == current.get(USE_SIM_TIME, value):
            return None
        return (f"use_sim_time is fixed at start-up (time.mode = {current['time.mode']}): "
                + ("the node clock would stop under the physics" if current["time.mode"] == "real_time"
                   else "restart the node to change it"))
    try:
        _check(name, value, env)
        if name in ("freeplay.offset", "limits.max_offset"):
            offset = value if name == "freeplay.offset" else current["freeplay.offset"]
            limit = value if name == "limits.max_offset" else current["limits.max_offset"]
            if abs(offset) > limit:
                raise ConfigError(f"freeplay.offset = {offset} rad would be beyond limits.max_offset = {limit} rad")
        if name in ("flight.speed", "limits.max_speed"):
            speed = value if name == "flight.speed" else current["flight.speed"]
            limit = value if name == "limits.max_speed" else current["limits.max_speed"]
            if speed > limit:
                raise ConfigError(f"flight.speed = {speed} m/s would be above limits.max_speed = {limit} m/s")
    except ConfigError as err:
        return str(err)
    return None
