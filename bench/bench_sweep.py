"""Benchmark of the paper's Fig. 4 sweep: regime, frequencies, amplitudes and Lyapunov exponent at
each speed, with this project's sweep against the solve_ivp route, and its scaling with workers.

- The sweep: :func:`flutter_ros.studies.sweep.sweep` over ``--speeds`` speeds in [1, 120], each integrated
  for ``--duration`` units of ω0·t from Table 1's initial conditions at output step ``--dt``,
  with the tangent vector (Lyapunov exponent), then classified by
  :func:`flutter_ros.analysis.classify_response`; timed on 2 workers and on 1.
- The baseline, "the way a user would without this project": ``solve_ivp`` (DOP853, rtol 1e-12,
  event location on the band edges, restart at each switch; see bench_stepper.solve_ivp_route)
  on the same region equations and output grid, then the same classification. It is timed on a
  subset of speeds spread over the range and **extrapolated** to the full sweep (per-point time
  × number of points / 2 workers, i.e. assuming perfect parallel scaling of the baseline).

- The cost growth: the 2-worker sweep again with half the points and with half the duration.
- Where the time goes, in this process: the compiled integration of all points (both threads), the
  same integration by the exact steppers (``method="exact"``: a batch of
  :class:`flutter_ros.integrate.exact.ExactStepper`, the compiled kernel's reference) on four of the points,
  extrapolated to all, and the classification per point.

The first sweep of a process also loads the compiled kernels and identifies the configuration's
mass model (once per process, inherited by the forked workers): it is timed apart from a repeated
sweep. The machine's load average is printed with the figures.

``--quick``: 60 speeds × 200 units and a 3-speed baseline subset. ``--smoke``: 8 speeds × 40 units,
a 1-speed baseline, no growth runs (seconds: the test suite's check that the bench runs). Figures go
to stdout and bench/results/bench_sweep.json.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python bench/bench_sweep.py [--quick | --smoke]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "bench"))

from bench_stepper import solve_ivp_route  # noqa: E402

from flutter_ros.analysis import RegimeCriteria, classify_response  # noqa: E402
from flutter_ros.integrate.exact import ExactStepper  # noqa: E402
from flutter_ros.model.config import FinConfig  # noqa: E402
from flutter_ros.model.system import AeroelasticSystem  # noqa: E402
from flutter_ros.studies.sweep import SweepSettings, sweep  # noqa: E402


def _ivp_point(cfg: FinConfig, system: AeroelasticSystem, speed: float, settings: SweepSettings) -> str:
    st = ExactStepper(cfg, speed, system=system)
    t, x, _ = solve_ivp_route(system, speed, settings.duration, settings.dt, st.state, st.region)
    criteria = RegimeCriteria(divergence_bound=settings.divergence_bound_deg, zero_one_n_c=settings.zero_one_n_c)
    beta, beta_dot = np.degrees(x[:, 1]), np.degrees(x[:, 3])
    if t.size < 128:
        return "divergent"
    return classify_response(t, beta, beta_dot, criteria=criteria).regime


def _stages(cfg: FinConfig, speeds: np.ndarray, settings: SweepSettings, n_exact: int) -> dict:
    """Integration (compiled on both threads; the exact steppers on ``n_exact`` of the speeds) and classification
    of the sweep's points."""
    from flutter_ros.integrate import make_batch
    from flutter_ros.studies.lyapunov import run_with_lyapunov
    from flutter_ros.studies.sweep import SweepPoint, _criteria, _row

    system = AeroelasticSystem(cfg)
    bound = math.radians(settings.divergence_bound_deg)
    out = {}
    subset = speeds[np.linspace(0, speeds.size - 1, n_exact).astype(int)]
    for name, points in (("compiled", speeds), ("exact", subset)):
        batch = make_batch(name, cfg, points, systems=[system] * points.size, divergence_bound=bound, tangent=True)
        t0 = time.perf_counter()
        run, lyap = run_with_lyapunov(batch, settings.n_steps, settings.dt, transient_time=settings.transient)
        out[f"{name}_seconds"] = time.perf_counter() - t0
        if name == "compiled":
            kept = run, lyap
    out["exact_points"] = int(subset.size)
    out["exact_seconds_extrapolated"] = out["exact_seconds"] * speeds.size / subset.size
    out["compiled_trajectory_steps_per_s"] = speeds.size * settings.n_steps / out["compiled_seconds"]
    run, lyap = kept
    criteria = _criteria(settings)
    t0 = time.perf_counter()
    for j, v in enumerate(speeds.tolist()):
        point = SweepPoint(j, "independent", None, math.nan, v, cfg)
        states = np.degrees(run.states[:, j])
        _row(point, run.t, states[:, 0], states[:, 1], states[:, 3], bool(run.diverged[j]), int(run.switch_count[j]),
             float(lyap.exponent[j]), criteria, settings)
    out["classify_seconds"] = time.perf_counter() - t0
    out["classify_seconds_per_point"] = out["classify_seconds"] / speeds.size
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="60 speeds x 200 units, 3 baseline points")
    parser.add_argument("--smoke", action="store_true", help="8 speeds x 40 units, 1 baseline point, no growth runs")
    parser.add_argument("--speeds", type=int, default=None, help="number of speeds [240; quick 60]")
    parser.add_argument("--duration", type=float, default=None, help="units of omega0*t per point [400; quick 200]")
    parser.add_argument("--dt", type=float, default=0.025, help="output step [0.025: Nyquist 20 cycles/unit]")
    parser.add_argument("--baseline-points", type=int, default=None, help="solve_ivp subset size [4; quick 3]")
    args = parser.parse_args()
    n_speeds = args.speeds or (8 if args.smoke else 60 if args.quick else 240)
    duration = args.duration or (40.0 if args.smoke else 200.0 if args.quick else 400.0)
    n_base = args.baseline_points or (1 if args.smoke else 3 if args.quick else 4)
    cfg = FinConfig()
    speeds = np.linspace(1.0, 120.0, n_speeds)
    settings = SweepSettings(duration=duration, dt=args.dt)
    results: dict = {"speeds": n_speeds, "duration": duration, "dt": args.dt, "cores": os.cpu_count()}

    results["load_average_at_start"] = os.getloadavg()
    timings = {}
    tables = {}
    for label, workers in (("first_2", 2), (2, 2), (1, 1)):
        t0 = time.perf_counter()
        tables[label] = sweep(cfg, speeds, settings=settings, workers=workers)
        timings[label] = time.perf_counter() - t0
    same = all(a.regime == b.regime == c.regime for a, b, c in zip(tables[1], tables[2], tables["first_2"]))
    counts: dict[str, int] = {}
    for r in tables[2]:
        counts[r.regime] = counts.get(r.regime, 0) + 1
    results["sweep_seconds"] = {"first_in_process_workers_2": timings["first_2"], "workers_2": timings[2],
                                "workers_1": timings[1]}
    results["speedup_2_workers"] = timings[1] / timings[2]
    results["regime_counts"] = counts
    results["regimes_equal_1_vs_2_workers"] = same
    growth = {}
    if not args.smoke:
        for label, n, dur in (("half_points", n_speeds // 2, duration), ("half_duration", n_speeds, duration / 2)):
            t0 = time.perf_counter()
            sweep(cfg, np.linspace(1.0, 120.0, n), settings=SweepSettings(duration=dur, dt=args.dt), workers=2)
            growth[label] = {"points": n, "duration": dur, "seconds": time.perf_counter() - t0}
    results["growth_2_workers"] = growth

    results["stages"] = _stages(cfg, speeds, settings, 2 if args.smoke else 4)

    system = AeroelasticSystem(cfg)
    subset = speeds[np.linspace(0, n_speeds - 1, n_base + 2).astype(int)[1:-1]]
    base_times, base_regimes = [], []
    for v in subset:
        t0 = time.perf_counter()
        base_regimes.append(_ivp_point(cfg, system, float(v), settings))
        base_times.append(time.perf_counter() - t0)
    per_point = float(np.mean(base_times))
    ivp_full = per_point * n_speeds / 2.0
    ours = {float(r.speed): r.regime for r in tables[2]}
    agree = sum(ours[float(v)] == g for v, g in zip(subset, base_regimes))
    results["solve_ivp"] = {"subset_speeds": subset.tolist(), "seconds_per_point": base_times,
                            "regimes": base_regimes, "agree_with_sweep": agree,
                            "extrapolated_seconds_2_workers": ivp_full}
    results["ratio_vs_solve_ivp"] = ivp_full / timings[2]

    print(f"Fig. 4 sweep: {n_speeds} speeds x {duration:g} units of omega0*t at dt = {args.dt} "
          f"(integration + Lyapunov tangent + classification), Table 1 configuration")
    results["load_average_at_end"] = os.getloadavg()
    print(f"  load average (1 min) {results['load_average_at_start'][0]:.2f} at the start, "
          f"{results['load_average_at_end'][0]:.2f} at the end, on {os.cpu_count()} cores")
    met = ("met" if timings[2] <= 3.0 else "NOT met") if (n_speeds, duration) == (240, 400.0) else "n/a"
    print(f"  2 workers: {timings[2]:.2f} s (target <= 3 s for 240 x 400: {met}); first sweep of the process "
          f"(+ kernel load, identification): {timings['first_2']:.2f} s; 1 worker: {timings[1]:.2f} s; "
          f"speed-up {timings[1] / timings[2]:.2f}x; regimes identical: {same}")
    st = results["stages"]
    print(f"  stages in one process: compiled integration (2 threads) {st['compiled_seconds']:.2f} s "
          f"({st['compiled_trajectory_steps_per_s']:,.0f} trajectory-steps/s) vs the exact steppers "
          f"{st['exact_seconds_extrapolated']:.1f} s (extrapolated from {st['exact_points']} points: "
          f"{st['exact_seconds_extrapolated'] / st['compiled_seconds']:.0f}x); classification "
          f"{1e3 * st['classify_seconds_per_point']:.1f} ms per point ({st['classify_seconds']:.2f} s on one core)")
    for label, g in growth.items():
        print(f"  {label.replace('_', ' ')}: {g['points']} points x {g['duration']:g} units: {g['seconds']:.2f} s "
              f"({g['seconds'] / timings[2]:.2f} of the full sweep)")
    print("  regimes: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    print(f"  solve_ivp route on {n_base} speeds ({', '.join(f'{v:.1f}' for v in subset)}): "
          f"{per_point:.1f} s per point (integration + the same classification); regimes agree on {agree}/{n_base}")
    print(f"  extrapolated to {n_speeds} points on 2 workers (perfect scaling assumed): {ivp_full:.0f} s -> "
          f"this sweep is {ivp_full / timings[2]:.0f}x faster")
    out = REPO / "bench" / "results"
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench_sweep.json").write_text(json.dumps(results, indent=1))
    return 0 if math.isfinite(timings[2]) else 1


if __name__ == "__main__":
    sys.exit(main())
