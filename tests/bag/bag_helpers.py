"""Helpers shared by the bag tests (sample bags, subprocess environment, the npm checker)."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

from flutter_ros.testing.domains import DomainLease, lease_domain

# Every test and every subprocess stays on this host, single-threaded BLAS.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["OPENBLAS_NUM_THREADS"] = "1"

REPO = Path(__file__).resolve().parents[2]
FIXTURES = Path(__file__).resolve().parent / "fixtures" / "rosbag2"
JS_DIR = Path(__file__).resolve().parent / "js"
_LEASE: list[DomainLease] = []


def ros_domain() -> int:
    """A domain leased host-wide for this test process (held until it exits)."""
    if not _LEASE:
        _LEASE.append(lease_domain())
    return _LEASE[0].domain_id


def subprocess_env(domain: int | None = None) -> dict[str, str]:
    """Environment for a child Python: the repo importable, localhost discovery, a domain of ours."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO), env.get("PYTHONPATH", "")]))
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["OPENBLAS_NUM_THREADS"] = "1"
    env["ROS_DOMAIN_ID"] = str(domain if domain is not None else ros_domain())
    return env


def joint_state(i: int):
    from sensor_msgs.msg import JointState

    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(i * 1_000_000, 1_000_000_000)
    msg.header.frame_id = "fin"
    msg.name = ["alpha", "beta"]
    msg.position = [0.001 * i, -0.002 * i]
    msg.velocity = [0.5 + i, -0.25 * i]
    msg.effort = [1.5 * i, -3.0 + i]
    return msg


def sample_messages(n: int) -> list[tuple[str, str, object, int]]:
    """(topic, type, message, log_time_ns) of the node's kinds, interleaved, 1 ms apart."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from geometry_msgs.msg import Vector3Stamped, WrenchStamped
    from std_msgs.msg import Float64, Float64MultiArray

    t0 = 1_700_000_000_000_000_000
    out: list[tuple[str, str, object, int]] = []
    for i in range(n):
        log = t0 + i * 1_000_000
        out.append(("/fin/joint_states", "sensor_msgs/msg/JointState", joint_state(i), log))
        wrench = WrenchStamped()
        wrench.header.stamp = joint_state(i).header.stamp
        wrench.wrench.torque.y = 0.1 * i - 2.0
        out.append(("/fin/hinge_moment", "geometry_msgs/msg/WrenchStamped", wrench, log + 1))
        if i % 10 == 0:
            flight = Vector3Stamped()
            flight.header.stamp = joint_state(i).header.stamp
            flight.vector.x, flight.vector.y, flight.vector.z = 300.0 + i, 13.0, 0.001 * i
            out.append(("/fin/flight_condition", "geometry_msgs/msg/Vector3Stamped", flight, log + 2))
        if i % 25 == 0:
            out.append(("/fin/speed_cmd", "std_msgs/msg/Float64", Float64(data=250.0 + i), log + 3))
            out.append(("/fin_controller/commands", "std_msgs/msg/Float64MultiArray",
                        Float64MultiArray(data=[0.002 * i]), log + 4))
        if i % 50 == 0:
            status = DiagnosticStatus(name="fin", message="ok", values=[KeyValue(key="i", value=str(i))])
            diagnostics = DiagnosticArray(status=[status])
            diagnostics.header.stamp = joint_state(i).header.stamp
            out.append(("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", diagnostics, log + 5))
    return out


def write_sample_bag(path: Path, n: int = 200, **writer_options) -> list[tuple[str, str, object, int]]:
    """Record :func:`sample_messages` with :class:`BagWriter`; returns what was written."""
    from rclpy.serialization import serialize_message

    from flutter_ros.bag.writer import BagWriter

    messages = sample_messages(n)
    with BagWriter(path, **writer_options) as writer:
        for topic, type_name, _msg, _log in messages:
            if topic not in writer.topics:
                writer.add_topic(topic, type_name)
        for topic, _type, msg, log in messages:
            stamp = getattr(getattr(msg, "header", None), "stamp", None)
            publish = stamp.sec * 1_000_000_000 + stamp.nanosec if stamp is not None else log
            assert writer.write(topic, serialize_message(msg), log, publish or log)
    return messages


@pytest.fixture
def sample_bag(tmp_path: Path) -> tuple[Path, list]:
    bag = tmp_path / "sample"
    return bag, write_sample_bag(bag, parameters={"speed": 13.0, "freeplay_half_width": 0.001745, "name": "t"})


@pytest.fixture(scope="session")
def fixtures_dir() -> Path:
    if not FIXTURES.is_dir():
        pytest.fail(f"the shared rosbag2 fixtures are missing at {FIXTURES}")
    return FIXTURES


def _npm_cache_dir(js_dir: Path, name: str) -> Path:
    digest = hashlib.sha256((js_dir / "package.json").read_bytes()).hexdigest()[:12]
    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))
    return base / "flutter_ros" / f"{name}-{digest}"


def npm_modules(js_dir: Path, name: str) -> tuple[str, Path]:
    """(node, node_modules) for the npm packages of ``js_dir/package.json``: its own node_modules if there is
    one, else installed once into a cache outside the repo (keyed by the package.json), ``name`` naming it.
    Skips the test when node or npm is not installed; fails it when the install fails."""
    node, npm = shutil.which("node"), shutil.which("npm")
    if node is None or npm is None:
        pytest.skip(f"node/npm not installed: the npm check of {js_dir.name} cannot run")
    if (js_dir / "node_modules").is_dir():
        return node, js_dir / "node_modules"
    cache = _npm_cache_dir(js_dir, name)
    modules = cache / "node_modules"
    if not (modules / ".complete").exists():
        staging = cache.with_name(cache.name + f".tmp{os.getpid()}")
        shutil.rmtree(staging, ignore_errors=True)
        staging.mkdir(parents=True)
        shutil.copy(js_dir / "package.json", staging / "package.json")
        done = subprocess.run(
            [npm, "install", "--no-audit", "--no-fund", "--no-package-lock", "--loglevel=error"],
            cwd=staging, capture_output=True, text=True, timeout=600,
        )
        if done.returncode != 0:
            pytest.fail(f"npm install of {js_dir} failed:\n{done.stdout}\n{done.stderr}")
        (staging / "node_modules" / ".complete").touch()
        shutil.rmtree(cache, ignore_errors=True)
        staging.rename(cache)
    return node, modules


@pytest.fixture(scope="session")
def js_checker() -> Callable[[Path], dict]:
    """Runs tests/bag/js/check_bag.js on one .mcap file; installs its npm packages once, outside the repo."""
    node, modules = npm_modules(JS_DIR, "bag-js-check")

    def check(mcap_file: Path) -> dict:
        env = dict(os.environ, NODE_PATH=str(modules))
        done = subprocess.run([node, str(JS_DIR / "check_bag.js"), str(mcap_file)],
                              capture_output=True, text=True, env=env, timeout=120)
        assert done.returncode == 0, done.stderr
        return json.loads(done.stdout)

    return check


def python() -> str:
    return sys.executable
