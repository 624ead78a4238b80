"""What a peer on the same domain must not be able to do through the live parameters, and what a fault
must never leave behind: every limit is bounded by the model's envelope, use_sim_time is fixed, an
exception at the physics or a callback boundary is held and reported, live conditions are the parameters
and land in the bag with their time, recording faults never stop the sim."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from mcap.reader import make_reader
from rcl_interfaces.srv import GetParameters
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray
from std_srvs.srv import Trigger

from flutter_ros.bag import bag_info
from flutter_ros.bag.parameters import parameter_timeline
from flutter_ros.model.config import FinConfig
from flutter_ros.model.system import AeroelasticSystem
from flutter_ros.studies.flutter import state_matrix
from tests.bag.full_disk import fill, small_tmpfs
from tests.ros.rosharness import BEST_EFFORT, RELIABLE, RosHarness, harness_fixture, wait_until

ros = harness_fixture()


def _status(diags: list[DiagnosticArray], part: str) -> DiagnosticStatus:
    return next(s for s in diags[-1].status if s.name.endswith(f": {part}"))


def _values(status: DiagnosticStatus) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


def _get(ros: RosHarness, *names: str) -> list:
    response = ros.call(GetParameters, "/flutter_sim/get_parameters", GetParameters.Request(names=list(names)))
    return [v.double_value for v in response.values]


def test_the_speed_ceiling_is_five_linear_flutter_speeds_of_the_model(ros: RosHarness) -> None:
    # independent of the node: the lowest speed where the linear state matrix gets an eigenvalue with Re > 0
    config = FinConfig()
    system = AeroelasticSystem(config)
    grid = np.linspace(1.0, 300.0, 600)
    growth = [np.max(np.linalg.eigvals(state_matrix(system, v)).real) for v in grid]
    k = int(np.argmax(np.array(growth) > 0))
    v_lo, v_hi = grid[k - 1], grid[k]
    node = ros.sim()
    try:
        (descriptor,) = ros.describe("flutter_sim", "limits.max_speed")
        ceiling = descriptor.floating_point_range[0].to_value
        omega0_l = config.reference.speed_to_si(1.0)
        assert 5 * v_lo * omega0_l <= ceiling <= 5 * v_hi * omega0_l
        assert node.envelope.speed_ceiling == ceiling
        (result,) = ros.set_parameters("flutter_sim", **{"limits.max_speed": ceiling * 1.0001})
        assert not result.successful and "out of range" in result.reason
    finally:
        ros.stop_sim(node)


@pytest.fixture
def sim(ros: RosHarness):
    log = ros.rosout()
    diags = ros.collect(DiagnosticArray, "/diagnostics", RELIABLE)
    joints = ros.collect(JointState, "/fin/joint_states", BEST_EFFORT)
    node = ros.sim(**{"diagnostics.period": 0.2})
    wait_until(lambda: len(joints) > 3 and len(diags) >= 2, 10.0, "states and diagnostics")
    yield node, log, diags, joints
    ros.stop_sim(node)


def test_a_command_sets_its_parameter_and_limits_check_the_live_value(ros: RosHarness, sim) -> None:
    node, _log, _diags, _joints = sim
    speed = ros.publisher(Float64, "/fin/speed_cmd")
    offset = ros.publisher(Float64, "/fin/offset_cmd")
    try:
        speed.publish(Float64(data=250.0))
        offset.publish(Float64(data=0.02))
        wait_until(lambda: node.sim.airspeed_mps == 250.0 and node.sim.offset == 0.02, 5.0, "the commands")
        assert _get(ros, "flight.speed", "freeplay.offset") == [250.0, 0.02]
        (result,) = ros.set_parameters("flutter_sim", **{"limits.max_speed": 200.0})
        assert not result.successful and "flight.speed = 250.0" in result.reason
        (result,) = ros.set_parameters("flutter_sim", **{"limits.max_offset": 0.01})
        assert not result.successful and "freeplay.offset = 0.02" in result.reason
    finally:
        ros.destroy_publisher(speed)
        ros.destroy_publisher(offset)


def test_use_sim_time_is_refused_in_real_time_mode_and_time_keeps_going(ros: RosHarness, sim) -> None:
    node, _log, _diags, joints = sim
    (result,) = ros.set_parameters("flutter_sim", use_sim_time=True)
    assert not result.successful and "use_sim_time is fixed at start-up" in result.reason
    assert node.get_parameter("use_sim_time").value is False
    n = len(joints)
    wait_until(lambda: len(joints) > n + 20, 5.0, "more states")
    stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in joints[n:]]
    assert min(stamps) > 1e9 and all(b > a for a, b in zip(stamps, stamps[1:]))


def test_the_largest_disturbance_the_limits_allow_keeps_every_output_finite(ros: RosHarness, sim) -> None:
    node, _log, _diags, joints = sim
    (result,) = ros.set_parameters("flutter_sim", **{"limits.max_disturbance": 1e308})
    assert not result.successful and "out of range" in result.reason
    ceiling = node.envelope.disturbance_ceiling
    assert ros.set_parameters("flutter_sim", **{"limits.max_disturbance": ceiling})[0].successful
    disturbance = ros.publisher(Float64MultiArray, "/flutter_sim/disturbance")
    try:
        n = len(joints)
        for _ in range(15):
            disturbance.publish(Float64MultiArray(data=[ceiling, ceiling]))
            time.sleep(0.01)
        wait_until(lambda: node.sim.diverged, 5.0, "the divergence hold")
        wait_until(lambda: len(joints) > n + 20, 5.0, "states after the disturbances")
        assert all(math.isfinite(v) for m in joints[n:] for v in (*m.position, *m.velocity, *m.effort))
    finally:
        ros.destroy_publisher(disturbance)


def test_a_physics_fault_is_held_reported_once_and_reset(ros: RosHarness, sim, monkeypatch) -> None:
    node, log, diags, joints = sim
    advance = node.sim.advance
    calls = {"n": 0}

    def failing(dt_ns: int) -> bool:
        calls["n"] += 1
        if calls["n"] == 1:
            raise MemoryError("Unable to allocate 1.34 TiB")
        return advance(dt_ns)

    monkeypatch.setattr(node.sim, "advance", failing)
    wait_until(lambda: node.runner.fault is not None, 5.0, "the fault")
    wait_until(lambda: _status(diags, "model").level == DiagnosticStatus.ERROR, 5.0, "diagnostics ERROR")
    assert "MemoryError" in _status(diags, "model").message
    # counted once the diagnostics report the fault: states published before it may still be on their way
    n = len(joints)
    time.sleep(0.3)
    assert len(joints) == n, "no states while held"
    assert node.runner.thread_error is None
    reports = [m.msg for m in log if m.name == "flutter_sim" and "physics fault" in m.msg]
    assert len(reports) == 1 and "1.34 TiB" in reports[0]
    assert ros.call(Trigger, "/flutter_sim/reset", Trigger.Request()).success
    wait_until(lambda: len(joints) > n + 10, 5.0, "states after the reset")
    wait_until(lambda: _status(diags, "model").level == DiagnosticStatus.OK, 5.0, "diagnostics OK")


def test_a_callback_fault_is_caught_counted_and_the_node_goes_on(ros: RosHarness, sim, monkeypatch) -> None:
    node, log, diags, joints = sim

    def broken(alpha_rate: float, beta_rate: float) -> None:
        raise RuntimeError("broken disturbance")

    monkeypatch.setattr(node.sim, "disturb", broken)
    disturbance = ros.publisher(Float64MultiArray, "/flutter_sim/disturbance")
    try:
        disturbance.publish(Float64MultiArray(data=[0.1, 0.0]))
        wait_until(lambda: node.diagnostics.stats.faults == 1, 5.0, "the caught fault")
        wait_until(lambda: _status(diags, "commands").level == DiagnosticStatus.ERROR, 5.0, "diagnostics ERROR")
        assert any("disturbance failed: RuntimeError: broken disturbance" in m.msg for m in log)
        n = len(joints)
        wait_until(lambda: len(joints) > n + 10, 5.0, "states go on")
    finally:
        ros.destroy_publisher(disturbance)


def test_the_watchdog_sees_the_physics_fall_behind(ros: RosHarness, sim, monkeypatch) -> None:
    node, _log, diags, _joints = sim
    advance = node.sim.advance

    def slow(dt_ns: int) -> bool:
        time.sleep(0.004)  # a 1 kHz physics that can do at most 250 steps per second
        return advance(dt_ns)

    monkeypatch.setattr(node.sim, "advance", slow)
    n = len(diags)
    wait_until(lambda: len(diags) > n + 2, 5.0, "two windows")
    timing = _status(diags, "timing")
    assert timing.level == DiagnosticStatus.ERROR and "below 0.5 of the requested 1000.0 Hz" in timing.message
    assert float(_values(timing)["physics step rate [Hz]"]) < 500


def test_a_huge_refused_array_is_logged_short(ros: RosHarness, sim) -> None:
    node, log, _diags, _joints = sim
    commands = ros.publisher(Float64MultiArray, "/fin_controller/commands")
    try:
        commands.publish(Float64MultiArray(data=[0.001] * 1_000_000))
        wait_until(lambda: any(m.msg.startswith("/fin_controller/commands") for m in log), 10.0, "the refusal")
    finally:
        ros.destroy_publisher(commands)
    text = next(m.msg for m in log if m.msg.startswith("/fin_controller/commands"))
    assert len(text) < 300 and "1000000 values" in text
    assert node.diagnostics.stats.received["/fin_controller/commands"] == 1


def test_recording_survives_a_bad_run_name_and_a_full_disk(ros: RosHarness, tmp_path: Path, capfd) -> None:
    # logged at start-up, before /rosout can have matched a subscriber: read from the console (stderr)
    for name in ("../escape", "/abs/olute", "x" * 255):
        node = ros.sim(**{"record.enabled": True, "record.folder": str(tmp_path / "bags"), "record.run_name": name})
        try:
            assert node.recorder is None
            assert "run_name" in node.diagnostics.stats.recording
        finally:
            ros.stop_sim(node)
    assert not (tmp_path / "escape").exists() and not Path("/abs").exists()
    assert list((tmp_path / "bags").iterdir()) == [] if (tmp_path / "bags").exists() else True

    with small_tmpfs(tmp_path / "disk", size="64k") as disk:
        fill(disk)
        joints = ros.collect(JointState, "/fin/joint_states", BEST_EFFORT)
        node = ros.sim(**{"record.enabled": True, "record.folder": str(disk), "record.run_name": "full"})
        try:
            assert node.recorder is None and "No space left" in node.diagnostics.stats.recording
            wait_until(lambda: len(joints) > 10, 5.0, "the sim runs on")
        finally:
            ros.stop_sim(node)
        assert not (disk / "full").exists()
    errors = [line for line in capfd.readouterr().err.splitlines() if "recording is off" in line]
    assert len(errors) == 4 and "No space left on device" in errors[-1]
    assert all("one path component" in e for e in errors[:2]) and "fit a file name" in errors[2]


def test_a_disk_that_fills_mid_run_turns_recording_off_with_one_line(ros: RosHarness, tmp_path: Path) -> None:
    log = ros.rosout()
    diags = ros.collect(DiagnosticArray, "/diagnostics", RELIABLE)
    joints = ros.collect(JointState, "/fin/joint_states", BEST_EFFORT)
    with small_tmpfs(tmp_path / "disk", size="256k") as disk:
        node = ros.sim(**{"record.enabled": True, "record.folder": str(disk), "record.run_name": "run",
                          "diagnostics.period": 0.2})
        try:
            wait_until(lambda: node.recorder.failure is not None, 30.0, "the disk to fill")
            n = len(joints)
            wait_until(lambda: len(joints) > n + 20, 5.0, "the sim runs on")
            wait_until(lambda: _status(diags, "recording").level == DiagnosticStatus.WARN, 5.0, "diagnostics")
            assert "No space left" in _status(diags, "recording").message
        finally:
            ros.stop_sim(node)
    errors = [m.msg for m in log if m.name == "flutter_sim" and "recording is off" in m.msg]
    assert len(errors) == 1 and "No space left" in errors[0]


def test_live_changes_are_in_the_bag_with_their_time_and_no_publish_time_is_zero(ros: RosHarness,
                                                                                  tmp_path: Path) -> None:
    joints = ros.collect(JointState, "/fin/joint_states", RELIABLE)
    node = ros.sim(**{"time.mode": "lockstep", "time.lockstep_wait_matching_subscriptions": 1,
                      "qos.state.reliability": "reliable",
                      "record.enabled": True, "record.folder": str(tmp_path),
                      "record.run_name": "lock"})
    offset = ros.publisher(Float64, "/fin/offset_cmd")
    try:
        wait_until(lambda: len(joints) >= 1, 5.0, "the t = 0 state")
        for k in range(1, 6):
            offset.publish(Float64(data=0.001 * k))
            wait_until(lambda: len(joints) >= k + 1, 5.0, f"state {k}")  # noqa: B023
        assert ros.set_parameters("flutter_sim", **{"freeplay.half_width": 0.003})[0].successful
        offset.publish(Float64(data=0.0))
        wait_until(lambda: len(joints) >= 7, 5.0, "state 6")
    finally:
        ros.destroy_publisher(offset)
        ros.stop_sim(node)
    bag = tmp_path / "lock"
    timeline = parameter_timeline(bag, "/flutter_sim")
    period_ns = 10_000_000  # time.lockstep_period 0.01 s: the k-th command arrives at sim time (k - 1) periods
    assert [timeline.value_at("freeplay.offset", (k - 1) * period_ns) for k in range(1, 6)] == \
        [0.001 * k for k in range(1, 6)]
    assert timeline.value_at("freeplay.offset", 0) == 0.001
    assert timeline.initial["freeplay.half_width"] != 0.003
    assert timeline.value_at("freeplay.half_width", 5 * period_ns) == 0.003
    assert {t.name for t in bag_info(bag).topics} >= {"/parameter_events"}
    with open(bag / "lock_0.mcap", "rb") as stream:
        times = [(m.log_time, m.publish_time) for _s, _c, m in make_reader(stream).iter_messages()]
    assert times and all(publish > 0 for _log, publish in times)
    assert min(log for log, _ in times) == 0  # the t = 0 state, logged at sim time 0
