"""The core (model, integrate, studies, analysis, fin) stands without ROS: it imports no ROS package and
nothing from the ROS wiring (flutter_ros.ros) or from the layers built on it (testing, controllers,
commands, cli). Read from the source with :mod:`ast`, imports inside functions included."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.source_imports import absolute_imports

ROOT = Path(__file__).resolve().parents[1]
CORE = ("model", "integrate", "studies", "analysis", "fin")
#: the ROS client library and the message/launch packages the project uses
ROS_PACKAGES = {"rclpy", "rcl_interfaces", "std_msgs", "sensor_msgs", "geometry_msgs", "std_srvs", "diagnostic_msgs",
                "rosgraph_msgs", "builtin_interfaces", "ament_index_python", "launch", "launch_ros"}
#: flutter_ros subpackages and modules above the core
ABOVE_CORE = {"ros", "testing", "controllers", "commands", "cli"}


def _offending(path: Path) -> list[str]:
    out = []
    for name in absolute_imports(path):
        parts = name.split(".")
        if parts[0] in ROS_PACKAGES or (parts[0] == "flutter_ros" and len(parts) > 1 and parts[1] in ABOVE_CORE):
            out.append(name)
    return out


@pytest.mark.parametrize("layer", [c for c in CORE if c != "fin"])
def test_core_layer_imports_no_ros(layer: str) -> None:
    found = {str(p.relative_to(ROOT)): bad for p in sorted((ROOT / "flutter_ros" / layer).rglob("*.py"))
             if (bad := _offending(p))}
    assert not found, found


def test_fin_imports_no_ros() -> None:
    found = {str(p.relative_to(ROOT)): bad for p in sorted((ROOT / "flutter_ros" / "fin").rglob("*.py"))
             if (bad := _offending(p))}
    assert not found, found


def test_the_check_sees_a_ros_import(tmp_path: Path) -> None:
    module = tmp_path / "m.py"
    module.write_text("def f():\n    from flutter_ros.ros import topics\n    import rclpy.node\n")
    assert _offending(module) == ["flutter_ros.ros", "rclpy.node"]
