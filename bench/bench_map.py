"""Benchmark of a two-parameter response map: speed × α(0), the paper's sensitivity to the initial pitch.

- The map: :func:`flutter_ros.studies.maps.response_map` over ``--speeds`` speeds in [1, 120] ×
  ``--values`` initial pitch angles α(0) in [0, 0.5°], each point ``--duration`` units of ω0·t from
  rest at output step 0.025 with the tangent vector (Lyapunov exponent), classified by the map
  classifier; timed on 2 workers (target for 240 × 64 × 400 units: ≤ 60 s).
- The baseline measured in the same run: the Fig. 4 sweep's per-point route (the compiled batch
  plus :func:`flutter_ros.analysis.classify_response`, :func:`flutter_ros.studies.sweep.sweep`) on
  one row of the map, extrapolated to the map's points.
- The exact steppers measured in the same run (``method="exact"``: a batch of
  :class:`flutter_ros.integrate.exact.ExactStepper`, with the tangent) on four points of the same row,
  extrapolated to the row and to the map's points, against the compiled integration of that row (both
  threads): the kernel's own ratio.
- The same map on a Dask LocalCluster (2 worker processes): identical cells, and its time.

The machine's load average is printed with the figures (the ratios are measured in the same run).

``--smoke``: 8 × 3 points × 40 units, no Dask (seconds: the test suite's check that the bench runs).
Figures go to stdout and bench/results/bench_map.json.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python bench/bench_map.py [--smoke] [--speeds 240 --values 64]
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

from flutter_ros.model.config import FinConfig  # noqa: E402
from flutter_ros.model.system import initial_state  # noqa: E402
from flutter_ros.studies.maps import MapSettings, response_map  # noqa: E402
from flutter_ros.studies.sweep import SweepSettings, sweep  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--smoke", action="store_true", help="8 x 3 points x 40 units, no Dask")
    parser.add_argument("--speeds", type=int, default=None, help="speed axis points [240; smoke 8]")
    parser.add_argument("--values", type=int, default=None, help="alpha(0) axis points [64; smoke 3]")
    parser.add_argument("--duration", type=float, default=None, help="units of omega0*t per point [400; smoke 40]")
    parser.add_argument("--no-dask", action="store_true", help="skip the Dask LocalCluster run")
    args = parser.parse_args()
    n_s = args.speeds or (8 if args.smoke else 240)
    n_v = args.values or (3 if args.smoke else 64)
    duration = args.duration or (40.0 if args.smoke else 400.0)
    cfg = FinConfig()
    speeds = np.linspace(1.0, 120.0, n_s)
    alphas = np.radians(np.linspace(0.0, 0.5, n_v))
    settings = MapSettings(duration=duration)
    results: dict = {"speeds": n_s, "values": n_v, "duration": duration, "cores": os.cpu_count(),
                     "load_average_at_start": os.getloadavg()}

    t0 = time.perf_counter()
    local = response_map(cfg, speeds, "initial.alpha", alphas, settings=settings, workers=2)
    t_map = time.perf_counter() - t0
    results["map_seconds_2_workers"] = t_map
    results["regime_counts"] = local.counts()

    # baseline: the sweep route (classify_response per point) on one row, extrapolated
    t0 = time.perf_counter()
    row = sweep(cfg, speeds, parameter="initial.alpha", values=alphas[-1:], settings=SweepSettings(duration=duration),
                workers=2)
    t_row = time.perf_counter() - t0
    sweep_full = t_row * n_v
    results["sweep_route_row_seconds"] = t_row
    results["sweep_route_extrapolated_seconds"] = sweep_full
    agree = sum(a == b.regime for a, b in zip([r["regime"] for r in local.as_rows()[-n_s:]], row))
    results["row_regimes_agree_with_sweep"] = agree

    # the kernel alone on the last row: compiled (both threads) against the exact steppers (a subset, extrapolated)
    from flutter_ros.integrate import make_batch

    x0 = initial_state(cfg.replace_dotted(**{"initial.alpha": float(alphas[-1])}), 2)
    integration = {}
    subset = speeds[np.linspace(0, n_s - 1, min(4, n_s)).astype(int)]
    for name, points in (("compiled", speeds), ("exact", subset)):
        stepper = make_batch(name, cfg, points, initial_states=x0, tangent=True,
                             divergence_bound=math.radians(settings.divergence_bound_deg))
        t0 = time.perf_counter()
        stepper.run(settings.n_steps, settings.dt, lyapunov_transient=settings.transient)
        integration[name] = time.perf_counter() - t0
    integration["exact"] *= n_s / subset.size
    results["row_integration_seconds"] = integration
    results["compiled_vs_exact_integration"] = integration["exact"] / integration["compiled"]

    dask_same = None
    if not (args.smoke or args.no_dask):
        from dask.distributed import Client, LocalCluster

        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
                Client(cluster) as client:
            t0 = time.perf_counter()
            on_dask = response_map(cfg, speeds, "initial.alpha", alphas, settings=settings, client=client)
            results["dask_seconds"] = time.perf_counter() - t0
        dask_same = on_dask.as_rows() == local.as_rows()
        results["dask_identical"] = dask_same

    points = n_s * n_v
    results["load_average_at_end"] = os.getloadavg()
    print(f"response map: {n_v} alpha(0) x {n_s} speeds = {points} points x {duration:g} units of omega0*t at "
          f"dt = {settings.dt} (compiled integration + Lyapunov tangent + map classifier); "
          f"load average {results['load_average_at_start'][0]:.2f} at the start, "
          f"{results['load_average_at_end'][0]:.2f} at the end, on {os.cpu_count()} cores")
    target = ("met" if t_map <= 60.0 else "NOT met") if (n_s, n_v, duration) == (240, 64, 400.0) else "n/a"
    print(f"  2 workers: {t_map:.1f} s = {1e3 * t_map / points:.2f} ms per point (target <= 60 s for "
          f"240 x 64 x 400: {target})")
    print("  regimes: " + ", ".join(f"{k} {v}" for k, v in local.counts().items()))
    print(f"  baseline, the sweep route (classify_response per point) on one row of {n_s}: {t_row:.1f} s -> "
          f"{sweep_full:.0f} s for the map: the map is {sweep_full / t_map:.1f}x faster; the row's regimes agree "
          f"on {agree}/{n_s}")
    print(f"  integration of one row of {n_s} (tangent): compiled (both threads) {integration['compiled']:.2f} s, "
          f"the exact steppers {integration['exact']:.1f} s (extrapolated from {subset.size} points) -> "
          f"{results['compiled_vs_exact_integration']:.0f}x; the exact steppers extrapolated to the map: "
          f"{integration['exact'] * n_v:.0f} s")
    if dask_same is not None:
        print(f"  Dask LocalCluster (2 processes): {results['dask_seconds']:.1f} s; identical cells: {dask_same}")
    out = REPO / "bench" / "results"
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench_map.json").write_text(json.dumps(results, indent=1))
    return 0 if math.isfinite(t_map) and dask_same is not False else 1


if __name__ == "__main__":
    sys.exit(main())
