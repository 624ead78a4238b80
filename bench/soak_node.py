"""Soak: the sim node at 1 kHz with recording on for a given time; RSS (the node's and its recorder
process's) sampled every minute.

    python bench/soak_node.py --minutes 30 --folder /tmp/soak

Runs ``python -m flutter_ros.ros.sim_node`` on a leased ROS domain (its defaults: real-time mode, physics
1 kHz, states at 500 Hz, recording on), sends a speed command every second (alternating 130 / 140 m/s, so parameter
events are recorded too), prints ``minute, RSS [MB]`` lines, then stops it with SIGINT and prints the exit
code, the growth in MB/min over the run (a least-squares slope after the first minute) and the bag's
message count.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def _own_rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise RuntimeError("no VmRSS")


def rss_mb(pid: int) -> float:
    """VmRSS of ``pid`` and of its children (the recorder's process) [MB]."""
    total = _own_rss_mb(pid)
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            if int(stat.read_text().rsplit(")", 1)[1].split()[1]) == pid:
                total += _own_rss_mb(int(stat.parent.name))
        except (FileNotFoundError, ProcessLookupError, IndexError, ValueError, RuntimeError):
            continue
    return total


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=30.0)
    parser.add_argument("--folder", default="/tmp/flutter_ros_soak")
    parser.add_argument("--smoke", action="store_true", help="0.2 minutes in a temporary folder (the test suite's run)")
    args = parser.parse_args()
    if args.smoke:
        args.minutes = 0.2
        args.folder = tempfile.mkdtemp(prefix="flutter_ros_soak_smoke_")

    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    import rclpy
    from std_msgs.msg import Float64

    from flutter_ros.bag.reader import bag_info
    from flutter_ros.fin import topics
    from flutter_ros.testing.domains import lease_domain

    lease = lease_domain()
    env = dict(os.environ, ROS_DOMAIN_ID=str(lease.domain_id))
    run = f"soak_{int(time.time())}"
    node = subprocess.Popen(
        [sys.executable, "-m", "flutter_ros.ros.sim_node", "--ros-args", "-p", "time.physics_rate:=1000.0",
         "-p", f"record.folder:={args.folder}", "-p", f"record.run_name:={run}"], env=env)
    rclpy.init(domain_id=lease.domain_id)
    probe = rclpy.create_node("soak_probe")
    speed = probe.create_publisher(Float64, topics.SPEED_CMD.name, 10)
    samples: list[tuple[float, float]] = []
    start = time.monotonic()
    next_sample = start + 5.0
    k = 0
    try:
        while time.monotonic() - start < args.minutes * 60:
            time.sleep(1.0)
            k += 1
            speed.publish(Float64(data=130.0 if k % 2 else 140.0))
            if node.poll() is not None:
                print(f"node exited early with {node.returncode}")
                return 1
            if time.monotonic() >= next_sample:
                minute = (time.monotonic() - start) / 60
                samples.append((minute, rss_mb(node.pid)))
                print(f"{minute:6.2f} min  RSS {samples[-1][1]:7.1f} MB", flush=True)
                next_sample += 60.0
    finally:
        node.send_signal(signal.SIGINT)
        code = node.wait(timeout=60)
        probe.destroy_node()
        rclpy.shutdown()
        lease.release()
    t, rss = np.array(samples).T
    later = t >= 1.0
    slope = np.polyfit(t[later], rss[later], 1)[0] if later.sum() >= 2 else float("nan")
    info = bag_info(Path(args.folder) / run)
    print(f"exit code {code}; RSS {rss[0]:.1f} MB at {t[0]:.2f} min, {rss[-1]:.1f} MB at {t[-1]:.2f} min; "
          f"slope after the first minute {slope:+.3f} MB/min; bag: {info.message_count} messages")
    return 0


if __name__ == "__main__":
    sys.exit(main())
