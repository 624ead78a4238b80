"""``replay``: republish a recorded bag on its ROS 2 topics with the recorded timing.

Messages go out as the recorded CDR bytes (rclpy's serialized publishing), paced by their log
times divided by ``--rate``, with each topic's recorded offered QoS; ``--clock`` also publishes
``/clock`` (at ``--clock-hz``) from the bag's time, for nodes running with ``use_sim_time``.

The recorded conditions (the recorded /parameter_events go out with the other topics) can also be
applied: ``--apply-conditions NODE`` sets, through NODE's ``set_parameters`` service, every live parameter
that the recorded node of the same name changed during the run: its value in force at the start of the
replay first, then each change at its recorded time (paced like the messages), so a live sim re-runs the
recording's speed, offset and freeplay changes.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from flutter_ros.bag.errors import BagError
from flutter_ros.bag.parameters import ParameterTimeline, parameter_timeline
from flutter_ros.bag.reader import BagReader, TopicInfo
from flutter_ros.ros.topics import CLOCK

__all__ = ["BagPlayer", "ReplayOptions", "add_arguments", "main", "replay"]

CLOCK_TOPIC = CLOCK.name

#: sets live parameters to recorded values: ``apply({name: value, ...})``
ApplyConditions = Callable[[Mapping[str, Any]], None]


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
        apply_conditions: fully qualified name of a node whose live parameters are set to the recorded
            conditions of the node of that name, at their recorded times (None: not applied).
    """

    bag: Path
    rate: float = 1.0
    start_offset: float = 0.0
    loop: bool = False
    clock: bool = False
    clock_hz: float = 100.0
    delay: float = 0.0
    topics: tuple[str, ...] = ()
    apply_conditions: str | None = None

    def __post_init__(self) -> None:
        if self.rate <= 0 or self.clock_hz <= 0 or self.start_offset < 0 or self.delay < 0:
            raise ValueError("rate and clock_hz must be positive, start_offset and delay non-negative")


class BagPlayer:
    """Paces a bag's raw messages in wall time; ROS-free, so the timing is testable on its own.

    ``publish(topic, data)`` is called for each message; ``bag_time_ns()`` is the bag's log time
    that corresponds to now (what ``/clock`` shows), held at the last message's time at the end.

    With ``conditions`` (the recorded parameter timeline) and ``apply(values)``, the parameters that change
    in the timeline are applied: ``apply`` gets their values in force at the start of each pass, then each
    change ``{name: value}`` when the replay reaches its recorded time.

    Parameters
    ----------
    options : ReplayOptions
        The bag, rate, start offset, loop and delay.
    topics : sequence of str
        Topics to play (their raw messages go to ``publish``).
    publish : callable
        ``publish(topic, data)`` for each message, CDR bytes.
    stop : threading.Event
        Set to end the playback.
    conditions : ParameterTimeline, optional
        The recorded parameters to apply.
    apply : callable, optional
        ``apply({name: value, ...})``; without it nothing is applied.
    """

    def __init__(
        self,
        options: ReplayOptions,
        topics: Sequence[str],
        publish: Callable[[str, bytes], None],
        stop: threading.Event,
        conditions: ParameterTimeline | None = None,
        apply: ApplyConditions | None = None,
    ) -> None:
        self._options = options
        self._topics = list(topics)
        self._publish = publish
        self._stop = stop
        self._apply = apply
        self._conditions = conditions if apply is not None else None
        self.applied = 0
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
        with BagReader(self._options.bag) as reader:
            info = reader.info()
            if info.start_ns is None:
                return
            first_ns = info.start_ns + int(self._options.start_offset * 1e9)
            wall_origin = time.monotonic()
            with self._lock:
                self._origin = (first_ns, wall_origin, info.end_ns if info.end_ns is not None else first_ns)
            changes = self._start_conditions(first_ns)
            for message in reader.raw_messages(self._topics):
                if message.log_time < first_ns:
                    continue
                if not self._wait_until(wall_origin, first_ns, message.log_time):
                    return
                while changes and changes[0][0] <= message.log_time:
                    self._apply_change(changes.pop(0))
                self._publish(message.topic, message.data)
                self.published += 1
            for change in changes:  # changes after the last message, at their times
                if not self._wait_until(wall_origin, first_ns, change[0]):
                    return
                self._apply_change(change)

    def _wait_until(self, wall_origin: float, first_ns: int, log_ns: int) -> bool:
        """Sleep until the bag time ``log_ns`` is due; False when stopped."""
        delay = wall_origin + (log_ns - first_ns) * 1e-9 / self._options.rate - time.monotonic()
        if delay > 0 and self._stop.wait(delay):
            return False
        return not self._stop.is_set()

    def _start_conditions(self, first_ns: int) -> list[tuple[int, str, Any]]:
        """Apply the conditions in force at ``first_ns``; the later changes, in time order."""
        if self._conditions is None or self._apply is None or not self._conditions.changes:
            return []
        timeline = self._conditions
        start = {name: timeline.value_at(name, first_ns) for name in timeline.changes}
        self._apply(start)
        self.applied += 1
        later = [(t, name, value) for name, history in timeline.changes.items() for t, value in history if t > first_ns]
        return sorted(later, key=lambda change: change[0])

    def _apply_change(self, change: tuple[int, str, Any]) -> None:
        assert self._apply is not None
        self._apply({change[1]: change[2]})
        self.applied += 1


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


def _condition_applier(node: Any, options: ReplayOptions) -> tuple[ParameterTimeline, ApplyConditions]:
    """The recorded timeline of ``options.apply_conditions`` and a function that sets those values on the live
    node of that name (asynchronously; a refused value is logged with the node's reason)."""
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    target = options.apply_conditions
    assert target is not None
    timeline = parameter_timeline(options.bag, target)
    client = node.create_client(SetParameters, f"{target.rstrip('/')}/set_parameters")
    if not client.wait_for_service(timeout_sec=max(5.0, options.delay)):
        node.get_logger().warning(f"{target}/set_parameters is not available: the recorded conditions are not applied")
    logger = node.get_logger()

    def apply(values: Mapping[str, Any]) -> None:
        request = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()
                                                    for name, value in values.items()])
        names = list(values)

        def done(future: Any) -> None:
            response = future.result()
            for name, result in zip(names, response.results if response is not None else []):
                if not result.successful:
                    logger.warning(f"{target} refused {name} = {values[name]!r}: {result.reason}")

        client.call_async(request).add_done_callback(done)

    if not timeline.changes:
        logger.info(f"the bag records no parameter change of {target}: no condition to apply")
    return timeline, apply


def replay(options: ReplayOptions, ros_args: Sequence[str] | None = None) -> int:
    """Run the replay node until the bag ends (or, with ``loop``, until SIGINT); return the exit code.

    Parameters
    ----------
    options : ReplayOptions
        What to replay and how.
    ros_args : sequence of str, optional
        Command line with ``--ros-args`` for ``rclpy.init`` (default: ``sys.argv``).
    """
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

    conditions, apply = None, None
    if options.apply_conditions is not None:
        conditions, apply = _condition_applier(node, options)
    player = BagPlayer(options, list(publishers), publish, stop, conditions, apply)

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
        applied = f", applied {player.applied} condition change(s)" if options.apply_conditions else ""
        node.get_logger().info(f"published {player.published} messages in {player.loops} pass(es){applied}")
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    if failure:
        print(f"replay: {failure[0]}", file=sys.stderr)
        return 1
    return 0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``replay`` (and ``flutter-ros replay``) to ``parser``."""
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
    parser.add_argument("--apply-conditions", default=None, metavar="NODE",
                        help="set NODE's live parameters (e.g. /flutter_sim) to the conditions that the node of "
                             "that name recorded, at their recorded times")


def options_from_args(args: argparse.Namespace) -> ReplayOptions:
    """The :class:`ReplayOptions` of the parsed ``args`` (``ValueError`` for invalid ones)."""
    return ReplayOptions(
        bag=args.bag, rate=args.rate, start_offset=args.start_offset, loop=args.loop, clock=args.clock,
        clock_hz=args.clock_hz, delay=args.delay, topics=tuple(args.topics), apply_conditions=args.apply_conditions,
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
