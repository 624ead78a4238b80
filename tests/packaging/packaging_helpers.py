"""Helpers of the packaging tests: a clean copy of the package, and a probe that runs an installed
``sim`` and watches its state topic over DDS (loopback only, domains 80-89)."""

from __future__ import annotations

import os

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["OPENBLAS_NUM_THREADS"] = "1"

import shutil  # noqa: E402
import signal  # noqa: E402
import subprocess  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import rclpy  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import qos_profile_sensor_data  # noqa: E402
from rclpy.signals import SignalHandlerOptions  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from flutter_ros.testing.domains import lease_domain  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
#: What makes up the package (the rest of the repository is not installed).
PACKAGE_PATHS = ("setup.py", "setup.cfg", "package.xml", "resource", "msg_config", "ros_wrappers", "flutter_ros",
                 "launch", "urdf", "config", "layouts")
#: Installed under share/flutter_ros/ by both routes.
SHARE_FILES = ("launch/sim.launch.py", "launch/sim_with_controller.launch.py", "launch/replay.launch.py",
               "urdf/flutter_fin.urdf.xacro", "urdf/flutter_fin.ros2_control.xacro", "config/fin_controllers.yaml",
               "layouts/flutter_ros.foxglove.json", "layouts/flutter_ros.plotjuggler.xml")


def copy_package(tmp_path: Path) -> Path:
    """A copy of the package sources at ``<tmp>/ws/src/flutter_ros``."""
    dest = tmp_path / "ws" / "src" / "flutter_ros"
    dest.mkdir(parents=True)
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info", "*.pyc")
    for name in PACKAGE_PATHS:
        src = REPO / name
        if src.is_dir():
            shutil.copytree(src, dest / name, ignore=ignore, symlinks=True)
        else:
            shutil.copy2(src, dest / name)
    return dest


def run_and_watch(command: list[str], env: dict[str, str], cwd: Path, domain_id: int | None = None,
                  seconds: float = 4.0, timeout: float = 30.0) -> tuple[int, int, str]:
    """Start ``command``, count /fin/joint_states messages for ``seconds`` after the first, SIGINT it.

    ``domain_id`` None leases one host-wide for the call. Returns (messages seen, exit code, stderr).
    """
    if domain_id is None:
        with lease_domain() as lease:
            return run_and_watch(command, env, cwd, lease.domain_id, seconds, timeout)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
    node = Node("packaging_probe", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    seen: list[JointState] = []
    node.create_subscription(JointState, "/fin/joint_states", seen.append, qos_profile_sensor_data)
    env = dict(env, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", OPENBLAS_NUM_THREADS="1")
    proc = subprocess.Popen(command, env=env, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + timeout
        watching = False
        while time.monotonic() < deadline and proc.poll() is None:
            executor.spin_once(timeout_sec=0.05)
            if seen and not watching:
                watching = True
                deadline = time.monotonic() + seconds
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=20)
        executor.shutdown()
        node.destroy_node()
        context.try_shutdown()
    return len(seen), proc.returncode, err
