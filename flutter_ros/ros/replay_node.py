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
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from flutter_ros.bag.errors import BagError
from flutter_ros.bag.parameters import ParameterTimeline, parameter_timeline
from flutter_ros.bag.reader import BagReader, TopicInfo
from flutter_ros.ros.bag_player import ApplyConditions, BagPlayer, ReplayOptions
from flutter_ros.ros.topics import CLOCK

if TYPE_CHECKING:  # the record's modules (numpy, scipy) load only for replay_run, not for the console script
    from flutter_ros.analysis.trajectory import Trajectory
    from flutter_ros.fin.run_reader import FinTopicNames

__all__ = ["BagPlayer", "ReplayOptions", "add_arguments", "main", "replay", "replay_run"]

CLOCK_TOPIC = CLOCK.name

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


def _bag_topics(bag: Path) -> list[TopicInfo]:
    with BagReader(bag) as reader:
        return list(reader.info().topics)


def _play(options: ReplayOptions, topics: Sequence[TopicInfo], context: Any,
          interrupted: Callable[[], bool]) -> tuple[BagPlayer, BaseException | None]:
    """The replay node on ``context`` (rclpy initialised on it) until the bag ends or ``interrupted()``; the
    player (what was played) and the error that ended the playback, if any. Shuts ``context`` down."""
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    node = Node("flutter_ros_replay", context=context)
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
    served = None  # --foxglove: the bag's topics and Foxglove's playback controls (flutter_ros/ros/foxglove)
    if options.foxglove:
        from flutter_ros.ros.foxglove.replay import start_replay_server
        served = start_replay_server(node, options, [(t.name, t.type) for t in topics if t.name in publishers])
    player = BagPlayer(options, list(publishers), publish, stop, conditions, apply,
                       tap=served.log if served is not None else None)
    if served is not None:
        served.attach(player)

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
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    thread.start()
    try:
        while not stop.is_set() and not interrupted():
            executor.spin_once(timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        stop.set()
        thread.join()
        if served is not None:
            served.close()
        applied = f", applied {player.applied} condition change(s)" if options.apply_conditions else ""
        node.get_logger().info(f"published {player.published} messages in {player.loops} pass(es){applied}")
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    return player, failure[0] if failure else None


def replay(options: ReplayOptions, ros_args: Sequence[str] | None = None) -> int:
    """Run the replay node until the bag ends (or, with ``loop``, until SIGINT); return the exit code.

    Parameters
    ----------
    options : ReplayOptions
        What to replay and how.
    ros_args : sequence of str, optional
        Command line with ``--ros-args`` for ``rclpy.init`` (default: ``sys.argv``).

    Returns
    -------
    int
        0 when the bag was played, 1 when it could not be read.
    """
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from flutter_ros.ros.signals import install_interrupt_handlers

    try:
        topics = _bag_topics(options.bag)
    except BagError as err:
        print(f"replay: {err}", file=sys.stderr)
        return 1

    # our handlers, not rclpy's: the context stays valid until the node has logged its summary and closed
    rclpy.init(args=list(ros_args) if ros_args is not None else None, signal_handler_options=SignalHandlerOptions.NO)
    interrupt = install_interrupt_handlers()
    _player, failure = _play(options, topics, None, lambda: interrupt.received)
    if failure is not None:
        print(f"replay: {failure}", file=sys.stderr)
        return 1
    return 0


def replay_run(options: ReplayOptions, ros_args: Sequence[str] | None = None, *, domain_id: int | None = None,
               stop: threading.Event | None = None, names: FinTopicNames | None = None) -> Trajectory:
    """Replay a fin run as :func:`replay` does and return what was played as a
    :class:`~flutter_ros.analysis.trajectory.Trajectory`.

    The node runs on an rclpy context of its own (the caller may use rclpy too) until the bag ends, ``stop``
    is set, or (called from the main thread) SIGINT/SIGTERM, whose handlers are restored afterwards.

    The record is :func:`~flutter_ros.fin.run_reader.read_fin_run` of the bag over the log-time span that was
    played (:attr:`BagPlayer.played_span_ns`): from the start offset to the last message published, so the
    states, moments and signals come from exactly the messages the replay sent on the fin's topics, and the
    conditions are the run's, restricted to the span. With ``loop`` every pass plays the same span, so the
    record holds it once: from the start offset to the furthest message any pass published (``passes`` in
    the metadata says how many passes there were). A replay stopped before its first message gives an empty
    record (no samples).

    Parameters
    ----------
    options : ReplayOptions
        What to replay and how (``topics`` selects what is published; the record is of the fin's topics
        over the span played).
    ros_args : sequence of str, optional
        Arguments with ``--ros-args`` for ``rclpy.init`` (default: none).
    domain_id : int, optional
        ROS domain to publish on (default: ``ROS_DOMAIN_ID``).
    stop : threading.Event, optional
        Set (from another thread) to end the playback, e.g. of a ``loop``.
    names : FinTopicNames, optional
        The fin's topic names in the bag (default: the node's).

    Returns
    -------
    Trajectory
        The played run in SI units; ``metadata["replay"]`` holds ``start_ns`` and ``end_ns`` (the log-time
        span [ns], None when nothing was played), ``passes``, ``published`` (messages sent) and ``rate``.

    Raises
    ------
    BagError
        The bag cannot be read, or reading it failed during the playback.
    BagReaderError
        The bag holds none of the fin's topics (checked before anything is played).
    """
    import signal

    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from flutter_ros.fin.run_reader import FinTopicNames, read_fin_run, require_fin_topics
    from flutter_ros.ros.signals import InterruptOnce

    names = names or FinTopicNames()
    topics = _bag_topics(options.bag)
    require_fin_topics(options.bag, topics, names)
    context = rclpy.Context()
    rclpy.init(args=list(ros_args or ()), context=context, domain_id=domain_id,
               signal_handler_options=SignalHandlerOptions.NO)
    interrupt = InterruptOnce()
    main_thread = threading.current_thread() is threading.main_thread()
    previous = {sig: signal.signal(sig, interrupt) for sig in (signal.SIGINT, signal.SIGTERM)} if main_thread else {}
    try:
        player, failure = _play(options, topics, context,
                                lambda: interrupt.received or (stop is not None and stop.is_set()))
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler if handler is not None else signal.SIG_DFL)
    if failure is not None:
        raise failure
    span = player.played_span_ns
    run = read_fin_run(options.bag, names=names, log_span=span if span is not None else (1, 0))
    played = {"start_ns": None if span is None else span[0], "end_ns": None if span is None else span[1],
              "passes": player.loops, "published": player.published, "rate": options.rate}
    return replace(run, metadata={**run.metadata, "replay": played})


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
    parser.add_argument("--foxglove", action="store_true",
                        help="serve the bag's topics over Foxglove's WebSocket protocol, with its playback controls "
                             "(play, pause, seek, speed); the replay then waits at the end for a seek until SIGINT")
    parser.add_argument("--foxglove-port", type=int, default=8765, metavar="PORT",
                        help="the Foxglove server's port (default 8765; 0: any free port)")
    parser.add_argument("--foxglove-address", default="127.0.0.1", metavar="ADDRESS",
                        help="address the Foxglove server binds to (default 127.0.0.1: this machine only)")


def options_from_args(args: argparse.Namespace) -> ReplayOptions:
    """The :class:`ReplayOptions` of the parsed ``args`` (``ValueError`` for invalid ones)."""
    return ReplayOptions(
        bag=args.bag, rate=args.rate, start_offset=args.start_offset, loop=args.loop, clock=args.clock,
        clock_hz=args.clock_hz, delay=args.delay, topics=tuple(args.topics), apply_conditions=args.apply_conditions,
        foxglove=args.foxglove, foxglove_port=args.foxglove_port, foxglove_address=args.foxglove_address,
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
