"""The pip route (plain and editable, as scripts/install.sh does): pip puts console scripts in ``bin/``
only, so the package also installs executable wrappers at ``lib/flutter_ros/<name>``; with
``AMENT_PREFIX_PATH=<venv>`` ament finds the package and ``lib/flutter_ros/sim`` (what
``ros2 run flutter_ros sim`` executes) runs the node."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from tests.packaging.packaging_helpers import SHARE_FILES, copy_package, run_and_watch

EXECUTABLES = ("sim", "replay", "pd_hold", "lco_suppressor", "response_monitor", "freeplay_preload", "flutter-ros")


def _venv_on_top_of_this_one(path: Path) -> Path:
    """A new venv that also sees this venv's packages (rclpy, numpy...), through a .pth that runs
    ``site.addsitedir`` so this venv's own .pth files (the ROS wheels' bootstrap) apply too."""
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(path)], check=True)
    purelib = Path(sysconfig.get_paths()["purelib"])
    site = next((path / "lib").glob("python3*/site-packages"))
    (site / "zz_parent_venv.pth").write_text(f"import site; site.addsitedir({str(purelib)!r})\n")
    return path


def _can_build_wheels_here() -> bool:
    """Whether this venv's setuptools builds wheels itself (>= 70.1, or with `wheel`); if not, pip's
    build isolation fetches a build backend from the package index."""
    import setuptools

    major, minor = (int(part) for part in setuptools.__version__.split(".")[:2])
    return (major, minor) >= (70, 1) or importlib.util.find_spec("wheel") is not None


@pytest.mark.parametrize("editable", [False, True], ids=["pip-install", "pip-install-e"])
def test_pip_install_wrappers_and_ament_index(tmp_path: Path, editable: bool) -> None:
    package_copy = copy_package(tmp_path)
    venv = _venv_on_top_of_this_one(tmp_path / "venv")
    python = venv / "bin" / "python"
    isolation = ["--no-build-isolation"] if _can_build_wheels_here() else []
    target = ["-e", str(package_copy)] if editable else [str(package_copy)]
    install = subprocess.run([str(python), "-m", "pip", "install", "-q", "--no-deps", *isolation, *target],
                             capture_output=True, text=True, timeout=300)
    assert install.returncode == 0, install.stdout + install.stderr

    for name in EXECUTABLES:
        assert (venv / "bin" / name).is_file(), name  # pip's console script
        wrapper = venv / "lib" / "flutter_ros" / name
        assert wrapper.is_file() and os.access(wrapper, os.X_OK), name
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH",)}
    env["AMENT_PREFIX_PATH"] = str(venv)
    found = subprocess.run([str(python), "-c", "from ament_index_python import get_package_prefix as g; "
                            "import flutter_ros; print(g('flutter_ros')); print(flutter_ros.__file__)"],
                           env=env, cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert found.returncode == 0, found.stderr
    prefix, module = found.stdout.split()
    assert Path(prefix) == venv
    # the installed copy (editable: the copied sources), not this repository
    assert Path(module).is_relative_to(package_copy if editable else venv)
    assert (venv / "share" / "flutter_ros" / "package.xml").is_file()
    assert (venv / "share" / "flutter_ros" / "msg_config" / "sim.yaml").is_file()
    for shared in SHARE_FILES:  # where ros2 launch, xacro and the layout users look
        assert (venv / "share" / "flutter_ros" / shared).is_file(), shared

    sim = venv / "lib" / "flutter_ros" / "sim"
    seen, code, err = run_and_watch([str(sim), "--ros-args", "-p", "record.enabled:=false"], env, tmp_path)
    assert seen > 100, err
    assert code == 0, err
