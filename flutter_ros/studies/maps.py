"""Two-parameter response maps: the regime over speed × one configuration parameter or initial condition.

Every grid point (speed V, value p of a dotted configuration name such as ``initial.alpha``,
``freeplay.half_width``, ``wing.x_leading`` or ``wing.hinge_fraction``) is integrated from the
configuration's initial conditions by a batch stepper of ``MapSettings.method`` (the compiled batch by
default) with the tangent vector, in chunks on a local process pool (forked after the kernels are loaded and
the system identified here) or on a Dask cluster (results do not depend on the executor). Chunks
run speed-major: points that differ only in an initial condition share their region tables. Each
point is classified by a map classifier built for thousands of points (a fraction of a millisecond
each, against several milliseconds for :func:`flutter_ros.analysis.classify_response`):

- ``divergent``: the stepper passed the divergence bound and held the state;
- ``damped``: β's half peak-to-peak over the last quarter is below ``settled_deg``, or below
  ``decay_ratio`` times that of the quarter before (still decaying);
- ``chaotic``: otherwise, if the largest Lyapunov exponent exceeds ``chaos_exponent``;
- ``limit_cycle``: otherwise; ``period_multiple`` is the number of clusters of β's maxima over
  the last half (tolerance 1 % of the peak-to-peak), None beyond 16.

The linear flutter boundary V_F(p) (eigenvalues of the linear system, no freeplay) comes with the map.
With the default mass model (``mass.model = flutter_speed``) the fin's static unbalance is identified
at every value so that V_F stays at ``mass.flutter_speed``: to see a geometry parameter move the
boundary, hold the mass (``mass.model = in_vacuo_frequencies`` or ``explicit``).
A parameter value that makes the configuration invalid is refused up front, all offending values
named, before anything is integrated.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np

from flutter_ros.integrate.methods import METHODS, make_batch
from flutter_ros.model.config import DEG_PER_RAD, FIELD_SPECS, ConfigError, FinConfig
from flutter_ros.model.system import AeroelasticSystem, initial_state
from flutter_ros.studies import executors
from flutter_ros.studies.flutter import FlutterError, flutter_point
from flutter_ros.studies.map_table import (
    CHAOTIC,
    DAMPED,
    DIVERGENT,
    LIMIT_CYCLE,
    MAP_COLUMNS,
    REGIMES,
    MapCell,
    ResponseMap,
    write_atomically,
)
from flutter_ros.studies.sweep_table import SweepError

__all__ = ["MapSettings", "ResponseMap", "MapError", "REGIMES", "MAP_COLUMNS", "response_map", "write_atomically"]

_MAX_PERIOD = 16


class MapError(SweepError):
    """An invalid map request: empty or inconsistent axes, an unknown parameter, values that make the
    configuration invalid, bad settings."""


@dataclass(frozen=True)
class MapSettings:
    """How each grid point is integrated and classified.

    Attributes
    ----------
    duration, dt : float
        Integration time and output step per point [ω0·t].
    lyapunov_transient : float or None
        Start of the Lyapunov fit window [ω0·t]; default a quarter of ``duration``.
    divergence_bound_deg : float
        |α| or |β| [deg] beyond which a point is divergent.
    chaos_exponent : float
        Largest Lyapunov exponent [per unit ω0·t] above which a sustained response is chaotic.
    settled_deg, decay_ratio : float
        The damped rule (see the module docstring).
    chunk_size : int
        Points integrated together (memory: about 32·duration/dt bytes per point).
    method : str
        The stepper (:func:`~flutter_ros.integrate.methods.make_batch`): "compiled" (numba, the default),
        "exact" or "henon" (a batch of single steppers: the reference, slower).
    """

    duration: float = 400.0
    dt: float = 0.025
    lyapunov_transient: float | None = None
    divergence_bound_deg: float = 20.0
    chaos_exponent: float = 0.005
    settled_deg: float = 1e-4
    decay_ratio: float = 0.9
    chunk_size: int = 128
    method: str = "compiled"

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise MapError(f"method must be one of {', '.join(METHODS)}, got {self.method!r}")
        if not (self.duration > 0 and self.dt > 0 and self.duration / self.dt >= 64):
            raise MapError(f"duration = {self.duration} and dt = {self.dt} must be > 0 with at least 64 steps")
        if self.lyapunov_transient is not None and not 0 <= self.lyapunov_transient < self.duration:
            raise MapError(f"lyapunov_transient = {self.lyapunov_transient} must be in [0, duration)")
        if not (self.divergence_bound_deg > 0 and self.chaos_exponent > 0 and self.settled_deg >= 0
                and 0 < self.decay_ratio <= 1 and self.chunk_size >= 1):
            raise MapError("divergence_bound_deg and chaos_exponent must be > 0, settled_deg >= 0, "
                           "decay_ratio in (0, 1], chunk_size >= 1")

    @property
    def n_steps(self) -> int:
        return int(round(self.duration / self.dt))

    @property
    def transient(self) -> float:
        return 0.25 * self.duration if self.lyapunov_transient is None else self.lyapunov_transient


# ---- the axes ----
def _axis(name: str, values: Iterable[float] | np.ndarray) -> np.ndarray:
    arr = np.asarray(list(values) if not isinstance(values, np.ndarray) else values, dtype=float).ravel()
    if arr.size == 0:
        raise MapError(f"the {name} axis is empty")
    if not np.all(np.isfinite(arr)):
        raise MapError(f"the {name} axis has non-finite values: {arr[~np.isfinite(arr)].tolist()}")
    levels, counts = np.unique(arr, return_counts=True)
    if np.any(counts > 1):
        raise MapError(f"the {name} axis repeats values: {levels[counts > 1].tolist()}")
    if arr.size > 1 and not (np.all(np.diff(arr) > 0) or np.all(np.diff(arr) < 0)):
        raise MapError(f"the {name} axis must be monotonic (a grid), got {arr.tolist()}")
    return arr


def point_configs(config: FinConfig, parameter: str, values: np.ndarray) -> list[FinConfig]:
    """The configuration at each value; refuses the whole request naming every value that is invalid."""
    if parameter == "speed":
        raise MapError("speed is the map's first axis: give another parameter")
    spec = FIELD_SPECS.get(parameter)
    if spec is None:
        raise MapError(f"unknown configuration parameter {parameter!r} (dotted name, e.g. initial.alpha, "
                       "freeplay.half_width, wing.x_leading, wing.hinge_fraction)")
    if spec.choices is not None:
        raise MapError(f"{parameter} takes one of {spec.choices}: it cannot be mapped over numbers")
    configs, bad = [], []
    for v in values.tolist():
        try:
            configs.append(config.replace_dotted(**{parameter: v}))
        except ConfigError as exc:
            bad.append(f"{v!r} ({exc})")
    if bad:
        raise MapError(f"{parameter}: {len(bad)} of {values.size} values make the configuration invalid, "
                       "nothing was computed: " + "; ".join(bad))
    return configs


def flutter_boundary(configs: list[FinConfig]) -> np.ndarray:
    """Linear flutter speed of each configuration (NaN where none up to V = 1000)."""
    out = np.full(len(configs), np.nan)
    cache: dict[Any, float] = {}
    for i, cfg in enumerate(configs):
        key = replace(cfg, initial=type(cfg.initial)())
        if key not in cache:
            try:
                cache[key] = flutter_point(AeroelasticSystem(cfg)).speed
            except FlutterError:
                cache[key] = math.nan
        out[i] = cache[key]
    return out


# ---- the work (module level: picklable for process pools and Dask) ----
@dataclass(frozen=True)
class _Chunk:
    value_index: np.ndarray
    speed_index: np.ndarray
    speeds: np.ndarray
    configs: tuple[FinConfig, ...]


def _system_key(cfg: FinConfig) -> FinConfig:
    """The configuration without its initial state: points differing only there share one system (and,
    at one speed, one set of region tables)."""
    return replace(cfg, initial=type(cfg.initial)())


def _warm_up(config: FinConfig, method: str) -> None:
    """Identify the configuration's system and (for the compiled batch) load the kernels in this process
    (forked workers inherit both)."""
    system = AeroelasticSystem(config)
    if method == "compiled":
        from flutter_ros.integrate.compiled import load_kernels

        load_kernels(config, system)


def _map_chunk(chunk: _Chunk, settings: MapSettings, threads: int = 1) -> list[MapCell]:
    """Integrate and classify one chunk of grid points (on ``threads`` threads)."""
    systems: dict[FinConfig, AeroelasticSystem] = {}
    per_point = []
    for cfg in chunk.configs:
        key = _system_key(cfg)
        if key not in systems:
            systems[key] = AeroelasticSystem(cfg)
        per_point.append(systems[key])
    n = per_point[0].n_dof
    x0 = np.stack([initial_state(cfg, n) for cfg in chunk.configs])
    stepper = make_batch(settings.method, chunk.configs[0], chunk.speeds, systems=per_point, initial_states=x0,
                         divergence_bound=math.radians(settings.divergence_bound_deg), tangent=True, threads=threads)
    run = stepper.run(settings.n_steps, settings.dt, lyapunov_transient=settings.transient)
    if run.lyapunov is None:
        raise RuntimeError("the batch returned no Lyapunov exponents although a transient was given")
    ib = per_point[0].mode_names.index("beta")
    stats = classify_map_points(run.t, run.states[:, :, ib] * DEG_PER_RAD, run.diverged, run.lyapunov, settings)
    return [MapCell(value_index=int(chunk.value_index[j]), speed_index=int(chunk.speed_index[j]),
                    regime=int(stats["regime"][j]), lyapunov=float(run.lyapunov[j]),
                    beta_amplitude_deg=float(stats["beta_amplitude_deg"][j]),
                    beta_mean_deg=float(stats["beta_mean_deg"][j]), period_multiple=int(stats["period_multiple"][j]),
                    frequency=float(stats["frequency"][j]), switch_count=int(run.switch_count[j]),
                    diverged=bool(run.diverged[j])) for j in range(chunk.speeds.size)]


def classify_map_points(t: np.ndarray, beta_deg: np.ndarray, diverged: np.ndarray, lyapunov: np.ndarray,
                        settings: MapSettings) -> dict[str, np.ndarray]:
    """The map classifier over a batch: β [deg] of shape (N+1, B) on the times ``t`` [ω0·t]."""
    n_t = t.size
    half, quarter = n_t // 2, (3 * n_t) // 4
    last = beta_deg[quarter:]
    before = beta_deg[half:quarter]
    amp_last = 0.5 * (last.max(axis=0) - last.min(axis=0))
    amp_before = 0.5 * (before.max(axis=0) - before.min(axis=0))
    steady = beta_deg[half:]
    mean = steady.mean(axis=0)
    damped = (amp_last <= settings.settled_deg) | (amp_last < settings.decay_ratio * amp_before)
    with np.errstate(invalid="ignore"):
        chaotic = lyapunov > settings.chaos_exponent
    regime = np.where(diverged, DIVERGENT, np.where(damped, DAMPED, np.where(chaotic, CHAOTIC, LIMIT_CYCLE)))
    centred = steady - mean
    up = (centred[:-1] < 0) & (centred[1:] >= 0)
    span = float(t[-1] - t[half])
    frequency = up.sum(axis=0) / span if span > 0 else np.full(beta_deg.shape[1], np.nan)
    period = np.zeros(beta_deg.shape[1], dtype=np.int64)
    for j in np.flatnonzero(regime == LIMIT_CYCLE):
        period[j] = _maxima_clusters(steady[:, j], 0.02 * amp_last[j])
    frequency = np.where(regime == DAMPED, np.nan, frequency)
    return {"regime": regime, "beta_amplitude_deg": np.where(diverged, np.nan, amp_last),
            "beta_mean_deg": np.where(diverged, np.nan, mean), "period_multiple": period, "frequency": frequency}


def _maxima_clusters(x: np.ndarray, tolerance: float) -> int:
    """Number of distinct values (within ``tolerance``) of the local maxima of x; 0 beyond 16 or none."""
    interior = x[1:-1]
    peaks = interior[(interior > x[:-2]) & (interior >= x[2:])]
    if peaks.size == 0:
        return 0
    levels = np.sort(peaks)
    clusters = 1 + int(np.count_nonzero(np.diff(levels) > tolerance))
    return clusters if clusters <= _MAX_PERIOD else 0


def response_map(config: FinConfig, speeds: Iterable[float] | np.ndarray, parameter: str,
                 values: Iterable[float] | np.ndarray, *, settings: MapSettings | None = None,
                 workers: int | None = None, scheduler: str | None = None, client: Any = None,
                 progress: bool = False) -> ResponseMap:
    """Integrate and classify every point of speeds × values of ``parameter``.

    Parameters
    ----------
    config : FinConfig
        Base configuration; each row of the map replaces ``parameter`` by one value.
    speeds : iterable of float
        Non-dimensional speeds V = U∞/(ω0 L) ≥ 0, monotonic, no repeats.
    parameter : str
        Dotted configuration name in its configuration units (angles in rad): ``initial.alpha``,
        ``initial.beta``, ``freeplay.half_width``, ``wing.x_leading``, ``wing.hinge_fraction``, ...
    values : iterable of float
        The parameter axis (monotonic, no repeats); every value must give a valid configuration.
    settings : MapSettings
    workers : int, optional
        Local worker processes (default: the CPU count); 1 runs in this process.
    scheduler, client
        A Dask distributed scheduler address or client: the same tasks run there.
    progress : bool
        A progress bar on stderr.
    """
    settings = settings or MapSettings()
    speeds_arr = _axis("speed", speeds)
    if np.any(speeds_arr < 0):
        raise MapError(f"speeds must be >= 0, got {speeds_arr[speeds_arr < 0].tolist()}")
    values_arr = _axis(parameter, values)
    configs = point_configs(config, parameter, values_arr)
    changed = [v for v, cfg in zip(values_arr.tolist(), configs) if cfg.freeplay.dof != configs[0].freeplay.dof]
    if changed:
        raise MapError(f"{parameter}: the values {changed} change the freeplay degree of freedom")
    flutter = flutter_boundary(configs)
    workers = os.cpu_count() or 1 if workers is None else max(1, int(workers))
    n_v, n_s = values_arr.size, speeds_arr.size
    # chunks in speed-major order (the values fastest): a chunk holds few speeds, so points that differ
    # only in an initial condition share their region tables
    si, vi = np.divmod(np.arange(n_v * n_s), n_v)
    size = min(settings.chunk_size, max(1, math.ceil(n_v * n_s / workers)))
    tasks: list[executors.Task[MapCell]] = []
    for start in range(0, n_v * n_s, size):
        sl = slice(start, min(start + size, n_v * n_s))
        chunk = _Chunk(vi[sl], si[sl], speeds_arr[si[sl]], tuple(configs[i] for i in vi[sl]))
        tasks.append((_map_chunk, chunk, sl.stop - sl.start))
    bar = executors.Progress(n_v * n_s, progress, "map")
    try:
        # a local pool is forked after the kernels are loaded and the systems identified here; measured
        # on a loaded machine, worker processes beat the threads of one process (no barrier per chunk)
        rows = executors.execute(tasks, settings, workers, scheduler, client, bar,
                                 warm_up=lambda: _warm_up(configs[0], settings.method))
    finally:
        bar.close()
    return ResponseMap.from_cells(rows, parameter=parameter, values=values_arr, speeds=speeds_arr,
                                  flutter_speed=flutter, config=config, settings=asdict(settings),
                                  parameter_units=FIELD_SPECS[parameter].units)
