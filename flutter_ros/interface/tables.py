"""The topic table of docs/node.md and the ``topics:`` section of msg_config/sim.yaml, written from the
declarations (:data:`~flutter_ros.interface.topics.TOPICS`): ``python -m flutter_ros.interface.tables`` rewrites
both in place; tests/interface/test_tables.py checks that the committed files hold what it writes.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

from flutter_ros.interface.topics import TOPICS, QosRole, Topic
from flutter_ros.model.config import DEFAULT_NODE_NAME

__all__ = ["DOC_BEGIN", "DOC_END", "NODE_DOC", "SIM_YAML", "main", "replace_topic_table", "replace_yaml_topics",
           "topic_table", "yaml_topics"]

#: The files written, relative to the repository root.
NODE_DOC = Path("docs/node.md")
SIM_YAML = Path("msg_config/sim.yaml")
#: The lines around the generated table in docs/node.md.
DOC_BEGIN = (
    "<!-- topic table: written by python -m flutter_ros.interface.tables from flutter_ros/interface/topics.py -->")
DOC_END = "<!-- end of the topic table -->"
#: The QoS of each role, in words (flutter_ros.ros.qos and the nodes hold the profiles).
QOS_TEXT: dict[QosRole, str] = {
    "state": "`qos.state.*` (best effort, keep last 10)",
    "commands": "`qos.commands.*` (reliable, keep last 10)",
    "diagnostics": "reliable, keep last 10",
    "clock": "ClockQoS (best effort, keep last 1)",
    "markers": "reliable, keep last 1",
    "latched": "reliable, keep last 1, transient local",
}
_YAML_SECTION = "    topics:\n"
_YAML_KEY_INDENT = " " * 6


def _resolved(name: str) -> str:
    """A ``~/x`` name as the node resolves it (``/flutter_sim/x``)."""
    return f"/{DEFAULT_NODE_NAME}/{name[2:]}" if name.startswith("~/") else name


def _row(topic: Topic) -> str:
    name = f"`{_resolved(topic.name)}`"
    if topic.renamable:
        default = f", default `{topic.name}`" if topic.name.startswith("~/") else ""
        name += f" (`{topic.parameter}`{default})"
    direction = topic.direction + (" (response monitor node)" if topic.node == "monitor" else "")
    return f"| {name} | `{topic.type}` | {direction} | {QOS_TEXT[topic.qos]} | {topic.doc} |"


def topic_table(topics: Sequence[Topic] = TOPICS) -> str:
    """The markdown table of ``topics``: name (and the parameter that renames it), type, direction, QoS, content."""
    lines = ["| topic (parameter) | type | direction | QoS | content |", "|---|---|---|---|---|"]
    return "\n".join([*lines, *(_row(t) for t in topics)]) + "\n"


def yaml_topics(topics: Sequence[Topic] = TOPICS) -> str:
    """The ``topics:`` section of the parameter file: each renamable topic's default name, its description as the
    comment."""
    lines = [f"{_YAML_KEY_INDENT}{t.key}: {t.name}  # {t.description}\n" for t in topics if t.renamable]
    return _YAML_SECTION + "".join(lines)


def replace_topic_table(text: str, table: str) -> str:
    """``text`` (docs/node.md) with the lines between :data:`DOC_BEGIN` and :data:`DOC_END` replaced by ``table``."""
    head, begin, rest = text.partition(DOC_BEGIN + "\n")
    _, end, tail = rest.partition(DOC_END)
    if not begin or not end:
        raise ValueError(f"{NODE_DOC} has no {DOC_BEGIN!r} ... {DOC_END!r} block")
    return head + begin + table + end + tail


def replace_yaml_topics(text: str, section: str) -> str:
    """``text`` (msg_config/sim.yaml) with its ``topics:`` section (up to the next key at its indentation)
    replaced by ``section``."""
    head, found, rest = text.partition(_YAML_SECTION)
    if not found:
        raise ValueError(f"{SIM_YAML} has no {_YAML_SECTION.strip()!r} section")
    lines = rest.splitlines(keepends=True)
    body = 0
    while body < len(lines) and lines[body].startswith(_YAML_KEY_INDENT):
        body += 1
    return head + section + "".join(lines[body:])


def main(argv: Sequence[str] | None = None) -> int:
    """Rewrite docs/node.md's topic table and msg_config/sim.yaml's ``topics:`` section under the repository root
    (``argv[0]``, default: the working directory)."""
    args = list(sys.argv[1:] if argv is None else argv)
    root = Path(args[0]) if args else Path.cwd()
    doc, params = root / NODE_DOC, root / SIM_YAML
    doc.write_text(replace_topic_table(doc.read_text(encoding="utf-8"), topic_table()), encoding="utf-8")
    params.write_text(replace_yaml_topics(params.read_text(encoding="utf-8"), yaml_topics()), encoding="utf-8")
    print(f"wrote {doc} and {params}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
