"""replay: the pacing (no ROS needed) and the node republishing to a real rclpy subscriber over DDS."""

from __future__ import annotations

import os
import signal
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from rclpy.serialization import serialize_message

from flutter_ros.bag.writer import BagWriter
from flutter_ros.ros.replay_node import BagPlayer, ReplayOptions
from tests.bag.bag_helpers import joint_state, python, ros_domain, subprocess_env

N = 50
STEP_NS = 10_000_000  # 100 Hz
T0 = 1_700_000_000_000_000_000


def _write(bag: Path, topic: str) -> list[bytes]:
    data = [serialize_message(joint_state(i)) for i in range(N)]
    with BagWriter(bag) as writer:
        writer.add_topic(topic, "sensor_msgs/msg/JointState")
        for i, payload in enumerate(data):
            writer.write(topic, payload, T0 + i * STEP_NS)
    return data


def test_player_paces_by_log_time_rate_and_offset(tmp_path):
    data = _write(tmp_path / "paced", "/fin/joint_states")
    sent: list[tuple[float, bytes]] = []
    options = ReplayOptions(bag=tmp_path / "paced", rate=2.0, start_offset=0.2)
    player = BagPlayer(options, ["/fin/joint_states"], lambda _t, d: sent.append((time.monotonic(), d)),
                       threading.Event())
    player.run()
    assert [d for _t, d in sent] == data[20:]  # 0.2 s of 10 ms steps skipped
    assert player.played_span_ns == (T0 + 20 * STEP_NS, T0 + (N - 1) * STEP_NS)
    gaps = np.diff([t for t, _d in sent])
    assert abs(np.median(gaps) - 0.005) < 0.001  # 10 ms recorded, twice as fast
    assert 0.12 < sent[-1][0] - sent[0][0] < 0.3  # 29 steps * 5 ms = 0.145 s


def test_player_loops_until_stopped(tmp_path):
    _write(tmp_path / "looped", "/fin/joint_states")
    stop = threading.Event()
    count = []

    def publish(_topic, _data):
        count.append(1)
        if len(count) == 2 * N + 5:
            stop.set()

    player = BagPlayer(ReplayOptions(bag=tmp_path / "looped", rate=20.0, loop=True), ["/fin/joint_states"], publish,
                       stop)
    assert player.played_span_ns is None
    player.run()
    assert len(count) == 2 * N + 5
    assert player.loops == 3 and player.played_span_ns == (T0, T0 + (N - 1) * STEP_NS)  # each pass, the same span


def test_options_are_validated():
    with pytest.raises(ValueError):
        ReplayOptions(bag=Path("x"), rate=0.0)


@pytest.mark.ros
def test_replay_node_republishes_over_dds(tmp_path):
    """The replay node (a subprocess) -> DDS -> an rclpy subscriber here; SIGINT ends it with 0."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    domain = ros_domain()
    topic = f"/bagtest{os.getpid()}/joint_states"
    _write(tmp_path / "replayed", topic)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node("bag_replay_test", context=context)
    received: list[JointState] = []
    clocks: list[int] = []
    node.create_subscription(JointState, topic, received.append, 100)
    node.create_subscription(Clock, "/clock", lambda m: clocks.append(m.clock.sec * 10**9 + m.clock.nanosec),
                             QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    process = subprocess.Popen(
        [python(), "-m", "flutter_ros.ros.replay_node", str(tmp_path / "replayed"), "--loop", "--rate", "2",
         "--clock", "--delay", "1.0"],
        env=subprocess_env(domain), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )
    try:
        deadline = time.monotonic() + 20
        while len(received) < N + N // 2 and time.monotonic() < deadline and process.poll() is None:
            executor.spin_once(timeout_sec=0.05)
        process.send_signal(signal.SIGINT)
        code = process.wait(timeout=15)
    finally:
        if process.poll() is None:
            process.kill()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    output = process.stdout.read()
    assert code == 0, output
    assert len(received) >= N + N // 2, output
    # discovery may cost the first few messages of the first pass; the rest is the bag, in order, looping
    expected = [joint_state(i) for i in range(N)]
    start = expected.index(received[0])
    assert received == [expected[(start + k) % N] for k in range(len(received))]
    assert clocks and all(T0 <= c <= T0 + N * STEP_NS for c in clocks)


def _conditions_played(tmp_path: Path, start_offset: float) -> tuple[list[tuple[str, object]], list[bytes]]:
    """What a player applies and publishes, in order, for a recorded speed change at state 20 (log time),
    and the payloads written (compared as written: CDR leaves its padding bytes unset, so two serializations
    of one message need not be equal byte for byte)."""
    from flutter_ros.bag.parameters import ParameterTimeline

    data = _write(tmp_path / "conditions", "/fin/joint_states")
    timeline = ParameterTimeline({"flight.speed": 250.0, "freeplay.half_width": 0.001},
                                 {"flight.speed": ((T0 + 20 * STEP_NS, 200.0),)})
    events: list[tuple[str, object]] = []
    player = BagPlayer(ReplayOptions(bag=tmp_path / "conditions", rate=10.0, start_offset=start_offset),
                       ["/fin/joint_states"], lambda _t, d: events.append(("message", d)), threading.Event(),
                       timeline, lambda values: events.append(("apply", dict(values))))
    player.run()
    return events, data


def test_player_applies_the_recorded_conditions_at_their_times(tmp_path):
    events, data = _conditions_played(tmp_path, start_offset=0.0)
    # the changing parameter's start value first (unchanged ones are not touched), then the change just
    # before the message logged at the same time
    assert events[0] == ("apply", {"flight.speed": 250.0})
    assert events[1:21] == [("message", d) for d in data[:20]]
    assert events[21] == ("apply", {"flight.speed": 200.0})
    assert events[22:] == [("message", d) for d in data[20:]]


def test_player_starts_from_the_conditions_in_force_at_the_offset(tmp_path):
    events, _ = _conditions_played(tmp_path, start_offset=0.25)  # 25 steps in: after the change
    assert events[0] == ("apply", {"flight.speed": 200.0})
    assert [kind for kind, _ in events[1:]] == ["message"] * (N - 25)
