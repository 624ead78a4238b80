"""Recorder benchmark: BagWriter throughput for JointState-sized messages, the node's recorder (the writer in a
process of its own, :class:`flutter_ros.ros.recording.Recorder`) at the same load with its drops, and what
recording costs a 1 kHz caller loop (tick lateness with recording off, with the node's recorder and with a
BagWriter thread in the caller's process, interleaved in the same run).

    .venv/bin/python bench/bench_recorder.py [--quick] [--compression zstd|lz4|none]

Finishes in well under 60 s by default (about 15 s); ``--quick`` takes about 3 s.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", "58")  # no DDS traffic here; set anyway, in our 40-59 range
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from rclpy.serialization import serialize_message  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from flutter_ros.bag.writer import BagWriter  # noqa: E402
from flutter_ros.fin import topics  # noqa: E402
from flutter_ros.ros.recording import Recorder  # noqa: E402

TOPIC = topics.JOINT_STATES.name


def _payloads(count: int) -> list[bytes]:
    out = []
    for i in range(count):
        msg = JointState(name=["alpha", "beta"], position=[1e-3 * i, -2e-3 * i], velocity=[0.1 * i, 0.2],
                         effort=[3.0, -4.0 * i])
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(i * 1_000_000, 1_000_000_000)
        out.append(serialize_message(msg))
    return out


def throughput(folder: Path, messages: int, compression: str) -> dict[str, float]:
    payloads = _payloads(1000)
    size = sum(len(p) for p in payloads) / len(payloads)
    writer = BagWriter(folder / f"throughput_{compression}", compression=compression, queue_size=2 * messages)
    writer.add_topic(TOPIC, "sensor_msgs/msg/JointState")
    start = time.perf_counter()
    for i in range(messages):
        writer.write(TOPIC, payloads[i % 1000], 1_000_000_000 + i * 1000)
    enqueued = time.perf_counter()
    writer.close()
    done = time.perf_counter()
    if any(writer.dropped.values()):
        raise SystemExit(f"throughput run dropped messages: {writer.dropped}")
    file_size = writer.mcap_path.stat().st_size
    return {
        "message_bytes": size,
        "write_call_us": (enqueued - start) / messages * 1e6,
        "messages_per_s": messages / (done - start),
        "mb_per_s": messages * size / (done - start) / 1e6,
        "file_bytes_per_message": file_size / messages,
    }


def recorder_throughput(folder: Path, messages: int, compression: str) -> dict[str, float]:
    """The node's recorder: ``write`` calls as fast as they come, then close (the process drains the pipe)."""
    payloads = _payloads(1000)
    recorder = Recorder.open(str(folder), f"recorder_{compression}", [(TOPIC, "sensor_msgs/msg/JointState", None)],
                             parameters={}, compression=compression, queue_size=2 * messages)
    start = time.perf_counter()
    for i in range(messages):
        recorder.write(TOPIC, payloads[i % 1000], 1_000_000_000 + i * 1000)
    enqueued = time.perf_counter()
    recorder.close()
    done = time.perf_counter()
    if recorder.dropped or recorder.failure:
        raise SystemExit(f"recorder throughput run dropped {recorder.dropped} messages ({recorder.failure})")
    return {"write_call_us": (enqueued - start) / messages * 1e6, "messages_per_s": messages / (done - start),
            "dropped": recorder.dropped}


def _loop(seconds: float, writer: BagWriter | Recorder | None, payloads: list[bytes],
          period: float = 1e-3) -> list[float]:
    """A 1 kHz loop on absolute deadlines; returns each tick's lateness [s]. Writes 3 messages a tick."""
    late = []
    ticks = int(seconds / period)
    next_tick = time.perf_counter() + period
    for i in range(ticks):
        remaining = next_tick - time.perf_counter()
        if remaining > 0:
            time.sleep(remaining)
        now = time.perf_counter()
        late.append(now - next_tick)
        if writer is not None:
            stamp = time.time_ns()
            for k in range(3):
                writer.write(TOPIC, payloads[(3 * i + k) % len(payloads)], stamp, stamp)
        next_tick += period
    return late


def _stats(late: list[float]) -> dict[str, float]:
    ordered = sorted(late)
    return {
        "mean_us": statistics.fmean(late) * 1e6,
        "p50_us": ordered[len(ordered) // 2] * 1e6,
        "p99_us": ordered[int(len(ordered) * 0.99)] * 1e6,
        "max_us": ordered[-1] * 1e6,
    }


def jitter(folder: Path, seconds: float, rounds: int, compression: str) -> dict[str, dict[str, float]]:
    """Tick lateness of the 1 kHz loop: off, the node's recorder (a process), a BagWriter thread here."""
    payloads = _payloads(300)
    late: dict[str, list[float]] = {"off": [], "recorder": [], "in-process": []}
    recorder = Recorder.open(str(folder), f"jitter_recorder_{compression}", [(TOPIC, "sensor_msgs/msg/JointState",
                                                                             None)],
                             parameters={}, compression=compression, queue_size=10_000)
    with BagWriter(folder / f"jitter_{compression}", compression=compression) as writer:
        writer.add_topic(TOPIC, "sensor_msgs/msg/JointState")
        for _ in range(rounds):  # interleaved so drift of the machine hits all alike
            late["off"] += _loop(seconds, None, payloads)
            late["recorder"] += _loop(seconds, recorder, payloads)
            late["in-process"] += _loop(seconds, writer, payloads)
    recorder.close()
    if any(writer.dropped.values()) or recorder.dropped or recorder.failure:
        raise SystemExit(f"jitter run dropped messages: {writer.dropped}, recorder {recorder.dropped} "
                         f"({recorder.failure})")
    return {name: _stats(values) for name, values in late.items()}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="short run (about 3 s)")
    parser.add_argument("--smoke", action="store_true", help="a second or so: checks that the bench runs")
    parser.add_argument("--compression", default="zstd", choices=["zstd", "lz4", "none"])
    args = parser.parse_args(argv)
    messages, seconds, rounds = (2_000, 0.1, 1) if args.smoke else (20_000, 0.5, 2) if args.quick \
        else (200_000, 2.0, 3)

    with tempfile.TemporaryDirectory(prefix="bench_recorder_") as tmp:
        folder = Path(tmp)
        result = throughput(folder, messages, args.compression)
        print(f"throughput ({messages} JointState messages of {result['message_bytes']:.0f} B, "
              f"{args.compression} chunks):")
        print(f"  write() call          {result['write_call_us']:8.2f} us")
        print(f"  recorded              {result['messages_per_s']:8.0f} messages/s"
              f"  {result['mb_per_s']:6.2f} MB/s  ({result['file_bytes_per_message']:.1f} file bytes/message)")
        node = recorder_throughput(folder, messages, args.compression)
        print(f"  the node's recorder   {node['messages_per_s']:8.0f} messages/s, write() call "
              f"{node['write_call_us']:.2f} us, dropped {node['dropped']}")
        late = jitter(folder, seconds, rounds, args.compression)
        keys = ("mean_us", "p50_us", "p99_us", "max_us")
        print(f"1 kHz loop tick lateness, {rounds} x {seconds:g} s each, 3 messages a tick while on (recorder: "
              "the node's, in a process; in-process: a BagWriter thread in the loop's process); dropped 0:")
        print(f"  {'':16} {'mean':>9} {'p50':>9} {'p99':>9} {'max':>9}  [us]")
        for name, values in late.items():
            print(f"  {name:16} " + " ".join(f"{values[k]:9.1f}" for k in keys))
        for name in ("recorder", "in-process"):
            print(f"  {name + ' on/off':16} " + " ".join(f"{late[name][k] / late['off'][k]:9.2f}" for k in keys))
    return 0


if __name__ == "__main__":
    sys.exit(main())
