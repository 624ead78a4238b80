"""runs.cdr: the three state messages decoded from CDR equal rclpy's own deserialization (an independent
implementation of the same ROS 2 wire format), for every alignment the variable-length fields give; and
the fin reader's fast path reads a bag exactly as its general path does."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from flutter_ros.analysis.trajectory import Trajectory
from flutter_ros.runs import cdr as state_cdr
from flutter_ros.runs import fields, reader

rclpy_serialization = pytest.importorskip("rclpy.serialization")


def _joint_state(frame: str, names: list[str], position: list[float], velocity: list[float], effort: list[float]):
    from sensor_msgs.msg import JointState

    msg = JointState(name=names, position=position, velocity=velocity, effort=effort)
    msg.header.frame_id = frame
    msg.header.stamp.sec, msg.header.stamp.nanosec = 1_765_000_123, 987_654_321
    return msg


@pytest.mark.parametrize("frame", ["", "b", "fin_body", "abcdefg"])  # frame_id lengths shift every later field
@pytest.mark.parametrize("names", [["alpha", "beta"], ["alpha", "beta", "actuator"], ["a"]])
def test_joint_state_matches_rclpy(frame: str, names: list[str]) -> None:
    n = len(names)
    position = [0.1 * (k + 1) for k in range(n)]
    velocity = [-1.5e-3 * (k + 2) for k in range(n)]
    for effort in ([], [7.25 * (k + 1) for k in range(n)]):
        msg = _joint_state(frame, names, position, velocity, effort)
        data = rclpy_serialization.serialize_message(msg)
        stamp, got_names, got_p, got_v, got_e = state_cdr.joint_state(data)
        back = rclpy_serialization.deserialize_message(data, type(msg))
        assert stamp == back.header.stamp.sec * 1_000_000_000 + back.header.stamp.nanosec
        assert list(got_names) == list(back.name)
        assert list(got_p) == list(back.position) and list(got_v) == list(back.velocity)
        assert list(got_e) == list(back.effort)


@pytest.mark.parametrize("frame", ["", "fin_hinge", "xyz"])
def test_wrench_and_vector_match_rclpy(frame: str) -> None:
    from geometry_msgs.msg import Vector3Stamped, WrenchStamped

    wrench = WrenchStamped()
    wrench.header.frame_id = frame
    wrench.header.stamp.sec, wrench.header.stamp.nanosec = 42, 5
    wrench.wrench.force.x, wrench.wrench.force.y, wrench.wrench.force.z = 1.0, -2.0, 3.5
    wrench.wrench.torque.x, wrench.wrench.torque.y, wrench.wrench.torque.z = -4.0, 0.123456789, 6e-9
    stamp, values = state_cdr.wrench_stamped(rclpy_serialization.serialize_message(wrench))
    assert stamp == 42 * 1_000_000_000 + 5
    assert values == (1.0, -2.0, 3.5, -4.0, 0.123456789, 6e-9)
    vector = Vector3Stamped()
    vector.header.frame_id = frame
    vector.header.stamp.sec = 7
    vector.vector.x, vector.vector.y, vector.vector.z = 250.0, 25.0, -1.7e-3
    stamp, values = state_cdr.vector3_stamped(rclpy_serialization.serialize_message(vector))
    assert stamp == 7 * 1_000_000_000 and values == (250.0, 25.0, -1.7e-3)


def test_big_endian_is_refused_for_the_general_path() -> None:
    data = bytearray(rclpy_serialization.serialize_message(_joint_state("f", ["alpha", "beta"], [0, 0], [0, 0], [])))
    data[1] = 0  # CDR_BE encapsulation
    with pytest.raises(state_cdr.NotLittleEndianCdr):
        state_cdr.joint_state(bytes(data))


def _arrays_equal(x: object, y: object, what: str) -> None:
    if x is None or y is None:
        assert x is None and y is None, what
        return
    x, y = np.asarray(x), np.asarray(y)
    assert x.shape == y.shape, what
    if x.dtype.kind in "fc":
        assert np.array_equal(x, y, equal_nan=True), what
    else:
        assert np.array_equal(x, y), what


def _runs_equal(a: Trajectory, b: Trajectory) -> None:
    """Two reads of one bag: every array of the record, every signal and every condition, exactly."""
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if f.name == "signals":
            assert sorted(x) == sorted(y)
            for name in x:
                _arrays_equal(x[name][0], y[name][0], f"{name} times")
                _arrays_equal(x[name][1], y[name][1], name)
        elif f.name == "conditions":
            assert sorted(x) == sorted(y)
            for name in x:
                _arrays_equal(x[name].times, y[name].times, f"condition {name} times")
                _arrays_equal(x[name].values, y[name].values, f"condition {name}")
        elif f.name == "metadata":
            assert x["parameters"] == y["parameters"] and x["bag"] == y["bag"]
        elif isinstance(x, np.ndarray) or x is None:
            _arrays_equal(x, y, f.name)
        else:
            assert x == y, f.name


def test_reader_fast_path_equals_general_path(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from tests.bag.bag_helpers import write_sample_bag

    bag = tmp_path / "sample"
    write_sample_bag(bag, 300, parameters={"speed": 13.0})
    fast = reader.read_fin_run(bag)
    assert fast.t.size == 300 and fast.signal("speed_cmd")[1].size == 12 and fast.signal("offset_cmd")[1].size == 12

    def refuse(*_args: object) -> None:
        raise state_cdr.NotLittleEndianCdr("forced: the general path")

    monkeypatch.setattr(fields, "_CDR_DECODERS", dict.fromkeys(fields._CDR_DECODERS, refuse))
    _runs_equal(fast, reader.read_fin_run(bag))
