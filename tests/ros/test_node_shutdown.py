"""Ctrl-C under ``ros2 launch``: two SIGINTs (the terminal's and launch's own), milliseconds apart, the second
often while the node is closing. The sim and the replay end with exit code 0, no traceback, no rosout error."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from flutter_ros.bag.writer import BagWriter
from flutter_ros.interface import topics
from flutter_ros.ros.signals import InterruptOnce
from tests.ros.rosharness import BEST_EFFORT, RosHarness, harness_fixture, wait_until

ros = harness_fixture()

REPO = Path(__file__).resolve().parents[2]
ROSOUT_ERROR = "Failed to publish log message to rosout"


def _env(ros: RosHarness) -> dict[str, str]:
    return dict(os.environ, ROS_DOMAIN_ID=str(ros.domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                OPENBLAS_NUM_THREADS="1", PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))


def _double_sigint(proc: subprocess.Popen, gap_s: float) -> tuple[str, str]:
    proc.send_signal(signal.SIGINT)
    time.sleep(gap_s)
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    return proc.communicate(timeout=30)


def test_interrupt_once_marks_the_first_signal_then_ignores_them() -> None:
    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    handler = InterruptOnce()
    try:
        handler(signal.SIGINT, None)  # nothing raised inside rclpy: the loop sees the flag
        handler(signal.SIGINT, None)  # one already pending: nothing
        assert handler.received
        assert signal.getsignal(signal.SIGINT) == signal.getsignal(signal.SIGTERM) == signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, before[0])
        signal.signal(signal.SIGTERM, before[1])


@pytest.mark.parametrize("gap_s", [0.0, 0.002, 0.05, 0.3])
def test_sim_survives_a_second_sigint(ros: RosHarness, tmp_path: Path, gap_s: float) -> None:
    joints = ros.collect(JointState, topics.JOINT_STATES.name, BEST_EFFORT)
    proc = subprocess.Popen([sys.executable, "-m", "flutter_ros.ros.sim_node", "--ros-args", "-p",
                             "record.run_name:=run"], cwd=tmp_path, env=_env(ros), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        wait_until(lambda: len(joints) > 10, 20.0, "states from the node process")
    finally:
        out, err = _double_sigint(proc, gap_s)
    assert proc.returncode == 0, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
    assert ROSOUT_ERROR not in err + out
    assert (tmp_path / "bags" / "run" / "metadata.yaml").is_file()  # the bag was finished


def _bag(path: Path, topic: str, n: int = 200) -> Path:
    with BagWriter(path) as writer:
        writer.add_topic(topic, "sensor_msgs/msg/JointState")
        for i in range(n):
            msg = JointState(name=["beta"], position=[1e-3 * i])
            msg.header.stamp.nanosec = i * 10_000_000 % 1_000_000_000
            writer.write(topic, serialize_message(msg), 1_000_000_000 + i * 10_000_000)
    return path


@pytest.mark.parametrize("second", [False, True])
def test_replay_ends_on_sigint_without_rosout_errors(ros: RosHarness, tmp_path: Path, second: bool) -> None:
    topic = f"/shutdown_test_{os.getpid()}_{int(second)}/joint_states"
    received = ros.collect(JointState, topic, BEST_EFFORT)
    bag = _bag(tmp_path / "bag", topic)
    proc = subprocess.Popen([sys.executable, "-m", "flutter_ros.ros.replay_node", str(bag), "--loop", "--clock"],
                            cwd=tmp_path, env=_env(ros), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_until(lambda: len(received) > 20, 20.0, "replayed messages")
    finally:
        if second:
            out, err = _double_sigint(proc, 0.0)
        else:
            proc.send_signal(signal.SIGINT)
            out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    assert "Traceback" not in err
    assert ROSOUT_ERROR not in err + out
    assert "published" in err + out  # the summary, logged on a valid context


def _has_our_handlers(pid: int) -> bool:
    """Whether the process catches SIGTERM (Linux: SigCgt of /proc/<pid>/status): Python catches SIGINT
    from its start (KeyboardInterrupt), SIGTERM only once flutter_ros.ros.signals has installed its handlers."""
    status = Path(f"/proc/{pid}/status").read_text()
    caught = int(next(line.split()[1] for line in status.splitlines() if line.startswith("SigCgt:")), 16)
    return bool(caught >> (signal.SIGTERM - 1) & 1)


@pytest.mark.skipif(not Path("/proc/self/status").is_file(), reason="needs Linux /proc")
@pytest.mark.parametrize("entry", ["sim", "response_monitor", "pd_hold"])
@pytest.mark.parametrize("after_s", [0.0, 4.0], ids=["while-importing", "running"])
def test_console_scripts_survive_ctrl_c_under_launch(ros: RosHarness, tmp_path: Path, entry: str,
                                                     after_s: float) -> None:
    """What ``ros2 run``/``ros2 launch`` start (flutter_ros.ros.entry): two SIGINTs 20 ms apart, from the
    moment the entry point has its handler (the node's modules still being imported) or once the node
    runs, end it with 0 and no traceback. (Before that, Python itself is starting: nothing can catch it.)"""
    code = f"import sys; from flutter_ros.ros.entry import {entry}; sys.exit({entry}())"
    proc = subprocess.Popen([sys.executable, "-c", code, "--ros-args", "-p", "record.enabled:=false"],
                            cwd=tmp_path, env=_env(ros), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_until(lambda: _has_our_handlers(proc.pid), 30.0, "the entry point's signal handlers")
    time.sleep(after_s)
    out, err = _double_sigint(proc, 0.02)
    assert proc.returncode == 0, err
    assert "Traceback" not in err and ROSOUT_ERROR not in err + out
