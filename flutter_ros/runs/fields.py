"""A topic's declared fields (:class:`~flutter_ros.interface.topics.Field`) read out of recorded messages, the same
way from their CDR bytes and from decoded message objects.

Either way a message first becomes a *flat* form: a JointState its joint names and its three arrays
(``names, position, velocity, effort``), any other type a tuple of its numbers (a WrenchStamped force then torque,
a Vector3Stamped x, y, z, a Float64 its value, a Float64MultiArray its data). A :class:`FieldReader` turns field
paths into places in that form once, and then reads each message's values in field order.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

from flutter_ros.runs import cdr

__all__ = ["FieldReader", "Flat", "cdr_decoder", "flat_message"]

#: A message's flat form (see the module's docstring).
Flat = tuple[Any, ...]

_ARRAYS = ("position", "velocity", "effort")
#: The numbers of each non-JointState type the fields may name, in their flat order.
_NUMBERS: dict[str, tuple[str, ...]] = {
    cdr.WRENCH_STAMPED: tuple(f"wrench.{part}.{axis}" for part in ("force", "torque") for axis in "xyz"),
    cdr.VECTOR3_STAMPED: ("vector.x", "vector.y", "vector.z"),
    "std_msgs/msg/Float64": ("data",),
}
_ARRAY_TYPES = ("std_msgs/msg/Float64MultiArray",)


def _header_stamp(msg: Any) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


def flat_message(type_name: str, msg: Any) -> tuple[int | None, Flat]:
    """(header stamp [ns], or None for a type without a header; the flat form) of ``msg``, a decoded message of
    ``type_name``."""
    if type_name == cdr.JOINT_STATE:
        return _header_stamp(msg), (tuple(msg.name), msg.position, msg.velocity, msg.effort)
    if type_name == cdr.WRENCH_STAMPED:
        force, torque = msg.wrench.force, msg.wrench.torque
        return _header_stamp(msg), (force.x, force.y, force.z, torque.x, torque.y, torque.z)
    if type_name == cdr.VECTOR3_STAMPED:
        return _header_stamp(msg), (msg.vector.x, msg.vector.y, msg.vector.z)
    if type_name == "std_msgs/msg/Float64":
        return None, (msg.data,)
    if type_name in _ARRAY_TYPES:
        return None, tuple(msg.data)
    raise ValueError(f"no flat form of {type_name}")


def _joint_state(data: bytes) -> tuple[int, Flat]:
    stamp, names, position, velocity, effort = cdr.joint_state(data)
    return stamp, (names, position, velocity, effort)


#: The CDR decoders of the node's state types: bytes → (stamp [ns], flat form).
_CDR_DECODERS: dict[str, Callable[[bytes], tuple[int, Flat]]] = {
    cdr.JOINT_STATE: _joint_state, cdr.WRENCH_STAMPED: cdr.wrench_stamped, cdr.VECTOR3_STAMPED: cdr.vector3_stamped}


def cdr_decoder(type_name: str) -> Callable[[bytes], tuple[int, Flat]] | None:
    """The decoder of ``type_name``'s little-endian CDR bytes into (stamp [ns], flat form), or None when there is
    none (such messages are read the general way); it raises :class:`~flutter_ros.runs.cdr.NotLittleEndianCdr` or
    :class:`struct.error` for bytes it cannot read."""
    return _CDR_DECODERS.get(type_name)


def _joint_path(path: str) -> tuple[int, str] | None:
    """``position[beta]`` → (0, ``beta``); None for a path of another form."""
    array, bracket, rest = path.partition("[")
    if bracket and rest.endswith("]") and array in _ARRAYS:
        return _ARRAYS.index(array), rest[:-1]
    return None


def _array_index(path: str) -> int | None:
    """``data[2]`` → 2; None for a path of another form."""
    if path.startswith("data[") and path.endswith("]") and path[5:-1].isdigit():
        return int(path[5:-1])
    return None


class FieldReader:
    """Reads the values at ``paths`` from the flat forms of ``type_name`` messages (:meth:`values`).

    Parameters
    ----------
    type_name : str
        The messages' ROS type.
    paths : sequence of str
        Field paths in it (:attr:`~flutter_ros.interface.topics.Field.path`).

    Raises
    ------
    ValueError
        A path this type has no such field at (or a type it cannot read).
    """

    def __init__(self, type_name: str, paths: Sequence[str]) -> None:
        self.type_name = type_name
        self.paths = tuple(paths)
        self._joint_names: tuple[str, ...] | None = None
        self._joint_index: list[tuple[int, int]] | None = None
        if type_name == cdr.JOINT_STATE:
            wanted = [_joint_path(p) for p in self.paths]
            if None in wanted:
                raise ValueError(f"{type_name}: the fields must be position, velocity or effort[joint]: {self.paths}")
            self._joints: list[tuple[int, str]] = [w for w in wanted if w is not None]
            #: the joints the fields name, in order
            self.joints = tuple(dict.fromkeys(joint for _, joint in self._joints))
            return
        if type_name in _ARRAY_TYPES:
            index = [_array_index(p) for p in self.paths]
        elif type_name in _NUMBERS:
            index = [_NUMBERS[type_name].index(p) if p in _NUMBERS[type_name] else None for p in self.paths]
        else:
            raise ValueError(f"cannot read fields of {type_name}")
        if None in index:
            raise ValueError(f"{type_name} has no field at one of {self.paths}")
        self._index = [i for i in index if i is not None]
        self.joints = ()

    def values(self, flat: Flat) -> list[float] | None:
        """The fields' values in path order; None when the message lacks one (a joint it does not name, a
        ``data[k]`` beyond its data). A JointState array shorter than its names gives NaN there."""
        if self.joints:
            names = flat[0]
            if names != self._joint_names:
                self._joint_names = names
                self._joint_index = ([(1 + a, names.index(j)) for a, j in self._joints]
                                     if all(j in names for j in self.joints) else None)
            if self._joint_index is None:
                return None
            return [flat[a][k] if k < len(flat[a]) else math.nan for a, k in self._joint_index]
        if self._index and max(self._index) >= len(flat):
            return None
        return [flat[i] for i in self._index]
