"""``replay``: republish a recorded bag on its ROS 2 topics with the recorded timing.

Messages go out as the recorded CDR bytes (rclpy's serialized publishing), paced by their log
times divided by ``--rate``, with each topic's recorded offered QoS; ``--clock`` also publishes
``/clock`` (at ``--clock-hz``) from the bag's time, for nodes running with ``use_sim_time``.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from flutter_ros.bag.errors import BagError
from flutter_ros.bag.reader import BagReader, TopicInfo
from flutter_ros.ros.topics import CLOCK

__all__ = ["BagPlayer", "ReplayOptions", "add_arguments", "main", "replay"]

CLOCK_TOPIC = CLOCK.name


@dataclass(frozen=True)
class ReplayOptions:
    """What to replay and how.

    Attributes:
        bag: bag directory or ``.mcap`` file.
        rate: playback speed factor (2.0 = twice as fast).
        start_offset: skip this much of the bag's beginning [s of log time].
        loop: start again at the end, until interrupted.
        clock: publish ``/clock`` from the bag's time.
        clock_hz: ``/clock`` rate [Hz of wall time].
        delay: wait this long before the first message [s], e.g. for discovery.
        topics: replay only these topics (all when empty).
    """

    bag: Path
    rate: float = 1.0
    start_offset: float = 0.0
    loop: bool = False
    clock: bool = False
    clock_hz: float = 100.0
    delay: float = 0.0
    topics: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.rate <= 0 or self.clock_hz <= 0 or self.start_offset < 0 or self.delay < 0:
            raise ValueError("rate and clock_hz must be positive, start_offset and delay non-negative")


class BagPlayer:
    """Paces a bag's raw messages in wall time; ROS-free, so the timing is testable on its own.

    ``publish(topic, data)`` is called for each message; ``bag_time_ns()`` is the bag's log time
    that corresponds to now (what ``/clock`` shows), held at the last message's time at the end.
    """

    def __init__(
        self,
        options: ReplayOptions,
        topics: Sequence[str],
        publish: Callable[[str, bytes], None],
        stop: threading.Event,
    ) -> None:
        self._options = options
        self._topics = list(topics)
        self._publish = publish
        self._stop = stop
        self._lock = threading.Lock()
        # (bag log time [ns], wall monotonic [s] at that bag time, last log time [ns]) of the current pass
        self._origin: tuple[int, float, int] | None = None
        self.published = 0
        self.loops = 0

    def bag_time_ns(self) -> int | None:
        with self._lock:
            origin = self._origin
        if origin is None:
            return None
        bag_ns, wall_s, end_ns = origin
        return min(end_ns, bag_ns + int((time.monotonic() - wall_s) * self._options.rate * 1e9))

    def run(self) -> None:
        """Play once, or until ``stop`` is set when looping."""
        if self._options.delay and self._stop.wait(self._options.delay):
            return
        while not self._stop.is_set():
            self._play_once()
            self.loops += 1
            if not self._options.loop:
                return

    def _play_once(self) -> None:
        rate = self._options.rate
        with BagReader(self._options.bag) as reader:
            info = reader.info()
            if info.start_ns is None:
                return
            first_ns = info.start_ns + int(self._options.start_offset * 1e9)
            wall_origin = time.monotonic()
            with self._lock:
                self._origin = (first_ns, wall_origin, info.end_ns if info.end_ns is not None else first_ns)
            for message in reader.raw_messages(self._topics):
                if message.log_time < first_ns:
                    continue
                delay = wall_origin + (message.log_time - first_ns) * 1e-9 / rate - time.monotonic()
                if delay > 0 and self._stop.wait(delay):
                    return
                if self._stop.is_set():
                    return
                self._publish(message.topic, message.data)
                self.published += 1


def _message_class(type_name: str) -> type:
    package, namespace, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.{namespace}"), name)


def _publishable(info: Sequence[TopicInfo], options: ReplayOptions, logger: Any) -> list[tuple[TopicInfo, type]]:
    chosen = []
    for topic in info:
        if options.topics and topic.name not in options.topics:
            continue
        if options.clock and topic.name == CLOCK_TOPIC:
            logger.info("not replaying the recorded /clock: --clock publishes it from the bag's time")
            continue
        try:
            chosen.append((topic, _message_class(topic.type)))
        except (ImportError, AttributeError, ValueError):
            logger.warning(f"skipping {topic.name}: type {topic.type!r} is not installed")
    return chosen


def replay(options: ReplayOptions, ros_args: Sequence[str] | None = None) -> int:
    """Run the replay node until the bag ends (or, with ``loop``, until SIGINT); return the exit code."""
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.signals import SignalHandlerOptions
    from rosgraph_msgs.msg import Clock

    from flutter_ros.ros.signals import install_interrupt_handlers

    try:
        with BagReader(options.bag) as reader:
            topics = reader.info().topics
    except BagError as err:
        print(f"replay: {err}", file=sys.stderr)
        return 1

    # our handlers, not rclpy's: the context stays valid until the node has logged its summary and closed
    rclpy.init(args=list(ros_args) if ros_args is not None else None, signal_handler_options=SignalHandlerOptions.NO)
    interrupt = install_interrupt_handlers()
    node = Node("flutter_ros_replay")
    stop = threading.Event()
    publishers = {}
    for topic, message_class in _publishable(topics, options, node.get_logger()):
        qos = topic.offered_qos_profiles[0].to_rclpy() if topic.offered_qos_profiles else QoSProfile(depth=10)
        publishers[topic.name] = node.create_publisher(message_class, topic.name, qos)

    def publish(name: str, data: bytes) -> None:
        publishers[name].publish(data)

    player = BagPlayer(options, list(publishers), publish, stop)

    if options.clock:
        # reliable offers match both best-effort (rclpy/rclcpp time sources) and reliable subscribers
        clock_qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)
        clock_publisher = node.create_publisher(Clock, CLOCK_TOPIC, clock_qos)

        def publish_clock() -> None:
            now_ns = player.bag_time_ns()
            if now_ns is not None:
                message = Clock()
                message.clock.sec, message.clock.nanosec = divmod(now_ns, 1_000_000_000)
                clock_publisher.publish(message)

        node.create_timer(1.0 / options.clock_hz, publish_clock)

    failure: list[BaseException] = []

    def play() -> None:
        try:
            player.run()
        except (BagError, OSError) as err:
            failure.append(err)
        finally:
            stop.set()

    node.get_logger().info(
        f"replaying {options.bag}: {len(publishers)} topics, rate {options.rate}, "
        f"offset {options.start_offset} s{', loop' if options.loop else ''}{', /clock' if options.clock else ''}"
    )
    thread = threading.Thread(target=play, name="replay", daemon=True)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    thread.start()
    try:
        while not stop.is_set() and not interrupt.received:
            executor.spin_once(timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        stop.set()
        thread.join()
        node.get_logger().info(f"published {player.published} messages in {player.loops} pass(es)")
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    if failure:
        print(f"replay: {failure[0]}", file=sys.stderr)
        return 1
    return 0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", type=Path, help="bag directory or .mcap file")
    parser.add_argument("--rate", type=float, default=1.0, help="playback speed factor (default 1)")
    parser.add_argument("--start-offset", type=float, default=0.0, metavar="S",
                        help="skip the first S seconds of the bag")
    parser.add_argument("--loop", action="store_true", help="play again from the start until interrupted")
    parser.add_argument("--clock", action="store_true", help="publish /clock from the bag's time")
    parser.add_argument("--clock-hz", type=float, default=100.0, help="/clock rate [Hz] (default 100)")
    parser.add_argument("--delay", type=float, default=0.0, metavar="S",
                        help="wait S seconds before the first message (discovery)")
    parser.add_argument("--topics", nargs="+", default=(), metavar="TOPIC", help="replay only these topics")


def options_from_args(args: argparse.Namespace) -> ReplayOptions:
    return ReplayOptions(
        bag=args.bag, rate=args.rate, start_offset=args.start_offset, loop=args.loop, clock=args.clock,
        clock_hz=args.clock_hz, delay=args.delay, topics=tuple(args.topics),
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Console script ``replay`` (``ros2 run flutter_ros replay BAG [--ros-args ...]``)."""
    from rclpy.utilities import remove_ros_args

    argv = list(sys.argv if argv is None else ["replay", *argv])
    parser = argparse.ArgumentParser(prog="replay", description=__doc__.splitlines()[0])
    add_arguments(parser)
    args = parser.parse_args(remove_ros_args(argv)[1:])
    try:
        options = options_from_args(args)
    except ValueError as err:
        parser.error(str(err))
    return replay(options, ros_args=argv)


if __name__ == "__main__":
    sys.exit(main())
