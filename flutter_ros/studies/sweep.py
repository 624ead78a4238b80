"""Response maps: regime, frequencies, amplitudes and Lyapunov exponent over speed or any parameter.

Points are integrated in batches by a batch stepper of ``SweepSettings.method`` (the compiled batch by
default; tangent carried for the Lyapunov exponent) and classified by
:func:`flutter_ros.analysis.classify_response` on β in degrees. Independent points (each from the
configuration's initial conditions, as the paper's Fig. 4) run in interleaved chunks (every n-th speed:
chunks alike in cost) on a local process pool forked after this process has loaded the kernels and
identified the systems, or, given a scheduler address, on a Dask distributed cluster; continuation paths
(up, down) carry the final state of one point into the next, so that hysteresis shows. Results come back
in point order whatever the executor.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np

from flutter_ros.analysis import RegimeCriteria, classify_response
from flutter_ros.integrate.methods import METHODS, make_batch
from flutter_ros.model.config import DEG_PER_RAD, FIELD_SPECS, ConfigError, FinConfig
from flutter_ros.model.system import AeroelasticSystem, initial_state
from flutter_ros.studies import executors
from flutter_ros.studies.executors import Progress, Task, execute
from flutter_ros.studies.lyapunov import run_with_lyapunov
from flutter_ros.studies.sweep_table import (
    COLUMNS,
    SweepError,
    SweepPoint,
    SweepResult,
    SweepTable,
    finite_or_none,
    hold_start,
    parse_values,
)

__all__ = [
    "SweepSettings",
    "SweepPoint",
    "SweepResult",
    "SweepTable",
    "SweepError",
    "sweep",
    "parse_values",
    "COLUMNS",
    "integrate_points",
]



@dataclass(frozen=True)
class SweepSettings:
    """How each point is integrated and analysed.

    Attributes
    ----------
    duration : float
        Integration time per point [ω0·t] (the paper's figures: a few hundred).
    dt : float
        Output step [ω0·t]; its Nyquist frequency 1/(2 dt) must clear the frequencies of interest
        (0.025: 20 cycles per unit ω0·t, above twice the flutter frequency).
    lyapunov_transient : float or None
        Start of the Lyapunov averaging window [ω0·t]; default a quarter of ``duration``.
    divergence_bound_deg : float
        |α| or |β| [deg] beyond which a point is divergent (the stepper then holds the state).
    zero_one_n_c : int
        Random frequencies of the 0-1 test in the classification (fewer than the analysis
        default of 100, to keep sweeps fast; the Lyapunov exponent is the second chaos test).
    zero_one_for_cycles : bool
        Run the 0-1 test also where the Poincaré clusters already identify a period-m cycle
        (default False: ``k_01`` is then empty; the test was the largest cost of a point).
    poincare_points : int
        At most this many Poincaré points (maxima of β, deg) kept per point for bifurcation
        diagrams (the last ones).
    method : str
        The stepper (:func:`~flutter_ros.integrate.methods.make_batch`): "compiled" (numba, the default),
        "exact" or "henon" (a batch of single steppers, in the worker's thread: the reference, slower).
    """

    duration: float = 400.0
    dt: float = 0.025
    lyapunov_transient: float | None = None
    divergence_bound_deg: float = 20.0
    zero_one_n_c: int = 16
    poincare_points: int = 200
    zero_one_for_cycles: bool = False
    method: str = "compiled"

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise SweepError(f"method must be one of {', '.join(METHODS)}, got {self.method!r}")
        if not (self.duration > 0 and self.dt > 0 and self.duration / self.dt >= 64):
            raise SweepError(f"duration = {self.duration} and dt = {self.dt} must be > 0 with at least 64 steps")
        if self.lyapunov_transient is not None and not 0 <= self.lyapunov_transient < self.duration:
            raise SweepError(f"lyapunov_transient = {self.lyapunov_transient} must be in [0, duration)")
        if not self.divergence_bound_deg > 0 or self.zero_one_n_c < 4 or self.poincare_points < 0:
            raise SweepError("divergence_bound_deg must be > 0, zero_one_n_c >= 4, poincare_points >= 0")

    @property
    def n_steps(self) -> int:
        return int(round(self.duration / self.dt))

    @property
    def transient(self) -> float:
        return 0.25 * self.duration if self.lyapunov_transient is None else self.lyapunov_transient


# ---- building the points ----
def _point_config(base: FinConfig, parameter: str | None, value: float) -> FinConfig:
    if parameter is None:
        return base
    try:
        return base.replace_dotted(**{parameter: value})
    except ConfigError as exc:
        raise SweepError(str(exc)) from exc


def _check_parameter(parameter: str | None) -> None:
    if parameter is None:
        return
    if parameter == "speed":
        raise SweepError("sweep over speed with the speeds argument, not parameter='speed'")
    spec = FIELD_SPECS.get(parameter)
    if spec is None:
        raise SweepError(f"unknown configuration parameter {parameter!r} (dotted name, e.g. freeplay.half_width)")
    if spec.choices is not None:
        raise SweepError(f"{parameter} takes one of {spec.choices}: it cannot be swept over numbers")


def _independent_points(config: FinConfig, speeds: np.ndarray, parameter: str | None,
                        values: np.ndarray) -> list[SweepPoint]:
    pts: list[SweepPoint] = []
    for value in values:
        cfg = _point_config(config, parameter, float(value))
        for v in speeds:
            pts.append(SweepPoint(len(pts), "independent", parameter, None if parameter is None else float(value),
                                  float(v), cfg))
    return pts


def _paths(config: FinConfig, speeds: np.ndarray, parameter: str | None, values: np.ndarray,
           directions: Sequence[str], start_index: int) -> list[list[SweepPoint]]:
    """Continuation paths: along speed for each parameter value (or along the parameter at one speed)."""
    along_speed = speeds.size > 1 or parameter is None
    paths: list[list[SweepPoint]] = []
    index = start_index
    for direction in directions:
        outer = values if along_speed else speeds
        for o in outer:
            inner = np.sort(speeds if along_speed else values)
            if direction == "down":
                inner = inner[::-1]
            path = []
            for v in inner:
                value, speed = (float(o), float(v)) if along_speed else (float(v), float(o))
                path.append(SweepPoint(index, direction, parameter, None if parameter is None else value, speed,
                                       _point_config(config, parameter, value)))
                index += 1
            paths.append(path)
    return paths


# ---- the work (module level, picklable for process pools and Dask) ----
def _criteria(settings: SweepSettings) -> RegimeCriteria:
    return RegimeCriteria(divergence_bound=settings.divergence_bound_deg, zero_one_n_c=settings.zero_one_n_c,
                          zero_one="always" if settings.zero_one_for_cycles else "aperiodic")


def _systems_for(points: Sequence[SweepPoint]) -> list[AeroelasticSystem]:
    cache: dict[FinConfig, AeroelasticSystem] = {}
    out = []
    for p in points:
        sys_ = cache.get(p.config)
        if sys_ is None:
            sys_ = cache[p.config] = AeroelasticSystem(p.config)
        out.append(sys_)
    return out


def integrate_points(points: Sequence[SweepPoint], settings: SweepSettings, initial_states: np.ndarray | None,
                     systems: list[AeroelasticSystem], threads: int = 1,
                     ) -> tuple[list[SweepResult], np.ndarray, np.ndarray]:
    """Integrate (a batch of ``settings.method``, ``threads`` threads) and classify a batch of points.

    Parameters
    ----------
    points : sequence of SweepPoint
        The batch, all of one configuration layout (the first point's configuration builds the stepper).
    settings : SweepSettings
        Duration, output step, Lyapunov transient, divergence bound and classification settings.
    initial_states : ndarray, shape (B, 2n), or None
        Start state of each point [rad, rad per unit ω0·t]; None: each configuration's initial conditions.
    systems : list of AeroelasticSystem
        The identified system of each point (one per point, shared where configurations are equal).
    threads : int
        Kernel threads of the compiled batch (1 inside a worker process).

    Returns
    -------
    results : list of SweepResult
        One per point (its initial and final state with it).
    final : ndarray, shape (B, 2n)
        States at the end (held at the last state inside the bound for diverged points).
    diverged : ndarray of bool, shape (B,)
        Which points passed the divergence bound.
    """
    stepper = make_batch(settings.method, points[0].config, [p.speed for p in points], systems=systems,
                         initial_states=initial_states, divergence_bound=math.radians(settings.divergence_bound_deg),
                         tangent=True, threads=threads)
    run, lyap = run_with_lyapunov(stepper, settings.n_steps, settings.dt, transient_time=settings.transient)
    n = stepper.n_dof
    names = systems[0].mode_names
    ia, ib = names.index("alpha"), names.index("beta")
    criteria = _criteria(settings)
    results = []
    final = stepper.states
    for j, p in enumerate(points):
        beta = run.states[:, j, ib] * DEG_PER_RAD
        beta_dot = run.states[:, j, n + ib] * DEG_PER_RAD
        alpha = run.states[:, j, ia] * DEG_PER_RAD
        results.append(_row(p, run.t, alpha, beta, beta_dot, bool(run.diverged[j]), int(run.switch_count[j]),
                            float(lyap.exponent[j]), criteria, settings, tuple(run.states[0, j].tolist()),
                            tuple(final[j].tolist())))
    return results, final, stepper.diverged.copy()


def _row(p: SweepPoint, t: np.ndarray, alpha: np.ndarray, beta: np.ndarray, beta_dot: np.ndarray, diverged: bool,
         switches: int, lyapunov: float, criteria: RegimeCriteria, settings: SweepSettings,
         initial_state: tuple[float, ...] = (), final_state: tuple[float, ...] = ()) -> SweepResult:
    """One point's row of the table: its record (angles in deg on the times ``t`` [ω0·t]) classified into its
    :class:`SweepResult`."""
    if diverged:
        # the stepper held the last state inside the bound: analyse the record up to the hold
        # (its regime is "divergent" whatever the record looks like: no 0-1 test)
        k = hold_start(alpha, beta)
        held = replace(criteria, zero_one="never")
        res = classify_response(t[:k], beta[:k], beta_dot[:k], criteria=held) if k >= 64 else \
            classify_response(t, np.full(t.size, np.inf), criteria=held)
    else:
        res = classify_response(t, beta, beta_dot, criteria=criteria)
    amp = {} if res.amplitude is None else {k: finite_or_none(v) for k, v in vars(res.amplitude).items()}
    env = res.envelope
    ch = res.characteristic
    alpha_amp = None
    if not diverged and res.amplitude is not None:
        steady = t >= res.transient_time
        alpha_amp = 0.5 * float(np.ptp(alpha[steady])) if steady.any() else None
    maxima = () if res.maxima is None or not settings.poincare_points else \
        tuple(res.maxima.x[-settings.poincare_points:].tolist())
    return SweepResult(
        point=p,
        regime="divergent" if diverged else res.regime,
        label="divergent" if diverged else res.label,
        period_multiple=res.period_multiple,
        maxima_clusters=res.maxima_clusters,
        dominant_frequency=finite_or_none(res.dominant_frequency),
        fundamental=None if ch is None else finite_or_none(ch.fundamental),
        characteristic_frequencies=() if ch is None else tuple(float(f) for f in ch.frequency),
        beta_amplitude_deg=amp.get("half_peak_to_peak"),
        beta_rms_deg=amp.get("rms"),
        beta_mean_deg=amp.get("mean"),
        beta_max_deg=amp.get("maximum"),
        beta_min_deg=amp.get("minimum"),
        alpha_amplitude_deg=alpha_amp,
        lyapunov=finite_or_none(lyapunov),
        k_01=finite_or_none(res.k_01),
        growth_rate=None if env is None else finite_or_none(env.growth_rate),
        switch_count=switches,
        diverged=diverged,
        transient_time=finite_or_none(res.transient_time),
        poincare_beta_deg=maxima,
        initial_state=initial_state,
        final_state=final_state,
    )


def _task_points(task: Task[SweepResult]) -> list[SweepPoint]:
    fn, arg, _ = task
    return list(arg) if fn is _run_chunk else [p for path in arg for p in path]


def _warm_up(points: list[SweepPoint], method: str) -> None:
    """Identify the points' systems and (for the compiled batch) load the kernels in this process (the forked
    workers inherit both)."""
    systems = _systems_for(points)
    if method == "compiled":
        from flutter_ros.integrate.compiled import load_kernels

        load_kernels(points[0].config, systems[0])


def _run_chunk(points: list[SweepPoint], settings: SweepSettings) -> list[SweepResult]:
    """Independent points: one batch from each point's initial conditions."""
    systems = _systems_for(points)
    x0 = np.stack([initial_state(p.config, s.n_dof) for p, s in zip(points, systems)])
    results, _, _ = integrate_points(points, settings, x0, systems)
    return results


def _run_paths(paths: list[list[SweepPoint]], settings: SweepSettings) -> list[SweepResult]:
    """Continuation paths advanced side by side: point k of every path in one batch, the final
    states carried into point k+1. After a divergent point a path restarts from the initial conditions."""
    results: list[SweepResult] = []
    carried: np.ndarray | None = None
    for k in range(max(len(p) for p in paths)):
        live = [i for i, p in enumerate(paths) if k < len(p)]
        points = [paths[i][k] for i in live]
        systems = _systems_for(points)
        fresh = np.stack([initial_state(p.config, s.n_dof) for p, s in zip(points, systems)])
        x0 = fresh if carried is None else np.where(np.isnan(carried[live]), fresh, carried[live])
        point_results, final, diverged = integrate_points(points, settings, x0, systems)
        results.extend(point_results)
        if carried is None:
            carried = np.full((len(paths), fresh.shape[1]), np.nan)
        carried[live] = np.where(diverged[:, None], np.nan, final)
    return results


def sweep(config: FinConfig, speeds: Iterable[float] | np.ndarray, *, parameter: str | None = None,
          values: Iterable[float] | np.ndarray | None = None, directions: Sequence[str] = ("independent",),
          settings: SweepSettings | None = None, workers: int | None = None, chunks: int | None = None,
          scheduler: str | None = None, client: Any = None, progress: bool = False) -> SweepTable:
    """Integrate, classify and tabulate the response over speeds (× parameter values).

    Parameters
    ----------
    config : FinConfig
        Base configuration; each point replaces ``parameter`` by one of ``values``.
    speeds : iterable of float
        Non-dimensional speeds V = U∞/(ω0 L), all ≥ 0.
    parameter : str, optional
        Dotted configuration name swept as well (``freeplay.half_width``, ``wing.hinge_fraction``,
        ``wing.x_leading``, ``initial.alpha``, ``initial.beta``, ...), in its configuration units
        (angles in rad); the table is the product values × speeds.
    values : iterable of float
        Values of ``parameter`` (required with it).
    directions : sequence of {"independent", "up", "down"}
        ``independent``: every point from the configuration's initial conditions, batched and
        parallel. ``up`` / ``down``: continuation along increasing / decreasing speed (along the
        parameter when there is one speed), the final state of a point being the initial state
        of the next, so that hysteresis shows.
    settings : SweepSettings
        Duration, output step and analysis settings per point.
    workers : int, optional
        Local worker processes (default: the CPU count); 1 runs in this process.
    chunks : int, optional
        Batches the independent points are split into (default: one per worker).
    scheduler : str, optional
        Address of a Dask distributed scheduler (``tcp://host:8786``): the same tasks run there.
    client : dask.distributed.Client, optional
        An existing Dask client instead of ``scheduler``.
    progress : bool
        Show a progress bar (tqdm) on stderr.
    """
    settings = settings or SweepSettings()
    speeds_arr = np.asarray(list(speeds) if not isinstance(speeds, np.ndarray) else speeds, dtype=float).ravel()
    if speeds_arr.size == 0 or not np.all(np.isfinite(speeds_arr)) or np.any(speeds_arr < 0):
        raise SweepError("speeds must be a non-empty list of finite values >= 0")
    _check_parameter(parameter)
    if parameter is None:
        if values is not None:
            raise SweepError("values given without a parameter")
        values_arr = np.array([math.nan])
    else:
        if values is None:
            raise SweepError(f"parameter {parameter!r} needs values")
        values_arr = np.asarray(list(values) if not isinstance(values, np.ndarray) else values, dtype=float).ravel()
        if values_arr.size == 0 or not np.all(np.isfinite(values_arr)):
            raise SweepError("values must be a non-empty list of finite numbers")
    bad = [d for d in directions if d not in ("independent", "up", "down")]
    if bad or not directions:
        raise SweepError(f"directions must be among 'independent', 'up', 'down', got {list(directions)!r}")
    workers = os.cpu_count() or 1 if workers is None else max(1, int(workers))
    tasks: list[Task[SweepResult]] = []
    n_independent = 0
    if "independent" in directions:
        pts = _independent_points(config, speeds_arr, parameter, values_arr)
        n_independent = len(pts)
        for chunk in executors.interleaved(pts, chunks or workers):
            tasks.append((_run_chunk, chunk, len(chunk)))
    continuation = [d for d in directions if d != "independent"]
    if continuation:
        paths = _paths(config, speeds_arr, parameter, values_arr, continuation, n_independent)
        # points along a path are sequential; separate paths may run in parallel
        for group in executors.chunks(paths, workers):
            tasks.append((_run_paths, group, sum(len(p) for p in group)))
    bar = Progress(sum(t[2] for t in tasks), progress, "sweep")
    try:
        rows = execute(tasks, settings, workers, scheduler, client, bar,
                       warm_up=lambda: _warm_up([p for task in tasks for p in _task_points(task)], settings.method))
    finally:
        bar.close()
    rows.sort(key=lambda r: r.index)
    return SweepTable(results=tuple(rows), config=config, speeds=tuple(speeds_arr.tolist()), parameter=parameter,
                      values=None if parameter is None else tuple(values_arr.tolist()), directions=tuple(directions),
                      settings=asdict(settings))
