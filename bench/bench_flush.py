"""What the recorder's flush interval costs: the node's traffic (three state topics at 200 Hz, /clock-free
real-time mode, diagnostics at 1 Hz) written in real time through BagWriter with flush_interval 1 s and
0.1 s; prints the file size, the chunk count and the process CPU time of each, as ratios against the
1 s baseline measured in the same run.

    python bench/bench_flush.py --seconds 30
"""

from __future__ import annotations

import argparse
import resource
import tempfile
import time
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from mcap.reader import make_reader
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from flutter_ros.bag.writer import BagWriter
from flutter_ros.interface import topics


def run(folder: Path, flush_interval: float, seconds: float) -> dict[str, float]:
    joint = JointState(name=["alpha", "beta"], position=[0.01, 0.02], velocity=[0.1, 0.2], effort=[1.0, 2.0])
    wrench, flight = WrenchStamped(), Vector3Stamped()
    diag = DiagnosticArray(status=[DiagnosticStatus(name=f"flutter_sim: part {k}", values=[
        KeyValue(key=f"key {j}", value="12.345") for j in range(8)]) for k in range(4)])
    bag = folder / f"flush_{flush_interval:g}"
    cpu0 = resource.getrusage(resource.RUSAGE_SELF)
    writer = BagWriter(bag, flush_interval=flush_interval)
    for topic, type_name in ((topics.JOINT_STATES.name, topics.JOINT_STATES.type),
                             (topics.HINGE_MOMENT.name, topics.HINGE_MOMENT.type),
                             (topics.FLIGHT_CONDITION.name, topics.FLIGHT_CONDITION.type),
                             (topics.DIAGNOSTICS.name, topics.DIAGNOSTICS.type)):
        writer.add_topic(topic, type_name)
    start = time.monotonic()
    k = 0
    while (now := time.monotonic()) - start < seconds:
        stamp = time.time_ns()
        joint.header.stamp.sec, joint.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
        joint.position = [0.01 * (k % 100), 0.02]
        writer.write(topics.JOINT_STATES.name, serialize_message(joint), stamp)
        writer.write(topics.HINGE_MOMENT.name, serialize_message(wrench), stamp)
        writer.write(topics.FLIGHT_CONDITION.name, serialize_message(flight), stamp)
        if k % 200 == 0:
            writer.write(topics.DIAGNOSTICS.name, serialize_message(diag), stamp)
        k += 1
        time.sleep(max(0.0, start + k * 0.005 - now))
    writer.close()
    cpu1 = resource.getrusage(resource.RUSAGE_SELF)
    with open(writer.mcap_path, "rb") as stream:
        chunks = len(make_reader(stream).get_summary().chunk_indexes)
    return {"bytes": writer.mcap_path.stat().st_size, "chunks": chunks,
            "cpu_s": (cpu1.ru_utime + cpu1.ru_stime) - (cpu0.ru_utime + cpu0.ru_stime)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=30.0)
    parser.add_argument("--smoke", action="store_true", help="2 s per setting (the test suite's run)")
    args = parser.parse_args()
    if args.smoke:
        args.seconds = 2.0
    with tempfile.TemporaryDirectory() as folder:
        base = run(Path(folder), 1.0, args.seconds)
        fast = run(Path(folder), 0.1, args.seconds)
    for name, result in (("flush 1 s (baseline)", base), ("flush 0.1 s", fast)):
        print(f"{name:22s} " + "  ".join(f"{key} {value:.4g} ({value / base[key]:.2f}x)" for key, value in
                                          result.items()))


if __name__ == "__main__":
    main()
