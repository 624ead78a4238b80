"""A real recording replayed in-process with ``replay_run``: the record it returns is the fin's run over the
log-time span that was played, sample for sample what ``read_fin_run`` reads from the bag over that span,
and the states a live subscriber received from a looped replay are among its samples."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np
import pytest
from sensor_msgs.msg import JointState

from flutter_ros.bag.reader import BagReader
from flutter_ros.interface.topics import JOINT_STATES
from flutter_ros.ros.replay_node import ReplayOptions, replay_run
from flutter_ros.runs.reader import read_fin_run
from tests.ros.rosharness import BEST_EFFORT, RosHarness, harness_fixture

pytestmark = [pytest.mark.ros, pytest.mark.slow]

ros = harness_fixture()

START_SPEED, COMMANDED_SPEED = 250.0, 200.0  # m/s


@pytest.fixture(scope="module")
def recorded(ros: RosHarness, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A run of the sim with a speed command (a signal and a condition change) after 300 states."""
    folder = tmp_path_factory.mktemp("replay_record")
    return ros.record_speed_change(folder, "played", START_SPEED, COMMANDED_SPEED, 300)


def _log_times(bag: Path) -> tuple[np.ndarray, np.ndarray]:
    """Log times [ns] of every message, and of the /fin/joint_states messages (in the reader's order)."""
    with BagReader(bag) as reader:
        messages = [(m.topic, m.log_time) for m in reader.raw_messages()]
    every = np.array([t for _topic, t in messages], dtype=np.int64)
    states = np.array([t for topic, t in messages if topic == JOINT_STATES.name], dtype=np.int64)
    return every, states


def _offset_between_ticks(every: np.ndarray, states: np.ndarray, fraction: float) -> float:
    """A start offset [s] in the middle of the widest gap between two messages near ``fraction`` of the
    states: no tick's messages (state, moment, flight condition) straddle the start of the span."""
    k = int(fraction * states.size)
    window = every[(every > states[k - 20]) & (every <= states[k + 20])]
    gaps = np.diff(window)
    i = int(np.argmax(gaps))
    return float((int(window[i]) + int(gaps[i]) // 2 - int(every[0])) / 1e9)


def _expected_part(bag: Path, start_ns: int, end_ns: int) -> tuple[object, np.ndarray]:
    """The whole-bag record and the mask of its samples whose state message was logged within the span."""
    _every, states = _log_times(bag)
    whole = read_fin_run(bag)
    assert whole.t.size == states.size
    return whole, (states >= start_ns) & (states <= end_ns)


def test_replay_run_returns_what_was_played(ros: RosHarness, recorded: Path) -> None:
    every, states = _log_times(recorded)
    offset = _offset_between_ticks(every, states, 0.25)
    played = replay_run(ReplayOptions(bag=recorded, rate=4.0, start_offset=offset, delay=0.5),
                        domain_id=ros.domain_id)

    info = played.metadata["replay"]
    assert info["start_ns"] == int(every[0]) + int(offset * 1e9)
    assert info["end_ns"] == int(every[-1])  # one whole pass, to the bag's last message
    assert info["passes"] == 1 and info["published"] == int(np.count_nonzero(every >= info["start_ns"]))
    whole, inside = _expected_part(recorded, info["start_ns"], info["end_ns"])
    assert 0 < np.count_nonzero(inside) < whole.t.size  # the offset skipped a quarter of the states

    np.testing.assert_array_equal(played.t, whole.t[inside])
    np.testing.assert_array_equal(played.states, whole.states[inside])
    assert played.hinge_moment is not None and whole.hinge_moment is not None
    np.testing.assert_array_equal(played.hinge_moment, whole.hinge_moment[inside])
    np.testing.assert_array_equal(played.airspeed_mps, whole.airspeed_mps[inside])
    # the speed command, on its log time, lies within the span; so does the change of the condition
    np.testing.assert_array_equal(played.signal("speed_cmd")[1], [COMMANDED_SPEED])
    np.testing.assert_array_equal(played.signal("speed_cmd")[0], whole.signal("speed_cmd")[0])
    speed = played.conditions["flight.speed"]
    assert speed.initial == START_SPEED and [v for _t, v in speed.changes] == [COMMANDED_SPEED]
    assert speed.times[0] == info["start_ns"] / 1e9
    for name in ("flight.speed", "airspeed_mps", "offset"):
        np.testing.assert_array_equal(played.conditions[name].at(played.t), whole.conditions[name].at(played.t))


def test_replay_run_with_loop_holds_the_span_once(ros: RosHarness, recorded: Path) -> None:
    every, states = _log_times(recorded)
    offset = _offset_between_ticks(every, states, 0.5)
    per_pass = int(np.count_nonzero(states >= int(every[0]) + int(offset * 1e9)))
    received = ros.collect(JointState, JOINT_STATES.name, BEST_EFFORT)
    stop = threading.Event()

    def stop_in_the_third_pass() -> None:  # from what a subscriber receives (a lost state only delays it)
        deadline = time.monotonic() + 60.0
        while len(received) < 2.3 * per_pass and time.monotonic() < deadline and not stop.is_set():
            time.sleep(0.005)
        stop.set()

    watcher = threading.Thread(target=stop_in_the_third_pass, daemon=True)
    watcher.start()
    try:
        played = replay_run(ReplayOptions(bag=recorded, rate=5.0, start_offset=offset, loop=True, delay=2.0),
                            domain_id=ros.domain_id, stop=stop)
    finally:
        stop.set()
        watcher.join()
    info = played.metadata["replay"]
    assert info["passes"] >= 3 and info["published"] > 2 * per_pass
    assert info["end_ns"] == int(every[-1])  # the furthest any pass got: the bag's end
    whole, inside = _expected_part(recorded, info["start_ns"], info["end_ns"])
    np.testing.assert_array_equal(played.t, whole.t[inside])
    np.testing.assert_array_equal(played.states, whole.states[inside])
    # what a live subscriber got from the replay (each pass) are samples of the record (best effort: some
    # may be lost; the first pass may start before discovery)
    stamps = np.array([(m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec) / 1e9 for m in received])
    assert stamps.size > 2 * per_pass
    assert np.all(np.isin(stamps, played.t))
