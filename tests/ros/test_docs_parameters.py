"""The parameters that bags/README.md names exist in the node (no ROS node started)."""

import re
from pathlib import Path

from flutter_ros.interface.settings import all_parameter_defaults

ROOT = Path(__file__).resolve().parents[2]


def test_bags_readme_names_existing_parameters() -> None:
    text = (ROOT / "bags" / "README.md").read_text(encoding="utf-8")
    named = set(re.findall(r"`([a-z_]+\.[a-z_]+)`", text))  # every `section.name` it quotes
    assert {name for name in named if name.startswith("record.")}, "bags/README.md names no record.* parameter"
    declared = set(all_parameter_defaults())  # the node's parameters and the model's
    assert named <= declared, sorted(named - declared)
