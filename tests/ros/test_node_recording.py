"""Recording: on by default, every topic the node publishes and the commands it receives, the full
parameter set; an unwritable bag folder is one clear error and the sim runs on without a bag."""

from __future__ import annotations

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from flutter_ros.bag import bag_info
from flutter_ros.fin.derived import derived_quantities
from flutter_ros.interface.settings import all_parameter_defaults
from flutter_ros.model.config import FinConfig
from flutter_ros.model.system import AeroelasticSystem
from flutter_ros.ros.parameters import descriptor
from flutter_ros.runs.reader import read_fin_run
from tests.ros.rosharness import BEST_EFFORT, RELIABLE, RosHarness, harness_fixture, wait_until

ros = harness_fixture()


def test_default_is_on() -> None:
    d = descriptor("record.enabled", all_parameter_defaults()["record.enabled"])
    assert all_parameter_defaults()["record.enabled"] is True and d.read_only


def test_records_every_topic_commands_and_parameters(ros: RosHarness, tmp_path) -> None:
    diags = ros.collect(DiagnosticArray, "/diagnostics", RELIABLE)
    node = ros.sim(**{"record.enabled": True, "record.folder": str(tmp_path), "record.run_name": "run1"})
    speed = ros.publisher(Float64, "/fin/speed_cmd")
    speed.publish(Float64(data=200.0))
    speed.publish(Float64(data=float("nan")))  # refused, but recorded as received
    wait_until(lambda: len(diags) >= 2, 10.0, "two diagnostics")
    ros.stop_sim(node)
    ros.destroy_publisher(speed)

    info = bag_info(tmp_path / "run1")
    counts = {t.name: t.message_count for t in info.topics}
    for topic in ("/fin/joint_states", "/fin/hinge_moment", "/fin/flight_condition", "/diagnostics"):
        assert counts[topic] > 0, topic
    assert counts["/fin/speed_cmd"] == 2
    assert {"/fin/offset_cmd", "/fin_controller/commands"} <= set(counts)
    run = read_fin_run(tmp_path / "run1")
    assert list(run.signal("speed_cmd")[1][:1]) == [200.0]
    assert run.airspeed_mps[-1] == 200.0
    parameters = run.metadata["parameters"]
    assert parameters["flight.speed"] == 250.0  # the default: V = 25 (paper Fig. 8)
    # the identified mass model travels with the bag: the paper's flutter speed it was identified from
    assert parameters["derived.flutter_speed"] == pytest.approx(115.0, rel=1e-6)
    assert parameters["derived.fin_static_unbalance"] < 0.0  # centre of mass ahead of the hinge
    # every declared parameter, and the read-only model quantities derived from them
    derived = {n for n in parameters if n.startswith("derived.")}
    assert set(parameters) == set(all_parameter_defaults()) | derived
    assert derived == set(derived_quantities(FinConfig(), AeroelasticSystem(FinConfig())))


def test_unwritable_bag_folder_is_one_error_and_the_sim_runs_on(ros: RosHarness, tmp_path) -> None:
    blocker = tmp_path / "not_a_folder"
    blocker.write_text("a file where the bag folder should be")
    log = ros.rosout()
    joints = ros.collect(JointState, "/fin/joint_states", BEST_EFFORT)
    diags = ros.collect(DiagnosticArray, "/diagnostics", RELIABLE)
    node = ros.sim(**{"record.enabled": True, "record.folder": str(blocker / "bags")})
    wait_until(lambda: len(joints) > 100 and len(diags) >= 1, 10.0, "the sim running")
    errors = [m.msg for m in log if m.name == "flutter_sim" and m.level == 40]
    assert len(errors) == 1 and "recording is off" in errors[0] and "not_a_folder" in errors[0]
    recording = next(s for s in diags[-1].status if s.name.endswith("recording"))
    assert recording.level == b"\x01" and "failed" in recording.message
    assert node.recorder is None
    ros.stop_sim(node)
