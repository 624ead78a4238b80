"""rosbag2's ``ros2msg`` schema text and RIHS01 type hash of a message type, from the installed files.

The text is built exactly as Jazzy's ``rosbag2_cpp::LocalMessageDefinitionSource::get_full_text``
does (docs: shared/formats/rosbag2_mcap.md §3.1): the top-level ``.msg`` file verbatim, then each
dependency found by rosbag2's field regex, in sorted order, depth-first and only the first time it is
seen, behind an 80 ``=`` separator and a ``MSG: <name as written in the field>`` header.
"""

from __future__ import annotations

import functools
import json
import os
import re
import sys
from dataclasses import dataclass
from pathlib import Path

from flutter_ros.bag.errors import SchemaError

__all__ = [
    "MessageDefinition",
    "SEPARATOR",
    "find_share_dir",
    "message_definition",
    "normalize_type_name",
    "split_type_name",
    "type_hash",
]

#: The line rosbag2 puts before every dependency block (80 ``=``, then a newline).
SEPARATOR = "=" * 80 + "\n"

# The field-type regex of rosbag2's MSG_FIELD_TYPE_REGEX, run over the whole file (comments too).
_MSG_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_IDL_INCLUDE = re.compile(r"""(?:^|\n)#include\s+(?:"|<)([a-zA-Z0-9_/]+)\.idl(?:"|>)""")
_PRIMITIVES = frozenset(
    {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
     "int32", "uint32", "int64", "uint64", "string"}
)
_ROS_NAME = r"[a-zA-Z][a-zA-Z0-9_]*"
_TYPE_NAME = re.compile(rf"^({_ROS_NAME})/(?:({_ROS_NAME})/)?({_ROS_NAME})$")
# rosbag2's ROSBAG2_CPP_LOCAL_MESSAGE_DEFINITION_SOURCE_MAX_RECURSION_DEPTH
_MAX_DEPTH = 50


@dataclass(frozen=True)
class MessageDefinition:
    """What goes into an MCAP Schema record for one type.

    Attributes:
        name: the type in the 3-part form, ``pkg/msg/Type``.
        encoding: ``"ros2msg"`` (or ``"ros2idl"`` when the package installs no ``.msg`` file).
        text: the full definition text, root first, then the dependency blocks.
        type_hash: ``RIHS01_<64 hex>`` from the package's ``.json`` type description, or ``""``.
    """

    name: str
    encoding: str
    text: str
    type_hash: str

    @property
    def data(self) -> bytes:
        """The schema record's data: the text in UTF-8."""
        return self.text.encode()


def split_type_name(type_name: str) -> tuple[str, str, str]:
    """``"pkg/msg/Type"`` or ``"pkg/Type"`` -> ``(pkg, "msg", Type)``; raise :class:`SchemaError` otherwise."""
    match = _TYPE_NAME.match(type_name)
    if match is None:
        raise SchemaError(f"not a ROS 2 type name (expected pkg/msg/Type): {type_name!r}")
    package, namespace, name = match.groups()
    return package, namespace or "msg", name


def normalize_type_name(type_name: str) -> str:
    """The 3-part form rosbag2 and rosbags expect, ``pkg/msg/Type``."""
    return "/".join(split_type_name(type_name))


@functools.cache
def find_share_dir(package: str) -> Path:
    """``share/<package>`` of an installed ROS package.

    Looked up through the ament index (``AMENT_PREFIX_PATH``), then in the running interpreter's
    prefix (``sys.prefix/share``), where the rclpy wheels of a venv put their packages.
    """
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    except ImportError:
        pass
    else:
        try:
            return Path(get_package_share_directory(package))
        except (PackageNotFoundError, OSError, ValueError):
            # OSError: AMENT_PREFIX_PATH unset; fall through to the interpreter prefix.
            pass
    for prefix in dict.fromkeys((sys.prefix, sys.base_prefix)):
        candidate = Path(prefix, "share", package)
        if candidate.is_dir():
            return candidate
    raise SchemaError(
        f"ROS package {package!r} not found (AMENT_PREFIX_PATH={os.environ.get('AMENT_PREFIX_PATH', '')!r}, "
        f"prefix {sys.prefix})"
    )


def _definition_file(type_name: str, extension: str) -> Path:
    package, namespace, name = split_type_name(type_name)
    return find_share_dir(package) / namespace / f"{name}{extension}"


def _dependencies(text: str, package: str, extension: str) -> list[str]:
    if extension == ".idl":
        return sorted(set(_IDL_INCLUDE.findall(text)))
    found = set()
    for field_type in _MSG_FIELD_TYPE.findall(text):
        if field_type in _PRIMITIVES:
            continue
        found.add(field_type if "/" in field_type else f"{package}/{field_type}")
    return sorted(found)


def _full_text(root: str, extension: str) -> str:
    header = "MSG: " if extension == ".msg" else "IDL: "
    seen: set[str] = set()

    def append_recursive(type_name: str, depth: int) -> str:
        if depth <= 0:
            raise SchemaError(f"maximum recursion depth reached resolving the definition of {root}")
        path = _definition_file(type_name, extension)
        try:
            text = path.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise SchemaError(f"no {extension} definition for {type_name} (looked for {path})") from None
        package = split_type_name(type_name)[0]
        result = text
        for dependency in _dependencies(text, package, extension):
            if dependency not in seen:
                seen.add(dependency)
                result += "\n" + SEPARATOR + header + dependency + "\n" + append_recursive(dependency, depth - 1)
        return result

    text = append_recursive(root, _MAX_DEPTH)
    return text if extension == ".msg" else SEPARATOR + header + root + "\n" + text


@functools.cache
def type_hash(type_name: str) -> str:
    """The RIHS01 hash of a type, from ``share/<pkg>/msg/<Type>.json``; ``""`` when not installed."""
    full_name = normalize_type_name(type_name)
    path = _definition_file(full_name, ".json")
    try:
        description = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return ""
    for entry in description.get("type_hashes", ()):
        if entry.get("type_name") == full_name:
            return str(entry["hash_string"])
    return ""


@functools.cache
def message_definition(type_name: str) -> MessageDefinition:
    """The schema rosbag2 would write for ``type_name`` (``pkg/msg/Type``; ``pkg/Type`` is accepted).

    Raises:
        SchemaError: the name is malformed, or neither a ``.msg`` nor an ``.idl`` file is installed.
    """
    full_name = normalize_type_name(type_name)
    try:
        text = _full_text(full_name, ".msg")
        encoding = "ros2msg"
    except SchemaError as msg_error:
        # rosbag2 falls back to the IDL files when any .msg of the closure is missing.
        try:
            text = _full_text(full_name, ".idl")
        except SchemaError:
            raise msg_error from None
        encoding = "ros2idl"
    return MessageDefinition(name=full_name, encoding=encoding, text=text, type_hash=type_hash(full_name))
