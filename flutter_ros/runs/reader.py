"""A recorded fin run as one :class:`~flutter_ros.analysis.trajectory.Trajectory`: the fin's topics read
from a bag (:class:`flutter_ros.bag.reader.BagReader`, which knows no fin topics) into SI time series, with
the run's conditions as step functions of time and its recorded parameters.

What is read is declared with the topics (:mod:`flutter_ros.interface.topics`): every field with a ``series``.
The state topic gives the record's times and states, the flight condition its conditions, the hinge moment
and the actuator are held onto the states' times, and every other series is a signal at its own stamps
(commands on log times, as a Float64 has no stamp), merged by series name across topics.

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
from flutter_ros.fin.sampling import run_config
from flutter_ros.interface.settings import TopicNames
from flutter_ros.interface.topics import (
    ACTUATOR_STATES,
    FLIGHT_CONDITION,
    HINGE_MOMENT,
    JOINT_STATES,
    TOPICS,
    Field,
    Topic,
)
from flutter_ros.model.config import FinConfig
from flutter_ros.runs.cdr import NotLittleEndianCdr
from flutter_ros.runs.fields import FieldReader, Flat, cdr_decoder, flat_message

__all__ = ["read_fin_run", "require_fin_topics", "run_model"]

#: The topics read: those with a field that fills a series.
READ_TOPICS = tuple(t for t in TOPICS if any(f.series for f in t.fields))
#: The node's parameter that gives a condition when /fin/flight_condition was not recorded
CONDITION_PARAMETERS = {"airspeed_mps": "flight.speed", "offset": "freeplay.offset"}
#: An ``actuator`` joint in the state's JointState (a bag of another actuator model): the actuator's position
#: and rate when the bag has no actuator topic.
_STATE_ACTUATOR = (Field("position[actuator]", "rad", "actuator position", "actuator"),
                   Field("velocity[actuator]", "rad/s", "actuator rate", "actuator_rate"))

#: a log-time span [ns], both ends included
LogSpan = tuple[int, int]


class _Series:
    """One topic's series while reading: the stamps [s] and a buffer per field (``fields``), all the same length.

    ``required``: a message without the fields' joints is an error (the state), else it is skipped.
    """

    def __init__(self, topic: Topic, name: str, fields: Sequence[Field], required: bool = False) -> None:
        self.topic, self.name, self.required = topic, name, required
        self.fields = tuple(fields)
        self.reader = FieldReader(topic.type, [f.path for f in self.fields])
        self.t: array[float] = array("d")
        self.columns: list[array[float]] = [array("d") for _ in self.fields]

    def add(self, stamp_s: float, flat: Flat) -> None:
        values = self.reader.values(flat)
        if values is None:
            if self.required:
                joints = " and ".join(repr(j) for j in self.reader.joints)
                raise BagReaderError(f"{self.name} message without joints {joints}: {list(flat[0])}")
            return
        self.t.append(stamp_s)
        for column, value in zip(self.columns, values):
            column.append(value)

    def clear(self) -> None:
        self.t = array("d")
        self.columns = [array("d") for _ in self.fields]

    def arrays(self) -> dict[str, np.ndarray]:
        """``{"t": stamps, <series>: values}`` (no copy)."""
        return {"t": _np(self.t), **{f.series: _np(c) for f, c in zip(self.fields, self.columns)}}


def _np(values: array[float]) -> np.ndarray:
    return np.frombuffer(values, dtype=float) if len(values) else np.empty(0)


def _plan(names: TopicNames) -> tuple[dict[str, list[_Series]], dict[Topic, _Series], _Series]:
    """(bag topic name → the series its messages fill, each read topic's series, the state's foreign actuator
    joint): the state's JointState fills two, its own and the actuator joint if it has one."""
    plan: dict[str, list[_Series]] = {}
    by_topic = {}
    for topic in READ_TOPICS:
        name = names[topic]
        by_topic[topic] = _Series(topic, name, [f for f in topic.fields if f.series], required=topic is JOINT_STATES)
        plan.setdefault(name, []).append(by_topic[topic])
    state_actuator = _Series(JOINT_STATES, names[JOINT_STATES], _STATE_ACTUATOR)
    plan[names[JOINT_STATES]].append(state_actuator)
    return plan, by_topic, state_actuator


def _skipped(span: LogSpan | None, log_time: int, series: list[_Series]) -> bool:
    """Whether a message outside ``span`` is left out. Of the flight conditions before the span the last one is
    kept (the condition in force at its start): each one before the span replaces the one before it."""
    if span is None or span[0] <= log_time <= span[1]:
        return False
    if series[0].topic is FLIGHT_CONDITION and log_time < span[0]:
        for s in series:
            s.clear()
        return False
    return True


def _read_raw(reader: BagReader, plan: dict[str, list[_Series]], types: dict[str, str], topics: list[str],
              span: LogSpan | None) -> None:
    """Append the messages of ``topics`` decoded straight from their CDR bytes (:mod:`flutter_ros.runs.cdr`): the
    bulk of a recording, several times faster than building a message object per sample."""
    if not topics:
        return
    decoders = {topic: cdr_decoder(types[topic]) for topic in topics}
    for message in reader.raw_messages(topics):
        series = plan[message.topic]
        if span is not None and _skipped(span, message.log_time, series):
            continue
        decode = decoders[message.topic]
        assert decode is not None  # the fast topics are those with a decoder
        stamp, flat = decode(message.data)
        for s in series:
            s.add(stamp / 1e9, flat)


def _read_decoded(reader: BagReader, plan: dict[str, list[_Series]], types: dict[str, str], topics: list[str],
                  events: ParameterEventLog, span: LogSpan | None) -> None:
    """Append the messages of ``topics`` decoded the general way (rclpy or the recorded schema): the commands,
    the parameter events, and the state topics of a bag the fast path cannot read."""
    if not topics:
        return
    for message in reader.messages(topics):
        if message.topic == PARAMETER_EVENTS_TOPIC:
            events.add(message.log_time, message.msg)
            continue
        series = plan[message.topic]
        if span is not None and _skipped(span, message.log_time, series):
            continue
        stamp, flat = flat_message(types[message.topic], message.msg)
        stamp_s = (message.log_time if stamp is None else stamp) / 1e9
        for s in series:
            s.add(stamp_s, flat)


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


def require_fin_topics(path: str | Path, topics: Sequence[TopicInfo], names: TopicNames | None = None) -> None:
    """Raise unless ``topics`` (a bag's) hold the fin's state: a ``sensor_msgs/msg/JointState`` topic
    ``names[JOINT_STATES]``.

    Parameters
    ----------
    path : str or Path
        The bag, named in the message.
    topics : sequence of TopicInfo
        The bag's topics (``BagReader.info().topics``).
    names : TopicNames, optional
        The fin's topic names (default: the node's).

    Raises
    ------
    BagReaderError
        No such topic; the message lists the topics the bag has.
    """
    state = (names or TopicNames.of())[JOINT_STATES]
    if not any(topic.name == state and topic.type == JOINT_STATES.type for topic in topics):
        listing = ", ".join(f"{t.name} ({t.type})" for t in topics) or "none"
        raise BagReaderError(
            f"{path} holds none of the fin's topics (no {state} of type "
            f"{JOINT_STATES.type}); topics found: {listing}"
        )


@dataclass(frozen=True)
class _Recorded:
    """What a bag holds of the fin: each read topic's series (SI, seconds), the state's foreign actuator joint,
    the parameter history, the start values, the topics."""

    series: dict[Topic, dict[str, np.ndarray]]
    state_actuator: dict[str, np.ndarray]
    parameters: ParameterTimeline
    start_values: dict[str, Any]
    topics: tuple[TopicInfo, ...]


def _read_bag(path: str | Path, names: TopicNames, log_span: LogSpan | None) -> _Recorded:
    """Stream the fin's topics of the bag into typed buffers: the state topics straight from their CDR bytes
    where the bag is this node's encoding, everything else (and then everything) the general way."""
    with BagReader(path) as reader:
        info = reader.info()
        require_fin_topics(path, info.topics, names)
        plan, by_topic, state_actuator = _plan(names)
        types = {name: series[0].topic.type for name, series in plan.items()}
        found = [t.name for t in info.topics if t.name in plan and t.type == types[t.name]]
        fast = [name for name in found if cdr_decoder(types[name]) is not None]
        others = [name for name in found if name not in fast]
        events = ParameterEventLog()
        try:
            _read_raw(reader, plan, types, fast, log_span)
        except (NotLittleEndianCdr, struct.error, UnicodeDecodeError):  # not this node's encoding: the general way
            for name in fast:
                for s in plan[name]:
                    s.clear()
            others = found
        if any(t.name == PARAMETER_EVENTS_TOPIC for t in info.topics):
            others = [*others, PARAMETER_EVENTS_TOPIC]
        _read_decoded(reader, plan, types, others, events, log_span)
        parameters = reader.parameters()
    return _Recorded({topic: s.arrays() for topic, s in by_topic.items()}, state_actuator.arrays(),
                     events.timeline(parameters), parameters, tuple(info.topics))


def _at(t: np.ndarray, own_t: np.ndarray, values: np.ndarray) -> np.ndarray:
    """``values`` at their stamps ``own_t`` onto ``t``: themselves when the stamps are ``t``'s, else linearly
    interpolated."""
    if own_t.shape == t.shape and np.array_equal(own_t, t):
        return values
    return np.interp(t, own_t, values)


def _hinge_moment(state: dict[str, np.ndarray], hinge: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """(its own stamps, the moment at the state stamps) [s, N·m]: /fin/hinge_moment (interpolated onto the state
    stamps if they differ), or the beta joint's effort when that topic was not recorded."""
    if hinge["t"].size == 0:
        return state["t"], state["hinge_moment"]
    return hinge["t"], _at(state["t"], hinge["t"], hinge["hinge_moment"])


def _conditions(flight: dict[str, np.ndarray], timeline: ParameterTimeline,
                log_span: LogSpan | None) -> dict[str, StepFunction]:
    """Every recorded parameter as a step function of time, and the flight conditions (from
    /fin/flight_condition, else from the parameters that set them)."""
    conditions = _parameter_conditions(timeline)
    if log_span is not None:  # the parameters are on log times
        conditions = {name: function.restricted(log_span[0] / 1e9, log_span[1] / 1e9)
                      for name, function in conditions.items()}
    if flight["t"].size:
        for f in FLIGHT_CONDITION.fields:
            if f.series:
                conditions[f.series] = StepFunction.from_samples(flight["t"], flight[f.series])
    else:
        for name, parameter in CONDITION_PARAMETERS.items():
            if parameter in conditions:
                conditions[name] = conditions[parameter]
    return conditions


#: The topics the record uses itself (times and states, conditions, moment and actuator at the states' times);
#: every other read series is a signal at its own stamps.
_RECORD_TOPICS = (JOINT_STATES, FLIGHT_CONDITION, HINGE_MOMENT, ACTUATOR_STATES)


def _signals(recorded: _Recorded, hinge_t: np.ndarray,
             hinge_at_t: np.ndarray) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The series at their own stamps: the hinge moment as recorded, every other topic's (the commands: those of
    one name merged by receive time), and the actuator's position and rate at the state stamps (its own topic,
    else a joint of the state's)."""
    series, state = recorded.series, recorded.series[JOINT_STATES]
    hinge = series[HINGE_MOMENT]
    signals = {"hinge_moment": (hinge_t, hinge["hinge_moment"] if hinge["t"].size else hinge_at_t)}
    merged: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    for topic in READ_TOPICS:
        if topic not in _RECORD_TOPICS:
            for f in topic.fields:
                if f.series:
                    merged.setdefault(f.series, []).append((series[topic]["t"], series[topic][f.series]))
    for name, parts in merged.items():
        times, values = np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])
        order = np.argsort(times, kind="stable")
        signals[name] = (times[order], values[order])
    t, actuator = state["t"], series[ACTUATOR_STATES]
    if t.size and actuator["t"].size:  # the actuator's own topic
        for f in ACTUATOR_STATES.fields:
            if f.series:
                signals[f.series] = (t, _at(t, actuator["t"], actuator[f.series]))
    elif t.size and recorded.state_actuator["t"].size == t.size:  # an actuator joint in the state's JointState
        for f in _STATE_ACTUATOR:
            signals[f.series] = (t, recorded.state_actuator[f.series])
    return signals


def read_fin_run(path: str | Path, *, names: TopicNames | None = None,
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
    names : TopicNames, optional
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
        The bag is unreadable or unfinished, or it has no JointState topic ``names[JOINT_STATES]`` (the
        message names the topics it has).
    """
    recorded = _read_bag(path, names or TopicNames.of(), log_span)
    state = recorded.series[JOINT_STATES]
    t = state["t"]
    hinge_t, hinge_at_t = _hinge_moment(state, recorded.series[HINGE_MOMENT])
    conditions = _conditions(recorded.series[FLIGHT_CONDITION], recorded.parameters, log_span)
    held = {name: conditions[name].at(t) if name in conditions and t.size else None
            for name in ("airspeed_mps", "offset")}
    return Trajectory.from_fin_arrays(
        t, state["alpha"], state["alpha_rate"], state["beta"], state["beta_rate"], hinge_at_t,
        airspeed_mps=_numeric(held["airspeed_mps"]), offset=_numeric(held["offset"]),
        signals=_signals(recorded, hinge_t, hinge_at_t), conditions=ConditionHistory(conditions),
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
