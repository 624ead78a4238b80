"""Cost of the live response monitor on the sim's real-time loop.

The sim (real_time, 1 kHz physics, 200 Hz state, recording off) runs in its own process for
``--duration`` s, alone and then with the ``response_monitor`` node (its own process, 10 s window,
classification every 1 s), alternated ``--rounds`` times on one leased ROS domain. From the sim's
/diagnostics: tick period p50/p99/max [ms] and overruns per window; printed side by side with the
with/without ratios measured in the same run, and written to bench/results/bench_monitor.json.
Also the monitor's own classification time [ms] (median, max) measured in-process on a 10 s window.

    .venv/bin/python bench/bench_monitor.py                      # about 2 min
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


def _run(domain: int, duration: float, with_monitor: bool) -> dict[str, list[float]]:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), PYTHONPATH=str(REPO))
    procs = [subprocess.Popen([sys.executable, "-m", "flutter_ros.ros.sim_node", "--ros-args", "-p",
                               "record.enabled:=false"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)]
    if with_monitor:
        procs.append(subprocess.Popen([sys.executable, "-m", "flutter_ros.ros.monitor_node"], env=env,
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

    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 100)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    deadline = time.monotonic() + duration + 5.0
    try:
        while time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
    finally:
        for proc in procs:
            proc.send_signal(signal.SIGINT)
        for proc in procs:
            proc.wait(timeout=30)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    # the first windows are start-up (imports of the other process, discovery)
    return {k: v[3:] if k != "monitor_reports" else v for k, v in figures.items()}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=25.0, help="seconds per run")
    parser.add_argument("--rounds", type=int, default=2, help="alone / with-monitor pairs")
    args = parser.parse_args()

    from flutter_ros.testing.domains import lease_domain

    results: dict[str, dict[str, list[float]]] = {"alone": {}, "with_monitor": {}}
    with lease_domain() as lease:
        for _ in range(args.rounds):
            for key, monitor in (("alone", False), ("with_monitor", True)):
                for name, values in _run(lease.domain_id, args.duration, monitor).items():
                    results[key].setdefault(name, []).extend(values)
    classify = _classification_ms()
    summary = {}
    for key in results:
        r = results[key]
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
    out = REPO / "bench" / "results"
    out.mkdir(exist_ok=True)
    (out / "bench_monitor.json").write_text(json.dumps(summary, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
