"""The node is wired from the declared interface: every declared input has a handler, every state topic an
encoder, every declared type a message class; and a topic added to flutter_ros/interface/topics.py is one
declaration: it has its parameter, its publisher, its parameter-file line and its docs row (or the docs' check
names the row that is missing)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from flutter_ros.interface.settings import NODE_PARAMETERS, TopicNames
from flutter_ros.interface.topics import INPUTS, OUTPUTS, STATE_TOPICS, TOPICS
from flutter_ros.ros.messages import StateEncoder, message_class
from flutter_ros.ros.sim_node import COMMAND_HANDLERS, PUBLISHED

ROOT = Path(__file__).resolve().parents[2]


def test_every_input_has_a_handler_and_every_state_topic_an_encoder() -> None:
    assert set(COMMAND_HANDLERS) == set(INPUTS)
    assert set(StateEncoder().encoders()) == set(STATE_TOPICS)


def test_every_declared_type_is_a_message_class() -> None:
    for topic in TOPICS:
        cls = message_class(topic.type)
        package, _, name = topic.type.split("/")
        assert cls.__name__ == name and cls.__module__.startswith(package), topic.type


def test_the_node_publishes_the_recorded_sim_outputs() -> None:
    assert [t.key for t in PUBLISHED] == ["joint_states", "hinge_moment", "flight_condition", "actuator_states",
                                          "diagnostics", "clock"]
    assert all(t in OUTPUTS for t in PUBLISHED)


def test_every_renamable_topic_is_a_parameter_with_its_default_name() -> None:
    names = TopicNames.of()
    for topic in TOPICS:
        assert (topic.parameter in NODE_PARAMETERS) == topic.renamable, topic.key
        if topic.renamable:
            assert NODE_PARAMETERS[topic.parameter].default == topic.name == names[topic]
            assert NODE_PARAMETERS[topic.parameter].spec.description == topic.description


#: Run in a child so that the declaration is added before anything derives from the interface.
_ADD_A_TOPIC = r'''
import json
from pathlib import Path

from flutter_ros.interface import topics as t

probe = t.Topic("test_probe", "/fin/test_probe", "std_msgs/msg/Float64", "out", "diagnostics",
                "test-only probe topic (std_msgs/Float64)", "a test-only probe", (t.Field("data", "-", "probe"),))
t.TOPICS = (*t.TOPICS, probe)
t.OUTPUTS = (*t.OUTPUTS, probe)

from flutter_ros.interface import settings, tables
from flutter_ros.ros.parameters import descriptor
from flutter_ros.ros.sim_node import PUBLISHED

root = Path(__import__("sys").argv[1])
doc = (root / tables.NODE_DOC).read_text(encoding="utf-8")
rows = tables.topic_table().splitlines()
print(json.dumps({
    "parameter": settings.NODE_PARAMETERS["topics.test_probe"].default,
    "setting": settings.NodeSettings().topics[probe],
    "renamed": settings.NodeSettings.from_flat_dict({"topics.test_probe": "/x/probe"}).topics[probe],
    "descriptor": descriptor("topics.test_probe", "/fin/test_probe").description,
    "published": [p.key for p in PUBLISHED],
    "row": [row for row in rows if "test_probe" in row],
    "yaml": [line.strip() for line in tables.yaml_topics().splitlines() if "test_probe" in line],
    "missing_in_docs": [row for row in rows if row.startswith("| `") and row not in doc],
}))
'''


def test_a_new_topic_is_one_declaration() -> None:
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get(
        "PYTHONPATH", "")]))
    done = subprocess.run([sys.executable, "-c", _ADD_A_TOPIC, str(ROOT)], env=env, capture_output=True, text=True,
                          timeout=120, check=False)
    assert done.returncode == 0, done.stderr
    got = json.loads(done.stdout)
    assert got["parameter"] == got["setting"] == "/fin/test_probe" and got["renamed"] == "/x/probe"
    assert got["descriptor"].startswith("test-only probe topic (std_msgs/Float64)")
    assert got["descriptor"].endswith("read-only (restart the node to change)")
    assert got["published"][-1] == "test_probe"  # the node makes its publisher
    (row,) = got["row"]
    assert row.startswith("| `/fin/test_probe` (`topics.test_probe`) | `std_msgs/msg/Float64` | out |")
    assert got["yaml"] == ["test_probe: /fin/test_probe  # test-only probe topic (std_msgs/Float64)"]
    assert got["missing_in_docs"] == [row]  # the docs' check (tests/interface/test_tables.py) names this row
