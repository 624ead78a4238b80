"""rosbag2's ``BagMetadata`` (Jazzy, version 9): the ``metadata.yaml`` file and the ``"rosbag2"``
MCAP metadata record, with the keys in the order ``YAML::convert<BagMetadata>::encode`` writes them
(shared/formats/rosbag2_mcap.md §2 and §3.4).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from flutter_ros.bag.qos import QosProfile

__all__ = [
    "BagMetadata",
    "FileRecord",
    "METADATA_FILE",
    "ROS2_PROFILE",
    "TopicRecord",
    "write_metadata_yaml",
]

METADATA_FILE = "metadata.yaml"
#: MCAP header profile of a rosbag2 file; rosbags refuses any other.
ROS2_PROFILE = "ros2"
_INT64_MAX = 2**63 - 1


@dataclass(frozen=True)
class TopicRecord:
    """One entry of ``topics_with_message_count``.

    ``name`` the topic (``/fin/joint_states``), ``type`` its message type (``pkg/msg/Name``),
    ``offered_qos_profiles`` the QoS of each publisher recorded, ``type_description_hash`` the type's
    RIHS01 hash (``"RIHS01_<64 hex digits>"``, empty if unknown), ``message_count`` the messages of the
    topic in the bag, ``serialization_format`` their encoding (``cdr``).
    """

    name: str
    type: str
    offered_qos_profiles: tuple[QosProfile, ...]
    type_description_hash: str
    message_count: int
    serialization_format: str = "cdr"

    def to_dict(self) -> dict[str, Any]:
        """The entry as rosbag2 writes it (``topic_metadata`` and ``message_count``)."""
        return {
            "topic_metadata": {
                "name": self.name,
                "type": self.type,
                "serialization_format": self.serialization_format,
                "offered_qos_profiles": [profile.to_dict() for profile in self.offered_qos_profiles],
                "type_description_hash": self.type_description_hash,
            },
            "message_count": self.message_count,
        }


@dataclass(frozen=True)
class FileRecord:
    """One entry of ``files``: a storage file and what it holds (times are log times in ns).

    ``path`` is relative to the bag folder, ``starting_time_ns`` the file's earliest log time [ns since
    the epoch; INT64_MAX for an empty file], ``duration_ns`` its latest minus earliest [ns], ``message_count`` its
    messages.
    """

    path: str
    starting_time_ns: int
    duration_ns: int
    message_count: int

    def to_dict(self) -> dict[str, Any]:
        """The entry as rosbag2 writes it (times as ``nanoseconds_since_epoch`` / ``nanoseconds``)."""
        return {
            "path": self.path,
            "starting_time": {"nanoseconds_since_epoch": self.starting_time_ns},
            "duration": {"nanoseconds": self.duration_ns},
            "message_count": self.message_count,
        }


@dataclass(frozen=True)
class BagMetadata:
    """What rosbag2 knows about a bag; ``custom_data`` values are strings, as in rosbag2.

    ``starting_time_ns`` is the smallest log time (INT64_MAX for an empty bag, as rosbag2 writes
    at open), ``duration_ns`` the largest minus the smallest. ``topics`` and ``files`` are the entries
    of ``topics_with_message_count`` and ``files``; ``ros_distro``, ``version`` (of the metadata format)
    and ``storage_identifier`` (the storage plugin) are written as given.
    """

    topics: tuple[TopicRecord, ...] = ()
    files: tuple[FileRecord, ...] = ()
    starting_time_ns: int = _INT64_MAX
    duration_ns: int = 0
    custom_data: Mapping[str, str] = field(default_factory=dict)
    ros_distro: str = "jazzy"
    version: int = 9
    storage_identifier: str = "mcap"

    @property
    def message_count(self) -> int:
        """Messages in the bag: the sum over its topics."""
        return sum(topic.message_count for topic in self.topics)

    def to_dict(self) -> dict[str, Any]:
        """The mapping under ``rosbag2_bagfile_information``, keys in rosbag2's order."""
        return {
            "version": self.version,
            "storage_identifier": self.storage_identifier,
            "duration": {"nanoseconds": self.duration_ns},
            "starting_time": {"nanoseconds_since_epoch": self.starting_time_ns},
            "message_count": self.message_count,
            "topics_with_message_count": [topic.to_dict() for topic in self.topics],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [record.path for record in self.files],
            "files": [record.to_dict() for record in self.files],
            "custom_data": dict(self.custom_data) or None,
            "ros_distro": self.ros_distro,
        }

    def serialized_metadata(self) -> str:
        """The value of the ``"rosbag2"`` record's ``serialized_metadata`` key (no wrapper key)."""
        return _dump(self.to_dict())

    def metadata_yaml(self) -> str:
        """The text of ``metadata.yaml``."""
        return _dump({"rosbag2_bagfile_information": self.to_dict()})


class _Dumper(yaml.SafeDumper):
    """Block style like yaml-cpp: sequences indented under their key, ``~`` for null, ``""``."""

    def increase_indent(self, flow: bool = False, indentless: bool = False) -> None:
        super().increase_indent(flow, False)


def _represent_str(dumper: yaml.SafeDumper, value: str) -> yaml.Node:
    if value == "":
        return dumper.represent_scalar("tag:yaml.org,2002:str", "", style='"')
    return dumper.represent_str(value)


_Dumper.add_representer(str, _represent_str)
_Dumper.add_representer(type(None), lambda dumper, _: dumper.represent_scalar("tag:yaml.org,2002:null", "~"))


def _dump(data: Mapping[str, Any]) -> str:
    return yaml.dump(data, Dumper=_Dumper, sort_keys=False, default_flow_style=False, width=1 << 30,
                     allow_unicode=True)


def write_metadata_yaml(bag_dir: str | os.PathLike[str], metadata: BagMetadata) -> Path:
    """Write ``<bag_dir>/metadata.yaml`` atomically (temporary file, fsync, rename)."""
    path = Path(bag_dir, METADATA_FILE)
    temporary = path.with_name(f".{METADATA_FILE}.tmp")
    with open(temporary, "w", encoding="utf-8") as stream:
        stream.write(metadata.metadata_yaml())
        stream.flush()
        os.fsync(stream.fileno())
    os.replace(temporary, path)
    return path
