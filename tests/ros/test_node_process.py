"""The node as its own process: ``--ros-args --params-file`` works, SIGINT and SIGTERM end it cleanly
with exit code 0 and a finished bag, an invalid configuration exits 2 with the reason."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from geometry_msgs.msg import Vector3Stamped
from sensor_msgs.msg import JointState

from tests.ros.foxglove_helpers import FoxgloveClient, client_fixture
from tests.ros.rosharness import BEST_EFFORT, RosHarness, harness_fixture, wait_until

ros = harness_fixture()

REPO = Path(__file__).resolve().parents[2]
SIM_YAML = REPO / "msg_config" / "sim.yaml"


def start(ros: RosHarness, cwd: Path, *ros_args: str) -> subprocess.Popen:
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros.domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               OPENBLAS_NUM_THREADS="1", PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))
    return subprocess.Popen([sys.executable, "-m", "flutter_ros.ros.sim_node", "--ros-args", *ros_args], cwd=cwd,
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_signal_ends_the_node_cleanly(ros: RosHarness, tmp_path: Path, signum: int) -> None:
    joints = ros.collect(JointState, "/fin/joint_states", BEST_EFFORT)
    proc = start(ros, tmp_path, "--params-file", str(SIM_YAML), "-p", "record.run_name:=run")
    try:
        wait_until(lambda: len(joints) > 20, 20.0, "states from the node process")
    finally:
        proc.send_signal(signum)
        out, err = proc.communicate(timeout=20)
    assert proc.returncode == 0, err
    assert "Traceback" not in err
    assert (tmp_path / "bags" / "run" / "metadata.yaml").is_file()  # the bag was finished


def test_params_file_is_applied(ros: RosHarness, tmp_path: Path) -> None:
    data = yaml.safe_load(SIM_YAML.read_text())
    params = data["flutter_sim"]["ros__parameters"]
    params["topics"]["flight_condition"] = "/other/flight_condition"
    params["flight"]["speed"] = 90.0
    params["reference"]["omega0"] = 30.0
    params["record"]["enabled"] = False
    custom = tmp_path / "custom.yaml"
    custom.write_text(yaml.safe_dump(data))
    flight = ros.collect(Vector3Stamped, "/other/flight_condition", BEST_EFFORT)
    proc = start(ros, tmp_path, "--params-file", str(custom))
    try:
        wait_until(lambda: len(flight) > 5, 20.0, "the renamed flight condition topic")
    finally:
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=20)
    assert proc.returncode == 0
    assert flight[-1].vector.x == 90.0
    assert flight[-1].vector.y == pytest.approx(90.0 / 30.0)  # V = U/(omega0 L) with the file's omega0
    assert not (tmp_path / "bags").exists()


def test_invalid_configuration_exits_2_with_the_reason(ros: RosHarness, tmp_path: Path) -> None:
    proc = start(ros, tmp_path, "-p", "wing.x_leading:=0.97")
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 2
    assert "wing.x_leading" in err and "x_trailing" in err


fox = client_fixture()


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


@pytest.mark.slow
def test_foxglove_client_drives_the_node_process(ros: RosHarness, tmp_path: Path, fox: FoxgloveClient) -> None:
    """The node as ``ros2 run flutter_ros sim`` runs it (rclpy's events executor, which has no guard
    conditions): a client's speed command and parameter set reach the node through its executor."""
    port = _free_port()
    flight = ros.collect(Vector3Stamped, "/fin/flight_condition", BEST_EFFORT)
    proc = start(ros, tmp_path, "--params-file", str(SIM_YAML), "-p", "record.enabled:=false",
                 "-p", "foxglove.enabled:=true", "-p", f"foxglove.port:={port}")
    try:
        wait_until(lambda: len(flight) > 5 or proc.poll() is not None, 20.0, "the flight condition")
        assert proc.poll() is None, proc.communicate()[1]
        url = f"ws://127.0.0.1:{port}"
        result = fox(url, "publish", topic="/fin/speed_cmd", value=150.0, watch="/fin/flight_condition")
        assert result["last"]["vector"]["x"] == 150.0
        answer = fox(url, "param", name="flight.speed", value=200.0, type="float64", waitMs=300)
        assert not answer["statuses"]
        wait_until(lambda: flight[-1].vector.x == 200.0, 10.0, "the speed the client set")
        refused = fox(url, "param", name="flight.speed", value=-10.0, type="float64", waitMs=300)
        assert refused["statuses"], "a speed below the range must be refused with a status"
    finally:
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=20)
    assert proc.returncode == 0, err
    assert "Traceback" not in err and "internal error" not in err
