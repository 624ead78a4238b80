"""Benchmark of the sim node: physics at 1 kHz, state at 200 Hz, recording on, for ``--duration`` s.

Measured in one run, beside the floor (a do-nothing rclpy node with a 1 kHz timer, SingleThreadedExecutor)
run first for ``--floor-duration`` s: achieved physics and publish rates, tick-period p50/p99/max,
overruns, sim-wall drift at the end, CPU % of one core (all threads of the process), and
command-to-state latency (a speed command's publication to the receipt of the first
/fin/flight_condition that carries it: an upper bound of arrival-to-publication).

    .venv/bin/python bench/bench_node.py                # about 60 s in all
    .venv/bin/python bench/bench_node.py --duration 60  # the issue's 60 s run (about 80 s in all)
    .venv/bin/python bench/bench_node.py --smoke        # seconds: that the bench runs (the test suite)

ROS domains are leased host-wide (:mod:`flutter_ros.testing.domains`).

Prints the figures and writes them to bench/results/bench_node.json. Targets (issue 3): no overrun at
p99 at 1 kHz; drift < 1 ms after 60 s; latency p99 <= one publish period + 1 ms; < 30 % of a core.
"""

from __future__ import annotations

import os

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["OPENBLAS_NUM_THREADS"] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import signal  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
RATE_HZ = 1000.0
PUBLISH_HZ = 200.0
COMMAND_HZ = 10.0


def _cpu_seconds(pid: int) -> float:
    """utime + stime of every thread of ``pid`` [s]."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def floor_child(seconds: float) -> None:
    """The floor: a node doing nothing but a 1 kHz rclpy timer; prints its figures as JSON."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    rclpy.init()
    node = Node("bench_floor")
    ticks: list[int] = []
    node.create_timer(1.0 / RATE_HZ, lambda: ticks.append(time.monotonic_ns()))
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    for _ in range(200):  # settle
        executor.spin_once(timeout_sec=0.01)
    ticks.clear()
    wall0, cpu0 = time.monotonic(), time.process_time()
    while time.monotonic() - wall0 < seconds:
        executor.spin_once(timeout_sec=0.1)
    wall, cpu = time.monotonic() - wall0, time.process_time() - cpu0
    periods = np.diff(ticks) * 1e-6
    print(json.dumps({"rate_hz": len(ticks) / wall, "cpu_percent": 100.0 * cpu / wall,
                      "p50_ms": float(np.percentile(periods, 50)), "p99_ms": float(np.percentile(periods, 99)),
                      "max_ms": float(periods.max()),
                      "overruns": int(np.sum(periods > 1.5 * 1e3 / RATE_HZ))}))
    node.destroy_node()
    rclpy.shutdown()


def run_floor(seconds: float, domain_id: int) -> dict:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
    out = subprocess.run([sys.executable, __file__, "--floor-child", str(seconds)], env=env, capture_output=True,
                         text=True, timeout=seconds + 60, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def run_sim(seconds: float, extra: list[str], domain_id: int) -> dict:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import Vector3Stamped
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64

    from flutter_ros.fin import topics

    rclpy.init(domain_id=domain_id)
    probe = Node("bench_probe")
    states: list[tuple[int, int]] = []  # (stamp ns, receive wall ns)
    flight: list[tuple[float, int]] = []  # (speed, receive wall ns)
    diags: list[dict[str, str]] = []

    def on_state(m: JointState) -> None:
        states.append((m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec, time.time_ns()))

    def on_diag(m: DiagnosticArray) -> None:
        values = {kv.key: kv.value for s in m.status for kv in s.values}
        values["_wall_ns"] = str(time.time_ns())
        diags.append(values)

    probe.create_subscription(JointState, topics.JOINT_STATES.name, on_state, qos_profile_sensor_data)
    probe.create_subscription(Vector3Stamped, topics.FLIGHT_CONDITION.name,
                              lambda m: flight.append((m.vector.x, time.time_ns())), qos_profile_sensor_data)
    probe.create_subscription(DiagnosticArray, topics.DIAGNOSTICS.name, on_diag, 100)
    speed_pub = probe.create_publisher(Float64, topics.SPEED_CMD.name,
                                       QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    executor = SingleThreadedExecutor()
    executor.add_node(probe)

    bag_dir = tempfile.mkdtemp(prefix="bench_node_bags_")
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id),
               PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.Popen(
        [sys.executable, "-m", "flutter_ros.ros.sim_node", "--ros-args", "--params-file",
         str(REPO / "msg_config" / "sim.yaml"), "-p", f"record.folder:={bag_dir}", "-p", "record.run_name:=bench",
         "-p", f"time.physics_rate:={RATE_HZ}", "-p", f"time.publish_rate:={PUBLISH_HZ}",
         *[arg for item in extra for arg in ("-p", item)]],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 30
        while len(diags) < 2 or speed_pub.get_subscription_count() == 0:
            executor.spin_once(timeout_sec=0.05)
            if time.monotonic() > deadline or proc.poll() is not None:
                raise RuntimeError(f"the sim did not come up: {proc.stderr.read() if proc.poll() is not None else ''}")
        diag0 = dict(diags[-1])
        n_states0 = len(states)
        cpu0, wall0 = _cpu_seconds(proc.pid), time.monotonic()
        commands: list[tuple[float, int]] = []
        next_command = wall0
        while time.monotonic() - wall0 < seconds:
            if time.monotonic() >= next_command:
                u = 130.0 + 0.5 * (len(commands) % 2)  # alternate 130 / 130.5 m/s: each one is a change
                commands.append((u, time.time_ns()))
                speed_pub.publish(Float64(data=u))
                next_command += 1.0 / COMMAND_HZ
            executor.spin_once(timeout_sec=0.002)
        cpu, wall = _cpu_seconds(proc.pid) - cpu0, time.monotonic() - wall0
        n_diags = len(diags)
        while len(diags) < n_diags + 1:  # the window that ends after the measurement
            executor.spin_once(timeout_sec=0.05)
        final = diags[-1]
    finally:
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
        executor.shutdown()
        probe.destroy_node()
        rclpy.try_shutdown()
    if proc.returncode != 0:
        raise RuntimeError(f"the sim exited with {proc.returncode}: {err}")

    windows = [d for d in diags if "tick period p99 [ms]" in d][2:]  # drop start-up windows
    p50 = np.array([float(d["tick period p50 [ms]"]) for d in windows])
    p99 = np.array([float(d["tick period p99 [ms]"]) for d in windows])
    pmax = np.array([float(d["tick period max [ms]"]) for d in windows])
    steps = np.array([float(d["physics step rate [Hz]"]) for d in windows])

    end_ns = time.time_ns() - int((time.monotonic() - wall0 - wall) * 1e9)
    measured = [(s, r) for s, r in states[n_states0:] if r <= end_ns]
    stamps = np.array([s for s, _ in measured])
    recv = np.array([r for _, r in measured])
    offset = (recv - stamps) * 1e-6  # receive wall minus stamp [ms]: latency + drift
    k = max(1, int(PUBLISH_HZ))  # one second of states
    external_drift_ms = float(np.median(offset[-k:]) - np.median(offset[:k]))

    latencies = []
    for u, sent in commands[:-1]:
        hit = next((r for x, r in flight if r >= sent and x == u), None)
        if hit is not None:
            latencies.append((hit - sent) * 1e-6)
    lat = np.array(latencies)
    return {
        "seconds": wall,
        "physics_rate_hz": float(np.median(steps)),
        "publish_rate_hz": len(measured) / wall,
        "tick_p50_ms": float(np.median(p50)),
        "tick_p99_ms_median_window": float(np.median(p99)),
        "tick_p99_ms_worst_window": float(p99.max()),
        "tick_max_ms": float(pmax.max()),
        "overruns": int(final["overruns"]) - int(diag0["overruns"]),
        "ticks": int(round(float(np.median(steps)) * wall)),
        "drift_ms_node": float(final["sim-wall drift [ms]"]),
        "drift_ms_external": external_drift_ms,
        "cpu_percent": 100.0 * cpu / wall,
        "latency_p50_ms": float(np.percentile(lat, 50)),
        "latency_p99_ms": float(np.percentile(lat, 99)),
        "latency_max_ms": float(lat.max()),
        "commands": len(lat),
        "recorder_dropped": int(final["dropped messages"]),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=40.0, help="seconds of measured sim run (default 40)")
    parser.add_argument("--floor-duration", type=float, default=10.0, help="seconds of the floor run (default 10)")
    parser.add_argument("-p", dest="params", action="append", default=[], metavar="NAME:=VALUE",
                        help="extra sim parameter, e.g. -p record.enabled:=false")
    parser.add_argument("--smoke", action="store_true",
                        help="1 s sim and 0.5 s floor: checks that the bench runs (its figures mean nothing)")
    parser.add_argument("--floor-child", type=float, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.smoke:
        args.duration, args.floor_duration = 1.0, 0.5
    if args.floor_child is not None:
        floor_child(args.floor_child)
        return 0

    from flutter_ros.testing.domains import lease_domain

    load = os.getloadavg()
    with lease_domain() as floor_domain, lease_domain() as sim_domain:
        floor = run_floor(args.floor_duration, floor_domain.domain_id)
        sim = run_sim(args.duration, args.params, sim_domain.domain_id)
    publish_period_ms = 1e3 / PUBLISH_HZ
    period_ms = 1e3 / RATE_HZ
    rows = [
        ("physics rate [Hz]", f"{sim['physics_rate_hz']:.1f}", f"{floor['rate_hz']:.1f}"),
        ("state publish rate [Hz]", f"{sim['publish_rate_hz']:.1f}", "-"),
        ("tick period p50 [ms]", f"{sim['tick_p50_ms']:.3f}", f"{floor['p50_ms']:.3f}"),
        ("tick period p99 [ms] (median window)", f"{sim['tick_p99_ms_median_window']:.3f}", f"{floor['p99_ms']:.3f}"),
        ("tick period p99 [ms] (worst window)", f"{sim['tick_p99_ms_worst_window']:.3f}", "-"),
        ("tick period max [ms]", f"{sim['tick_max_ms']:.3f}", f"{floor['max_ms']:.3f}"),
        ("overruns (> 1.5 periods)", f"{sim['overruns']} of {sim['ticks']}", f"{floor['overruns']}"),
        ("sim-wall drift at the end [ms] (node)", f"{sim['drift_ms_node']:.6f}", "-"),
        ("sim-wall drift at the end [ms] (stamps vs receipt)", f"{sim['drift_ms_external']:.3f}", "-"),
        ("CPU [% of one core]", f"{sim['cpu_percent']:.1f}", f"{floor['cpu_percent']:.1f}"),
        ("command-to-state latency p50 [ms]", f"{sim['latency_p50_ms']:.2f}", "-"),
        ("command-to-state latency p99 [ms]", f"{sim['latency_p99_ms']:.2f}", "-"),
        ("command-to-state latency max [ms]", f"{sim['latency_max_ms']:.2f}", "-"),
        ("recorder dropped messages", f"{sim['recorder_dropped']}", "-"),
    ]
    recording = "off" if "record.enabled:=false" in args.params else "on"
    print(f"sim node benchmark: {sim['seconds']:.0f} s at {RATE_HZ:.0f} Hz physics, {PUBLISH_HZ:.0f} Hz state, "
          f"recording {recording}; floor: do-nothing rclpy {RATE_HZ:.0f} Hz timer, {args.floor_duration:.0f} s; "
          f"load average at start {load[0]:.2f} on {os.cpu_count()} cores")
    width = max(len(r[0]) for r in rows)
    print(f"{'':{width}}  {'sim':>16}  {'floor':>10}")
    for name, value, base in rows:
        print(f"{name:{width}}  {value:>16}  {base:>10}")
    print(f"ratios sim/floor: CPU {sim['cpu_percent'] / floor['cpu_percent']:.2f}, "
          f"tick p99 {sim['tick_p99_ms_median_window'] / floor['p99_ms']:.2f}, "
          f"tick max {sim['tick_max_ms'] / floor['max_ms']:.2f}")
    checks = [
        ("no overrun at p99 (p99 tick <= 1.5 periods)", sim["tick_p99_ms_median_window"] <= 1.5 * period_ms),
        ("drift < 1 ms", abs(sim["drift_ms_node"]) < 1.0 and abs(sim["drift_ms_external"]) < 1.0),
        (f"latency p99 <= {publish_period_ms + 1:.0f} ms", sim["latency_p99_ms"] <= publish_period_ms + 1.0),
        ("CPU < 30 % of a core", sim["cpu_percent"] < 30.0),
    ]
    for name, ok in checks:
        print(f"target {name}: {'met' if ok else 'NOT met'}")
    results = REPO / "bench" / "results"
    results.mkdir(parents=True, exist_ok=True)
    (results / "bench_node.json").write_text(json.dumps({"sim": sim, "floor": floor, "load_average": load,
                                                         "targets": dict(checks)}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
