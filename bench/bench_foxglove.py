"""Benchmark of the sim's display outputs: the tick period without markers, with the 30 Hz markers, and with the
Foxglove server and one real client subscribed to every channel, alternated in one run.

Each configuration is ``bench_node.run_sim`` (1 kHz physics, 200 Hz states, recording on, a speed command every
100 ms) for ``--duration`` s; the client is tests/ros/foxglove_js/client.js (@foxglove/ws-protocol over
foxglove.sdk.v1, decoding every message), connected for the whole measured run. The rounds alternate the three
(``--rounds``), and the figures are the medians over the rounds of each configuration's median 1 s window.

    .venv/bin/python bench/bench_foxglove.py               # 3 x 2 x 20 s, about 3 min
    .venv/bin/python bench/bench_foxglove.py --smoke       # seconds: that the bench runs (the test suite)

Prints the figures and the differences (markers - none, server - markers) and writes bench/results/
bench_foxglove.json. Target (issue 23): the server with one client adds at most 0.2 ms to the tick p99.
"""

from __future__ import annotations

import os

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["OPENBLAS_NUM_THREADS"] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import socket  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import threading  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from bench_node import run_sim  # noqa: E402  (bench/ is the script's own folder on sys.path)

#: configuration -> the sim parameters it adds (the client connects to the server's)
CONFIGURATIONS = {
    "no markers": ["display.markers:=false"],
    "markers 30 Hz": [],
    "markers + Foxglove, 1 client": ["foxglove.enabled:=true"],
}
FIGURES = ("tick_p50_ms", "tick_p99_ms_median_window", "tick_max_ms", "overruns", "cpu_percent", "latency_p99_ms",
           "recorder_dropped")


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


class Client(threading.Thread):
    """The protocol client, started once the sim's server accepts connections, watching for ``seconds``."""

    def __init__(self, port: int, seconds: float) -> None:
        super().__init__(daemon=True)
        self.port, self.seconds = port, seconds
        self.result: dict | None = None
        self.error = ""

    def run(self) -> None:
        from tests.bag.bag_helpers import npm_modules
        from tests.ros.foxglove_helpers import JS_DIR

        node, modules = npm_modules(JS_DIR, "foxglove-ws-check")
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline:
            try:
                socket.create_connection(("127.0.0.1", self.port), timeout=1.0).close()
                break
            except OSError:
                time.sleep(0.1)
        done = subprocess.run([node, str(JS_DIR / "client.js"), f"ws://127.0.0.1:{self.port}", "watch",
                               json.dumps({"seconds": self.seconds})], capture_output=True, text=True,
                              env=dict(os.environ, NODE_PATH=str(modules)), timeout=self.seconds + 120)
        if done.returncode == 0:
            self.result = json.loads(done.stdout)
        else:
            self.error = done.stderr[-2000:]


def run_configuration(name: str, seconds: float, domain_id: int) -> dict:
    """One ``run_sim`` of configuration ``name``; with the server, its client's message counts too."""
    extra = list(CONFIGURATIONS[name])
    client = None
    if "foxglove.enabled:=true" in extra:
        port = _free_port()
        extra.append(f"foxglove.port:={port}")
        # connected from the sim's start-up to past the measured run (run_sim measures after its start-up)
        client = Client(port, seconds + 20.0)
        client.start()
    figures = run_sim(seconds, extra, domain_id)
    if client is not None:
        client.join(timeout=seconds + 150)
        if client.result is None:
            raise RuntimeError(f"the Foxglove client failed: {client.error}")
        figures["client_counts"] = client.result["counts"]
    return figures


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0, help="seconds of each measured run (default 20)")
    parser.add_argument("--rounds", type=int, default=2, help="rounds of the three configurations (default 2)")
    parser.add_argument("--smoke", action="store_true", help="1 s runs, one round: that the bench runs")
    args = parser.parse_args()
    if args.smoke:
        args.duration, args.rounds = 1.0, 1

    from flutter_ros.testing.domains import lease_domain

    load = os.getloadavg()
    runs: dict[str, list[dict]] = {name: [] for name in CONFIGURATIONS}
    with lease_domain() as lease:
        for _ in range(args.rounds):
            for name in CONFIGURATIONS:
                runs[name].append(run_configuration(name, args.duration, lease.domain_id))
    table = {name: {f: statistics.median(r[f] for r in results) for f in FIGURES} for name, results in runs.items()}
    none, markers, served = (table[name] for name in CONFIGURATIONS)
    print(f"sim display outputs: {args.rounds} round(s) of 3 x {args.duration:.0f} s, 1 kHz physics, 200 Hz states, "
          f"recording on; load average at start {load[0]:.2f} on {os.cpu_count()} cores")
    width = max(len(f) for f in FIGURES)
    print(f"{'':{width}}" + "".join(f"  {name:>28}" for name in CONFIGURATIONS))
    for figure in FIGURES:
        print(f"{figure:{width}}" + "".join(f"  {table[name][figure]:>28.3f}" for name in CONFIGURATIONS))
    counts = runs["markers + Foxglove, 1 client"][-1]["client_counts"]
    print("the client received: " + ", ".join(f"{topic} {n}" for topic, n in sorted(counts.items()) if n))
    markers_cost = markers["tick_p99_ms_median_window"] - none["tick_p99_ms_median_window"]
    server_cost = served["tick_p99_ms_median_window"] - markers["tick_p99_ms_median_window"]
    p99 = "tick_p99_ms_median_window"
    print(f"tick p99: markers - none {markers_cost:+.3f} ms (ratio {markers[p99] / none[p99]:.3f}); "
          f"server + client - markers {server_cost:+.3f} ms (ratio {served[p99] / markers[p99]:.3f})")
    met = server_cost <= 0.2
    print(f"target the server with one client adds <= 0.2 ms to tick p99: {'met' if met else 'NOT met'}")
    results = REPO / "bench" / "results"
    results.mkdir(parents=True, exist_ok=True)
    (results / "bench_foxglove.json").write_text(json.dumps(
        {"runs": runs, "medians": table, "load_average": load, "markers_cost_ms": markers_cost,
         "server_cost_ms": server_cost, "target_met": met}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
