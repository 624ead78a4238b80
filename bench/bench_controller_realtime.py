"""The example ``freeplay_preload`` against the real-time node, as docs/controller-testing.md tabulates it.

Per speed: one open-loop run and ``repeat_real_time(3, ...)`` of the law as its own process (the ``sim``
executable in its default real-time mode, default rates, DDS on a leased domain), amplitude of β over
t >= 9.5 s of each 12 s run, each closed run's amplitude over the open loop's (the baseline of the same
run), its command-to-effect delay p50 / p99 / max, the states it recorded and its late states (the run's
``RealTimeTiming``), with the load average around each speed. Prints the table rows of the docs.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

import argparse  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from flutter_ros.model.config import FinConfig  # noqa: E402
from flutter_ros.testing.realtime import (  # noqa: E402
    RealTimeMissed,
    RealTimeRun,
    python_module,
    repeat_real_time,
    run_real_time,
)

AFTER = 9.5  #: [s] the law watches 1 s and makes up to four approaches of 2 s first


def _g(value: float) -> str:
    return "0" if value == 0.0 else f"{value:.2g}"


def speed_row(v: float, runs: int, duration: float, preset: str, folder: Path) -> str:
    """The docs' table row of speed ``v`` (non-dimensional)."""
    cfg = FinConfig()
    delta = cfg.freeplay.half_width
    options = {"speed": cfg.reference.speed_to_si(v), "duration": duration,
               "sim_parameters": {"actuator.preset": preset}}
    load_before = os.getloadavg()[0]
    open_run = run_real_time(None, bag_folder=folder, run_name=f"open_{v:g}", **options)
    open_loop = open_run.amplitude(min(AFTER, 0.8 * duration))
    closed: list[RealTimeRun] = repeat_real_time(runs, python_module("flutter_ros.controllers.freeplay_preload"),
                                                 bag_folder=folder / f"closed_{v:g}", **options)
    load_after = os.getloadavg()[0]
    ratios = [r.amplitude(min(AFTER, 0.8 * duration)) / open_loop for r in closed]
    delays = []
    for r in closed:
        d = r.response.delay_summary()
        delays.append(f"{1e3 * d['p50']:.2f} / {1e3 * d['p99']:.1f} / {1e3 * d['max']:.0f}")
    return (f"| {v:g} ({options['speed']:.0f}) | {open_loop / delta:.3g} | {', '.join(_g(x) for x in ratios)} | "
            f"{_g(float(np.median(ratios)))} | {_g(max(ratios))} | {'; '.join(delays)} | "
            f"{', '.join(str(r.timing.states) for r in closed)} | "
            f"{', '.join(f'{100 * r.timing.late_share:.2f}' for r in closed)} | "
            f"{min(load_before, load_after):.1f}-{max(load_before, load_after):.1f} |")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--speeds", type=float, nargs="+", default=[20.0, 25.0, 45.0],
                        help="non-dimensional speeds V (default 20 25 45)")
    parser.add_argument("--preset", default="ideal", help="the sim's actuator.preset (default ideal)")
    parser.add_argument("--runs", type=int, default=3, help="closed-loop runs per speed (default 3)")
    parser.add_argument("--duration", type=float, default=12.0, help="seconds of each run (default 12)")
    parser.add_argument("--smoke", action="store_true", help="one speed, one closed run of 3 s")
    args = parser.parse_args()
    if args.smoke:
        args.speeds, args.runs, args.duration = [25.0], 1, 3.0
    print(f"freeplay_preload in real time, actuator {args.preset}, {args.runs} closed runs of {args.duration:g} s "
          f"per speed against one open-loop run; {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}")
    print("| V (U m/s) | open loop [δ] | closed / open, per run | median | worst | command-to-effect p50 / p99 / max "
          "[ms], per run | states recorded | late states [%] | load average |")
    print("|---|---|---|---|---|---|---|---|---|")
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="bench_controller_rt_") as tmp, warnings.catch_warnings():
        warnings.simplefilter("ignore", RealTimeMissed)  # the late states are in the table
        for v in args.speeds:
            print(speed_row(v, args.runs, args.duration, args.preset, Path(tmp)), flush=True)
    print(f"({time.perf_counter() - started:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
