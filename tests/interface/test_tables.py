"""The topic table of docs/node.md and the ``topics:`` section of msg_config/sim.yaml are what the declarations
write; a topic declared and not written there fails here, naming its row."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from flutter_ros.interface import tables
from flutter_ros.interface.settings import TopicNames
from flutter_ros.interface.topics import TOPICS

ROOT = Path(__file__).resolve().parents[2]
FIX = "python -m flutter_ros.interface.tables"


def _rows(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.startswith("| `")]


def test_docs_topic_table_is_the_declarations() -> None:
    text = (ROOT / tables.NODE_DOC).read_text(encoding="utf-8")
    committed = _rows(text.partition(tables.DOC_BEGIN)[2].partition(tables.DOC_END)[0])
    written = _rows(tables.topic_table())
    missing = [row for row in written if row not in committed]
    assert not missing, f"docs/node.md lacks (run {FIX}): {missing}"
    stale = [row for row in committed if row not in written]
    assert not stale, f"docs/node.md has rows no declaration writes (run {FIX}): {stale}"
    assert tables.replace_topic_table(text, tables.topic_table()) == text, f"out of order or reworded: run {FIX}"


def test_interfaces_page_links_to_the_table_instead_of_repeating_it() -> None:
    text = (ROOT / "docs" / "INTERFACES.md").read_text(encoding="utf-8")
    assert "node.md#topics" in text
    assert not any(row.startswith(f"| `{t.name}`") for t in TOPICS for row in text.splitlines())


def test_sim_yaml_topics_are_the_declarations() -> None:
    text = (ROOT / tables.SIM_YAML).read_text(encoding="utf-8")
    assert tables.replace_yaml_topics(text, tables.yaml_topics()) == text, f"msg_config/sim.yaml's topics: run {FIX}"
    names = yaml.safe_load(text)["flutter_sim"]["ros__parameters"]["topics"]
    defaults = TopicNames.of()
    assert names == {t.key: defaults[t] for t in TOPICS if t.renamable}


def test_every_declared_topic_has_one_row() -> None:
    rows = _rows(tables.topic_table())
    assert len(rows) == len(TOPICS)
    for topic, row in zip(TOPICS, rows):
        assert topic.type in row and topic.doc in row
        assert (f"`{topic.parameter}`" in row) == topic.renamable


def test_a_missing_block_is_an_error() -> None:
    with pytest.raises(ValueError, match="topic table"):
        tables.replace_topic_table("# no table here\n", tables.topic_table())
    with pytest.raises(ValueError, match="topics"):
        tables.replace_yaml_topics("flutter_sim:\n  ros__parameters: {}\n", tables.yaml_topics())


def test_main_rewrites_both_files(tmp_path: Path) -> None:
    for relative in (tables.NODE_DOC, tables.SIM_YAML):
        (tmp_path / relative).parent.mkdir(parents=True, exist_ok=True)
        text = (ROOT / relative).read_text(encoding="utf-8")
        (tmp_path / relative).write_text(text.replace("/fin/joint_states", "/stale/joint_states"), encoding="utf-8")
    assert tables.main([str(tmp_path)]) == 0
    for relative in (tables.NODE_DOC, tables.SIM_YAML):
        written = (tmp_path / relative).read_text(encoding="utf-8")
        block = written.partition(tables.DOC_BEGIN)[2] if relative == tables.NODE_DOC else written
        assert "/fin/joint_states" in block
