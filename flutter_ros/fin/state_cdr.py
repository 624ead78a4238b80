"""The node's state messages in CDR without rclpy message objects: decoded for the fin reader (building
messages costs most of the time of reading a long bag) and encoded for the node's physics tick
(:class:`FixedCdr`: one ``struct.pack`` a message, no allocation besides the bytes).

The layouts are the ROS 2 message definitions in XCDR1 (what rmw and rosbag2 store), little-endian
encapsulation only (``00 01`` header; alignment counted from the end of the 4-byte header):

- ``sensor_msgs/msg/JointState``: Header, string[] name, float64[] position, velocity, effort;
- ``geometry_msgs/msg/WrenchStamped``: Header, Wrench (force, torque: 3 float64 each);
- ``geometry_msgs/msg/Vector3Stamped``: Header, Vector3 (3 float64).

Header = builtin_interfaces/Time (int32 sec, uint32 nanosec) + string frame_id. Anything else (big-endian
encapsulation, a truncated message) raises :class:`NotLittleEndianCdr` or :class:`struct.error`; the
reader then decodes those messages the general way.
"""

from __future__ import annotations

import struct

__all__ = ["JOINT_STATE", "FixedCdr", "NotLittleEndianCdr", "VECTOR3_STAMPED", "WRENCH_STAMPED", "joint_state",
           "joint_state_encoder", "stamped_vector_encoder", "time_encoder", "vector3_stamped", "wrench_stamped"]

JOINT_STATE = "sensor_msgs/msg/JointState"
WRENCH_STAMPED = "geometry_msgs/msg/WrenchStamped"
VECTOR3_STAMPED = "geometry_msgs/msg/Vector3Stamped"

_CDR_LE = b"\x00\x01"
_HEADER = struct.Struct("<iII")  # stamp.sec, stamp.nanosec, frame_id length (with its NUL)
_U32 = struct.Struct("<I")
_VEC3 = struct.Struct("<3d")
_WRENCH = struct.Struct("<6d")


class NotLittleEndianCdr(ValueError):
    """The message is not little-endian CDR: decode it the general way."""


def _header(data: bytes) -> tuple[int, int]:
    """(stamp [ns], offset after the header)."""
    if data[:2] != _CDR_LE:
        raise NotLittleEndianCdr(f"encapsulation {data[:2].hex()}")
    sec, nanosec, n = _HEADER.unpack_from(data, 4)
    return sec * 1_000_000_000 + nanosec, 16 + n


def _align8(offset: int) -> int:
    return offset + (-(offset - 4)) % 8


def _align4(offset: int) -> int:
    return offset + (-(offset - 4)) % 4


def joint_state(data: bytes) -> tuple[int, tuple[str, ...], tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
    """(stamp [ns], names, positions, velocities, efforts) of a JointState."""
    stamp, off = _header(data)
    off = _align4(off)
    (count,) = _U32.unpack_from(data, off)
    off += 4
    names = []
    for _ in range(count):
        off = _align4(off)
        (n,) = _U32.unpack_from(data, off)
        off += 4
        names.append(data[off:off + n - 1].decode())
        off += n
    sequences = []
    for _ in range(3):
        off = _align4(off)
        (k,) = _U32.unpack_from(data, off)
        off += 4
        if k:
            off = _align8(off)
        sequences.append(struct.unpack_from(f"<{k}d", data, off))
        off += 8 * k
    return stamp, tuple(names), sequences[0], sequences[1], sequences[2]


def wrench_stamped(data: bytes) -> tuple[int, tuple[float, ...]]:
    """(stamp [ns], (force x, y, z, torque x, y, z)) of a WrenchStamped."""
    stamp, off = _header(data)
    return stamp, _WRENCH.unpack_from(data, _align8(off))


def vector3_stamped(data: bytes) -> tuple[int, tuple[float, ...]]:
    """(stamp [ns], (x, y, z)) of a Vector3Stamped."""
    stamp, off = _header(data)
    return stamp, _VEC3.unpack_from(data, _align8(off))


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
