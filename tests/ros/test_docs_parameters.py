"""The parameters that bags/README.md names exist in the node (no ROS node started)."""

import re
from pathlib import Path

from flutter_ros.ros.parameters import NODE_PARAMETERS

ROOT = Path(__file__).resolve().parents[2]


def test_bags_readme_names_existing_parameters() -> None:
    text = (ROOT / "bags" / "README.md").read_text(encoding="utf-8")
    named = set(re.findall(r"`(record\.[a-z_]+)`", text))
    assert named, "bags/README.md names no record.* parameter"
    assert named <= set(NODE_PARAMETERS), sorted(named - set(NODE_PARAMETERS))
