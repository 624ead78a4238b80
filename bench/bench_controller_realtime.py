"""The example ``freeplay_preload`` against the real-time node, as docs/controller-testing.md tabulates it.

With ``--modes``: the same law (``FreeplayPreload``) against the open loop (``ZeroOffset``) at V = 20 in each
time mode of the kit (lockstep over DDS at a 1 and a 2 ms period, sim time at factors 1 and 0.25; the
electromechanical actuator), with the wall time each 12 s of sim took: the docs' table of the modes.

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


def _amplitude(t: np.ndarray, beta: np.ndarray, after: float) -> float:
    x = beta[t >= t[0] + after]
    return float(0.5 * (x.max() - x.min())) if x.size else float("nan")


def modes_rows(v: float, duration: float) -> list[str]:
    """The docs' rows of the time-mode table at speed ``v`` (non-dimensional)."""
    from flutter_ros.controllers.laws import ZeroOffset
    from flutter_ros.controllers.preload import FreeplayPreload
    from flutter_ros.testing.domains import lease_domain
    from flutter_ros.testing.harness import FinSim
    from flutter_ros.testing.options import SimOptions

    cfg = FinConfig()
    delta = cfg.freeplay.half_width
    speed = cfg.reference.speed_to_si(v)
    preset = {"actuator.preset": "electromechanical"}
    cases = [("lockstep over DDS, 1 kHz (1 ms period)", SimOptions(mode="lockstep", period=0.001, parameters=preset)),
             ("lockstep over DDS, 2 ms period", SimOptions(mode="lockstep", period=0.002, parameters=preset)),
             ("sim time, 1 kHz physics, factor 1",
              SimOptions(mode="sim_time", real_time_factor=1.0, parameters=preset)),
             ("sim time, 1 kHz physics, factor 0.25",
              SimOptions(mode="sim_time", real_time_factor=0.25, parameters=preset))]
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench_controller_modes_") as tmp, lease_domain() as lease:
        sim = FinSim(lease.domain_id, Path(tmp), timeout=120.0)
        for name, options in cases:
            walls, amplitudes = [], []
            for law in (ZeroOffset(), FreeplayPreload()):
                started = time.perf_counter()
                r = sim.run(law, speed=speed, duration=duration, options=options)
                walls.append(time.perf_counter() - started)
                amplitudes.append(_amplitude(np.asarray(r.t), np.asarray(r.beta), min(AFTER, 0.8 * duration)))
            rows.append(f"| {name} | {walls[0]:.0f} s open, {walls[1]:.0f} s closed "
                        f"({duration / max(walls):.2f}-{duration / min(walls):.2f}x real time; load "
                        f"{os.getloadavg()[0]:.1f}) | {amplitudes[0] / delta:.4g} | {amplitudes[1] / delta:.2g} |")
            print(rows[-1], flush=True)
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--speeds", type=float, nargs="+", default=[20.0, 25.0, 45.0],
                        help="non-dimensional speeds V (default 20 25 45)")
    parser.add_argument("--preset", default="ideal", help="the sim's actuator.preset (default ideal)")
    parser.add_argument("--runs", type=int, default=3, help="closed-loop runs per speed (default 3)")
    parser.add_argument("--duration", type=float, default=12.0, help="seconds of each run (default 12)")
    parser.add_argument("--modes", action="store_true", help="the time-mode table at the first speed instead")
    parser.add_argument("--smoke", action="store_true", help="one speed, one closed run of 3 s")
    args = parser.parse_args()
    if args.modes:
        duration = 0.5 if args.smoke else args.duration
        print(f"FreeplayPreload against ZeroOffset at V = {args.speeds[0]:g} in each time mode, {duration:g} s of "
              f"sim; {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}")
        print("| mode | wall time | open loop [δ] | FreeplayPreload [δ] |")
        print("|---|---|---|---|")
        modes_rows(args.speeds[0], duration)
        return 0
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
