"""Cost of the live response monitor on the sim's real-time loop.

The sim (its defaults: real_time, 1 kHz physics, 500 Hz states; recording off) runs in its own process for
``--duration`` s, alone and then with the ``response_monitor`` node (its own process, 10 s window,
classification every 1 s), alternated ``--rounds`` times on one leased ROS domain. From the sim's
/diagnostics: tick period p50/p99/max [ms] and overruns per window; printed side by side with the
with/without ratios measured in the same run, and written to bench/results/bench_monitor.json.
Also the monitor's own classification time [ms] (median, max) measured in-process on a 10 s window.

    .venv/bin/python bench/bench_monitor.py                      # about 2 min
    .venv/bin/python bench/bench_monitor.py --smoke [--out DIR]  # one 12 s pair: the test suite's check

``--smoke`` (the monitor's window 2 s) checks that both runs produced tick windows and that the monitor
reported (and only when it ran).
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
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
_START_TIMEOUT_S = 120.0


def _classification_ms(repeats: int = 20) -> list[float]:
    from flutter_ros.fin.monitor import ResponseWindow

    t = np.arange(0, 10, 1 / 200.0)
    window = ResponseWindow(10.0)
    rng = np.random.default_rng(0)
    beta = 0.01 * np.sin(2 * np.pi * 4.2 * t) + 1e-4 * rng.standard_normal(t.size)
    for ti, b in zip(t, beta):
        window.add(float(ti), 0.0, float(b), 0.0)
    out = []
    for _ in range(repeats):
        start = time.perf_counter()
        window.classify()
        out.append((time.perf_counter() - start) * 1e3)
    return out


def _run(domain: int, duration: float, with_monitor: bool, monitor_window: float) -> dict[str, list[float]]:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    from flutter_ros.fin import topics

    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), PYTHONPATH=str(REPO))
    procs = [subprocess.Popen([sys.executable, "-m", "flutter_ros.ros.sim_node", "--ros-args", "-p",
                               "record.enabled:=false"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)]
    if with_monitor:
        procs.append(subprocess.Popen([sys.executable, "-m", "flutter_ros.ros.monitor_node", "--ros-args", "-p",
                                       f"window:={monitor_window}"], env=env,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.PIPE))
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("bench_monitor_probe", context=context)
    figures: dict[str, list[float]] = {"p50": [], "p99": [], "max": [], "overruns": [], "monitor_reports": []}

    def on_diag(msg: DiagnosticArray) -> None:
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            if status.name.endswith(": timing") and "tick period p99 [ms]" in values:
                figures["p50"].append(float(values["tick period p50 [ms]"]))
                figures["p99"].append(float(values["tick period p99 [ms]"]))
                figures["max"].append(float(values["tick period max [ms]"]))
                figures["overruns"].append(float(values["overruns in window"]))
            if status.name.endswith("fin response"):
                figures["monitor_reports"].append(1.0)

    node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS.name, on_diag, 100)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    # the run's duration counts from the first report of every process started (the sim's timing window and,
    # with it, the monitor's): start-up (imports, discovery) takes from a second to tens on a loaded machine
    start_timeout = time.monotonic() + _START_TIMEOUT_S
    deadline: float | None = None
    try:
        while deadline is None or time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
            if deadline is None and figures["p99"] and (figures["monitor_reports"] or not with_monitor):
                deadline = time.monotonic() + duration
            if deadline is None and time.monotonic() > start_timeout:
                raise SystemExit(f"bench_monitor: no report from the {'sim and monitor' if with_monitor else 'sim'} "
                                 f"within {_START_TIMEOUT_S:g} s of their start")
    finally:
        for proc in procs:
            proc.send_signal(signal.SIGINT)
        for proc in procs:
            proc.wait(timeout=30)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    # the first windows are start-up (the other process's first callbacks)
    return {k: v[3:] if k != "monitor_reports" else v for k, v in figures.items()}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=25.0, help="seconds per run")
    parser.add_argument("--rounds", type=int, default=2, help="alone / with-monitor pairs")
    parser.add_argument("--smoke", action="store_true", help="one pair of 12 s runs, results checked")
    parser.add_argument("--out", type=Path, default=REPO / "bench" / "results", help="folder of bench_monitor.json")
    args = parser.parse_args()
    window = 10.0
    if args.smoke:  # a 2 s monitor window: it classifies (and reports) within the short run
        args.duration, args.rounds, window = 12.0, 1, 2.0

    from flutter_ros.testing.domains import lease_domain

    results: dict[str, dict[str, list[float]]] = {"alone": {}, "with_monitor": {}}
    with lease_domain() as lease:
        for _ in range(args.rounds):
            for key, monitor in (("alone", False), ("with_monitor", True)):
                for name, values in _run(lease.domain_id, args.duration, monitor, window).items():
                    results[key].setdefault(name, []).extend(values)
    classify = _classification_ms(5 if args.smoke else 20)
    summary = {}
    for key in results:
        r = results[key]
        if not r.get("p99"):
            raise SystemExit(f"bench_monitor: no tick windows from the sim {key.replace('_', ' ')} "
                             "(it did not start or publish /diagnostics)")
        summary[key] = {"tick p50 [ms]": float(np.median(r["p50"])), "tick p99 [ms] (median of windows)":
                        float(np.median(r["p99"])), "tick max [ms] (max of windows)": float(np.max(r["max"])),
                        "overruns per 1 s window": float(np.mean(r["overruns"])), "windows": len(r["p99"]),
                        "monitor reports": int(sum(r["monitor_reports"]))}
    a, m = summary["alone"], summary["with_monitor"]
    summary["ratio with/alone"] = {k: (m[k] / a[k] if a[k] else float("nan")) for k in a
                                   if k not in ("windows", "monitor reports")}
    summary["classification of a 10 s window [ms]"] = {"median": float(np.median(classify)),
                                                       "max": float(np.max(classify))}
    print(json.dumps(summary, indent=2))
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "bench_monitor.json").write_text(json.dumps(summary, indent=2) + "\n")
    if args.smoke and not (m["monitor reports"] > 0 and a["monitor reports"] == 0):
        print(f"bench_monitor smoke: monitor reports alone {a['monitor reports']}, with it {m['monitor reports']} "
              "(expected 0 and > 0)", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
