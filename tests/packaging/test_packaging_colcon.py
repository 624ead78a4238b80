"""The colcon route: ``colcon build`` of a copy of the package in a temporary workspace, with the
colcon of this venv (the generated scripts' shebang is the python that ran colcon), gives the ament
layout, and the installed ``lib/flutter_ros/sim`` runs and publishes its state."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.packaging.packaging_helpers import SHARE_FILES, copy_package, run_and_watch

COLCON = Path(sys.executable).parent / "colcon"
EXECUTABLES = ("sim", "replay", "pd_hold", "lco_suppressor", "response_monitor", "freeplay_preload", "flutter-ros")


@pytest.mark.skipif(not COLCON.exists(), reason="colcon-common-extensions is not installed in this venv")
def test_colcon_build_layout_and_run(tmp_path: Path) -> None:
    package_copy = copy_package(tmp_path)
    ws = package_copy.parents[1]
    env = {k: v for k, v in os.environ.items() if k not in ("AMENT_PREFIX_PATH", "COLCON_PREFIX_PATH", "PYTHONPATH")}
    build = subprocess.run([str(COLCON), "build", "--event-handlers", "console_cohesion-"], cwd=ws, env=env,
                           capture_output=True, text=True, timeout=300)
    assert build.returncode == 0, build.stdout + build.stderr

    prefix = ws / "install" / "flutter_ros"
    assert (prefix / "share" / "ament_index" / "resource_index" / "packages" / "flutter_ros").is_file()
    assert (prefix / "share" / "flutter_ros" / "package.xml").is_file()
    assert (prefix / "share" / "flutter_ros" / "msg_config" / "sim.yaml").is_file()
    for shared in SHARE_FILES:  # where ros2 launch, xacro and the layout users look
        assert (prefix / "share" / "flutter_ros" / shared).is_file(), shared
    for name in EXECUTABLES:
        exe = prefix / "lib" / "flutter_ros" / name
        assert exe.is_file() and os.access(exe, os.X_OK), name
        # the console script itself, not the pip-route wrapper (both target lib/flutter_ros under colcon)
        assert exe.read_text().startswith(f"#!{Path(sys.executable).parent}"), exe.read_text()[:200]

    site = next((prefix / "lib").glob("python3*/site-packages"))
    run_env = dict(env, AMENT_PREFIX_PATH=str(prefix), PYTHONPATH=str(site))
    seen, code, err = run_and_watch([str(prefix / "lib" / "flutter_ros" / "sim"), "--ros-args", "--params-file",
                                     str(prefix / "share" / "flutter_ros" / "msg_config" / "sim.yaml"),
                                     "-p", "record.enabled:=false"],
                                    run_env, ws)
    assert seen > 100, err
    assert code == 0, err
