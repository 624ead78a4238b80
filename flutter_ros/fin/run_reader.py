"""A recorded fin run as arrays: the fin's topics read from a bag (:class:`flutter_ros.bag.reader.BagReader`,
which knows no fin topics) into SI time series, with the run's model and state rate.

Memory stays at 8 bytes per recorded value: the series are streamed from the bag into typed buffers
(``array('d')``), never Python lists of floats, and become numpy arrays without a copy.
"""

from __future__ import annotations

import struct
from array import array
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from flutter_ros.bag.errors import BagReaderError
from flutter_ros.bag.reader import BagReader, TopicInfo
from flutter_ros.fin import state_cdr
from flutter_ros.fin.sampling import run_config
from flutter_ros.fin.state_cdr import JOINT_STATE, VECTOR3_STAMPED, WRENCH_STAMPED, NotLittleEndianCdr
from flutter_ros.model.config import FinConfig
from flutter_ros.ros import topics as node_topics

__all__ = ["FinSeries", "FinTopicNames", "read_fin_series"]


@dataclass(frozen=True)
class FinTopicNames:
    """The node's topic names (defaults of docs/INTERFACES.md)."""

    joint_states: str = node_topics.JOINT_STATES.name
    hinge_moment: str = node_topics.HINGE_MOMENT.name
    flight_condition: str = node_topics.FLIGHT_CONDITION.name
    actuator_states: str = node_topics.ACTUATOR_STATES.name
    speed_cmd: str = node_topics.SPEED_CMD.name
    offset_cmd: str = node_topics.OFFSET_CMD.name
    controller_commands: str = node_topics.COMMANDS.name


@dataclass(frozen=True)
class FinSeries:
    """The fin's recorded time series, SI units and radians (docs/INTERFACES.md, "Bag reader").

    ``t`` are the /fin/joint_states stamps [s]; ``alpha``, ``beta`` [rad] and ``alpha_dot``,
    ``beta_dot`` [rad/s] are sampled there. ``hinge_moment`` [N·m] is sampled at ``t`` too: the
    /fin/hinge_moment ``torque.y`` (linearly interpolated if its stamps ``hinge_moment_t`` differ
    from ``t``), or the beta joint effort when that topic was not recorded. ``speed`` [m/s] and
    ``offset`` [rad] come from /fin/flight_condition (header stamps), the commands from
    /fin/speed_cmd, /fin/offset_cmd and /fin_controller/commands ``data[0]`` (log times, since
    Float64 has no stamp). ``actuator`` [rad] and ``actuator_rate`` [rad/s] are the actuator's actual
    position and rate at ``t``: the ``fin_actuator`` joint of /fin/actuator/joint_states (interpolated if its
    stamps differ from ``t``), or an ``actuator`` joint of the state's JointState; empty in bags without either.
    ``parameters`` are the run's recorded parameters (may be empty),
    ``topics`` every topic found in the bag.
    """

    t: np.ndarray
    alpha: np.ndarray
    alpha_dot: np.ndarray
    beta: np.ndarray
    beta_dot: np.ndarray
    hinge_moment: np.ndarray
    hinge_moment_t: np.ndarray
    speed_t: np.ndarray
    speed: np.ndarray
    offset_t: np.ndarray
    offset: np.ndarray
    speed_cmd_t: np.ndarray
    speed_cmd: np.ndarray
    offset_cmd_t: np.ndarray
    offset_cmd: np.ndarray
    parameters: Mapping[str, Any]
    topics: tuple[TopicInfo, ...]
    actuator: np.ndarray = field(default_factory=lambda: np.empty(0))
    actuator_rate: np.ndarray = field(default_factory=lambda: np.empty(0))

    @property
    def state_rate(self) -> float:
        """The states' rate [Hz]: 1 / median stamp spacing (NaN with fewer than two states)."""
        if self.t.size < 2:
            return float("nan")
        return float(1.0 / np.median(np.diff(self.t)))

    def config(self) -> FinConfig | None:
        """The run's model from its recorded parameters (:func:`flutter_ros.fin.sampling.run_config`)."""
        return run_config(self.parameters)


def _stamp_s(msg: Any) -> float:
    return (msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec) / 1e9  # one rounding


def _np(values: array[float]) -> np.ndarray:
    return np.frombuffer(values, dtype=float) if len(values) else np.empty(0)


def _joint_index(joints: tuple[str, ...], topic: str) -> tuple[int, int, int]:
    try:
        a, b = joints.index("alpha"), joints.index("beta")
    except ValueError:
        raise BagReaderError(f"{topic} message without joints 'alpha' and 'beta': {list(joints)}") from None
    return a, b, joints.index("actuator") if "actuator" in joints else -1


def _read_states_raw(reader: BagReader, topics: list[str], names: FinTopicNames,
                     series: dict[str, array[float]]) -> None:
    """Append the state topics decoded straight from their CDR bytes (:mod:`flutter_ros.fin.state_cdr`)."""
    if not topics:
        return
    joints_seen: tuple[str, ...] | None = None
    index = (0, 0, -1)
    t, alpha, beta, alpha_dot, beta_dot, effort_beta = (series[k] for k in (
        "t", "alpha", "beta", "alpha_dot", "beta_dot", "effort_beta"))
    nan = float("nan")
    for message in reader.raw_messages(topics):
        if message.topic == names.joint_states:
            stamp, joints, position, velocity, effort = state_cdr.joint_state(message.data)
            if joints != joints_seen:
                index = _joint_index(joints, names.joint_states)
                joints_seen = joints
            a, b, act = index
            t.append(stamp / 1e9)
            alpha.append(position[a])
            beta.append(position[b])
            alpha_dot.append(velocity[a])
            beta_dot.append(velocity[b])
            effort_beta.append(effort[b] if len(effort) > b else nan)
            if act >= 0:
                series["actuator"].append(position[act])
                series["actuator_rate"].append(velocity[act])
        elif message.topic == names.actuator_states:
            stamp, joints, position, velocity, _ = state_cdr.joint_state(message.data)
            if node_topics.ACTUATOR_JOINT in joints:
                k = joints.index(node_topics.ACTUATOR_JOINT)
                series["act_t"].append(stamp / 1e9)
                series["act"].append(position[k])
                series["act_rate"].append(velocity[k])
        elif message.topic == names.hinge_moment:
            stamp, wrench = state_cdr.wrench_stamped(message.data)
            series["hinge_t"].append(stamp / 1e9)
            series["hinge"].append(wrench[4])
        else:
            stamp, vector = state_cdr.vector3_stamped(message.data)
            series["speed_t"].append(stamp / 1e9)
            series["speed"].append(vector[0])
            series["offset_t"].append(stamp / 1e9)
            series["offset"].append(vector[2])


def _read_decoded(reader: BagReader, topics: list[str], names: FinTopicNames,
                  series: dict[str, array[float]]) -> None:
    """Append the messages of ``topics``, decoded the general way (rclpy or the recorded schema)."""
    joints_seen: tuple[str, ...] | None = None
    index = (0, 0, -1)
    for message in reader.messages(topics):
        msg = message.msg
        if message.topic == names.joint_states:
            joints = tuple(msg.name)
            if joints != joints_seen:
                index = _joint_index(joints, names.joint_states)
                joints_seen = joints
            a, b, act = index
            series["t"].append(_stamp_s(msg))
            series["alpha"].append(msg.position[a])
            series["beta"].append(msg.position[b])
            series["alpha_dot"].append(msg.velocity[a])
            series["beta_dot"].append(msg.velocity[b])
            series["effort_beta"].append(msg.effort[b] if len(msg.effort) > b else np.nan)
            if act >= 0:
                series["actuator"].append(msg.position[act])
                series["actuator_rate"].append(msg.velocity[act])
        elif message.topic == names.actuator_states:
            if node_topics.ACTUATOR_JOINT in msg.name:
                k = list(msg.name).index(node_topics.ACTUATOR_JOINT)
                series["act_t"].append(_stamp_s(msg))
                series["act"].append(msg.position[k])
                series["act_rate"].append(msg.velocity[k])
        elif message.topic == names.hinge_moment:
            series["hinge_t"].append(_stamp_s(msg))
            series["hinge"].append(msg.wrench.torque.y)
        elif message.topic == names.flight_condition:
            stamp = _stamp_s(msg)
            series["speed_t"].append(stamp)
            series["speed"].append(msg.vector.x)
            series["offset_t"].append(stamp)
            series["offset"].append(msg.vector.z)
        elif message.topic == names.speed_cmd:
            series["speed_cmd_t"].append(message.log_time / 1e9)
            series["speed_cmd"].append(msg.data)
        elif message.topic == names.offset_cmd or (message.topic == names.controller_commands and len(msg.data)):
            series["offset_cmd_t"].append(message.log_time / 1e9)
            series["offset_cmd"].append(msg.data if message.topic == names.offset_cmd else msg.data[0])


def read_fin_series(path: str | Path, *, names: FinTopicNames | None = None) -> FinSeries:
    """The fin's time series from a bag (ours or any rosbag2 MCAP bag holding the fin's topics).

    Raises:
        BagReaderError: the bag is unreadable or unfinished, or it has no JointState topic
            ``names.joint_states`` (the message names the topics it has).
    """
    names = names or FinTopicNames()
    with BagReader(path) as reader:
        info = reader.info()
        found = {topic.name: topic for topic in info.topics}
        joint_topic = found.get(names.joint_states)
        if joint_topic is None or joint_topic.type != "sensor_msgs/msg/JointState":
            listing = ", ".join(f"{t.name} ({t.type})" for t in info.topics) or "none"
            raise BagReaderError(
                f"{path} holds none of the fin's topics (no {names.joint_states} of type "
                f"sensor_msgs/msg/JointState); topics found: {listing}"
            )
        wanted = [
            names.joint_states, names.hinge_moment, names.flight_condition, names.actuator_states,
            names.speed_cmd, names.offset_cmd, names.controller_commands,
        ]
        series: dict[str, array[float]] = {key: array("d") for key in (
            "t", "alpha", "alpha_dot", "beta", "beta_dot", "effort_beta", "hinge_t", "hinge",
            "speed_t", "speed", "offset_t", "offset", "speed_cmd_t", "speed_cmd", "offset_cmd_t", "offset_cmd",
            "actuator", "actuator_rate", "act_t", "act", "act_rate",
        )}
        state_topics = {names.joint_states: JOINT_STATE, names.hinge_moment: WRENCH_STAMPED,
                        names.flight_condition: VECTOR3_STAMPED, names.actuator_states: JOINT_STATE}
        fast = [t for t, type_name in state_topics.items() if t in found and found[t].type == type_name]
        others = [topic for topic in wanted if topic in found and topic not in fast]
        try:
            _read_states_raw(reader, fast, names, series)
        except (NotLittleEndianCdr, struct.error, UnicodeDecodeError):
            for key in ("t", "alpha", "alpha_dot", "beta", "beta_dot", "effort_beta", "hinge_t", "hinge",
                        "speed_t", "speed", "offset_t", "offset", "actuator", "actuator_rate", "act_t", "act",
                        "act_rate"):
                series[key] = array("d")
            others = [topic for topic in wanted if topic in found]
        if others:
            _read_decoded(reader, others, names, series)
        parameters = reader.parameters()

    arrays = {key: _np(values) for key, values in series.items()}
    t = arrays["t"]
    hinge_t, hinge = arrays["hinge_t"], arrays["hinge"]
    if hinge_t.size == 0:
        hinge_t, hinge_at_t = t, arrays["effort_beta"]
    elif hinge_t.shape == t.shape and np.array_equal(hinge_t, t):
        hinge_at_t = hinge
    else:
        hinge_at_t = np.interp(t, hinge_t, hinge)
    offset_cmd_t = arrays["offset_cmd_t"]
    order = np.argsort(offset_cmd_t, kind="stable")  # two command topics, merged by receive time
    actuator = arrays["actuator"] if arrays["actuator"].size == t.size else np.empty(0)
    actuator_rate = arrays["actuator_rate"] if arrays["actuator_rate"].size == t.size else np.empty(0)
    act_t = arrays["act_t"]
    if act_t.size and t.size:
        same = act_t.shape == t.shape and np.array_equal(act_t, t)
        actuator = arrays["act"] if same else np.interp(t, act_t, arrays["act"])
        actuator_rate = arrays["act_rate"] if same else np.interp(t, act_t, arrays["act_rate"])
    return FinSeries(
        t=t,
        alpha=arrays["alpha"],
        alpha_dot=arrays["alpha_dot"],
        beta=arrays["beta"],
        beta_dot=arrays["beta_dot"],
        hinge_moment=hinge_at_t,
        hinge_moment_t=hinge_t,
        speed_t=arrays["speed_t"],
        speed=arrays["speed"],
        offset_t=arrays["offset_t"],
        offset=arrays["offset"],
        speed_cmd_t=arrays["speed_cmd_t"],
        speed_cmd=arrays["speed_cmd"],
        offset_cmd_t=offset_cmd_t[order],
        offset_cmd=arrays["offset_cmd"][order],
        parameters=parameters,
        topics=info.topics,
        actuator=actuator,
        actuator_rate=actuator_rate,
    )
