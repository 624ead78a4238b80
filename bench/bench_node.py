"""Benchmark of the sim node in its default configuration (msg_config/sim.yaml: 1 kHz physics, 500 Hz states,
recording on) beside the floor measured in the same run, with met / not met against the real-time targets.

The floor is a do-nothing rclpy node with a 1 kHz timer on a SingleThreadedExecutor, run first for
``--floor-duration`` s. Then the sim runs for ``--duration`` s while a probe (this process) takes every state
and flight condition (raw CDR on rclpy's EventsExecutor, so that the probe's own Python stays small beside the
sim on two cores) and sends a command every 1/``COMMAND_HZ`` s, alternately a speed (a flight condition: the
model's closed forms are rebuilt at the new speed in the first tick) and an offset (a controller's command).
``--with-monitor`` adds the response monitor beside the sim (as ``sim.launch.py`` starts it), ``--with-replay``
a bag replaying (``replay --loop``, a 10 s recording of the default node, on a domain of its own); ``--all``
runs the three configurations one after the other beside the one floor and prints them side by side.

Figures: physics ticks delivered [Hz] and the ticks skipped, tick period p50 / p99 (the median of the 1 s
/diagnostics windows, and the worst) / p99.9 / max, overruns (> 1.5 periods), states published [Hz] (the
node's count) and received by the probe, CPU % of one core (the node's process and its children, all
threads), command-to-state latency for each kind of command (its publication to the receipt of the first
/fin/flight_condition that carries it: x the speed, z the offset; split at the state's stamp, the tick that
published it), sim-wall drift, recorder drops.

Targets (issue 24), each against the floor measured in the same run:

- physics: every tick delivered, at most 0.1 % of the 1 kHz ticks skipped (none at p99.9);
- tick period p99 within 0.3 ms of the floor's p99;
- states at 500 Hz ± 0.5 % (each command restarts the state decimation, so that the state that carries it
  goes out at the next tick: a quarter of a state a command on average, at ``COMMAND_HZ`` = 5 +0.25 %);
- command-to-state latency p99 ≤ 3 ms (each kind of command);
- CPU within 10 points of the floor's.

    .venv/bin/python bench/bench_node.py                 # about 60 s: floor 10 s, default configuration 40 s
    .venv/bin/python bench/bench_node.py --all --duration 60   # the complete table (about 4 min)
    .venv/bin/python bench/bench_node.py --quick         # <= 30 s in all: the same figures and targets, shorter
    .venv/bin/python bench/bench_node.py --smoke         # seconds: that the bench runs (the test suite)

``run_sim(seconds, extra_params, domain_id)`` is importable by other benches. ROS domains are leased
host-wide (:mod:`flutter_ros.testing.domains`). Prints the table and writes bench/results/bench_node.json.
"""

from __future__ import annotations

import os

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["OPENBLAS_NUM_THREADS"] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import shutil  # noqa: E402
import signal  # noqa: E402
import struct  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from collections.abc import Sequence  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402
import yaml  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
from flutter_ros.model.config import DEFAULT_NODE_NAME  # noqa: E402

PARAMS_FILE = REPO / "msg_config" / "sim.yaml"
_TIME = yaml.safe_load(PARAMS_FILE.read_text())["flutter_sim"]["ros__parameters"]["time"]
RATE_HZ = float(_TIME["physics_rate"])  #: the default configuration's physics rate
PUBLISH_HZ = RATE_HZ / max(1, round(RATE_HZ / float(_TIME["publish_rate"])))  #: and its state rate
COMMAND_HZ = 5.0
SIM_STATUS = f"/{DEFAULT_NODE_NAME}: "  #: the sim's /diagnostics statuses (the monitor publishes there too)
_STAMP = struct.Struct("<iI")  # a Header's stamp, right after the 4-byte CDR encapsulation

#: (key, label): the configurations ``--all`` runs.
CONFIGURATIONS = (("default", "default"), ("monitor", "+ monitor"), ("replay", "+ replay"))
#: Targets, as limits on the figures against the same run's floor.
SKIPPED_MAX_PERCENT = 0.1
TICK_P99_MARGIN_MS = 0.3
STATE_RATE_TOLERANCE = 0.005
LATENCY_P99_MAX_MS = 3.0
CPU_MARGIN_POINTS = 10.0


def _cpu_seconds(pid: int) -> float:
    """utime + stime of every thread of ``pid`` and of its live children [s] (0 once it has gone)."""
    def own(p: int) -> float:
        try:
            fields = Path(f"/proc/{p}/stat").read_text().rsplit(")", 1)[1].split()
        except (FileNotFoundError, ProcessLookupError):
            return 0.0
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")

    total = own(pid)
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            if int(stat.read_text().rsplit(")", 1)[1].split()[1]) == pid:
                total += own(int(stat.parent.name))
        except (FileNotFoundError, ProcessLookupError, IndexError, ValueError):
            continue
    return total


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
                      "p999_ms": float(np.percentile(periods, 99.9)), "max_ms": float(periods.max()),
                      "overruns": int(np.sum(periods > 1.5 * 1e3 / RATE_HZ)), "ticks": len(ticks)}))
    node.destroy_node()
    rclpy.shutdown()


def run_floor(seconds: float, domain_id: int) -> dict:
    """The floor's figures (a process of its own on ``domain_id``, for ``seconds``)."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id))
    out = subprocess.run([sys.executable, __file__, "--floor-child", str(seconds)], env=env, capture_output=True,
                         text=True, timeout=seconds + 60, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def write_replay_bag(folder: Path, seconds: float = 10.0) -> Path:
    """A bag of the default node's four state topics at its rates (no ROS graph: the model stepped here)."""
    from rclpy.qos import qos_profile_sensor_data

    from flutter_ros.bag.writer import BagWriter
    from flutter_ros.fin.simulation import FinSimulation
    from flutter_ros.interface import topics
    from flutter_ros.model.config import FinConfig
    from flutter_ros.ros.messages import StateEncoder

    sim = FinSimulation(FinConfig(), 250.0, 0.35)
    encoder = StateEncoder()
    bag = folder / "replayed"
    names = {"joint_states": (topics.JOINT_STATES.name, "sensor_msgs/msg/JointState", encoder.joint_state),
             "hinge_moment": (topics.HINGE_MOMENT.name, "geometry_msgs/msg/WrenchStamped", encoder.hinge_moment),
             "flight": (topics.FLIGHT_CONDITION.name, "geometry_msgs/msg/Vector3Stamped", encoder.flight_condition),
             "actuator": (topics.ACTUATOR_STATES.name, "sensor_msgs/msg/JointState", encoder.actuator_state)}
    period_ns = round(1e9 / RATE_HZ)
    every = round(RATE_HZ / PUBLISH_HZ)
    with BagWriter(bag, queue_size=1_000_000) as writer:
        for topic, type_name, _ in names.values():
            writer.add_topic(topic, type_name, qos_profile_sensor_data)
        for k in range(1, int(seconds * RATE_HZ) + 1):
            sim.advance(period_ns)
            if k % every == 0:
                sample = sim.sample(sim.sim_ns)
                for topic, _, encode in names.values():
                    writer.write(topic, encode(sample), sim.sim_ns)
    return bag


def _start(argv: Sequence[str], domain_id: int) -> subprocess.Popen[str]:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id),
               PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))
    return subprocess.Popen([sys.executable, *argv], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True)


def _stop(proc: subprocess.Popen[str]) -> str:
    """SIGINT, then its stderr (SIGKILL after 30 s)."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
    return err or ""


def run_sim(seconds: float, extra: list[str], domain_id: int, *, monitor: bool = False,
            replay_bag: Path | None = None, replay_domain: int | None = None) -> dict:
    """The sim's figures over ``seconds`` of its default configuration plus ``extra`` (``name:=value``) on
    ``domain_id``; ``monitor``: the response monitor beside it; ``replay_bag``: that bag replaying in a loop
    beside it on ``replay_domain``. Keys include ``tick_p99_ms_median_window``, ``physics_rate_hz``,
    ``latency_p99_ms`` and ``cpu_percent``."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import Vector3Stamped
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64

    from flutter_ros.interface import topics
    from flutter_ros.runs import cdr

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id)
    probe = Node("bench_probe", context=context)
    states: list[tuple[int, int]] = []  # (stamp ns, receive wall ns)
    flight: list[tuple[float, float, int, int]] = []  # (speed, offset, receive wall ns, stamp ns)
    diags: list[dict[str, str]] = []
    commands: list[tuple[str, float, int]] = []  # (kind, value, publication wall ns)

    def on_state(data: bytes) -> None:
        sec, nanosec = _STAMP.unpack_from(data, 4)
        states.append((sec * 1_000_000_000 + nanosec, time.time_ns()))

    def on_flight(data: bytes) -> None:
        stamp, vector = cdr.vector3_stamped(data)
        flight.append((vector[0], vector[2], time.time_ns(), stamp))

    def on_diag(m: DiagnosticArray) -> None:
        values = {kv.key: kv.value for s in m.status if s.name.startswith(SIM_STATUS) for kv in s.values}
        if not values:  # the response monitor's
            return
        values["_stamp_ns"] = str(m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec)
        diags.append(values)

    probe.create_subscription(JointState, topics.JOINT_STATES.name, on_state, qos_profile_sensor_data, raw=True)
    probe.create_subscription(Vector3Stamped, topics.FLIGHT_CONDITION.name, on_flight, qos_profile_sensor_data,
                              raw=True)
    probe.create_subscription(DiagnosticArray, topics.DIAGNOSTICS.name, on_diag, 100)
    reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    speed_pub = probe.create_publisher(Float64, topics.SPEED_CMD.name, reliable)
    offset_pub = probe.create_publisher(Float64, topics.OFFSET_CMD.name, reliable)
    sending = [False]

    def send() -> None:
        if sending[0]:
            k = len(commands)
            if k % 2 == 0:  # 130 / 130.5 m/s, 0 / 1e-4 rad in turn: each one is a change
                u = 130.0 + 0.5 * (k // 2 % 2)
                commands.append(("speed", u, time.time_ns()))
                speed_pub.publish(Float64(data=u))
            else:
                offset = 1e-4 * (k // 2 % 2 == 0)
                commands.append(("offset", offset, time.time_ns()))
                offset_pub.publish(Float64(data=offset))

    probe.create_timer(1.0 / COMMAND_HZ, send)
    executor = EventsExecutor(context=context)
    executor.add_node(probe)

    bag_dir = tempfile.mkdtemp(prefix="bench_node_bags_")
    procs: list[subprocess.Popen[str]] = []
    sim = _start(["-m", "flutter_ros.ros.sim_node", "--ros-args", "--params-file", str(PARAMS_FILE),
                  "-p", f"record.folder:={bag_dir}", "-p", "record.run_name:=bench",
                  *[arg for item in extra for arg in ("-p", item)]], domain_id)
    procs.append(sim)
    if monitor:
        procs.append(_start(["-m", "flutter_ros.ros.monitor_node"], domain_id))
    if replay_bag is not None:
        procs.append(_start(["-m", "flutter_ros.ros.replay_node", str(replay_bag), "--loop"],
                            replay_domain if replay_domain is not None else domain_id))
    sim_error = ""
    try:
        deadline = time.monotonic() + 60
        while len(diags) < 3 or speed_pub.get_subscription_count() == 0 or offset_pub.get_subscription_count() == 0:
            executor.spin_once(timeout_sec=0.05)
            if time.monotonic() > deadline or sim.poll() is not None:
                raise RuntimeError(f"the sim did not come up: {sim.stderr.read() if sim.poll() is not None else ''}")
        diag0 = dict(diags[-1])
        n_states0 = len(states)
        beside = procs[1:]  # the monitor or the replay
        cpu0, beside0, wall0 = _cpu_seconds(sim.pid), sum(_cpu_seconds(p.pid) for p in beside), time.monotonic()
        sending[0] = True
        while time.monotonic() - wall0 < seconds:
            executor.spin_once(timeout_sec=0.05)
        sending[0] = False
        cpu, wall = _cpu_seconds(sim.pid) - cpu0, time.monotonic() - wall0
        beside_cpu = sum(_cpu_seconds(p.pid) for p in beside) - beside0
        end_ns = time.time_ns()
        n_diags = len(diags)
        while len(diags) < n_diags + 1:  # the window that ends after the measurement
            executor.spin_once(timeout_sec=0.05)
        final = diags[-1]
    finally:
        for proc in reversed(procs):
            err = _stop(proc)
            if proc is sim:
                sim_error = err
        executor.shutdown()
        probe.destroy_node()
        rclpy.try_shutdown(context=context)
        shutil.rmtree(bag_dir, ignore_errors=True)  # the run's bag: its drops are in /diagnostics
    if sim.returncode != 0:
        raise RuntimeError(f"the sim exited with {sim.returncode}: {sim_error[-2000:]}")

    measured_diags = [d for d in diags if "tick period p99 [ms]" in d and int(d["_stamp_ns"]) > int(diag0["_stamp_ns"])]
    windows = [d for d in measured_diags if int(d["_stamp_ns"]) <= int(final["_stamp_ns"])]

    def column(key: str) -> np.ndarray:
        return np.array([float(d[key]) for d in windows])

    span_s = (int(final["_stamp_ns"]) - int(diag0["_stamp_ns"])) * 1e-9
    steps = int(final["physics steps"]) - int(diag0["physics steps"])
    published = int(final["state publications"]) - int(diag0["state publications"])
    expected = span_s * RATE_HZ

    measured = [(s, r) for s, r in states[n_states0:] if r <= end_ns]
    stamps = np.array([s for s, _ in measured])
    recv = np.array([r for _, r in measured])
    offset = (recv - stamps) * 1e-6  # receive wall minus stamp [ms]: latency + drift
    k = max(1, int(PUBLISH_HZ))  # one second of states
    external_drift_ms = float(np.median(offset[-k:]) - np.median(offset[:k]))

    latency: dict[str, dict[str, np.ndarray]] = {}
    for kind, field in (("speed", 0), ("offset", 1)):
        total, to_tick, to_receipt = [], [], []
        for k, value, sent in commands[:-1]:
            hit = next(((f[2], f[3]) for f in flight if f[2] >= sent and f[field] == value), None) \
                if k == kind else None
            if hit is not None:
                total.append((hit[0] - sent) * 1e-6)
                to_tick.append((hit[1] - sent) * 1e-6)  # the stamp: the node clock at the tick that carries it
                to_receipt.append((hit[0] - hit[1]) * 1e-6)
        latency[kind] = {name: np.array(v) if v else np.array([np.nan])
                         for name, v in (("total", total), ("to_tick", to_tick), ("to_receipt", to_receipt))}
    lat = latency["speed"]["total"]

    return {
        "seconds": wall,
        "physics_rate_hz": steps / span_s,
        "ticks_skipped": max(0.0, expected - steps),
        "ticks_skipped_percent": 100.0 * max(0.0, expected - steps) / expected,
        "publish_rate_hz": published / span_s,
        "received_rate_hz": len(measured) / wall,
        "tick_p50_ms": float(np.median(column("tick period p50 [ms]"))),
        "tick_p99_ms_median_window": float(np.median(column("tick period p99 [ms]"))),
        "tick_p99_ms_worst_window": float(column("tick period p99 [ms]").max()),
        "tick_p999_ms_median_window": float(np.median(column("tick period p99.9 [ms]"))),
        "tick_max_ms": float(column("tick period max [ms]").max()),
        "overruns": int(final["overruns"]) - int(diag0["overruns"]),
        "ticks": steps,
        "drift_ms_node": float(final["sim-wall drift [ms]"]),
        "drift_ms_external": external_drift_ms,
        "cpu_percent": 100.0 * cpu / wall,
        "beside_cpu_percent": 100.0 * beside_cpu / wall,
        "latency_p50_ms": float(np.percentile(lat, 50)),  # the speed commands' (a flight condition)
        "latency_p99_ms": float(np.percentile(lat, 99)),
        "latency_max_ms": float(lat.max()),
        **{f"latency_{kind}_{name}_{q}_ms": float(np.percentile(values, q) if q != "max" else values.max())
           for kind, parts in latency.items() for name, values in parts.items() for q in (50, 99, "max")},
        "commands": sum(int(np.isfinite(parts["total"]).sum()) for parts in latency.values()),
        "recorder_dropped": int(final["dropped messages"]),
    }


def targets(sim: dict, floor: dict) -> list[tuple[str, bool, str]]:
    """(target, met, the figures against it) of one configuration against the same run's floor."""
    p99_limit = floor["p99_ms"] + TICK_P99_MARGIN_MS
    cpu_limit = floor["cpu_percent"] + CPU_MARGIN_POINTS
    rate_error = sim["publish_rate_hz"] / PUBLISH_HZ - 1.0
    return [
        (f"physics ticks delivered (<= {SKIPPED_MAX_PERCENT:g} % skipped)",
         sim["ticks_skipped_percent"] <= SKIPPED_MAX_PERCENT,
         f"{sim['physics_rate_hz']:.1f} Hz, {sim['ticks_skipped_percent']:.2f} % skipped"),
        (f"tick period p99 <= floor + {TICK_P99_MARGIN_MS:g} ms", sim["tick_p99_ms_median_window"] <= p99_limit,
         f"{sim['tick_p99_ms_median_window']:.3f} ms vs {p99_limit:.3f} ms"),
        (f"states {PUBLISH_HZ:.0f} Hz +- {100 * STATE_RATE_TOLERANCE:g} %", abs(rate_error) <= STATE_RATE_TOLERANCE,
         f"{sim['publish_rate_hz']:.1f} Hz ({100 * rate_error:+.2f} %)"),
        *[(f"command-to-state latency p99 <= {LATENCY_P99_MAX_MS:g} ms, {kind} commands",
           sim[f"latency_{kind}_total_99_ms"] <= LATENCY_P99_MAX_MS, f"{sim[f'latency_{kind}_total_99_ms']:.2f} ms")
          for kind in ("speed", "offset")],
        (f"CPU <= floor + {CPU_MARGIN_POINTS:g} points", sim["cpu_percent"] <= cpu_limit,
         f"{sim['cpu_percent']:.1f} % vs {cpu_limit:.1f} %"),
    ]


def table(runs: dict[str, dict], floor: dict) -> list[str]:
    """The figures of each configuration beside the floor, one line a figure."""
    def each(fmt: str) -> list[str]:
        return [fmt.format(**r) for r in runs.values()]

    rows = [
        ("physics rate [Hz] (ticks delivered)", each("{physics_rate_hz:.1f}"), f"{floor['rate_hz']:.1f}"),
        ("physics ticks skipped [%]", each("{ticks_skipped_percent:.2f}"), "-"),
        ("tick period p50 [ms]", each("{tick_p50_ms:.3f}"), f"{floor['p50_ms']:.3f}"),
        ("tick period p99 [ms] (median window)", each("{tick_p99_ms_median_window:.3f}"), f"{floor['p99_ms']:.3f}"),
        ("tick period p99 [ms] (worst window)", each("{tick_p99_ms_worst_window:.3f}"), "-"),
        ("tick period p99.9 [ms] (median window)", each("{tick_p999_ms_median_window:.3f}"),
         f"{floor['p999_ms']:.3f}"),
        ("tick period max [ms]", each("{tick_max_ms:.2f}"), f"{floor['max_ms']:.2f}"),
        ("overruns (> 1.5 periods)", each("{overruns} of {ticks}"), f"{floor['overruns']} of {floor['ticks']}"),
        ("states published [Hz]", each("{publish_rate_hz:.1f}"), "-"),
        ("states received by the probe [Hz]", each("{received_rate_hz:.1f}"), "-"),
        ("CPU [% of one core]", each("{cpu_percent:.1f}"), f"{floor['cpu_percent']:.1f}"),
        ("CPU of the process beside it [% of one core]", each("{beside_cpu_percent:.1f}"), "-"),
        *[row for kind in ("speed", "offset") for row in (
            (f"command-to-state latency p50 [ms], {kind}", each(f"{{latency_{kind}_total_50_ms:.2f}}"), "-"),
            (f"command-to-state latency p99 [ms], {kind}", each(f"{{latency_{kind}_total_99_ms:.2f}}"), "-"),
            (f"command-to-state latency max [ms], {kind}", each(f"{{latency_{kind}_total_max_ms:.2f}}"), "-"),
            ("  command to the tick p50 / p99 [ms]",
             each(f"{{latency_{kind}_to_tick_50_ms:.2f}} / {{latency_{kind}_to_tick_99_ms:.2f}}"), "-"),
            ("  the tick to the receipt p50 / p99 [ms]",
             each(f"{{latency_{kind}_to_receipt_50_ms:.2f}} / {{latency_{kind}_to_receipt_99_ms:.2f}}"), "-"))],
        ("sim-wall drift at the end [ms] (stamps vs receipt)", each("{drift_ms_external:.3f}"), "-"),
        ("recorder dropped messages", each("{recorder_dropped}"), "-"),
    ]
    labels = [dict(CONFIGURATIONS)[key] for key in runs]
    width = max(len(r[0]) for r in rows)
    lines = [f"{'':{width}}" + "".join(f"  {label:>14}" for label in labels) + f"  {'floor':>14}"]
    lines += [f"{name:{width}}" + "".join(f"  {v:>14}" for v in values) + f"  {base:>14}"
              for name, values, base in rows]
    return lines


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=40.0, help="seconds of each measured sim run (default 40)")
    parser.add_argument("--floor-duration", type=float, default=10.0, help="seconds of the floor run (default 10)")
    parser.add_argument("-p", dest="params", action="append", default=[], metavar="NAME:=VALUE",
                        help="extra sim parameter, e.g. -p record.enabled:=false")
    parser.add_argument("--with-monitor", action="store_true", help="also run with the response monitor beside it")
    parser.add_argument("--with-replay", action="store_true", help="also run with a bag replaying beside it")
    parser.add_argument("--all", action="store_true", help="the default configuration, + monitor and + replay")
    parser.add_argument("--quick", action="store_true",
                        help="<= 30 s in all (floor 4 s, sim 15 s): the same figures and targets, for a contributor")
    parser.add_argument("--smoke", action="store_true",
                        help="2 s sim and 0.5 s floor: checks that the bench runs (its figures mean nothing)")
    parser.add_argument("--floor-child", type=float, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.floor_child is not None:
        floor_child(args.floor_child)
        return 0
    if args.smoke:
        args.duration, args.floor_duration = 2.0, 0.5
    elif args.quick:
        args.duration, args.floor_duration = 15.0, 4.0
    chosen = ["default"] + [key for key, flag in (("monitor", args.with_monitor), ("replay", args.with_replay))
                            if flag or args.all]

    from flutter_ros.testing.domains import lease_domain

    load = os.getloadavg()
    runs: dict[str, dict[str, Any]] = {}
    with lease_domain() as floor_domain, lease_domain() as sim_domain, lease_domain() as replay_domain:
        floor = run_floor(args.floor_duration, floor_domain.domain_id)
        with tempfile.TemporaryDirectory(prefix="bench_node_replay_") as tmp:
            bag = write_replay_bag(Path(tmp)) if "replay" in chosen else None
            for key in chosen:
                runs[key] = run_sim(args.duration, args.params, sim_domain.domain_id, monitor=key == "monitor",
                                    replay_bag=bag if key == "replay" else None,
                                    replay_domain=replay_domain.domain_id)
    recording = "off" if "record.enabled:=false" in args.params else "on"
    print(f"sim node benchmark: {args.duration:.0f} s per configuration at {RATE_HZ:.0f} Hz physics, "
          f"{PUBLISH_HZ:.0f} Hz states, recording {recording}, a command every {1e3 / COMMAND_HZ:.0f} ms (speed "
          "and offset in turn); "
          f"floor: do-nothing rclpy {RATE_HZ:.0f} Hz timer, {args.floor_duration:.0f} s; load average at start "
          f"{load[0]:.2f} on {os.cpu_count()} cores")
    for line in table(runs, floor):
        print(line)
    checks: dict[str, dict[str, bool]] = {}
    for key, sim in runs.items():
        label = dict(CONFIGURATIONS)[key]
        print(f"ratios sim/floor ({label}): CPU {sim['cpu_percent'] / floor['cpu_percent']:.2f}, "
              f"tick p99 {sim['tick_p99_ms_median_window'] / floor['p99_ms']:.2f}, "
              f"tick max {sim['tick_max_ms'] / floor['max_ms']:.2f}, "
              f"physics rate {sim['physics_rate_hz'] / floor['rate_hz']:.4f}")
        checks[key] = {}
        for name, ok, figures in targets(sim, floor):
            checks[key][name] = ok
            print(f"target {name} ({label}): {'met' if ok else 'NOT met'} ({figures})")
    results = REPO / "bench" / "results"
    results.mkdir(parents=True, exist_ok=True)
    (results / "bench_node.json").write_text(json.dumps(
        {"runs": runs, "sim": runs["default"], "floor": floor, "load_average": load, "targets": checks,
         "duration_s": args.duration, "floor_duration_s": args.floor_duration}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
