"""``replay --foxglove``: Foxglove's playback controls (pause, seek, speed, play) drive the replay, driven by the
protocol's own client (tests/ros/foxglove_js/client.js, the PlaybackControlRequest of foxglove-sdk 0.30's
protocol); the bag's messages arrive at their recorded times, and the server's time is the bag's."""

from __future__ import annotations

import socket
import subprocess
import sys
import time

import pytest

from flutter_ros.bag.writer import BagWriter
from tests.bag.bag_helpers import joint_state, subprocess_env
from tests.ros.foxglove_helpers import FoxgloveClient, client_fixture

fox = client_fixture()

T0 = 1_700_000_000_000_000_000  # the bag's first log time [ns]
PERIOD = 10_000_000  # one state every 10 ms
COUNT = 1000  # 10 s


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


@pytest.fixture(scope="module")
def replay(tmp_path_factory: pytest.TempPathFactory):
    from rclpy.serialization import serialize_message

    bag = tmp_path_factory.mktemp("replay") / "states"
    with BagWriter(bag) as writer:
        writer.add_topic("/fin/joint_states", "sensor_msgs/msg/JointState")
        for i in range(COUNT):
            message = joint_state(0)
            message.header.stamp.sec, message.header.stamp.nanosec = divmod(T0 + i * PERIOD, 1_000_000_000)
            writer.write("/fin/joint_states", serialize_message(message), T0 + i * PERIOD, T0 + i * PERIOD)
    port = _free_port()
    process = subprocess.Popen([sys.executable, "-m", "flutter_ros.ros.replay_node", str(bag), "--foxglove",
                                "--foxglove-port", str(port)], env=subprocess_env(), stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True)
    url = f"ws://127.0.0.1:{port}"
    deadline = time.monotonic() + 30.0
    while True:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1.0).close()
            break
        except OSError:
            assert process.poll() is None and time.monotonic() < deadline, "the replay's server did not start"
            time.sleep(0.2)
    yield url, process
    process.terminate()
    process.wait(timeout=20)


def _stamp_s(ns: str | None) -> float:
    assert ns is not None, "no message in the step"
    return (int(ns) - T0) * 1e-9


def test_playback_controls_pause_seek_speed_and_play(replay, fox: FoxgloveClient) -> None:
    url, process = replay
    info = fox(url, "info")
    assert "playbackControl" in info["capabilities"] and "time" in info["capabilities"]
    steps = [
        {"command": "pause", "waitMs": 700},
        {"command": "pause", "seek": T0 + 5_000_000_000, "waitMs": 700},  # a seek while paused: nothing plays
        {"command": "play", "speed": 2.0, "waitMs": 1000},
        {"command": "play", "speed": 1.0, "seek": T0 + 1_000_000_000, "waitMs": 1000},
        {"command": "pause", "waitMs": 500},
    ]
    results = fox(url, "playback", steps=steps)["results"]
    paused, seek_paused, fast, back, paused_again = results
    PAUSED, PLAYING = 1, 0  # foxglove-sdk PlaybackStatus
    assert paused["state"]["status"] == PAUSED and paused["received"] <= 5  # what was in flight
    assert seek_paused["state"]["status"] == PAUSED and seek_paused["state"]["didSeek"]
    assert int(seek_paused["state"]["currentTime"]) == T0 + 5_000_000_000 and seek_paused["received"] == 0
    # playing at twice the speed from 5 s: about 2 s of the bag in the step's second (counted from 0.1 s after
    # the answer, what was on its way before the answer having arrived: 0.2 s of the bag at 2x)
    assert fast["state"]["status"] == PLAYING and fast["state"]["speed"] == 2.0
    assert 5.0 <= _stamp_s(fast["firstStamp"]) <= 5.5
    assert _stamp_s(fast["lastStamp"]) - _stamp_s(fast["firstStamp"]) == pytest.approx(2.0, rel=0.35)
    # back to 1 s: the messages from there, at the recorded rate
    assert back["state"]["didSeek"] and 1.0 <= _stamp_s(back["firstStamp"]) <= 1.3
    assert _stamp_s(back["lastStamp"]) - _stamp_s(back["firstStamp"]) == pytest.approx(1.0, rel=0.35)
    assert paused_again["state"]["status"] == PAUSED and paused_again["received"] <= 5
    assert process.poll() is None


def test_server_time_is_the_bags_time(replay, fox: FoxgloveClient) -> None:
    url, _process = replay
    results = fox(url, "playback", steps=[{"command": "pause", "seek": T0 + 3_000_000_000, "waitMs": 500}])
    times = [int(t) for t in results["times"]]
    assert times and all(T0 <= t <= T0 + COUNT * PERIOD for t in times)
    assert times[-1] == T0 + 3_000_000_000  # held at the seek while paused
