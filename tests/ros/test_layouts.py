"""The Foxglove / PlotJuggler layouts reference only topics and fields the node publishes: committed files
are the generator's output, every path resolves to a field of the topic's message type, JointState
entries to the joints the node's encoder writes, and the topic names are the node's parameter defaults."""

from __future__ import annotations

import importlib
import json
import re
from pathlib import Path
from xml.etree import ElementTree

import pytest
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from flutter_ros.fin.simulation import FinSample
from flutter_ros.ros import layouts, topics
from flutter_ros.ros.messages import StateEncoder
from flutter_ros.ros.parameters import all_parameter_defaults

LAYOUTS = Path(__file__).resolve().parents[2] / "layouts"
BY_NAME = {t.name: t for t in topics.TOPICS.values()}


def _message(topic: topics.Topic):
    package, namespace, name = topic.type.split("/")
    return getattr(importlib.import_module(f"{package}.{namespace}"), name)()


def _resolve(topic: topics.Topic, path: str) -> None:
    """Raise unless ``path`` (``a.b.c`` or ``position[i]``) is a field of the topic's message."""
    value = _message(topic)
    for part in path.split("."):
        match = re.fullmatch(r"(\w+)(?:\[(\d+)\])?", part)
        value = getattr(value, match.group(1))
        if match.group(2) is not None:
            assert int(match.group(2)) < len(topics.JOINT_NAMES), path


def test_committed_layouts_are_the_generated_ones(tmp_path: Path) -> None:
    layouts.main([str(tmp_path)])
    for name in (layouts.FOXGLOVE_FILE, layouts.PLOTJUGGLER_FILE):
        assert (LAYOUTS / name).read_text() == (tmp_path / name).read_text(), f"regenerate {name}"


def _foxglove_paths() -> list[str]:
    config = json.loads((LAYOUTS / layouts.FOXGLOVE_FILE).read_text())["configById"]
    paths = [p["value"] for panel in config.values() for p in panel["paths"]]
    return paths + [panel["xAxisPath"]["value"] for panel in config.values() if "xAxisPath" in panel]


def test_foxglove_paths_are_fields_the_node_publishes() -> None:
    paths = _foxglove_paths()
    assert len(paths) == 8
    for path in paths:
        topic_name, field = path.split(".", 1)
        topic = BY_NAME[topic_name]
        assert topic.direction == "out", path
        _resolve(topic, field)


def test_plotjuggler_series_are_fields_the_node_publishes() -> None:
    root = ElementTree.parse(LAYOUTS / layouts.PLOTJUGGLER_FILE).getroot()
    names = [n for c in root.iter("curve") for n in (c.get("curve_x"), c.get("curve_y")) if n]
    names += [c.get("name") for c in root.iter("curve") if c.get("curve_x") is None]
    assert len(names) == 8
    for name in names:
        topic = next(t for n, t in BY_NAME.items() if name.startswith(n + "/"))
        rest = name[len(topic.name) + 1:].split("/")
        if topic is topics.JOINT_STATES:  # PlotJuggler: /topic/<joint>/<array>
            assert rest[0] in topics.JOINT_NAMES and f"{rest[1]}[{rest[0]}]" in topic.fields, name
        else:
            _resolve(topic, ".".join(rest))
            assert ".".join(rest) in topic.fields, name


def test_joint_indices_are_the_encoders_order() -> None:
    sample = FinSample(*([0] * len(FinSample._fields)))
    msg = deserialize_message(StateEncoder().joint_state(sample), JointState)
    assert tuple(msg.name) == topics.JOINT_NAMES
    assert topics.ACTUATED_JOINT in topics.JOINT_NAMES


@pytest.mark.parametrize("topic", [t for t in topics.TOPICS.values() if t.parameter], ids=lambda t: t.parameter)
def test_topic_names_are_the_node_parameter_defaults(topic: topics.Topic) -> None:
    assert all_parameter_defaults()[topic.parameter] == topic.name
    _message(topic)  # the type exists
