"""Benchmark of the exact steppers against scipy ``solve_ivp`` with event location, in one run.

Measured, each at a fixed output step dt = 0.01 (ω0·t; the node's 1 kHz tick at ω0 = 10 rad/s):

(a) one trajectory, :class:`flutter_ros.integrate.exact.ExactStepper` (the node's stepper), also with dt
    jittering by ±5 % as a real-time node's ticks do, and a one-trajectory
    :class:`~flutter_ros.integrate.compiled.CompiledBatchStepper` stepped call by call as the node would
    (fixed and jittering dt, kernels loaded from a warm cache): output steps per second, and the share of
    one core a 1 kHz node would spend in it; :meth:`flutter_ros.fin.simulation.FinSimulation.advance` (the
    node's SI adapter around the exact stepper) per tick; and the exact stepper carrying its tangent flow (the 4×4
    state-transition matrix, for monodromy matrices and Lyapunov exponents);
(c) the baseline: ``solve_ivp`` (DOP853, rtol 1e-12) on the same region equations, restarted at
    each switch found by its event location, evaluated on the same output grid. Its accuracy is
    measured against the exact stepper on the same run ("matched accuracy": the most accurate
    setting DOP853 sustains; the exact steppers are at round-off).

(d) the compiled batch (:class:`flutter_ros.integrate.compiled.CompiledBatchStepper`, numba, one
    trajectory per thread on both cores, and on one for the thread scaling): ``run`` over B trajectories
    (speeds spread over the limit-cycle range), with the switches, against (c) and against (a) (the exact
    stepper's steps per second, per trajectory) in the same run; and
    the first call's cost in a fresh process, with an empty JIT cache (compilation) and with the cache
    filled (loading).

The machine's load average is printed with the figures (a shared machine: the ratios, measured in
the same run, are what compare).

Ratios are against (c) measured in the same run. ``--quick`` shortens every run (~1 min with the
compilation); ``--smoke`` runs every part on tiny sizes in seconds (the test suite's check that the
bench works; its figures mean nothing). Figures go to stdout and bench/results/bench_stepper.json.

    OPENBLAS_NUM_THREADS=1 .venv/bin/python bench/bench_stepper.py [--quick | --smoke]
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
from scipy.integrate import solve_ivp  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from flutter_ros.integrate.compiled import CompiledBatchStepper  # noqa: E402
from flutter_ros.integrate.exact import ExactStepper  # noqa: E402
from flutter_ros.model.config import FinConfig  # noqa: E402
from flutter_ros.model.freeplay import ABOVE, BELOW, INSIDE  # noqa: E402
from flutter_ros.model.system import AeroelasticSystem  # noqa: E402

DT = 0.01
NODE_RATE_HZ = 1000.0


def solve_ivp_route(system: AeroelasticSystem, speed: float, duration: float, dt: float, x0: np.ndarray,
                    region: int, *, rtol: float = 1e-12, atol: float = 1e-15,
                    divergence_bound: float = math.radians(20.0)) -> tuple[np.ndarray, np.ndarray, int]:
    """The piecewise-linear model the way a user would integrate it without this project.

    ``solve_ivp`` (DOP853) integrates x' = A_r x + b_r of the current region; a terminal event on
    each of the region's band edges stops it, the state is put on the edge, the next region is
    chosen by the sign of β' there (inside on a tie, as the exact stepper does) and the
    integration restarts. Returns the output times, the states on them (rows), and the number
    of switches. Stops early (rows shorter) if |ξ| exceeds ``divergence_bound``.
    """
    spring = system.spring()
    i, n = system.nonlinear_dof, system.n_dof
    mats = {r: system.state_space(speed, r, spring) for r in system.regions()}
    n_out = int(round(duration / dt))
    t_eval = np.arange(n_out + 1) * dt
    out = [x0.copy()]
    t, x, switches = 0.0, x0.astype(float).copy(), 0
    k_next = 1

    def make_event(sign: float, edge: float):
        def event(_t: float, y: np.ndarray) -> float:
            return sign * (y[i] - edge)
        event.terminal = True
        event.direction = -1.0
        return event

    def too_big(_t: float, y: np.ndarray) -> float:
        return divergence_bound - float(np.max(np.abs(y[:n])))
    too_big.terminal = True

    while t < t_eval[-1] and k_next <= n_out:
        a, b = mats[region]
        guards = spring.guards(region)
        events = [make_event(g.sign, g.edge) for g in guards] + [too_big]
        sol = solve_ivp(lambda _t, y, a=a, b=b: a @ y + b, (t, t_eval[-1]), x, method="DOP853", rtol=rtol,
                        atol=atol, t_eval=t_eval[k_next:], events=events)
        if sol.status == -1:
            raise RuntimeError(f"solve_ivp failed at t = {t}: {sol.message}")
        y = np.asarray(sol.y)
        if y.ndim == 2 and y.shape[1]:
            out.extend(y.T)
            k_next += y.shape[1]
        if sol.status != 1:
            break
        hit = next(j for j, te in enumerate(sol.t_events) if te.size)
        if hit == len(guards):
            break
        t = float(sol.t_events[hit][0])
        x = sol.y_events[hit][0].copy()
        x[i] = guards[hit].edge
        # the region the velocity points into from the edge (inside on a tie, as the exact stepper)
        upper = guards[hit].edge == spring.upper_edge
        edge_region, outward = (ABOVE, 1.0) if upper else (BELOW, -1.0)
        region = edge_region if outward * x[n + i] > 0 else INSIDE
        switches += 1
    return t_eval[: len(out)], np.array(out), switches


_FIRST_CALL = """
import time
t0 = time.perf_counter()
from flutter_ros.integrate.compiled import CompiledBatchStepper
from flutter_ros.model.config import FinConfig
CompiledBatchStepper(FinConfig(), [40.0, 60.0], tangent=True).run(10, 0.01, lyapunov_transient=0.0)
print(time.perf_counter() - t0)
"""


def first_call_seconds(cache_dir: str) -> float:
    """Import + first run() of the compiled batch in a fresh process with NUMBA_CACHE_DIR = ``cache_dir``."""
    import subprocess

    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir, PYTHONPATH=str(REPO))
    out = subprocess.run([sys.executable, "-c", _FIRST_CALL], env=env, capture_output=True, text=True, check=True,
                         timeout=900)
    return float(out.stdout.strip().splitlines()[-1])


def _time(fn, repeat: int = 3) -> float:
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="shorter runs (about a minute in all)")
    parser.add_argument("--smoke", action="store_true", help="every part on tiny sizes, in seconds (no figures)")
    parser.add_argument("--speed", type=float, default=60.0, help="speed of the single-trajectory runs [60]")
    args = parser.parse_args()
    quick = args.quick or args.smoke
    smoke = args.smoke
    cfg = FinConfig()
    system = AeroelasticSystem(cfg)
    speed = args.speed
    results: dict = {"dt": DT, "speed_single": speed, "quick": quick, "smoke": smoke,
                     "load_average_at_start": os.getloadavg(), "cores": os.cpu_count()}

    # (c) solve_ivp baseline, and its accuracy against the exact stepper on the same grid
    ivp_duration = 1.0 if smoke else 10.0 if quick else 40.0
    st = ExactStepper(cfg, speed, system=system)
    x0, r0 = st.state, st.region
    ivp_time = _time(lambda: solve_ivp_route(system, speed, ivp_duration, DT, x0, r0), repeat=1 if quick else 2)
    t_ivp, x_ivp, sw_ivp = solve_ivp_route(system, speed, ivp_duration, DT, x0, r0)
    exact = [st.state]
    for _ in range(len(t_ivp) - 1):
        st.step(DT)
        exact.append(st.state)
    ivp_err = float(np.max(np.abs(np.array(exact)[:, :2] - x_ivp[:, :2])))
    ivp_rate = (len(t_ivp) - 1) / ivp_time
    results["solve_ivp"] = {"steps_per_s": ivp_rate, "switches": sw_ivp, "exact_switches": st.switch_count,
                            "max_abs_error_rad_vs_exact": ivp_err, "rtol": 1e-12, "atol": 1e-15,
                            "duration": ivp_duration}

    # (a) one trajectory
    n_single = 200 if smoke else 4000 if quick else 20000

    def exact_run() -> None:
        s = ExactStepper(cfg, speed, system=system)
        for _ in range(n_single):
            s.step(DT)

    # a real-time node steps by the exact elapsed time of each tick: dt jitters around its nominal value
    jittered = DT * (1.0 + np.random.default_rng(0).uniform(-0.05, 0.05, n_single))

    def exact_jitter_run() -> None:
        s = ExactStepper(cfg, speed, system=system)
        for dt in jittered.tolist():
            s.step(dt)

    from flutter_ros.fin.simulation import FinSimulation

    tick_ns = int(round(DT / cfg.reference.omega0 * 1e9))

    def fin_run() -> None:
        sim = FinSimulation(cfg, cfg.reference.speed_to_si(speed), divergence_bound=math.radians(20.0))
        for _ in range(n_single):
            sim.advance(tick_ns)

    def tangent_run() -> None:
        s = ExactStepper(cfg, speed, system=system)
        s.start_tangent()
        for _ in range(n_single):
            s.step(DT)

    # the compiled kernels for one trajectory (the node's question: should it step with them?), kernels
    # loaded beforehand (a warm cache) so that only the stepping is timed
    CompiledBatchStepper(cfg, [speed], systems=[system], threads=1).step(DT)

    def compiled1_run() -> None:
        c = CompiledBatchStepper(cfg, [speed], systems=[system], threads=1)
        for _ in range(n_single):
            c.step(DT)

    def compiled1_jitter_run() -> None:
        c = CompiledBatchStepper(cfg, [speed], systems=[system], threads=1)
        for dt in jittered.tolist():
            c.step(dt)

    # best of three, the fixed and the jittered runs interleaved: both see the same state of the machine
    t_exact = t_jitter = math.inf
    for _ in range(1 if smoke else 3):
        t_exact = min(t_exact, _time(exact_run, repeat=1))
        t_jitter = min(t_jitter, _time(exact_jitter_run, repeat=1))
    t_tangent = _time(tangent_run, repeat=1 if smoke else 2)
    t_fin = _time(fin_run, repeat=1 if smoke else 3)
    t_c1 = _time(compiled1_run, repeat=1 if smoke else 3)
    t_c1_jitter = _time(compiled1_jitter_run, repeat=1 if smoke else 3)
    exact_rate = n_single / t_exact
    jitter_rate = n_single / t_jitter
    results["exact_single_jittered_dt"] = {"steps_per_s": jitter_rate, "core_share_at_1kHz": NODE_RATE_HZ / jitter_rate}
    results["exact_single"] = {"steps_per_s": exact_rate, "us_per_step": 1e6 / exact_rate,
                               "core_share_at_1kHz": NODE_RATE_HZ / exact_rate, "steps": n_single}
    results["exact_single_tangent"] = {"us_per_step": 1e6 * t_tangent / n_single}
    results["fin_simulation_advance"] = {"us_per_tick": 1e6 * t_fin / n_single, "tick_ns": tick_ns}
    results["compiled_single"] = {"us_per_step": 1e6 * t_c1 / n_single,
                                  "us_per_step_jittered_dt": 1e6 * t_c1_jitter / n_single}

    sizes = (64,) if smoke else (1024, 4096) if quick else (240, 4096, 16384)
    n_batch = 50 if smoke else 200 if quick else 1000

    # (d) the compiled batch on both cores, against (c) and (a)
    compiled_results = []
    n_compiled = 10 * n_batch
    for size in sizes:
        speeds = np.linspace(10.0, 88.0, size)
        rates = {}
        for threads in (os.cpu_count() or 1, 1):
            cb = CompiledBatchStepper(cfg, speeds, systems=[system] * size, threads=threads)
            cb.run(20, DT)
            sw0 = cb.switch_count.sum()
            # best of three: the shortest time is the one least disturbed by the shared machine
            repeat = 1 if smoke else 3
            el = _time(lambda cb=cb: cb.run(n_compiled, DT), repeat=repeat)
            rates[threads] = size * n_compiled / el
            switch_rate = float(cb.switch_count.sum() - sw0) / (size * n_compiled * repeat)
        rate = rates[os.cpu_count() or 1]
        compiled_results.append({"trajectories": size, "run_trajectory_steps_per_s": rate, "threads": os.cpu_count(),
                                 "run_trajectory_steps_per_s_1_thread": rates[1],
                                 "switches_per_trajectory_step": switch_rate,
                                 "ratio_vs_solve_ivp": rate / ivp_rate, "ratio_vs_exact_stepper": rate / exact_rate})
    results["compiled"] = compiled_results
    first_call = {}
    if not smoke:
        import tempfile

        with tempfile.TemporaryDirectory() as cache:
            cold = first_call_seconds(cache)
            first_call = {"cold_cache_seconds": cold, "warm_cache_seconds": first_call_seconds(cache)}
    results["compiled_first_call"] = first_call

    results["load_average_at_end"] = os.getloadavg()
    print(f"load average (1 min) {results['load_average_at_start'][0]:.2f} at the start, "
          f"{results['load_average_at_end'][0]:.2f} at the end, on {os.cpu_count()} cores: ratios are within this run")
    print(f"solve_ivp route (DOP853 rtol 1e-12, events, restarts), V = {speed:g}, dt = {DT}: "
          f"{ivp_rate:,.0f} steps/s; {sw_ivp} switches in {ivp_duration:g} (exact stepper: {st.switch_count}); "
          f"max |error| vs exact = {ivp_err:.1e} rad")
    print(f"(a) ExactStepper, one trajectory: {exact_rate:,.0f} steps/s = {1e6 / exact_rate:.1f} us/step -> "
          f"{100 * NODE_RATE_HZ / exact_rate:.1f} % of a core at 1 kHz (target < 5 %); "
          f"{exact_rate / ivp_rate:,.0f}x solve_ivp")
    print(f"    the same with dt jittering by +-5 % as a real-time node's ticks: {jitter_rate:,.0f} steps/s = "
          f"{100 * NODE_RATE_HZ / jitter_rate:.1f} % of a core at 1 kHz")
    print(f"    FinSimulation.advance (the node's SI adapter, ExactStepper inside), {tick_ns} ns ticks: "
          f"{1e6 * t_fin / n_single:.1f} us/tick")
    print(f"    the same carrying the tangent flow (the 4x4 state-transition matrix): "
          f"{1e6 * t_tangent / n_single:.1f} us/step")
    print(f"    CompiledBatchStepper, one trajectory, step() per tick (the node's alternative): "
          f"{1e6 * t_c1 / n_single:.1f} us/step at a fixed dt, {1e6 * t_c1_jitter / n_single:.1f} us/step with dt "
          f"jittering (ExactStepper: {1e6 / exact_rate:.1f} and {1e6 / jitter_rate:.1f})")
    for r in compiled_results:
        print(f"(d) CompiledBatchStepper, B = {r['trajectories']:>5d}, {r['threads']} threads "
              f"({r['switches_per_trajectory_step']:.3f} switches per trajectory-step): run() "
              f"{r['run_trajectory_steps_per_s']:,.0f} trajectory-steps/s = {r['ratio_vs_solve_ivp']:,.0f}x solve_ivp, "
              f"{r['ratio_vs_exact_stepper']:.0f}x the exact stepper; 1 thread "
              f"{r['run_trajectory_steps_per_s_1_thread']:,.0f}/s (thread scaling "
              f"{r['run_trajectory_steps_per_s'] / r['run_trajectory_steps_per_s_1_thread']:.2f}x)")
    best_c = max(compiled_results, key=lambda r: r["run_trajectory_steps_per_s"])
    print(f"best compiled batch: {best_c['run_trajectory_steps_per_s']:,.0f} trajectory-steps/s with switches "
          f"(target >= 1e7: {'met' if best_c['run_trajectory_steps_per_s'] >= 1e7 else 'NOT met'}); "
          f"{best_c['ratio_vs_solve_ivp']:,.0f}x solve_ivp (target >= 5000x: "
          f"{'met' if best_c['ratio_vs_solve_ivp'] >= 5000 else 'NOT met'})")
    if first_call:
        print(f"    first call in a fresh process (import + run): {first_call['cold_cache_seconds']:.1f} s with an "
              f"empty JIT cache (compilation), {first_call['warm_cache_seconds']:.1f} s with the cache filled")
    out = REPO / "bench" / "results"
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench_stepper.json").write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
