"""What a ``kill -9`` of the recording sim node loses: the node runs (its defaults: real time, 1 kHz physics,
states at 500 Hz, recording on) for a random 3-6 s while a subscriber takes its states; then SIGKILL. The
recorder's process (flutter_ros.ros.recording) sees its pipe close and finishes the bag; ``repair_bag``
(which leaves a complete bag alone) for the case it could not. The loss is the span between the last state
the subscriber got and the last state in the bag.

    python bench/bench_kill.py --cycles 20
"""

from __future__ import annotations

import argparse
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=20)
    parser.add_argument("--smoke", action="store_true", help="one kill (the test suite's run)")
    args = parser.parse_args()
    if args.smoke:
        args.cycles = 1
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    from flutter_ros.bag.repair import repair_bag
    from flutter_ros.fin import topics
    from flutter_ros.fin.run_reader import read_fin_run
    from flutter_ros.testing.domains import lease_domain

    lease = lease_domain()
    rclpy.init(domain_id=lease.domain_id)
    probe = rclpy.create_node("kill_probe")
    executor = SingleThreadedExecutor()
    executor.add_node(probe)
    received: list[float] = []
    probe.create_subscription(JointState, topics.JOINT_STATES.name,
                              lambda m: received.append(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9),
                              QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT))
    env = dict(os.environ, ROS_DOMAIN_ID=str(lease.domain_id))
    rng = random.Random(1)
    losses, fractions = [], []
    finished = 0  # bags the recorder's process finished itself
    with tempfile.TemporaryDirectory() as folder:
        for cycle in range(args.cycles):
            received.clear()
            run = f"kill{cycle}"
            node = subprocess.Popen([sys.executable, "-m", "flutter_ros.ros.sim_node", "--ros-args", "-p",
                                     f"record.folder:={folder}", "-p", f"record.run_name:={run}"], env=env,
                                    stderr=subprocess.DEVNULL)
            deadline = time.monotonic() + 30
            while not received and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.05)
            end = time.monotonic() + rng.uniform(3.0, 6.0)
            while time.monotonic() < end:
                executor.spin_once(timeout_sec=0.01)
            node.send_signal(signal.SIGKILL)
            node.wait()
            for _ in range(20):  # states already on the wire
                executor.spin_once(timeout_sec=0.01)
            bag = Path(folder) / run
            finished_by = time.monotonic() + 30
            while not (bag / "metadata.yaml").exists() and time.monotonic() < finished_by:
                time.sleep(0.05)  # the recorder's process finishing the bag
            finished += (bag / "metadata.yaml").exists()
            repair_bag(bag)
            run = read_fin_run(Path(folder) / run)
            last_bag = float(run.t[-1]) if len(run.t) else 0.0
            stamps = np.asarray(received)
            losses.append(max(0.0, stamps.max() - last_bag))
            fractions.append(float(np.mean(stamps > last_bag)))
            print(f"cycle {cycle}: received {stamps.size}, in the bag {len(run.t)}, lost the last "
                  f"{losses[-1] * 1e3:.0f} ms", flush=True)
    probe.destroy_node()
    rclpy.shutdown()
    lease.release()
    ms = np.asarray(losses) * 1e3
    print(f"{args.cycles} kills: states lost median {np.median(ms):.0f} ms, max {ms.max():.0f} ms; "
          f"received states missing from the bag: median {np.median(fractions) * 100:.1f} %, "
          f"max {max(fractions) * 100:.1f} %; {finished} of {args.cycles} bags finished by the recorder's process")


if __name__ == "__main__":
    main()
