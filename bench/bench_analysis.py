"""Bag analysis benchmark: time and peak memory of reading a fin run (``read_fin_run``) and analysing it
and writing its report (``flutter-ros analyze``), per minute of recording at the node's default state rate.

    .venv/bin/python bench/bench_analysis.py [--minutes 2 8] [--rate 500] [--cap N]
    .venv/bin/python bench/bench_analysis.py --hours 1 [--keep-bag DIR]
    .venv/bin/python bench/bench_analysis.py --smoke

``--minutes``: a bag of each length is written with the node's own encoder and recorder (three state
topics at ``--rate``, flight speed 250 m/s, a period-1 limit cycle in β with the fin's mode on top), then
read and analysed in a fresh child process whose peak RSS (``ru_maxrss``) and wall time are printed, with
the ratios between the lengths (so memory and time per hour follow from the slope: the baseline is the
shorter bag of the same run).

``--hours H``: a real recording of H hours, made fast: :class:`~flutter_ros.fin.simulation.FinSimulation`
stepped in lockstep at the node's defaults (1 kHz physics, every second tick published, 500 Hz states,
U = 250 m/s, the paper's Table 1) and written through the node's recorder (same topics, types, QoS,
recorded parameters, zstd chunks, 5-minute file splits); then ``flutter-ros analyze <bag>`` runs as a
child process, timed, with its peak RSS, beside the baseline measured in the same run: the same command
on the first 2 minutes of the same recording. The bag goes to a temporary folder (``--keep-bag DIR``
keeps it there instead; never in git).

``--keep-bag DIR`` with the bags already there (and their ``.json`` counts) analyses them again.

``--smoke``: a 3 s synthetic bag, and a 6 s simulated recording against a 3 s one: both paths, checked.
"""

from __future__ import annotations

import argparse
import json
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
import flutter_ros.runs.report as bag_report
from flutter_ros.fin.run_reader import read_fin_run
from flutter_ros.runs import analyze_fin_run, write_report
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
    from flutter_ros.fin.topics import FLIGHT_CONDITION, HINGE_MOMENT, JOINT_STATES
    from flutter_ros.ros.messages import StateEncoder
    from flutter_ros.ros.parameters import all_parameter_defaults
    from flutter_ros.ros.recording import Recorder

    topics = [(topic.name, topic.type, None) for topic in (JOINT_STATES, HINGE_MOMENT, FLIGHT_CONDITION)]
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
        rec.write(JOINT_STATES.name, enc.joint_state(s), s.stamp_ns, s.stamp_ns)
        rec.write(HINGE_MOMENT.name, enc.hinge_moment(s), s.stamp_ns, s.stamp_ns)
        rec.write(FLIGHT_CONDITION.name, enc.flight_condition(s), s.stamp_ns, s.stamp_ns)
    rec.close()


def node_recording_setup(rate: float | None = None) -> tuple[dict, list]:
    """The node's recorded parameters and its recorder's topic list (name, type, QoS) at its defaults."""
    from flutter_ros.fin.topics import DIAGNOSTICS
    from flutter_ros.model.config import DEFAULT_NODE_NAME
    from flutter_ros.ros.live import PARAMETER_EVENTS_QOS, PARAMETER_EVENTS_TOPIC
    from flutter_ros.ros.parameters import all_parameter_defaults
    from flutter_ros.ros.qos import DIAGNOSTICS_QOS, keep_last

    params = dict(all_parameter_defaults())
    if rate is not None:
        params["time.publish_rate"] = rate
    state_qos = keep_last(params["qos.state.reliability"], params["qos.state.depth"])
    command_qos = keep_last(params["qos.commands.reliability"], params["qos.commands.depth"])
    topics = [(params["topics.joint_states"], "sensor_msgs/msg/JointState", state_qos),
              (params["topics.hinge_moment"], "geometry_msgs/msg/WrenchStamped", state_qos),
              (params["topics.flight_condition"], "geometry_msgs/msg/Vector3Stamped", state_qos),
              (params["topics.actuator_states"], "sensor_msgs/msg/JointState", state_qos),
              (DIAGNOSTICS.name, "diagnostic_msgs/msg/DiagnosticArray", DIAGNOSTICS_QOS)]
    def resolved(name: str) -> str:  # the node's private names (~/disturbance) as rclpy resolves them
        return f"/{DEFAULT_NODE_NAME}/{name[2:]}" if name.startswith("~/") else name

    topics += [(resolved(params["topics.speed_cmd"]), "std_msgs/msg/Float64", command_qos),
               (resolved(params["topics.offset_cmd"]), "std_msgs/msg/Float64", command_qos),
               (resolved(params["topics.commands"]), "std_msgs/msg/Float64MultiArray", command_qos),
               (resolved(params["topics.disturbance"]), "std_msgs/msg/Float64MultiArray", command_qos),
               (resolved(params["topics.joint_commands"]), "sensor_msgs/msg/JointState", command_qos),
               (PARAMETER_EVENTS_TOPIC, "rcl_interfaces/msg/ParameterEvent", PARAMETER_EVENTS_QOS)]
    return params, topics


_BACKLOG_HIGH, _BACKLOG_LOW = 40_000, 5_000  # messages queued for the recorder's writer thread (queue: 100 000)


def write_simulated_bag(path: Path, seconds: float, start_ns: int = 1_800_000_000 * 10**9) -> dict:
    """A recording of ``seconds`` of the node's default run, stepped in lockstep (not in real time).

    The node's tick: ``FinSimulation.advance(physics period)``, every ``publish_every``-th tick the four
    state messages from its :class:`StateEncoder` (as ``SimRunner`` emits them), stamped like a real-time run
    (wall clock from ``start_ns``). Returns counts and the recorder's dropped messages (must be 0).
    """
    from flutter_ros.fin.actuator import ACTUATOR_PRESETS
    from flutter_ros.fin.simulation import FinSimulation
    from flutter_ros.model.config import FinConfig
    from flutter_ros.ros.messages import StateEncoder
    from flutter_ros.ros.parameters import NodeSettings, model_defaults
    from flutter_ros.ros.recording import Recorder

    params, topics = node_recording_setup()
    settings = NodeSettings.from_values(params)
    config = FinConfig.from_flat_dict({name: params[name] for name in model_defaults()})
    sim = FinSimulation(config, params["flight.speed"], params["limits.divergence_bound"],
                        ACTUATOR_PRESETS[params["actuator.preset"]])
    # the loop pauses while the writer's backlog is high; the caller checks that nothing was dropped
    rec = Recorder.open(str(path.parent), path.name, topics, parameters=params,
                        compression=params["record.compression"], queue_size=100_000)
    enc = StateEncoder()
    period_ns, every = settings.physics_period_ns, settings.publish_every
    ticks = int(round(seconds * 1e9 / period_ns))
    js, hm, fc, act = (params[f"topics.{k}"] for k in ("joint_states", "hinge_moment", "flight_condition",
                                                      "actuator_states"))
    states = 0
    for tick in range(1, ticks + 1):
        sim.advance(period_ns)
        if tick % every:
            continue
        stamp = start_ns + sim.sim_ns
        sample = sim.sample(stamp)
        rec.write(js, enc.joint_state(sample), stamp, stamp)
        rec.write(hm, enc.hinge_moment(sample), stamp, stamp)
        rec.write(fc, enc.flight_condition(sample), stamp, stamp)
        rec.write(act, enc.actuator_state(sample), stamp, stamp)
        states += 1
        if rec.backlog > _BACKLOG_HIGH:  # lockstep outruns the writer thread (the GIL): let it drain
            while rec.backlog > _BACKLOG_LOW:
                time.sleep(0.01)
    rec.close()
    return {"states": states, "ticks": ticks, "dropped": rec.dropped, "diverged": sim.diverged,
            "bytes": sum(f.stat().st_size for f in path.glob("*.mcap"))}


def measure_analyze(bag: Path, out: Path) -> tuple[float, float, str]:
    """``flutter-ros analyze BAG -o OUT`` in a child: wall time [s], peak RSS [MiB] (its ru_maxrss), stdout."""
    cmd = [sys.executable, "-c", "import sys; from flutter_ros.cli import main; sys.exit(main())", "analyze",
           str(bag), "-o", str(out)]
    with tempfile.TemporaryFile("w+") as stdout, tempfile.TemporaryFile("w+") as stderr:
        start = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=stdout, stderr=stderr, text=True)
        _, status, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - start
        proc.returncode = os.waitstatus_to_exitcode(status)
        stdout.seek(0)
        stderr.seek(0)
        text, errors = stdout.read(), stderr.read()
    if proc.returncode != 0:
        raise SystemExit(f"flutter-ros analyze failed ({proc.returncode}):\n{text}\n{errors}")
    return wall, usage.ru_maxrss / 1024, text


def measure(bag: Path, cap: str) -> tuple[float, float, float, int, str]:
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    start = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", _CHILD, str(bag), cap], check=True, capture_output=True, text=True)
    wall = time.perf_counter() - start
    peak_kib = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    read_s, analyse_s, n, regime = out.stdout.split()
    rss = peak_kib / 1024 if peak_kib > before else float("nan")
    return wall, rss, float(read_s) + float(analyse_s), int(n), regime


#: the paper's Fig. 8 (V = 25: the node's default 250 m/s at ω0 = 10 rad/s, L = 1 m): LCO₁ at 1.300 cycles per unit
#: ω0·t; cycles per unit ω0·t times ω0 [1/s] are Hz: 1.300 × 10 = 13.0 Hz
PAPER_LCO1_HZ = 13.0


def _beta_line(stdout: str) -> str:
    return next((line for line in stdout.splitlines() if line.startswith("beta")), "")


def _dominant_hz(line: str) -> float:
    try:
        return float(line.split("dominant frequency ")[1].split(" Hz")[0])
    except (IndexError, ValueError):
        return float("nan")


def run_hours(hours: float, keep: Path | None, baseline_s: float) -> dict:
    """Write an ``hours``-long recording and a ``baseline_s`` one of the same run; time ``flutter-ros analyze``."""
    load = os.getloadavg()
    result: dict = {"hours": hours, "cores": os.cpu_count(), "load_average_at_start": load}
    with tempfile.TemporaryDirectory(prefix="bench_analysis_") as tmp:
        folder = keep if keep is not None else Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        for name, seconds in (("baseline", baseline_s), ("recording", hours * 3600.0)):
            bag = folder / f"fin_{seconds:g}s"
            made_file = folder / f"fin_{seconds:g}s.json"
            if bag.exists() and made_file.exists():  # --keep-bag of an earlier run: analysed again
                made = json.loads(made_file.read_text())
            else:
                if bag.exists():
                    raise SystemExit(f"{bag} exists without {made_file.name}: give another --keep-bag folder")
                t0 = time.perf_counter()
                made = write_simulated_bag(bag, seconds)
                made["write_s"] = time.perf_counter() - t0
                made_file.write_text(json.dumps(made, indent=1))
            if made["dropped"] or made["diverged"]:
                raise SystemExit(f"the simulated recording is not complete: {made}")
            wall, rss, stdout = measure_analyze(bag, Path(tmp) / f"{name}_analysis")
            line = _beta_line(stdout)
            result[name] = {**made, "seconds": seconds, "analyze_s": wall, "peak_rss_mib": rss, "beta": line,
                            "beta_dominant_hz": _dominant_hz(line)}
            print(f"{name}: {seconds / 60:g} min, {made['states']} states, {made['bytes'] / 1e6:.1f} MB of MCAP "
                  f"(written in {made['write_s']:.0f} s); flutter-ros analyze: {wall:.1f} s, peak RSS {rss:.0f} MiB; "
                  f"{line}", flush=True)
        if keep is not None:
            print(f"kept the bags in {folder}")
    r, b = result["recording"], result["baseline"]
    result["load_average_at_end"] = os.getloadavg()
    per_hour_s, per_hour_mib = r["analyze_s"] / hours, r["peak_rss_mib"]
    print(f"{hours:g} h of recording: analyze {r['analyze_s']:.0f} s ({per_hour_s:.0f} s per hour), peak RSS "
          f"{per_hour_mib:.0f} MiB; ratio to the {baseline_s / 60:g}-min baseline of the same run: time "
          f"x{r['analyze_s'] / b['analyze_s']:.2f}, memory x{r['peak_rss_mib'] / b['peak_rss_mib']:.2f} "
          f"(load average {load[0]:.1f} at start, {result['load_average_at_end'][0]:.1f} at end, "
          f"{os.cpu_count()} cores)")
    return result


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, nargs="+", default=[2.0, 8.0])
    parser.add_argument("--rate", type=float, default=500.0)
    parser.add_argument("--cap", default="default", help="MAX_ANALYSED_SAMPLES for the run (default: the module's): "
                        "a small cap with bags longer than it measures the per-state cost beyond the cap")
    parser.add_argument("--hours", type=float, default=None,
                        help="a real recording this long (lockstep FinSimulation through the node's recorder), "
                        "analysed by flutter-ros analyze: time and peak RSS")
    parser.add_argument("--keep-bag", type=Path, default=None, metavar="DIR",
                        help="--hours: keep the bags in DIR (e.g. bags/) instead of a temporary folder")
    parser.add_argument("--smoke", action="store_true",
                        help="seconds: a 3 s synthetic bag, and a 6 s simulated recording against a 3 s one")
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "results",
                        help="folder of bench_analysis.json [bench/results]")
    args = parser.parse_args()
    if args.smoke:
        return smoke(args.out)
    if args.hours is not None:
        if not args.hours > 0:
            parser.error("--hours must be > 0")
        result = run_hours(args.hours, args.keep_bag, 120.0)
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "bench_analysis.json").write_text(json.dumps(result, indent=2) + "\n")
        return 0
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


def smoke(out: Path) -> int:
    """Both paths on seconds of recording; the states read back and the β frequency are checked."""
    problems = []
    with tempfile.TemporaryDirectory() as tmp:
        for seconds in (3.0,):
            bag = Path(tmp) / f"bag_{seconds:g}s"
            write_bag(bag, seconds / 60.0, 500.0)
            wall, peak_mib, work_s, n, regime = measure(bag, "default")
            print(f"synthetic {seconds:g} s: {n} states, {regime}, read+report {work_s:.2f} s, peak RSS "
                  f"{peak_mib:.0f} MiB")
            if n != int(seconds * 500):
                problems.append(f"synthetic {seconds:g} s bag: {n} states read back, {int(seconds * 500)} written")
    result = run_hours(6.0 / 3600.0, None, 3.0)
    rec = result["recording"]
    if rec["states"] != 3000 or rec["dropped"]:
        problems.append(f"simulated 6 s: {rec['states']} states, {rec['dropped']} dropped (expected 3000, 0)")
    # 6 s = 60 units of ω0·t at V = 25: β oscillates at about the paper's LCO₁ frequency already
    if not abs(rec["beta_dominant_hz"] / PAPER_LCO1_HZ - 1) < 0.05:
        problems.append(f"simulated 6 s: beta dominant {rec['beta_dominant_hz']} Hz, paper Fig. 8: {PAPER_LCO1_HZ} Hz")
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench_analysis.json").write_text(json.dumps({"smoke": result, "problems": problems}, indent=2) + "\n")
    for p in problems:
        print(f"bench_analysis smoke: {p}", file=sys.stderr)
    print(f"bench_analysis smoke: {'ok' if not problems else 'FAILED'}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
