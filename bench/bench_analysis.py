"""Bag analysis benchmark: time and peak memory of reading a fin run (``read_fin_run``) and analysing it
and writing its report (``flutter-ros analyze``), per minute of recording at the node's default state rate.

    .venv/bin/python bench/bench_analysis.py [--minutes 2 8] [--rate 500] [--cap N]

A bag of each length is written with the node's own encoder and recorder (the three state topics at
``--rate``, flight speed 250 m/s, a period-1 limit cycle in β with the fin's mode on top), then read and
analysed in a fresh child process whose peak RSS (``ru_maxrss``) and wall time are printed, with the
ratios between the lengths (so memory and time per hour follow from the slope: the baseline is the
shorter bag of the same run).
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

_CHILD = """
import sys, tempfile, time
t0 = time.perf_counter()
import flutter_ros.analysis.bag_report as bag_report
from flutter_ros.fin.run_reader import read_fin_run
from flutter_ros.analysis.bag_report import analyze_fin_run, write_report
if sys.argv[2] != "default":
    bag_report.MAX_ANALYSED_SAMPLES = int(sys.argv[2])
run = read_fin_run(sys.argv[1])
t1 = time.perf_counter()
report = analyze_fin_run(run, unit="rad")
with tempfile.TemporaryDirectory() as out:
    write_report(report, out)
t2 = time.perf_counter()
print(f"{t1 - t0:.3f} {t2 - t1:.3f} {run.t.size} {report.channels[0].regime.regime}")
"""


def write_bag(path: Path, minutes: float, rate: float) -> None:
    from flutter_ros.fin.simulation import FinSample
    from flutter_ros.ros.messages import StateEncoder
    from flutter_ros.ros.parameters import all_parameter_defaults
    from flutter_ros.ros.recording import Recorder

    topics = [("/fin/joint_states", "sensor_msgs/msg/JointState", None),
              ("/fin/hinge_moment", "geometry_msgs/msg/WrenchStamped", None),
              ("/fin/flight_condition", "geometry_msgs/msg/Vector3Stamped", None)]
    params = {**all_parameter_defaults(), "flight.speed": 250.0, "time.publish_rate": rate}
    rec = Recorder.open(str(path.parent), path.name, topics, parameters=params, compression="zstd",
                        queue_size=10_000_000)
    enc = StateEncoder()
    n = int(minutes * 60 * rate)
    dt_ns = int(round(1e9 / rate))
    d = np.radians(0.1)
    for k in range(n):
        t = k / rate
        w = 2 * np.pi * 13.0 * t
        beta = d * (np.sin(w) + 0.2 * np.sin(2 * w) + 0.05 * np.sin(2 * np.pi * 132.0 * t))
        s = FinSample(k * dt_ns, 0.3 * beta, float(beta), 0.0, float(d * 2 * np.pi * 13.0 * np.cos(w)),
                      1e-2 * beta, 0.0, 250.0, 25.0, 0.0)
        rec.write("/fin/joint_states", enc.joint_state(s), s.stamp_ns, s.stamp_ns)
        rec.write("/fin/hinge_moment", enc.hinge_moment(s), s.stamp_ns, s.stamp_ns)
        rec.write("/fin/flight_condition", enc.flight_condition(s), s.stamp_ns, s.stamp_ns)
    rec.close()


def measure(bag: Path, cap: str) -> tuple[float, float, float, int, str]:
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    start = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", _CHILD, str(bag), cap], check=True, capture_output=True, text=True)
    wall = time.perf_counter() - start
    peak_kib = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    read_s, analyse_s, n, regime = out.stdout.split()
    rss = peak_kib / 1024 if peak_kib > before else float("nan")
    return wall, rss, float(read_s) + float(analyse_s), int(n), regime


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, nargs="+", default=[2.0, 8.0])
    parser.add_argument("--rate", type=float, default=500.0)
    parser.add_argument("--cap", default="default", help="MAX_ANALYSED_SAMPLES for the run (default: the module's): "
                        "a small cap with bags longer than it measures the per-state cost beyond the cap")
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for minutes in sorted(args.minutes):
            bag = Path(tmp) / f"bag_{minutes:g}min"
            write_bag(bag, minutes, args.rate)
            wall, peak_mib, work_s, n, regime = measure(bag, args.cap)
            rows.append((minutes, wall, peak_mib, work_s, n))
            print(f"{minutes:6.2f} min ({n} states, {regime}): {wall:7.2f} s wall, read+report {work_s:7.2f} s, "
                  f"peak RSS {peak_mib:7.1f} MiB", flush=True)
    if len(rows) >= 2:
        (m0, _, p0, s0, _), (m1, _, p1, s1, _) = rows[0], rows[-1]
        per_min_s = (s1 - s0) / (m1 - m0)
        per_min_mib = (p1 - p0) / (m1 - m0)
        print(f"ratios {m1:g} min / {m0:g} min: time x{s1 / s0:.2f}, memory x{p1 / p0:.2f}")
        print(f"per hour of recording (slope x 60 + the {m0:g}-min baseline's fixed part): "
              f"{s0 + per_min_s * (60 - m0):.0f} s, {p0 + per_min_mib * (60 - m0):.0f} MiB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
