"""A recorded fin run as one :class:`~flutter_ros.analysis.trajectory.Trajectory`: the fin's topics read
from a bag (:class:`flutter_ros.bag.reader.BagReader`, which knows no fin topics) into SI time series, with
the run's conditions as step functions of time and its recorded parameters.

Memory stays at 8 bytes per recorded value: the series are streamed from the bag into typed buffers
(``array('d')``), never Python lists of floats, and become numpy arrays without a copy.
"""

from __future__ import annotations

import math
import struct
from array import array
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flutter_ros.analysis.conditions import ConditionHistory, StepFunction
from flutter_ros.analysis.trajectory import Trajectory
from flutter_ros.bag.errors import BagReaderError
from flutter_ros.bag.parameters import PARAMETER_EVENTS_TOPIC, ParameterEventLog, ParameterTimeline
from flutter_ros.bag.reader import BagReader, TopicInfo
from flutter_ros.fin import state_cdr
from flutter_ros.fin import topics as node_topics
from flutter_ros.fin.sampling import run_config
from flutter_ros.fin.state_cdr import JOINT_STATE, VECTOR3_STAMPED, WRENCH_STAMPED, NotLittleEndianCdr
from flutter_ros.model.config import FinConfig

__all__ = ["FinTopicNames", "read_fin_run", "require_fin_topics", "run_model"]

#: the conditions read from /fin/flight_condition: name -> Vector3Stamped field
FLIGHT_CONDITIONS = {"airspeed_mps": "x", "speed_nd": "y", "offset": "z"}
#: the node's parameter that gives a condition when /fin/flight_condition was not recorded
CONDITION_PARAMETERS = {"airspeed_mps": "flight.speed", "offset": "freeplay.offset"}


@dataclass(frozen=True)
class FinTopicNames:
    """The node's topic names (defaults of docs/INTERFACES.md): ``joint_states``, ``hinge_moment``,
    ``flight_condition``, ``actuator_states``, ``speed_cmd``, ``offset_cmd`` and ``controller_commands``
    (the controller's Float64MultiArray, whose ``data[0]`` counts as an offset command)."""

    joint_states: str = node_topics.JOINT_STATES.name
    hinge_moment: str = node_topics.HINGE_MOMENT.name
    flight_condition: str = node_topics.FLIGHT_CONDITION.name
    actuator_states: str = node_topics.ACTUATOR_STATES.name
    speed_cmd: str = node_topics.SPEED_CMD.name
    offset_cmd: str = node_topics.OFFSET_CMD.name
    controller_commands: str = node_topics.COMMANDS.name


def _stamp_s(msg: Any) -> float:
    return (msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec) / 1e9  # one rounding


def _np(values: array[float]) -> np.ndarray:
    return np.frombuffer(values, dtype=float) if len(values) else np.empty(0)

#: the series the state topics fill (emptied again when their fast decoding has to give way)
_STATE_SERIES = ("t", "alpha", "alpha_rate", "beta", "beta_rate", "effort_beta", "hinge_t", "hinge", "flight_t",
                 "airspeed_mps", "speed_nd", "offset", "actuator", "actuator_rate", "actuator_joint_t",
                 "actuator_joint", "actuator_joint_rate")
#: every series read from a bag: the state topics' and the commands' (on log times)
_SERIES = (*_STATE_SERIES, "speed_cmd_t", "speed_cmd", "offset_cmd_t", "offset_cmd")


def _joint_index(joints: tuple[str, ...], topic: str) -> tuple[int, int, int]:
    """Positions of α, β and the optional ``actuator`` joint in a JointState's names."""
    try:
        a, b = joints.index("alpha"), joints.index("beta")
    except ValueError:
        raise BagReaderError(f"{topic} message without joints 'alpha' and 'beta': {list(joints)}") from None
    return a, b, joints.index("actuator") if "actuator" in joints else -1


def _append_joint_state(series: dict[str, array[float]], index: tuple[int, int, int], stamp_s: float,
                        position: Any, velocity: Any, effort: Any) -> None:
    a, b, act = index
    series["t"].append(stamp_s)
    series["alpha"].append(position[a])
    series["beta"].append(position[b])
    series["alpha_rate"].append(velocity[a])
    series["beta_rate"].append(velocity[b])
    series["effort_beta"].append(effort[b] if len(effort) > b else math.nan)
    if act >= 0:
        series["actuator"].append(position[act])
        series["actuator_rate"].append(velocity[act])


def _append_actuator_joint(series: dict[str, array[float]], stamp_s: float, joints: Any, position: Any,
                           velocity: Any) -> None:
    if node_topics.ACTUATOR_JOINT in joints:
        k = list(joints).index(node_topics.ACTUATOR_JOINT)
        series["actuator_joint_t"].append(stamp_s)
        series["actuator_joint"].append(position[k])
        series["actuator_joint_rate"].append(velocity[k])


#: a log-time span [ns], both ends included
LogSpan = tuple[int, int]


def _skipped(span: LogSpan | None, log_time: int, topic: str, names: FinTopicNames,
             series: dict[str, array[float]]) -> bool:
    """Whether a message outside ``span`` is left out. The parameter events are all kept (the parameters'
    history from the start record), and of the flight conditions before the span the last one (the condition
    in force at its start): each one before the span replaces the one before it."""
    if span is None or span[0] <= log_time <= span[1] or topic == PARAMETER_EVENTS_TOPIC:
        return False
    if topic == names.flight_condition and log_time < span[0]:
        for key in ("flight_t", *FLIGHT_CONDITIONS):
            del series[key][:]
        return False
    return True


def _read_states_raw(reader: BagReader, topics: list[str], names: FinTopicNames,
                     series: dict[str, array[float]], span: LogSpan | None) -> None:
    """Append the state topics decoded straight from their CDR bytes (:mod:`flutter_ros.fin.state_cdr`):
    the bulk of a recording, several times faster than building a message object per sample."""
    if not topics:
        return
    joints_seen: tuple[str, ...] | None = None
    index = (0, 0, -1)
    for message in reader.raw_messages(topics):
        if span is not None and _skipped(span, message.log_time, message.topic, names, series):
            continue
        if message.topic == names.joint_states:
            stamp, joints, position, velocity, effort = state_cdr.joint_state(message.data)
            if joints != joints_seen:
                index, joints_seen = _joint_index(joints, names.joint_states), joints
            _append_joint_state(series, index, stamp / 1e9, position, velocity, effort)
        elif message.topic == names.actuator_states:
            stamp, joints, position, velocity, _ = state_cdr.joint_state(message.data)
            _append_actuator_joint(series, stamp / 1e9, joints, position, velocity)
        elif message.topic == names.hinge_moment:
            stamp, wrench = state_cdr.wrench_stamped(message.data)
            series["hinge_t"].append(stamp / 1e9)
            series["hinge"].append(wrench[4])  # torque.y
        else:
            stamp, vector = state_cdr.vector3_stamped(message.data)
            series["flight_t"].append(stamp / 1e9)
            for name, component in FLIGHT_CONDITIONS.items():
                series[name].append(vector["xyz".index(component)])


def _read_decoded(reader: BagReader, topics: list[str], names: FinTopicNames, series: dict[str, array[float]],
                  events: ParameterEventLog, span: LogSpan | None) -> None:
    """Append the messages of ``topics`` decoded the general way (rclpy or the recorded schema): the
    commands, the parameter events, and the state topics of a bag the fast path cannot read."""
    if not topics:
        return
    joints_seen: tuple[str, ...] | None = None
    index = (0, 0, -1)
    for message in reader.messages(topics):
        if span is not None and _skipped(span, message.log_time, message.topic, names, series):
            continue
        msg = message.msg
        if message.topic == names.joint_states:
            joints = tuple(msg.name)
            if joints != joints_seen:
                index, joints_seen = _joint_index(joints, names.joint_states), joints
            _append_joint_state(series, index, _stamp_s(msg), msg.position, msg.velocity, msg.effort)
        elif message.topic == names.actuator_states:
            _append_actuator_joint(series, _stamp_s(msg), msg.name, msg.position, msg.velocity)
        elif message.topic == names.hinge_moment:
            series["hinge_t"].append(_stamp_s(msg))
            series["hinge"].append(msg.wrench.torque.y)
        elif message.topic == names.flight_condition:
            series["flight_t"].append(_stamp_s(msg))
            for name, component in FLIGHT_CONDITIONS.items():
                series[name].append(getattr(msg.vector, component))
        elif message.topic == names.speed_cmd:
            series["speed_cmd_t"].append(message.log_time / 1e9)
            series["speed_cmd"].append(msg.data)
        elif message.topic == names.offset_cmd or (message.topic == names.controller_commands and len(msg.data)):
            series["offset_cmd_t"].append(message.log_time / 1e9)
            series["offset_cmd"].append(msg.data if message.topic == names.offset_cmd else msg.data[0])
        elif message.topic == PARAMETER_EVENTS_TOPIC:
            events.add(message.log_time, msg)


def run_model(run: Trajectory) -> FinConfig | None:
    """The model a read run was recorded with (:func:`flutter_ros.fin.sampling.run_config` of its
    ``metadata["parameters"]``); None for a bag without the model's parameters."""
    return run_config(run.metadata.get("parameters", {}))


def _parameter_conditions(timeline: ParameterTimeline) -> dict[str, StepFunction]:
    """Each recorded parameter as a step function of time [s of the node's clock]; a parameter changed by
    another node of the same bag but not recorded at start is left out when a start record exists."""
    functions = {}
    names = set(timeline.initial) | (set() if timeline.initial else set(timeline.changes))
    for name in sorted(names):
        times, values = timeline.steps(name)
        if name not in timeline.initial:
            times, values = times[1:], values[1:]
        seconds = [-math.inf if t is None else t / 1e9 for t in times]
        if seconds and all(isinstance(v, (bool, int, float, str)) for v in values):
            functions[name] = StepFunction(np.asarray(seconds), np.asarray(values))
    return functions


def require_fin_topics(path: str | Path, topics: Sequence[TopicInfo], names: FinTopicNames | None = None) -> None:
    """Raise unless ``topics`` (a bag's) hold the fin's state: a ``sensor_msgs/msg/JointState`` topic
    ``names.joint_states``.

    Parameters
    ----------
    path : str or Path
        The bag, named in the message.
    topics : sequence of TopicInfo
        The bag's topics (``BagReader.info().topics``).
    names : FinTopicNames, optional
        The fin's topic names (default: the node's).

    Raises
    ------
    BagReaderError
        No such topic; the message lists the topics the bag has.
    """
    names = names or FinTopicNames()
    if not any(topic.name == names.joint_states and topic.type == "sensor_msgs/msg/JointState" for topic in topics):
        listing = ", ".join(f"{t.name} ({t.type})" for t in topics) or "none"
        raise BagReaderError(
            f"{path} holds none of the fin's topics (no {names.joint_states} of type "
            f"sensor_msgs/msg/JointState); topics found: {listing}"
        )


@dataclass(frozen=True)
class _Recorded:
    """What a bag holds of the fin: its series (SI, seconds), the parameter history, the start values, the topics."""

    series: dict[str, np.ndarray]
    parameters: ParameterTimeline
    start_values: dict[str, Any]
    topics: tuple[TopicInfo, ...]


def _read_bag(path: str | Path, names: FinTopicNames, log_span: LogSpan | None) -> _Recorded:
    """Stream the fin's topics of the bag into typed buffers: the state topics straight from their CDR bytes
    where the bag is this node's encoding, everything else (and then everything) the general way."""
    with BagReader(path) as reader:
        info = reader.info()
        found = {topic.name: topic for topic in info.topics}
        require_fin_topics(path, info.topics, names)
        wanted = [
            names.joint_states, names.hinge_moment, names.flight_condition, names.actuator_states,
            names.speed_cmd, names.offset_cmd, names.controller_commands, PARAMETER_EVENTS_TOPIC,
        ]
        series: dict[str, array[float]] = {key: array("d") for key in _SERIES}
        events = ParameterEventLog()
        state_topics = {names.joint_states: JOINT_STATE, names.hinge_moment: WRENCH_STAMPED,
                        names.flight_condition: VECTOR3_STAMPED, names.actuator_states: JOINT_STATE}
        fast = [topic for topic, type_name in state_topics.items() if topic in found and found[topic].type == type_name]
        others = [topic for topic in wanted if topic in found and topic not in fast]
        try:
            _read_states_raw(reader, fast, names, series, log_span)
        except (NotLittleEndianCdr, struct.error, UnicodeDecodeError):  # not this node's encoding: the general way
            for key in _STATE_SERIES:
                series[key] = array("d")
            others = [topic for topic in wanted if topic in found]
        _read_decoded(reader, others, names, series, events, log_span)
        parameters = reader.parameters()
    return _Recorded({key: _np(values) for key, values in series.items()}, events.timeline(parameters), parameters,
                     tuple(info.topics))


def _hinge_moment(series: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """(its own stamps, the moment at the state stamps) [s, N·m]: /fin/hinge_moment (interpolated onto the state
    stamps if they differ), or the beta joint's effort when that topic was not recorded."""
    t, hinge_t, hinge = series["t"], series["hinge_t"], series["hinge"]
    if hinge_t.size == 0:
        return t, series["effort_beta"]
    if hinge_t.shape == t.shape and np.array_equal(hinge_t, t):
        return hinge_t, hinge
    return hinge_t, np.interp(t, hinge_t, hinge)


def _conditions(series: dict[str, np.ndarray], timeline: ParameterTimeline,
                log_span: LogSpan | None) -> dict[str, StepFunction]:
    """Every recorded parameter as a step function of time, and the flight conditions (from
    /fin/flight_condition, else from the parameters that set them)."""
    conditions = _parameter_conditions(timeline)
    if log_span is not None:  # the parameters are on log times
        conditions = {name: function.restricted(log_span[0] / 1e9, log_span[1] / 1e9)
                      for name, function in conditions.items()}
    if series["flight_t"].size:
        for name in FLIGHT_CONDITIONS:
            conditions[name] = StepFunction.from_samples(series["flight_t"], series[name])
    else:
        for name, parameter in CONDITION_PARAMETERS.items():
            if parameter in conditions:
                conditions[name] = conditions[parameter]
    return conditions


def _signals(series: dict[str, np.ndarray], hinge_t: np.ndarray,
             hinge_at_t: np.ndarray) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The series at their own stamps: the hinge moment as recorded, the commands (merged by receive time) and
    the actuator's position and rate at the state stamps (its own topic, else a joint of the state's)."""
    t = series["t"]
    order = np.argsort(series["offset_cmd_t"], kind="stable")  # two command topics, merged by receive time
    signals = {
        "hinge_moment": (hinge_t, series["hinge"] if series["hinge_t"].size else hinge_at_t),
        "speed_cmd": (series["speed_cmd_t"], series["speed_cmd"]),
        "offset_cmd": (series["offset_cmd_t"][order], series["offset_cmd"][order]),
    }
    actuator_t = series["actuator_joint_t"]
    if t.size and actuator_t.size:  # the actuator's own topic
        same = actuator_t.shape == t.shape and np.array_equal(actuator_t, t)
        for key, values in (("actuator", series["actuator_joint"]), ("actuator_rate", series["actuator_joint_rate"])):
            signals[key] = (t, values if same else np.interp(t, actuator_t, values))
    elif t.size and series["actuator"].size == t.size:  # an actuator joint in the state's JointState
        signals["actuator"] = (t, series["actuator"])
        signals["actuator_rate"] = (t, series["actuator_rate"])
    return signals


def read_fin_run(path: str | Path, *, names: FinTopicNames | None = None,
                 log_span: LogSpan | None = None) -> Trajectory:
    """The fin's run from a bag (ours or any rosbag2 MCAP bag holding the fin's topics), SI units and radians.

    The record (docs/INTERFACES.md, "Bag reader"): ``t`` are the /fin/joint_states stamps [s]; the states
    (α, β [rad], α̇, β̇ [rad/s]) are sampled there. ``hinge_moment`` [N·m] is at ``t`` too: the
    /fin/hinge_moment ``torque.y`` (linearly interpolated if its stamps differ from ``t``), or the beta
    joint effort when that topic was not recorded; ``airspeed_mps`` and ``offset`` [rad] are the conditions
    held onto ``t``.

    ``conditions`` are step functions of time: ``airspeed_mps``, ``speed_nd`` and ``offset`` from
    /fin/flight_condition (header stamps; without that topic, from the ``flight.speed`` and
    ``freeplay.offset`` parameters), and every recorded parameter under its own name (``flight.speed``,
    ``freeplay.half_width``, ...), from the start record and the changes on /parameter_events (log times,
    the node's clock). ``signals`` hold the series at their own stamps: ``hinge_moment`` (as recorded),
    ``speed_cmd`` [m/s] and ``offset_cmd`` [rad] (/fin/speed_cmd, /fin/offset_cmd and
    /fin_controller/commands ``data[0]``, on log times since Float64 has no stamp), and ``actuator`` [rad]
    and ``actuator_rate`` [rad/s], the actuator's actual position and rate at ``t``: the ``fin_actuator``
    joint of /fin/actuator/joint_states (interpolated if its stamps differ from ``t``), or an ``actuator``
    joint of the state's JointState; absent in bags without either.
    ``metadata`` has ``parameters`` (the recorded start values), ``topics`` (every topic of the bag),
    ``bag`` (the path) and ``log_span``.

    With ``log_span`` the record is of a part of the bag (what a replay of that part publishes): the states,
    moments, actuator and commands from the messages logged within the span only, and the conditions
    restricted to it: each in force at the span's start (the last flight condition logged before it, the
    parameters' history from the start record), then their changes within the span.

    Parameters
    ----------
    path : str or Path
        Bag directory or ``.mcap`` file.
    names : FinTopicNames, optional
        The fin's topic names in the bag (default: the node's).
    log_span : (int, int), optional
        ``(start, end)`` log times [ns], both included (default: the whole bag).

    Returns
    -------
    Trajectory
        The run in SI units (``units="si"``).

    Raises
    ------
    BagReaderError
        The bag is unreadable or unfinished, or it has no JointState topic ``names.joint_states`` (the
        message names the topics it has).
    """
    recorded = _read_bag(path, names or FinTopicNames(), log_span)
    series = recorded.series
    t = series["t"]
    hinge_t, hinge_at_t = _hinge_moment(series)
    conditions = _conditions(series, recorded.parameters, log_span)
    held = {name: conditions[name].at(t) if name in conditions and t.size else None
            for name in ("airspeed_mps", "offset")}
    return Trajectory.from_fin_arrays(
        t, series["alpha"], series["alpha_rate"], series["beta"], series["beta_rate"], hinge_at_t,
        airspeed_mps=_numeric(held["airspeed_mps"]), offset=_numeric(held["offset"]),
        signals=_signals(series, hinge_t, hinge_at_t), conditions=ConditionHistory(conditions),
        metadata={"parameters": recorded.start_values, "topics": recorded.topics, "bag": Path(path),
                  "log_span": log_span},
    )


def _numeric(values: Any) -> np.ndarray | None:
    if values is None:
        return None
    try:
        return np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        return None
