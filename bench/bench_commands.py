"""Benchmark of the model's command path: what a speed or offset command costs the node's physics, in one run.

Measured on :class:`flutter_ros.fin.simulation.FinSimulation` (the node's SI adapter around the exact stepper),
default configuration (msg_config/sim.yaml: V = 25 at start, the LCO1 limit cycle), 1 ms ticks:

(a) the baseline: a tick (``advance``) with no command, on the limit cycle;
(b) a speed command: ``set_airspeed`` (on the node's executor thread: it rebuilds the region's closed form and
    step table at the new speed, under the model's lock) and the first tick after it, and the sum of the two
    (all the work a speed command costs the model);
(c) a closed loop: an offset command before every other tick (a controller answering each 500 Hz state):
    ``set_offset`` (re-binds the step table to the moved band) and the ticks, against (a).

Ratios are against (a) measured in the same run; the machine's load average is printed with them (a shared
machine: the ratios compare). ``--smoke`` runs every part on tiny sizes in seconds (the suite's check that the
bench works; its figures mean nothing). Figures go to stdout and bench/results/bench_commands.json.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python bench/bench_commands.py [--smoke]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import gc  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from flutter_ros.fin.simulation import FinSimulation  # noqa: E402
from flutter_ros.model.config import FinConfig  # noqa: E402

TICK_NS = 1_000_000
PARAMS_FILE = REPO / "msg_config" / "sim.yaml"
#: speed commands [m/s] around the default 250 m/s, each a new value (no speed is met twice)
SPEED_STEP_MPS = 0.01
OFFSET_AMPLITUDE = 5e-4  # [rad], inside the ±0.1° band


def _sim(config: FinConfig) -> FinSimulation:
    sim = FinSimulation(config, 250.0, math.radians(20.0))
    for _ in range(2000):  # onto the limit cycle
        sim.advance(TICK_NS)
    return sim


def _timed(call: Callable[[], object]) -> float:
    start = time.perf_counter_ns()
    call()
    return (time.perf_counter_ns() - start) * 1e-3


def _summary(values: list[float]) -> dict[str, float]:
    v = np.asarray(values)
    return {"mean_us": float(v.mean()), "p50_us": float(np.percentile(v, 50)), "p90_us": float(np.percentile(v, 90)),
            "p99_us": float(np.percentile(v, 99)), "max_us": float(v.max()), "n": int(v.size)}


def plain_ticks(sim: FinSimulation, n: int) -> list[float]:
    return [_timed(lambda: sim.advance(TICK_NS)) for _ in range(n)]


def speed_commands(sim: FinSimulation, n: int, gap: int) -> dict[str, list[float]]:
    command, first, total = [], [], []
    for k in range(n):
        for _ in range(gap):
            sim.advance(TICK_NS)
        speed = 250.0 + SPEED_STEP_MPS * (k + 1) * (-1) ** k
        c = _timed(lambda: sim.set_airspeed(speed))  # noqa: B023
        f = _timed(lambda: sim.advance(TICK_NS))
        command.append(c)
        first.append(f)
        total.append(c + f)
    return {"command": command, "first_tick": first, "command_and_first_tick": total}


def closed_loop(sim: FinSimulation, n: int) -> dict[str, list[float]]:
    command, ticks, per_state = [], [], []
    for k in range(n):
        offset = OFFSET_AMPLITUDE * math.sin(0.013 * k)
        c = _timed(lambda: sim.set_offset(offset))  # noqa: B023
        t1 = _timed(lambda: sim.advance(TICK_NS))
        t2 = _timed(lambda: sim.advance(TICK_NS))
        command.append(c)
        ticks += [t1, t2]
        per_state.append(c + t1 + t2)
    return {"command": command, "ticks": ticks, "command_and_two_ticks": per_state}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--smoke", action="store_true", help="tiny sizes, seconds: that the bench runs")
    args = parser.parse_args()
    n_plain, n_speed, gap, n_loop = (200, 20, 20, 200) if args.smoke else (20_000, 1000, 40, 10_000)
    config = FinConfig.from_params_file(PARAMS_FILE)
    gc.disable()  # the node freezes its start-up garbage; collections here would land on random samples
    load = os.getloadavg()
    fast = _sim(config)
    base = _summary(plain_ticks(fast, n_plain))
    speed = {k: _summary(v) for k, v in speed_commands(fast, n_speed, gap).items()}
    base_after = _summary(plain_ticks(_sim(config), n_plain))  # (a) again: how much the run drifted
    loop = {k: _summary(v) for k, v in closed_loop(_sim(config), n_loop).items()}
    gc.enable()

    def ratio(stats: dict[str, float], key: str = "mean_us") -> float:
        return stats[key] / base[key]

    print(f"model command path (FinSimulation, default configuration, V = 25, 1 ms ticks); load average at start "
          f"{load[0]:.2f} on {os.cpu_count()} cores")
    print(f"(a) tick, no command: mean {base['mean_us']:.1f} us, p50 {base['p50_us']:.1f}, p99 {base['p99_us']:.1f} "
          f"(again at the end: mean {base_after['mean_us']:.1f}, p50 {base_after['p50_us']:.1f})")
    for name, stats in speed.items():
        print(f"(b) speed command, {name.replace('_', ' ')}: p50 {stats['p50_us']:.1f} us, p90 {stats['p90_us']:.1f}, "
              f"p99 {stats['p99_us']:.1f}; p50 {ratio(stats, 'p50_us'):.2f}x the tick's")
    for name, stats in loop.items():
        print(f"(c) closed loop, {name.replace('_', ' ')}: mean {stats['mean_us']:.1f} us, p50 {stats['p50_us']:.1f}, "
              f"p99 {stats['p99_us']:.1f}, max {stats['max_us']:.0f}; mean {ratio(stats):.2f}x the tick's")
    print(f"ratios: first tick after a speed command / tick, p50 {ratio(speed['first_tick'], 'p50_us'):.2f}, "
          f"p90 {ratio(speed['first_tick'], 'p90_us'):.2f}; closed-loop tick / tick, mean "
          f"{ratio(loop['ticks']):.2f}, p99 {ratio(loop['ticks'], 'p99_us'):.2f}")
    results = REPO / "bench" / "results"
    results.mkdir(parents=True, exist_ok=True)
    (results / "bench_commands.json").write_text(json.dumps(
        {"load_average": load, "tick": base, "tick_again": base_after, "speed_command": speed,
         "closed_loop": loop}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
