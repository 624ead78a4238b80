"""A :class:`FinSample` as the node's messages, serialized once (the same CDR bytes are published and
recorded): JointState (joints ``alpha``, ``beta``), WrenchStamped (hinge moment), Vector3Stamped
(flight condition), the actuator's JointState (joint ``fin_actuator``) and the /clock message, each packed
by a :class:`FixedCdr` (the run reader decodes them: :mod:`flutter_ros.runs.cdr`).
"""

from __future__ import annotations

import importlib
import struct
from collections.abc import Callable

from builtin_interfaces.msg import Time

from flutter_ros.fin.simulation import FinSample
from flutter_ros.interface.topics import (
    ACTUATOR_JOINT,
    ACTUATOR_STATES,
    FLIGHT_CONDITION,
    HINGE_MOMENT,
    JOINT_NAMES,
    JOINT_STATES,
    Topic,
)

__all__ = ["BODY_FRAME", "HINGE_FRAME", "FixedCdr", "StateEncoder", "joint_state_encoder", "message_class",
           "stamp", "stamped_vector_encoder", "time_encoder"]

#: Frames (docs/node.md): x forward, y to starboard along the hinge axis (+y rotation: nose / leading edge
#: up), z down.
HINGE_FRAME = "fin_hinge"
BODY_FRAME = "fin_body"

_CDR_LE = b"\x00\x01"
_U32 = struct.Struct("<I")


def stamp(ns: int) -> Time:
    """``ns`` [ns, ≥ 0] as a builtin_interfaces Time (whole seconds and the nanoseconds left over)."""
    sec, nanosec = divmod(ns, 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def message_class(type_name: str) -> type:
    """The rclpy message class of ``package/msg/Name`` (an interface's declared type)."""
    package, namespace, name = type_name.split("/")
    cls: type = getattr(importlib.import_module(f"{package}.{namespace}"), name)
    return cls


class FixedCdr:
    """A little-endian XCDR1 message whose shape is fixed (strings, sequence lengths): its constant bytes
    precomputed, its variable fields (int32 ``i``, uint32 ``I``, float64 ``d``) packed by one
    :class:`struct.Struct`.

    Built field by field in the message definition's order (:meth:`constant_u32`, :meth:`constant_string`,
    :meth:`field`), alignment counted from the end of the 4-byte encapsulation header; :meth:`pack` takes the
    variable fields' values in the same order.
    """

    def __init__(self) -> None:
        self._format = ["<"]
        self._constants: list[bytes] = []
        self._template: list[int] = []  # -1: the next value; k >= 0: constant k
        self._pending = bytearray(_CDR_LE + b"\x00\x00")
        self._offset = 0
        self._struct: struct.Struct | None = None

    def _pad(self, size: int) -> None:
        pad = -self._offset % size
        self._pending += bytes(pad)
        self._offset += pad

    def _flush(self) -> None:
        if self._pending:
            self._format.append(f"{len(self._pending)}s")
            self._template.append(len(self._constants))
            self._constants.append(bytes(self._pending))
            self._pending = bytearray()

    def constant_u32(self, value: int) -> FixedCdr:
        """A uint32 that never changes (a sequence length)."""
        self._pad(4)
        self._pending += _U32.pack(value)
        self._offset += 4
        return self

    def constant_string(self, text: str) -> FixedCdr:
        """A string that never changes (a frame id, a joint name)."""
        data = text.encode() + b"\x00"
        self.constant_u32(len(data))
        self._pending += data
        self._offset += len(data)
        return self

    def field(self, code: str, count: int = 1) -> FixedCdr:
        """``count`` consecutive variable fields of struct code ``code`` (``i``, ``I`` or ``d``)."""
        size = struct.calcsize(f"<{code}")
        self._pad(size)
        self._flush()
        self._format.append(f"{count}{code}")
        self._template += [-1] * count
        self._offset += size * count
        return self

    def pack(self, *values: float) -> bytes:
        """The message with the variable fields set to ``values`` (in the order they were declared)."""
        if self._struct is None:
            self._flush()
            self._struct = struct.Struct("".join(self._format))
        it = iter(values)
        return self._struct.pack(*[next(it) if k < 0 else self._constants[k] for k in self._template])


def time_encoder() -> FixedCdr:
    """``builtin_interfaces/Time`` as a message (rosgraph_msgs/Clock's layout): sec, nanosec."""
    return FixedCdr().field("i").field("I")


def _header_fields(cdr: FixedCdr, frame_id: str) -> FixedCdr:
    return cdr.field("i").field("I").constant_string(frame_id)


def joint_state_encoder(frame_id: str, names: tuple[str, ...]) -> FixedCdr:
    """``sensor_msgs/msg/JointState`` of fixed joints: :meth:`FixedCdr.pack` takes sec, nanosec, then the
    positions, velocities and efforts, one per joint.

    Parameters
    ----------
    frame_id : str
        The header's frame.
    names : tuple of str
        The joints, in order.
    """
    cdr = _header_fields(FixedCdr(), frame_id).constant_u32(len(names))
    for name in names:
        cdr.constant_string(name)
    for _ in range(3):
        cdr.constant_u32(len(names)).field("d", len(names))
    return cdr


def stamped_vector_encoder(frame_id: str, doubles: int) -> FixedCdr:
    """A Header and float64 fields (``geometry_msgs`` Vector3Stamped, WrenchStamped): :meth:`FixedCdr.pack`
    takes sec, nanosec, then the doubles.

    Parameters
    ----------
    frame_id : str
        The header's frame.
    doubles : int
        How many float64 follow the header (Vector3Stamped: 3, WrenchStamped: 6).
    """
    return _header_fields(FixedCdr(), frame_id).field("d", doubles)


class StateEncoder:
    """The state messages' CDR bytes straight from a sample (:class:`FixedCdr`: the frames and joint names are
    fixed, so one ``struct.pack`` a message, no rclpy message objects: the physics tick's encoding costs a tenth of
    ``serialize_message``'s)."""

    def __init__(self) -> None:
        self._joint = joint_state_encoder(BODY_FRAME, tuple(JOINT_NAMES))
        self._actuator = joint_state_encoder(BODY_FRAME, (ACTUATOR_JOINT,))
        self._wrench = stamped_vector_encoder(HINGE_FRAME, 6)
        self._flight = stamped_vector_encoder(BODY_FRAME, 3)
        self._clock = time_encoder()

    def encoders(self) -> dict[Topic, Callable[[FinSample], bytes]]:
        """The encoder of each state topic (:data:`~flutter_ros.interface.topics.STATE_TOPICS`; a test checks
        that every one has its encoder here)."""
        return {JOINT_STATES: self.joint_state, HINGE_MOMENT: self.hinge_moment,
                FLIGHT_CONDITION: self.flight_condition, ACTUATOR_STATES: self.actuator_state}

    def joint_state(self, s: FinSample) -> bytes:
        """position [rad], velocity [rad/s], effort [N·m]: pitch-support moment (alpha), hinge moment (beta)."""
        sec, nanosec = divmod(s.stamp_ns, 1_000_000_000)
        return self._joint.pack(sec, nanosec, s.alpha, s.beta, s.alpha_rate, s.beta_rate, s.pitch_moment,
                                s.hinge_moment)

    def actuator_state(self, s: FinSample) -> bytes:
        """The actuator's actual position (the band centre) [rad], rate [rad/s] and the hinge moment it carries
        [N·m]."""
        sec, nanosec = divmod(s.stamp_ns, 1_000_000_000)
        return self._actuator.pack(sec, nanosec, s.offset, s.offset_rate, s.hinge_moment)

    def hinge_moment(self, s: FinSample) -> bytes:
        """torque.y = the structural moment through the actuator [N·m]; force and torque.x/z zero."""
        sec, nanosec = divmod(s.stamp_ns, 1_000_000_000)
        return self._wrench.pack(sec, nanosec, 0.0, 0.0, 0.0, 0.0, s.hinge_moment, 0.0)

    def flight_condition(self, s: FinSample) -> bytes:
        """x = U∞ [m/s], y = V = U∞/(ω0 L), z = actuator offset [rad]."""
        sec, nanosec = divmod(s.stamp_ns, 1_000_000_000)
        return self._flight.pack(sec, nanosec, s.airspeed_mps, s.speed_nd, s.offset)

    def clock(self, ns: int) -> bytes:
        """The /clock message at sim time ``ns`` [ns]."""
        return self._clock.pack(*divmod(ns, 1_000_000_000))
