"""The sim node's own parameters, typed: one frozen record per section (``s.time.mode``, ``s.topics[JOINT_STATES]``),
each field with its :class:`~flutter_ros.model.config_fields.FieldSpec` and whether a set changes it live; the ROS
parameters and their descriptors (flutter_ros.ros.parameters) are made from them, ``topics.*`` from the topics.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field, fields, make_dataclass
from typing import Any, TypeVar

from flutter_ros.fin.actuator import ACTUATOR_PRESETS
from flutter_ros.fin.envelope import DISTURBANCE_CEILING, DIVERGENCE_BOUND_CEILING, Envelope
from flutter_ros.interface.topics import TOPICS, Topic
from flutter_ros.model.config import FIELD_SPECS, ConfigError, FieldSpec, FinConfig

__all__ = [
    "LIVE_PARAMETERS",
    "NODE_PARAMETERS",
    "NodeParameter",
    "NodeSettings",
    "SPEED_PARAMETERS",
    "TIME_MODES",
    "TopicNames",
    "USE_SIM_TIME",
    "all_parameter_defaults",
    "model_defaults",
    "parameter_spec",
    "validate_change",
]

TIME_MODES = ("real_time", "sim_time", "lockstep")
_RELIABILITY = ("best_effort", "reliable")
#: rclpy's own parameter: this node makes its time (``time.mode``), so it may only be false in real-time mode.
USE_SIM_TIME = "use_sim_time"
#: Model fields that a ``ros2 param set`` changes from the next step; the others need a restart.
_LIVE_MODEL_FIELDS = ("freeplay.offset", "freeplay.half_width")


def _f(default: Any, description: str, units: str = "-", minimum: float | None = None,
       maximum: float | None = None, *, min_exclusive: bool = False, choices: tuple[str, ...] | None = None,
       live: bool = False, speed: bool = False) -> Any:
    """A setting: its default (which fixes its ROS type), spec, whether it is ``live`` and whether it is a
    ``speed`` bounded by the model's speed ceiling."""
    spec = FieldSpec(description, units, minimum, maximum, min_exclusive, choices)
    return field(default=default, metadata={"spec": spec, "live": live, "speed": speed})


class TopicNames:
    """The names of the fin's topics in one run: ``names[JOINT_STATES]`` (the ``topics.*`` parameters; a topic with
    a fixed name answers its declared one). Build one with :meth:`of`; the record's fields are the renamable
    topics' keys."""

    def __getitem__(self, topic: Topic) -> str:
        return str(getattr(self, topic.key)) if topic.renamable else topic.name

    @classmethod
    def of(cls, renamed: Mapping[Topic, str] | None = None) -> TopicNames:
        """The default names, with the topics of ``renamed`` under their names there."""
        names: TopicNames = _TopicNameFields(**{topic.key: name for topic, name in (renamed or {}).items()})
        return names


#: One ``str`` field per renamable topic, its default the declared name: a declared topic has its parameter.
_TopicNameFields = make_dataclass(
    "TopicNames", [(t.key, str, _f(t.name, t.description)) for t in TOPICS if t.renamable],
    bases=(TopicNames,), frozen=True)
_TopicNameFields.__doc__ = TopicNames.__doc__
_TopicNameFields.__module__ = __name__


@dataclass(frozen=True)
class StateQosSettings:
    """``qos.state.*``: the state publishers."""

    reliability: str = _f("best_effort", "reliability of the state, hinge moment and flight condition publishers",
                          choices=_RELIABILITY)
    depth: int = _f(10, "keep-last depth of the state publishers", "messages", 1, 10000)


@dataclass(frozen=True)
class CommandQosSettings:
    """``qos.commands.*``: the command subscriptions."""

    reliability: str = _f("reliable", "reliability the command subscriptions request", choices=_RELIABILITY)
    depth: int = _f(10, "keep-last depth of the command subscriptions", "messages", 1, 10000)


@dataclass(frozen=True)
class QosSettings:
    """``qos.*``: the profiles of the state and command topics (the others are fixed)."""

    state: StateQosSettings = field(default_factory=StateQosSettings)
    commands: CommandQosSettings = field(default_factory=CommandQosSettings)


@dataclass(frozen=True)
class TimeSettings:
    """``time.*``: the clock mode and the rates."""

    mode: str = _f("real_time", "clock mode: real_time (node clock), sim_time (publishes /clock), lockstep (one "
                   "control period per offset command or ~/step call)", choices=TIME_MODES)
    physics_rate: float = _f(1000.0, "physics ticks per second (real_time; the sim-time step is 1/rate)", "Hz",
                             0.0, 20000.0, min_exclusive=True)
    publish_rate: float = _f(500.0, "state publish rate (at most physics_rate; every k-th tick); keep it above "
                             "twice the model's highest mode (logged at start)", "Hz", 0.0, 20000.0,
                             min_exclusive=True)
    real_time_factor: float = _f(1.0, "sim_time mode: sim seconds per wall second; 0 = as fast as possible", "-",
                                 0.0, 1000.0)
    lockstep_period: float = _f(0.01, "lockstep mode: sim time advanced per offset command or ~/step call", "s",
                                0.0, 10.0, min_exclusive=True)
    lockstep_wait_matching_subscriptions: int = _f(
        0, "lockstep mode: the t = 0 state is published once the state topic has this many matched subscriptions "
        "(0: as soon as the node is up)", "subscriptions", 0, 1000)
    realtime_priority: int = _f(0, "SCHED_FIFO priority of the physics thread (real_time and sim_time), so that "
                                "no other job's thread delays its ticks; 0: the host's default policy. Needs "
                                "CAP_SYS_NICE or an RLIMIT_RTPRIO this high: refused, it is logged and the run "
                                "goes on at the default policy", "-", 0, 99)
    overrun_tolerance: float = _f(0.5, "a tick later than (1 + this) periods after the previous one is an overrun",
                                  "periods", 0.0, 100.0, min_exclusive=True)


@dataclass(frozen=True)
class ActuatorSettings:
    """``actuator.*``."""

    preset: str = _f("ideal", "actuator between the offset command and the band centre: ideal (the paper's) or "
                     "electromechanical (2nd order 150 rad/s, zeta 0.7, 300 deg/s, +-20 deg; flutter_ros.fin.actuator)",
                     choices=tuple(ACTUATOR_PRESETS))


@dataclass(frozen=True)
class DiagnosticsSettings:
    """``diagnostics.*``."""

    period: float = _f(1.0, "/diagnostics period", "s", 0.05, 60.0)


@dataclass(frozen=True)
class FlightSettings:
    """``flight.*``: the flight condition at start-up (live)."""

    speed: float = _f(250.0, "flight speed U at start-up (default: V = U/(omega0 L) = 25, the paper's Fig. 8 limit "
                      "cycle); a set changes it from the next step (as a speed command does)", "m/s", 0.0, None,
                      live=True, speed=True)


@dataclass(frozen=True)
class LimitSettings:
    """``limits.*``: what commands may ask for, and the divergence bound (live)."""

    max_speed: float = _f(3000.0, "speed commands above this are refused", "m/s", 0.0, None, live=True, speed=True)
    max_offset: float = _f(0.1, "offset commands with |offset| above this are refused", "rad", 0.0, 0.5, live=True)
    max_disturbance: float = _f(10.0, "disturbance rate jumps with |delta| above this are refused", "rad/s", 0.0,
                                DISTURBANCE_CEILING, live=True)
    divergence_bound: float = _f(0.35, "|alpha| or |beta| past this is divergence: state held, diagnostics ERROR",
                                 "rad", 0.0, DIVERGENCE_BOUND_CEILING, min_exclusive=True, live=True)


@dataclass(frozen=True)
class DisplaySettings:
    """``display.*``: the 3-D markers and the robot description."""

    rate: float = _f(30.0, "rate of the 3-D markers (topics.markers) and of the Foxglove server's time broadcast",
                     "Hz", 0.0, 200.0, min_exclusive=True)
    markers: bool = _f(True, "publish the body and the fin as markers on topics.markers at display.rate")
    angle_scale: float = _f(1.0, "the markers draw alpha and beta this many times larger (the freeplay band is "
                            "+-0.1 deg: 50 makes a limit cycle visible); the published states are not scaled", "-",
                            1.0, 1000.0, live=True)
    robot_description: bool = _f(True, "publish the fin's URDF (urdf/flutter_fin.urdf.xacro with the node's topic "
                                 "names) on /robot_description, transient local, as controller_manager reads it")


@dataclass(frozen=True)
class FoxgloveSettings:
    """``foxglove.*``: the node's own Foxglove WebSocket server."""

    enabled: bool = _f(False, "serve the Foxglove WebSocket protocol (foxglove-sdk, subprotocol foxglove.sdk.v1): "
                       "the fin's topics, commands from the Publish panel, the parameters, the sim time")
    port: int = _f(8765, "Foxglove WebSocket port (0: any free port, logged)", "-", 0, 65535)
    address: str = _f("127.0.0.1", "address the Foxglove server binds to (127.0.0.1: this machine only; 0.0.0.0: "
                      "every interface, anyone on the network can command the sim)")


@dataclass(frozen=True)
class RecordSettings:
    """``record.*``: the run's bag."""

    enabled: bool = _f(True, "record every published and received topic to an MCAP bag")
    folder: str = _f("bags", "folder of the bags: one <folder>/<run_name>/ per run")
    run_name: str = _f("", "bag directory name; empty: sim_<UTC date>_<time>")
    compression: str = _f("zstd", "MCAP chunk compression", choices=("zstd", "lz4", "none"))
    queue_size: int = _f(10000, "messages the recorder may lag behind before it drops (counted)", "messages", 1,
                         10_000_000)


_S = TypeVar("_S")


@dataclass(frozen=True)
class NodeSettings:
    """The node's own parameters, one section per dotted prefix (``time.mode`` is ``settings.time.mode``); the
    model's are a :class:`~flutter_ros.model.config.FinConfig`. Immutable: :meth:`replace_dotted` makes a
    changed copy."""

    topics: TopicNames = field(default_factory=_TopicNameFields)  #: ``topics.*``: one per renamable topic
    qos: QosSettings = field(default_factory=QosSettings)  #: ``qos.*``: the state and command profiles
    time: TimeSettings = field(default_factory=TimeSettings)  #: ``time.*``: the clock mode and the rates
    actuator: ActuatorSettings = field(default_factory=ActuatorSettings)  #: ``actuator.*``
    diagnostics: DiagnosticsSettings = field(default_factory=DiagnosticsSettings)  #: ``diagnostics.*``
    flight: FlightSettings = field(default_factory=FlightSettings)  #: ``flight.*``: the start-up speed (live)
    limits: LimitSettings = field(default_factory=LimitSettings)  #: ``limits.*``: command limits (live)
    display: DisplaySettings = field(default_factory=DisplaySettings)  #: ``display.*``: markers, description
    foxglove: FoxgloveSettings = field(default_factory=FoxgloveSettings)  #: ``foxglove.*``: the node's server
    record: RecordSettings = field(default_factory=RecordSettings)  #: ``record.*``: the run's bag

    @classmethod
    def from_flat_dict(cls, values: Mapping[str, Any], env: Envelope | None = None) -> NodeSettings:
        """The settings of the node parameters in ``values`` (dotted names; any missing keeps its default), each
        checked against its spec (the speeds against ``env``'s ceiling) and together: ``use_sim_time`` only outside
        real time, the publish rate at most the physics rate, ``freeplay.offset`` and ``flight.speed`` within
        their limits. Raises :class:`ConfigError` naming the first bad value."""
        node_values = {name: values[name] for name in NODE_PARAMETERS if name in values}
        for name, value in node_values.items():
            _check(name, value, env)
        settings = _build(cls, node_values, "")
        if values.get(USE_SIM_TIME) and settings.time.mode == "real_time":
            raise ConfigError(_USE_SIM_TIME_REAL_TIME)
        time, limits = settings.time, settings.limits
        if time.publish_rate > time.physics_rate:
            raise ConfigError(f"time.publish_rate = {time.publish_rate} Hz must not exceed "
                              f"time.physics_rate = {time.physics_rate} Hz")
        offset = values.get("freeplay.offset", 0.0)
        if abs(offset) > limits.max_offset:
            raise ConfigError(f"freeplay.offset = {offset} rad is beyond limits.max_offset = {limits.max_offset} rad")
        if settings.flight.speed > limits.max_speed:
            raise ConfigError(f"flight.speed = {settings.flight.speed} m/s is above limits.max_speed = "
                              f"{limits.max_speed} m/s")
        return settings

    def to_flat_dict(self) -> dict[str, Any]:
        """``{"topics.joint_states": "/fin/joint_states", ..., "record.queue_size": 10000}`` in declaration order."""
        return {name: _get(self, name) for name in NODE_PARAMETERS}

    def replace_dotted(self, **values: Any) -> NodeSettings:
        """``settings.replace_dotted(**{"flight.speed": 150.0})``: a copy with those parameters changed (each
        checked against its spec; the cross-checks of a live change are :func:`validate_change`'s)."""
        changed = self
        for name, value in values.items():
            if name not in NODE_PARAMETERS:
                raise ConfigError(f"unknown node parameter {name!r}")
            _check(name, value)
            changed = _replace(changed, name.split("."), value)
        return changed

    @property
    def physics_period_ns(self) -> int:
        """The physics period 1/``time.physics_rate`` [ns]."""
        return round(1e9 / self.time.physics_rate)

    def sampling_rates(self) -> tuple[float, float]:
        """(physics, publish) rates [Hz] the mode runs at: lockstep steps and publishes once per period."""
        if self.time.mode == "lockstep":
            rate = 1.0 / self.time.lockstep_period
            return rate, rate
        physics = self.time.physics_rate
        return physics, physics / self.publish_every

    @property
    def publish_every(self) -> int:
        """Publish the state every k-th physics tick (k ≥ 1)."""
        return max(1, round(self.time.physics_rate / self.time.publish_rate))


def _sections(cls: type, prefix: str) -> Iterator[tuple[str, dataclasses.Field[Any]]]:
    """(dotted name, field) of every setting under the record class ``cls``, in declaration order."""
    for f in fields(cls):
        if "spec" in f.metadata:
            yield prefix + f.name, f
        else:
            yield from _sections(_section_class(f), f"{prefix}{f.name}.")


def _section_class(f: dataclasses.Field[Any]) -> type:
    factory = f.default_factory
    assert isinstance(factory, type), f.name  # every section is declared with its class as default factory
    return factory


def _build(cls: type[_S], values: Mapping[str, Any], prefix: str) -> _S:
    kwargs: dict[str, Any] = {}
    for f in fields(cls):  # type: ignore[arg-type]
        name = prefix + f.name
        if "spec" not in f.metadata:
            kwargs[f.name] = _build(_section_class(f), values, name + ".")
        elif name in values:
            kwargs[f.name] = values[name]
    return cls(**kwargs)


def _get(settings: Any, name: str) -> Any:
    for part in name.split("."):
        settings = getattr(settings, part)
    return settings


def _replace(section: _S, path: list[str], value: Any) -> _S:
    head, *rest = path
    new = value if not rest else _replace(getattr(section, head), rest, value)
    return dataclasses.replace(section, **{head: new})  # type: ignore[type-var]


@dataclass(frozen=True)
class NodeParameter:
    """One node parameter: its default (which fixes its ROS type), its spec (description, units, range), whether a
    set changes it while the node runs (``live``) and whether it is a speed bounded by the model's ceiling."""

    default: Any
    spec: FieldSpec
    live: bool = False
    speed: bool = False


#: The node's own parameters by dotted name (the model's are FinConfig's), in declaration order.
NODE_PARAMETERS: dict[str, NodeParameter] = {
    name: NodeParameter(f.default, f.metadata["spec"], f.metadata["live"], f.metadata["speed"])
    for name, f in _sections(NodeSettings, "")}
LIVE_PARAMETERS = frozenset(_LIVE_MODEL_FIELDS) | {name for name, p in NODE_PARAMETERS.items() if p.live}
#: Speeds [m/s] whose upper bound is the model's speed ceiling (:class:`~flutter_ros.fin.envelope.Envelope`).
SPEED_PARAMETERS = tuple(name for name, p in NODE_PARAMETERS.items() if p.speed)


def model_defaults() -> dict[str, Any]:
    """Dotted model field → Table 1 default (the ROS type of each parameter follows from it)."""
    return FinConfig().to_flat_dict()


def all_parameter_defaults() -> dict[str, Any]:
    """Every parameter the node declares, with its default."""
    return {**model_defaults(), **{name: p.default for name, p in NODE_PARAMETERS.items()}}


def parameter_spec(name: str, env: Envelope | None = None) -> FieldSpec:
    """The spec of parameter ``name`` (the node's or the model's); the speeds get ``env``'s ceiling as their
    maximum."""
    spec = NODE_PARAMETERS[name].spec if name in NODE_PARAMETERS else FIELD_SPECS[name]
    if env is not None and name in SPEED_PARAMETERS:
        return dataclasses.replace(spec, maximum=env.speed_ceiling,
                                   description=f"{spec.description} (at most {env.describe_speed()})")
    return spec


def _check(name: str, value: Any, env: Envelope | None = None) -> None:
    """Raise :class:`ConfigError` unless ``value`` is allowed for ``name`` (free strings: topic names, folders)."""
    spec = parameter_spec(name, env)
    if isinstance(value, str) and spec.choices is None:
        return
    spec.check(name, value)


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
