"""Benchmark of the periodic-orbit diagram: every branch of the default fin computed, against finding the
stable orbits by simulation.

- The diagram: :func:`flutter_ros.studies.orbits.bifurcation_diagram` over ``--speeds`` speeds in [5, 114]
  (every branch found from the simulated starts and the check runs, followed both ways, rows at each
  speed); target for 219 speeds: ≤ 20 s on 2 cores.
- One orbit's Newton solve: multi-segment shooting at V from the orbit one unit of speed higher (a
  neighbouring solution), and from a simulation's crossings (the exact stepper past its transient), for
  LCO₁ (V = 25, 8 segments), LCO₂ (V = 60, 6 segments) and the near-sinusoidal orbit (V = 100, 4 segments);
  median of ``--repeats`` solves, the region flows computed afresh each time; target ≤ 5 ms.
- The baselines measured in the same run: the sweep route on the same speeds (:func:`flutter_ros.studies.sweep.sweep`,
  independent points of 400 units from Table 1's start and the up and down paths of 100 units, 2 workers),
  which finds the stable orbits a simulation reaches; and, for one orbit, reaching it by simulation (the
  exact stepper over the transient the starts use) against Newton.

The machine's load average is printed with the figures (the ratios are measured in the same run).

``--smoke``: 3 speeds of LCO₁ (20-30), 2 simulated speeds, 3 repeats (seconds: the suite's check that the
bench runs). Figures go to stdout and bench/results/bench_lco.json.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python bench/bench_lco.py [--smoke] [--speeds 219] [--repeats 50]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from flutter_ros.integrate.compiled import load_kernels  # noqa: E402
from flutter_ros.integrate.exact import ExactStepper  # noqa: E402
from flutter_ros.model.config import FinConfig  # noqa: E402
from flutter_ros.studies.orbits import (  # noqa: E402
    DiagramSettings,
    FinFamily,
    ShootingProblem,
    StartSettings,
    bifurcation_diagram,  # noqa: E402
)
from flutter_ros.studies.orbits.starts import closest_return, crossings_of, entered_regions  # noqa: E402
from flutter_ros.studies.sweep import SweepSettings, sweep  # noqa: E402


def newton_timing(family: FinFamily, speed: float, repeats: int, transient: float) -> dict[str, float]:
    """Newton at ``speed`` from the orbit solved 1 unit of speed higher (a neighbouring solution, as in a
    row or a check): the median solve [ms]; and from the simulation's own crossings; against the
    simulation that reaches the orbit [ms]."""
    cfg = family.config
    t0 = time.perf_counter()
    stepper = ExactStepper(cfg, speed, system=family.system)
    for _ in range(int(transient / 0.05)):
        stepper.step(0.05)
    t_sim = time.perf_counter() - t0
    times, states = crossings_of(stepper, 8.0, 64)
    rs = family.at(speed)
    width = 0.5 * (rs.upper - rs.lower)
    regions = entered_regions(states, family.index, rs.upper, rs.lower)
    scale = np.array([width, width, 10 * width, 10 * width])
    _, p, s = closest_return(times, states, regions, scale, 32, 1e-4)
    prob = ShootingProblem(family, regions[s:s + p])
    simulated = prob.pack(states[s:s + p], np.diff(times[s:s + p + 1]))
    neighbour, _, _ = prob.solve(simulated, speed + 1.0)

    def timed(y0: np.ndarray) -> tuple[list[float], float, int]:
        laps = []
        for _ in range(repeats):
            family._sets.clear()  # the region flows at this speed computed again every time
            t1 = time.perf_counter()
            _, residual, iterations = prob.solve(y0, speed)
            laps.append(time.perf_counter() - t1)
        return laps, residual, iterations

    laps, residual, iterations = timed(neighbour)
    sim_laps, _, sim_iterations = timed(simulated)
    return {"speed": speed, "segments": p, "newton_ms": 1e3 * statistics.median(laps),
            "newton_best_ms": 1e3 * min(laps), "iterations": iterations, "residual": residual,
            "from_simulation_ms": 1e3 * statistics.median(sim_laps), "from_simulation_iterations": sim_iterations,
            "simulation_ms": 1e3 * t_sim}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--smoke", action="store_true", help="3 speeds of LCO1, 2 simulated speeds, 3 repeats")
    parser.add_argument("--speeds", type=int, default=None, help="speeds of the rows in [5, 114] [219]")
    parser.add_argument("--repeats", type=int, default=None, help="Newton solves timed per orbit [50; smoke 3]")
    parser.add_argument("--no-sweep", action="store_true", help="skip the sweep-route baseline")
    args = parser.parse_args()
    cfg = FinConfig()
    family = FinFamily(cfg)
    load_kernels(cfg, family.system)  # compiled once, outside the timings
    repeats = args.repeats or (3 if args.smoke else 50)
    if args.smoke:
        speeds = np.linspace(20.0, 30.0, 3)
        settings = DiagramSettings(starts=StartSettings(speeds=2), check_states=())
    else:
        speeds = np.linspace(5.0, 114.0, args.speeds or 219)
        settings = DiagramSettings()
    results: dict = {"speeds": len(speeds), "range": [float(speeds[0]), float(speeds[-1])], "cores": os.cpu_count(),
                     "load_average_at_start": os.getloadavg()}

    t0 = time.perf_counter()
    diagram = bifurcation_diagram(cfg, speeds, settings=settings)
    t_diagram = time.perf_counter() - t0
    kinds: dict[str, int] = {}
    for b in diagram.bifurcations:
        kinds[b.kind.value] = kinds.get(b.kind.value, 0) + 1
    results.update(diagram_seconds=t_diagram, branches=len(diagram.branches), rows=len(diagram.rows),
                   stable_rows=sum(1 for r in diagram.rows if r.orbit.stable), special_points=kinds,
                   points=sum(len(b.points) for b in diagram.branches),
                   largest_residual=max((r.orbit.residual for r in diagram.rows), default=math.nan),
                   worst_trivial_multiplier=max((abs(r.orbit.trivial_multiplier - 1) for r in diagram.rows),
                                                default=math.nan))

    newton = [newton_timing(family, v, repeats, 300.0) for v in ((25.0,) if args.smoke else (25.0, 60.0, 100.0))]
    results["newton"] = newton

    t_sweep = math.nan
    if not args.no_sweep:
        duration = 40.0 if args.smoke else 400.0
        t0 = time.perf_counter()
        sweep(cfg, speeds, directions=("independent",), settings=SweepSettings(duration=duration), workers=2)
        sweep(cfg, speeds, directions=("up", "down"), settings=SweepSettings(duration=duration / 4), workers=2)
        t_sweep = time.perf_counter() - t0
        results["sweep_route_seconds"] = t_sweep

    results["load_average_at_end"] = os.getloadavg()
    print(f"periodic-orbit diagram: {len(speeds)} speeds {speeds[0]:g}-{speeds[-1]:g}; load average "
          f"{results['load_average_at_start'][0]:.2f} at the start, {results['load_average_at_end'][0]:.2f} at the "
          f"end, on {os.cpu_count()} cores")
    full = len(speeds) == 219 and not args.smoke
    target = ("met" if t_diagram <= 20.0 else "NOT met") if full else "n/a"
    print(f"  diagram: {t_diagram:.1f} s (target <= 20 s for 5-114: {target}); {len(diagram.branches)} branches, "
          f"{results['points']} continuation points, {len(diagram.rows)} rows ({results['stable_rows']} stable); "
          + ", ".join(f"{k} {v}" for k, v in sorted(kinds.items())))
    print(f"  accuracy: residual <= {results['largest_residual']:.1e}, |trivial multiplier - 1| <= "
          f"{results['worst_trivial_multiplier']:.1e}")
    for n in newton:
        ok = "met" if n["newton_ms"] <= 5.0 else "NOT met"
        print(f"  Newton, V = {n['speed']:g} ({n['segments']} segments) from the orbit at V + 1: "
              f"{n['newton_ms']:.2f} ms "
              f"median (best {n['newton_best_ms']:.2f}, {n['iterations']} iterations, residual {n['residual']:.1e}; "
              f"target <= 5 ms: {ok}); from the simulation's crossings {n['from_simulation_ms']:.2f} ms "
              f"({n['from_simulation_iterations']} iterations); reaching the orbit by simulation (300 units, "
              f"exact stepper): {n['simulation_ms']:.0f} ms = {n['simulation_ms'] / n['newton_ms']:.0f}x")
    if math.isfinite(t_sweep):
        print(f"  baseline, the sweep route on the same speeds (independent + up + down, 2 workers): {t_sweep:.1f} s "
              f"= {t_sweep / t_diagram:.2f}x the diagram's time; it finds the stable orbits a simulation reaches, "
              f"the diagram every branch with its stability and bifurcations")
    out = REPO / "bench" / "results"
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench_lco.json").write_text(json.dumps(results, indent=1, default=float))
    return 0 if math.isfinite(t_diagram) and diagram.rows else 1


if __name__ == "__main__":
    sys.exit(main())
