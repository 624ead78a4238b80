"""schema.py: rosbag2's ros2msg text (§3.1 of shared/formats/rosbag2_mcap.md) and the RIHS01 hash."""

from __future__ import annotations

import pytest
from mcap.reader import make_reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from flutter_ros.bag.errors import SchemaError
from flutter_ros.bag.schema import SEPARATOR, find_share_dir, message_definition, normalize_type_name, type_hash

NODE_TYPES = [
    "sensor_msgs/msg/JointState",
    "geometry_msgs/msg/WrenchStamped",
    "geometry_msgs/msg/Vector3Stamped",
    "std_msgs/msg/Float64",
    "std_msgs/msg/Float64MultiArray",
    "diagnostic_msgs/msg/DiagnosticArray",
    "rosgraph_msgs/msg/Clock",
]


def _msg_file(package: str, name: str) -> str:
    return (find_share_dir(package) / "msg" / f"{name}.msg").read_text()


def test_joint_state_text_is_the_documented_layout():
    """Root verbatim, then Header and Time blocks in sorted order behind the 80-'=' separator."""
    expected = (
        _msg_file("sensor_msgs", "JointState")
        + "\n" + "=" * 80 + "\nMSG: std_msgs/Header\n" + _msg_file("std_msgs", "Header")
        + "\n" + "=" * 80 + "\nMSG: builtin_interfaces/Time\n" + _msg_file("builtin_interfaces", "Time")
    )
    definition = message_definition("sensor_msgs/msg/JointState")
    assert definition.text == expected
    assert definition.encoding == "ros2msg"
    assert definition.name == "sensor_msgs/msg/JointState"
    assert "MSG: std_msgs/msg/Header" not in definition.text
    assert definition.text.endswith("uint32 nanosec\n")


def test_joint_state_hash_is_the_installed_rihs01():
    assert type_hash("sensor_msgs/msg/JointState").startswith("RIHS01_a13ee3a3")


@pytest.mark.parametrize("type_name", NODE_TYPES)
def test_rosbags_recomputes_the_installed_hash_from_our_text(type_name):
    """rosbags parses the text and computes RIHS01 itself; it must equal share/<pkg>/msg/<Type>.json."""
    definition = message_definition(type_name)
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(definition.text, type_name))
    assert definition.type_hash.startswith("RIHS01_")
    assert store.hash_rihs01(type_name) == definition.type_hash


@pytest.mark.parametrize("type_name", ["rcl_interfaces/msg/ParameterEvent", "rcl_interfaces/msg/Log"])
def test_same_text_as_rosbag2_wrote_in_the_fixture(fixtures_dir, type_name):
    """only_topics.mcap was written by rosbag2 itself: same blocks, same order, same headers.

    Its builtin_interfaces/Time.msg is an older revision (shorter comment) than the installed
    Jazzy one, so that block is compared with the installed file instead.
    """
    with open(fixtures_dir / "only_topics.mcap", "rb") as stream:
        schemas = {s.name: s for s in make_reader(stream).get_summary().schemas.values()}
    theirs = schemas[type_name].data.decode().split("\n" + SEPARATOR)
    ours = message_definition(type_name).text.split("\n" + SEPARATOR)
    assert [block.split("\n", 1)[0] for block in ours[1:]] == [block.split("\n", 1)[0] for block in theirs[1:]]
    assert ours[0] == theirs[0]
    for mine, recorded in zip(ours[1:], theirs[1:]):
        header = mine.split("\n", 1)[0]
        if header == "MSG: builtin_interfaces/Time":
            assert mine == header + "\n" + _msg_file("builtin_interfaces", "Time")
        else:
            assert mine == recorded


def test_parameter_event_dependencies_are_depth_first_and_once():
    text = message_definition("rcl_interfaces/msg/ParameterEvent").text
    headers = [line for line in text.splitlines() if line.startswith("MSG: ")]
    assert headers == ["MSG: builtin_interfaces/Time", "MSG: rcl_interfaces/Parameter",
                       "MSG: rcl_interfaces/ParameterValue"]


def test_two_part_names_are_normalized():
    assert normalize_type_name("std_msgs/Float64") == "std_msgs/msg/Float64"
    assert message_definition("std_msgs/Float64").name == "std_msgs/msg/Float64"


@pytest.mark.parametrize("bad", ["Float64", "std_msgs/msg/Float64/x", "1pkg/msg/T", ""])
def test_malformed_names_raise(bad):
    with pytest.raises(SchemaError):
        message_definition(bad)


def test_missing_package_or_type_raises():
    with pytest.raises(SchemaError, match="no_such_pkg"):
        message_definition("no_such_pkg/msg/Thing")
    with pytest.raises(SchemaError):
        message_definition("std_msgs/msg/NoSuchType")


def test_share_dir_found_without_ament_prefix_path(monkeypatch):
    find_share_dir.cache_clear()
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    try:
        assert (find_share_dir("sensor_msgs") / "msg" / "JointState.msg").is_file()
    finally:
        find_share_dir.cache_clear()
