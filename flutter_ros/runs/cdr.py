"""The fin's state messages decoded from CDR without rclpy message objects, for the run reader (building
messages costs most of the time of reading a long bag) and the response monitor; the node encodes them in
:mod:`flutter_ros.ros.messages`.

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

__all__ = ["JOINT_STATE", "NotLittleEndianCdr", "VECTOR3_STAMPED", "WRENCH_STAMPED", "joint_state", "vector3_stamped",
           "wrench_stamped"]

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
