"""The compiled steppers: ExactStepper's algorithm per trajectory, in numba, over all cores.

:class:`CompiledBatchStepper` is a :class:`~flutter_ros.integrate.batch_base.BatchStepper` whose trajectories
are each :class:`~flutter_ros.integrate.exact.ExactStepper` stepped on its own: the kernels
(:mod:`flutter_ros.integrate.compiled_kernels`) run its event loop — table step, switch-by-switch closed form,
landing on the edge, divergence hold — over plain arrays, one trajectory per thread.
:class:`CompiledStepper` is one trajectory of it on the single-trajectory
:class:`~flutter_ros.integrate.base.Stepper` base (``method="compiled"`` of the single-trajectory studies).

The region tables (matrices, eigen-decompositions, guards: :mod:`flutter_ros.integrate.region_tables`) are
built with numpy, once per (trajectory, region); the transition matrix Φ(dt) and the freeplay coordinate on
the piece grid of a step once per step length. Trajectories without a well-conditioned eigenbasis in some
region (V = 0 inside the band, or exactly at a divergence speed) are delegated to an ExactStepper each;
they carry no tangent vector.

A dense output replays the last step in closed form up to the time asked
(:mod:`flutter_ros.integrate.compiled_dense`): the step loop records nothing for it.

The first call in a process compiles the kernels (or loads them from the cache: see
:mod:`flutter_ros.integrate.jit_cache`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numba
import numpy as np

from flutter_ros.integrate import compiled_kernels as kernels
from flutter_ros.integrate.base import DenseOutput, StepConditions, Stepper, StepperError, StepperStatus
from flutter_ros.integrate.batch_base import DIVERGED, FIT_COLUMNS, RUNNING, STUCK, BatchStepper
from flutter_ros.integrate.batch_dense import Evaluator
from flutter_ros.integrate.compiled_dense import ClosedFormReplay
from flutter_ros.integrate.compiled_step import MAX_SWITCHES_PER_STEP, Band, Bands, classify
from flutter_ros.integrate.exact import ExactStepper
from flutter_ros.integrate.region_tables import (
    N_SLOTS,
    RegionTables,
    TransitionTables,
    build_region_tables,
    build_transition_tables,
    modal_trajectories,
)
from flutter_ros.model.config import FinConfig
from flutter_ros.model.freeplay import Region
from flutter_ros.model.system import LINEAR, AeroelasticSystem

__all__ = ["CompiledBatchStepper", "CompiledStepper", "load_kernels"]

#: float64 entries per cache line (the kernels' working blocks start on one)
CACHE_LINE_FLOATS = 8

#: batches from this size on spread a single step() over the threads (below it the start-up of the
#: threads costs more than the step)
_PARALLEL_STEP_SIZE = 8192


class CompiledBatchStepper(BatchStepper):
    """B exact piecewise-linear trajectories, compiled: :meth:`step` by a common dt, :meth:`run` on a grid.

    Parameters
    ----------
    config : FinConfig
        Shared configuration (modes, mass, aerodynamics, freeplay law).
    speeds : array_like, shape (B,)
        Non-dimensional flight speed V = U∞/(ω0 L) of each trajectory, ≥ 0.
    offsets, half_widths : array_like, shape (B,), optional
        Actuator offset (band centre) and band half width δ [rad]; default each system's configuration's.
    initial_states : array_like, shape (B, 2n) or (2n,), optional
        Initial [ξ, ξ'] (rad, rad per unit ω0·t); default each configuration's ``initial`` section.
    systems : sequence of AeroelasticSystem, optional
        One system per trajectory (same modes and freeplay degree of freedom); default one from ``config``.
    divergence_bound : float
        |ξ| [rad] beyond which a trajectory is divergent: it is held at the start of the step that
        crossed it, as ExactStepper does.
    tangent : bool
        Also propagate a tangent vector per trajectory (Lyapunov exponents, :meth:`run`).
    threads : int, optional
        Threads the trajectories are spread over (default numba's, the CPU count); 1 runs in this
        thread (for use inside worker processes).
    """

    def __init__(self, config: FinConfig, speeds: Sequence[float] | np.ndarray, *,
                 offsets: Sequence[float] | np.ndarray | None = None,
                 half_widths: Sequence[float] | np.ndarray | None = None,
                 initial_states: np.ndarray | None = None,
                 systems: Sequence[AeroelasticSystem] | None = None,
                 divergence_bound: float = math.radians(20.0),
                 tangent: bool = False, threads: int | None = None) -> None:
        if threads is not None and threads < 1:
            raise ValueError(f"threads must be >= 1, got {threads!r}")
        super().__init__(config, speeds, offsets=offsets, half_widths=half_widths, systems=systems,
                         divergence_bound=divergence_bound, tangent=tangent)
        self.threads = threads
        self._tables: RegionTables | None = None
        self._build_tables(np.arange(self.size))
        self._last_dt = math.nan
        self._block: np.ndarray | None = None
        self._block_cap = self._block_rows = 0
        self.reset(initial_states)

    # ---- construction ----
    def _build_tables(self, traj: np.ndarray) -> None:
        """Region tables of the trajectories ``traj`` (new arrays: a dense output keeps its step's)."""
        self._tables = build_region_tables(self._tables, self._systems, self.speeds, self.offsets, self.half_widths,
                                           self.enabled, traj)
        self._modal_traj = modal_trajectories(self._tables, self.enabled)
        self._steps: TransitionTables | None = None
        # the kernels' arguments that change only with the tables, the bands or the bound (see _advance), and
        # the step length and table rows the working blocks were last sized for (_scratch)
        self._kernel_args: tuple[float, tuple[object, ...], tuple[object, ...]] | None = None
        self._block_key: tuple[float, int] | None = None

    @property
    def tables(self) -> RegionTables:
        """The region tables the next step runs with."""
        assert self._tables is not None  # built in __init__
        return self._tables

    @property
    def _table_dt(self) -> float:
        return math.nan if self._steps is None else self._steps.dt

    def _build_step_tables(self, dt: float) -> TransitionTables:
        self._steps = build_transition_tables(self.tables, self.dof, dt)
        return self._steps

    # ---- state ----
    def _reset_impl(self) -> None:
        self._slot = np.zeros(self.size, dtype=np.int64)
        self._classify_all(np.arange(self.size))
        self._fallback: dict[int, ExactStepper] = {}
        self._sync_fallback()

    def _states_replaced(self, which: np.ndarray) -> None:
        self._classify_all(which)
        self._sync_fallback()

    def _conditions_changed(self, changed: np.ndarray, moved: np.ndarray) -> None:
        self._build_tables(changed)
        self._classify_all(moved)
        self._sync_fallback()

    def _classify_all(self, traj: np.ndarray) -> None:
        tables = self.tables
        for j in np.asarray(traj).tolist():
            band = Band(j * N_SLOTS, self.dof, bool(self.enabled[j]), float(self.offsets[j] + self.half_widths[j]),
                        float(self.offsets[j] - self.half_widths[j]), float(self.half_widths[j]),
                        float(self.offsets[j]))
            self._slot[j] = j * N_SLOTS + classify(self._x[j], band, tables.a, tables.affine)

    def _sync_fallback(self) -> None:
        for j in np.flatnonzero(~self._modal_traj).tolist():
            self._delegate(j, bool(self._status[j] == DIVERGED))
        for j in list(self._fallback):
            if self._modal_traj[j]:
                del self._fallback[j]

    def _delegate(self, j: int, diverged: bool) -> ExactStepper:
        """The ExactStepper of trajectory j (made on first use), set to its conditions, state and status."""
        stepper = self._fallback.get(j)
        if stepper is None:
            system = self._systems[j]
            stepper = ExactStepper(system.config, float(self.speeds[j]), divergence_bound=self.divergence_bound,
                                   system=system)
            self._fallback[j] = stepper
        stepper.set_conditions(speed_nd=float(self.speeds[j]), offset=float(self.offsets[j]),
                               half_width=float(self.half_widths[j]))
        stepper.set_state(self._x[j], self.t)
        stepper.set_status(StepperStatus.DIVERGED if diverged else StepperStatus.RUNNING)
        return stepper

    def _tangent_valid(self) -> np.ndarray:
        return self._modal_traj

    @property
    def regions(self) -> np.ndarray:
        """(B,) region per trajectory: −1 below the band, 0 inside, +1 above, 2 linear (freeplay disabled)."""
        region = self._slot % N_SLOTS - 1
        for j, stepper in self._fallback.items():
            region[j] = stepper.region
        return np.where(self.enabled, region, LINEAR)

    # ---- stepping ----
    def _step_impl(self, dt: float, starts: np.ndarray) -> tuple[Evaluator | None, Mapping[int, DenseOutput]]:
        slots = self._slot.copy()
        if dt > 0:
            # a table for a step length seen twice in a row (a one-off length takes the exact path)
            if dt != self._table_dt and (dt == self._last_dt or math.isnan(self._table_dt)):
                self._build_step_tables(dt)
            self._last_dt = dt
            self._advance(np.array([dt]), 1, None, None, parallel=self.size >= _PARALLEL_STEP_SIZE)
        delegated = {j: stepper.dense_output() for j, stepper in self._fallback.items()}
        return ClosedFormReplay(self, starts, slots), delegated

    def _before_run(self, dt: float) -> None:
        if dt != self._table_dt:
            self._build_step_tables(dt)

    def _run_impl(self, dts: np.ndarray, every: int, transient: float | None, sample_times: np.ndarray,
                  ) -> tuple[np.ndarray, np.ndarray | None]:
        # trajectory-major: each kernel thread writes one contiguous block (the run's view is (N+1, B, 2n))
        states = np.empty((self.size, dts.size // every + 1, 2 * self.n_dof))
        states[:, 0] = self._x
        fit = self._advance(dts, every, states, transient, sample_times)
        return states.transpose(1, 0, 2), fit

    def _advance(self, dts: np.ndarray, every: int, states: np.ndarray | None, transient: float | None,
                 sample_times: np.ndarray | None = None, parallel: bool = True) -> np.ndarray | None:
        record = states is not None
        for j, stepper in self._fallback.items():
            self._advance_delegated(j, stepper, dts, every, states)
        recorded = states if states is not None else np.zeros((1, 1, 2 * self.n_dof))
        fit = np.zeros((self.size, FIT_COLUMNS))
        track = self.track_tangent and transient is not None
        if track and transient is not None:
            self.renormalize_tangent()
            for j in range(self.size):
                kernels.lyapunov_sample(fit, j, 0.0, 0.0, float(transient))
        active = np.flatnonzero(self._modal_traj).astype(np.int64)
        if active.size and dts.size:
            steps = self._steps if self._steps is not None else self._build_step_tables(float(dts.max()))
            blocks, grid_cap = self._scratch(float(dts.max()), steps)
            plan = kernels.RunPlan(dts, int(every), record, recorded, self.track_tangent,
                                   -math.inf if transient is None else float(transient),
                                   np.zeros(1) if sample_times is None else sample_times)
            trajectories = kernels.Trajectories(self._x, self._slot, self.switch_count, self._status, self._v, fit,
                                                blocks, grid_cap)
            # plain tuples for the dispatcher (the kernels rebuild the records: compiled_kernels.advance_serial)
            args = (tuple(plan), tuple(trajectories), *self._static_kernel_args(), tuple(steps))
            threads = min(self.threads or numba.config.NUMBA_NUM_THREADS, numba.config.NUMBA_NUM_THREADS)
            if parallel and threads > 1 and active.size > 1:
                previous = numba.get_num_threads()
                numba.set_num_threads(threads)
                try:
                    # static scheduling (each thread one contiguous part of the iteration space) over an
                    # interleaved order: every thread gets every threads-th trajectory, so neighbours in speed
                    # (alike in cost: switches) are spread evenly. Measured faster than numba's dynamic
                    # chunks, whose scheduling cost the threads' scaling.
                    order = np.concatenate([active[t::threads] for t in range(threads)])
                    kernels.advance_parallel(order, *args)
                finally:
                    numba.set_num_threads(previous)
            else:
                kernels.advance_serial(active, *args)
            stuck = np.flatnonzero(self._status == STUCK)
            if stuck.size:
                self._status[stuck] = RUNNING
                raise StepperError(f"more than {MAX_SWITCHES_PER_STEP} switches in one step "
                                   f"(trajectories {stuck.tolist()}): sliding on a band edge (preload?)")
        return fit if track else None

    def _static_kernel_args(self) -> tuple[tuple[object, ...], tuple[object, ...]]:
        """The bands and the region tables as the kernels take them, kept while the tables and the bound stay
        (a step() per tick would otherwise rebuild them every call)."""
        cached = self._kernel_args
        if cached is None or cached[0] != self.divergence_bound:
            bands = Bands(self.enabled, self.offsets + self.half_widths, self.offsets - self.half_widths,
                          self.half_widths, self.offsets, int(self.dof), self.divergence_bound)
            cached = self._kernel_args = (self.divergence_bound, tuple(bands), tuple(self.tables))
        return cached[1], cached[2]

    def _scratch(self, longest_step: float, steps: TransitionTables) -> tuple[np.ndarray, int]:
        """The kernels' per-trajectory working blocks (B, L), kept between calls and on 64-byte boundaries,
        and the piece-grid capacity they hold (enough points for a step of ``longest_step``)."""
        rows = steps.matrix.shape[1]
        key = (longest_step, rows)
        if self._block is not None and key == self._block_key:
            return self._block, self._block_cap
        max_piece = self.tables.max_piece
        finite = max_piece[np.isfinite(max_piece)]
        cap = 2 + (int(math.ceil(longest_step / finite.min())) if finite.size else 1)
        block = self._block
        if block is None or self._block_cap < cap or self._block_rows != rows:
            length = int(kernels.block_length(2 * self.n_dof, rows, cap))
            buffer = np.empty(self.size * length + CACHE_LINE_FLOATS)
            start = (-buffer.ctypes.data % (8 * CACHE_LINE_FLOATS)) // 8
            block = buffer[start:start + self.size * length].reshape(self.size, length)
            self._block, self._block_cap, self._block_rows = block, cap, rows
        self._block_key = key
        return block, self._block_cap

    def _advance_delegated(self, j: int, stepper: ExactStepper, dts: np.ndarray, every: int,
                           states: np.ndarray | None) -> None:
        k_out = 1
        for k, dt in enumerate(dts.tolist(), start=1):
            if not stepper.diverged:
                self.switch_count[j] += stepper.step(dt)
            if states is not None and k % every == 0:
                states[j, k_out] = stepper.state
                k_out += 1
        self._x[j] = stepper.state
        if stepper.diverged:
            self._status[j] = DIVERGED


#: the divergence bound of a CompiledStepper's own batch: the Stepper base holds the divergence itself
_NO_BOUND = 1e300


class CompiledStepper(Stepper):
    """One trajectory of the compiled kernels on the single-trajectory :class:`~flutter_ros.integrate.base.Stepper`
    base: the results of :class:`~flutter_ros.integrate.exact.ExactStepper` (to 1e-10), at a per-step cost of
    the kernels' call (the node keeps ExactStepper, faster per step: ``bench/bench_stepper.py`` (a)).

    The tangent flow is the kernels' tangent vectors, one trajectory per column of Φ (n copies of the
    trajectory, stepped alongside while a tangent is carried); NaN where the trajectory is delegated to an
    ExactStepper (no well-conditioned eigenbasis).

    Parameters
    ----------
    config : FinConfig
        Model configuration (freeplay band and initial state as for ExactStepper).
    speed_nd : float
        Non-dimensional flight speed V = U∞/(ω0 L).
    divergence_bound : float
        |ξ| [rad] beyond which the response is declared divergent (the base's hold).
    system : AeroelasticSystem, optional
        Prebuilt matrices (to share between steppers).
    """

    def __init__(self, config: FinConfig, speed_nd: float = 0.0, *, divergence_bound: float = math.radians(20.0),
                 system: AeroelasticSystem | None = None) -> None:
        self._config = config
        self._batch: CompiledBatchStepper | None = None
        self._tangent_batch: CompiledBatchStepper | None = None
        self._step_start: np.ndarray | None = None
        self._step_dt = 0.0
        super().__init__(config, speed_nd, divergence_bound=divergence_bound, system=system)

    def _own_batch(self, size: int, tangent: bool) -> CompiledBatchStepper:
        c = self._conditions
        return CompiledBatchStepper(self._config, [c.speed_nd] * size, offsets=[c.offset] * size,
                                    half_widths=[c.half_width] * size,
                                    initial_states=self._x, systems=[self.system] * size, divergence_bound=_NO_BOUND,
                                    tangent=tangent, threads=1)

    def _state_replaced(self) -> None:
        if self._batch is None:
            self._batch = self._own_batch(1, False)
        self._batch.set_states(self._x)
        self._batch.set_status(StepperStatus.RUNNING)
        self._batch.t = self.t

    def _conditions_changed(self, old: StepConditions, new: StepConditions) -> None:
        for batch in (self._batch, self._tangent_batch):
            if batch is not None:
                batch.set_conditions(speed_nd=new.speed_nd, offset=new.offset, half_width=new.half_width)

    def _step_impl(self, dt: float) -> tuple[np.ndarray, int]:
        batch = self._batch
        assert batch is not None  # made by the first reset
        batch.t = self.t
        self._step_start, self._step_dt = self._x, dt
        switches = int(batch.step(dt)[0])
        if batch.diverged[0]:  # non-finite within the step: the base holds its start
            return np.full(self._x.size, np.nan), switches
        self.region = Region(int(batch.regions[0]))
        return batch.states[0], switches

    def _dense_impl(self) -> DenseOutput:
        assert self._batch is not None
        return self._batch.dense_output().trajectory(0)

    def _step_transition(self) -> np.ndarray:
        n = self._x.size
        if self._tangent_batch is None:
            self._tangent_batch = self._own_batch(n, True)
        tb = self._tangent_batch
        assert self._step_start is not None  # kept by the step just taken
        tb.set_states(self._step_start)
        tb.set_tangent(np.eye(n))
        tb.step(self._step_dt)
        return tb.tangent.T


def load_kernels(config: FinConfig, system: AeroelasticSystem | None = None) -> None:
    """Compile or load (from the cache) the serial kernels now, by a short tangent run of two trajectories
    (a process that will fork workers does it once for them all).

    Parameters
    ----------
    config : FinConfig
        The model configuration the warm-up run uses.
    system : AeroelasticSystem or None
        Its matrices, when already built (else built from ``config``).
    """
    systems = None if system is None else [system, system]
    stepper = CompiledBatchStepper(config, [40.0, 60.0],
                                   systems=systems, tangent=True, threads=1)
    stepper.run(8, 0.01, lyapunov_transient=0.0)
