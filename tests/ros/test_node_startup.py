"""Start-up errors of ``ros2 run flutter_ros sim``: a bad configuration ends with exit code 2 and one line
that names the problem; a parameter file for another node is one warning listing what was ignored."""

from __future__ import annotations

import signal
from pathlib import Path

import pytest
import yaml
from sensor_msgs.msg import JointState

from tests.ros.rosharness import BEST_EFFORT, RosHarness, harness_fixture, wait_until
from tests.ros.test_node_process import SIM_YAML, start

ros = harness_fixture()


def _file(tmp_path: Path, name: str, text: str) -> str:
    path = tmp_path / name
    path.write_text(text)
    return str(path)


CASES = {
    "missing file": (lambda d: ["--params-file", str(d / "missing.yaml")], "No such file"),
    "malformed file": (lambda d: ["--params-file", _file(d, "bad.yaml", "flutter_sim: [\n")], "not valid YAML"),
    "empty file": (lambda d: ["--params-file", _file(d, "empty.yaml", "\n")], "is empty"),
    "not a node map": (lambda d: ["--params-file", _file(d, "list.yaml", "- 1\n- 2\n")], "must map node names"),
    "no ros__parameters": (lambda d: ["--params-file", _file(d, "flat.yaml", "flutter_sim:\n  speed: 3\n")],
                           "ros__parameters"),
    "unknown -p": (lambda d: ["-p", "flight.sped:=140.0"], "flight.sped"),
    "unknown in the node's section": (
        lambda d: ["--params-file", _file(d, "typo.yaml", "flutter_sim:\n  ros__parameters:\n    limits:\n"
                                                           "      max_sped: 10.0\n")], "limits.max_sped"),
    "invalid topic name": (lambda d: ["-p", "topics.joint_states:=/fin/joint states"], "topics.joint_states"),
    "use_sim_time in real time": (lambda d: ["-p", "use_sim_time:=true"], "time.mode:=sim_time"),
    "speed above the ceiling": (lambda d: ["-p", "limits.max_speed:=1e10"], "linear flutter speed"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_bad_configuration_exits_2_with_one_line(ros: RosHarness, tmp_path: Path, case: str) -> None:
    args, named = CASES[case]
    proc = start(ros, tmp_path, *args(tmp_path))
    _, err = proc.communicate(timeout=30)
    lines = err.strip().splitlines()
    assert proc.returncode == 2, err
    assert len(lines) == 1, err
    assert lines[0].startswith("sim: invalid configuration:") and named in lines[0], err


def test_a_file_for_another_node_is_one_warning_and_the_node_runs(ros: RosHarness, tmp_path: Path) -> None:
    data = yaml.safe_load(SIM_YAML.read_text())
    other = {"other_sim": data["flutter_sim"], "/**": {"ros__parameters": {"use_sim_time": False, "foo": 1}}}
    path = _file(tmp_path, "other.yaml", yaml.safe_dump(other))
    joints = ros.collect(JointState, "/fin/joint_states", BEST_EFFORT)
    proc = start(ros, tmp_path, "--params-file", path, "-p", "record.enabled:=false")
    try:
        wait_until(lambda: len(joints) > 5, 20.0, "states on defaults")
    finally:
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=20)
    assert proc.returncode == 0, err
    warnings = [line for line in err.splitlines() if "ignored:" in line]
    assert len(warnings) == 1
    assert "'other_sim'" in warnings[0] and "foo in section '/**'" in warnings[0]
