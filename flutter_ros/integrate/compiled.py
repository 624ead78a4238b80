"""The batch stepper compiled: ExactStepper's algorithm per trajectory, in numba, over all cores.

:class:`CompiledBatchStepper` has the interface of :class:`~flutter_ros.integrate.batch.BatchStepper`
(the batch form of the stepper contract, :class:`~flutter_ros.integrate.contract.BatchContract`: ``t``,
``t_old``, ``states``, ``status``, ``step(dt)``, ``dense_output()``, ``set_conditions``, ``set_states``;
and ``run(...)``) and the results of :class:`~flutter_ros.integrate.exact.ExactStepper` stepped trajectory
by trajectory: the kernels (:mod:`flutter_ros.integrate.compiled_kernels`) run its event loop — table step, switch-by-
switch closed form, landing on the edge, divergence hold — over plain arrays, one trajectory per
thread. The numpy :class:`BatchStepper` stays as the independent implementation the tests compare
it with (and with ExactStepper directly).

The region tables (matrices, eigen-decompositions, guards) are built here with numpy, once per
(trajectory, region); the transition matrix Φ(dt) and the freeplay coordinate on the piece grid of
a step once per step length. Trajectories without a well-conditioned eigenbasis in some region
(V = 0 inside the band, or exactly at a divergence speed) are delegated to an ExactStepper each, as
in BatchStepper; they carry no tangent vector.

A dense output replays the last step in closed form up to the time asked
(:mod:`flutter_ros.integrate.compiled_dense`): the step loop records nothing for it.

The first call in a process compiles the kernels (or loads them from the cache: see
:mod:`flutter_ros.integrate.jit_cache`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numba
import numpy as np

from flutter_ros.integrate import compiled_kernels as kernels
from flutter_ros.integrate.batch_setup import N_SLOTS, BatchSetup
from flutter_ros.integrate.batch_support import BatchRun
from flutter_ros.integrate.compiled_dense import ClosedFormReplay
from flutter_ros.integrate.compiled_step import MAX_SWITCHES_PER_STEP, classify
from flutter_ros.integrate.exact import ExactStepper, StepperError
from flutter_ros.model.config import FinConfig
from flutter_ros.model.system import LINEAR, AeroelasticSystem

__all__ = ["CompiledBatchStepper", "load_kernels"]

#: float64 entries per cache line (the kernels' working blocks start on one)
CACHE_LINE_FLOATS = 8

#: batches from this size on spread a single step() over the threads (below it the start-up of the
#: threads costs more than the step)
_PARALLEL_STEP_SIZE = 8192


class CompiledBatchStepper(BatchSetup):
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
        self._configure(config, speeds, offsets, half_widths, systems, divergence_bound, tangent)
        self.threads = threads
        slots, n2 = self.size * N_SLOTS, 2 * self.n_dof
        self._guard_sign = np.zeros((slots, 2))
        self._guard_edge = np.zeros((slots, 2))
        self._n_guards = np.zeros(slots, dtype=np.int64)
        self._mode_weight = np.ones((slots, n2))
        self._table_dt = math.nan
        self._last_dt = math.nan
        self._block: np.ndarray | None = None
        self._block_cap = self._block_rows = 0
        self._build_tables(np.arange(self.size))
        self.reset(self._initial_states(initial_states))

    # ---- construction ----
    def _build_tables(self, traj: np.ndarray) -> None:
        """Region tables (:class:`BatchSetup`), conjugate-pair weights and guards of the trajectories ``traj``."""
        built = self._build_region_tables(traj)
        # copies, not writes in place: the last step's dense output reads the tables it ran with
        self._mode_weight, self._guard_sign = self._mode_weight.copy(), self._guard_sign.copy()
        self._guard_edge, self._n_guards = self._guard_edge.copy(), self._n_guards.copy()
        for k in built[self._slot_modal[built]].tolist():
            self._mode_weight[k] = _conjugate_pair_weights(self._lam[k], self._w[k])
        copied, source = self._copied_slots
        self._mode_weight[copied] = self._mode_weight[source]
        # ExactStepper's guards (freeplay.PiecewiseLinearSpring.guards), in its order
        for j in np.asarray(traj).tolist():
            base = j * N_SLOTS
            if self.enabled[j]:
                upper = float(self.offsets[j] + self.half_widths[j])
                lower = float(self.offsets[j] - self.half_widths[j])
                self._guard_sign[base: base + 3] = ((-1.0, 0.0), (-1.0, 1.0), (1.0, 0.0))
                self._guard_edge[base: base + 3] = ((lower, 0.0), (upper, lower), (upper, 0.0))
                self._n_guards[base: base + 3] = (1, 2, 1)
            else:
                self._n_guards[base: base + 3] = 0
        self._table_dt = math.nan

    def _build_step_tables(self, dt: float) -> None:
        """Φ(dt) and the freeplay coordinate's rows (q, q') at the interior points of each slot's piece grid."""
        n, n2, i = self.n_dof, 2 * self.n_dof, self.dof
        pieces = np.where(np.isfinite(self._max_piece), np.ceil(dt / self._max_piece), 1.0)
        pieces = np.maximum(pieces, 1).astype(np.int64)
        rows = n2 + 2 * (int(pieces.max()) - 1)
        matrix = np.zeros((self._a.shape[0], rows, n2))
        for k in np.flatnonzero(self._slot_modal):
            p = int(pieces[k])
            taus = np.append(np.arange(1, p) * (dt / p), dt)
            e = np.exp(self._lam[k][None, :] * taus[:, None])                       # (P, 2n)
            phi = np.einsum("am,tm,mc->tac", self._w[k], e, self._winv[k]).real       # (P, 2n, 2n)
            matrix[k, :n2] = phi[-1]
            grid = phi[:-1][:, [i, n + i], :].reshape(2 * (p - 1), n2)
            matrix[k, n2: n2 + grid.shape[0]] = grid
        # affine form out = M x + m0 with m0 = x_p rows − M x_p (no subtraction in the kernel)
        shift = np.concatenate([self._xp, np.tile(self._xp[:, [i, n + i]], (1, (rows - n2) // 2))], axis=1)
        self._step_offset = shift - np.einsum("src,sc->sr", matrix, self._xp)
        self._step_matrix = matrix
        self._step_pieces = pieces
        self._table_dt = dt

    # ---- state ----
    def reset(self, initial_states: np.ndarray | None = None) -> None:
        """Back to t = 0 with ``initial_states`` (default: the configurations' initial conditions)."""
        self._x = self._initial_states(initial_states)
        self.t = 0.0
        self._forget_last_step()
        self.switch_count = np.zeros(self.size, dtype=np.int64)
        self._status = np.zeros(self.size, dtype=np.int64)
        self._diverged_speed = np.full(self.size, math.inf)
        self._slot = np.zeros(self.size, dtype=np.int64)
        self._classify_all(np.arange(self.size))
        self._v = self._initial_tangent()
        self._fallback: dict[int, ExactStepper] = {}
        self._sync_fallback()

    def _classify_all(self, traj: np.ndarray) -> None:
        for j in traj:
            self._slot[j] = j * N_SLOTS + classify(
                self._x[j], self.dof, bool(self.enabled[j]), float(self.offsets[j] + self.half_widths[j]),
                float(self.offsets[j] - self.half_widths[j]), float(self.half_widths[j]), float(self.offsets[j]),
                self._a, self._bv, int(j * N_SLOTS))

    def _sync_fallback(self) -> None:
        for j in np.flatnonzero(~self._modal_traj).tolist():
            self._delegate(j, bool(self._status[j] == kernels.DIVERGED))
        self._drop_delegates()

    @property
    def state(self) -> np.ndarray:
        """The same as :attr:`states` (scipy's OdeSolver name)."""
        return self.states

    @property
    def diverged(self) -> np.ndarray:
        """(B,) True where the trajectory passed the divergence bound and is held."""
        return self._status == kernels.DIVERGED

    def _diverged_mask(self) -> np.ndarray:
        return self.diverged

    def _release(self, traj: np.ndarray) -> None:
        self._status[traj] = kernels.RUNNING

    def _reclassify(self, traj: np.ndarray) -> None:
        self._classify_all(traj)

    @property
    def regions(self) -> np.ndarray:
        """(B,) region per trajectory: −1 below the band, 0 inside, +1 above, 2 linear (freeplay disabled)."""
        region = self._slot % N_SLOTS - 1
        for j, stepper in self._fallback.items():
            region[j] = stepper.region
        return np.where(self.enabled, region, LINEAR)

    # ---- stepping ----
    def step(self, dt: float) -> np.ndarray:
        """Advance every trajectory by dt (non-dimensional, ≥ 0) exactly; returns switches per trajectory (B,)."""
        if not (dt >= 0 and math.isfinite(dt)):
            raise ValueError(f"dt must be finite and >= 0, got {dt!r}")
        before = self.switch_count.copy()
        t_old, starts, slots = self.t, self._x.copy(), self._slot.copy()
        if dt > 0:
            # a table for a step length seen twice in a row (a one-off length takes the exact path)
            if dt != self._table_dt and (dt == self._last_dt or math.isnan(self._table_dt)):
                self._build_step_tables(float(dt))
            self._last_dt = dt
            self._advance(np.array([float(dt)]), 1, None, None, parallel=self.size >= _PARALLEL_STEP_SIZE)
        self.t += dt
        self._record_step(t_old, starts, slots, ClosedFormReplay(self, starts, slots),
                          {j: stepper.dense_output() for j, stepper in self._fallback.items()})
        return self.switch_count - before

    def run(self, n_steps: int, dt: float, *, every: int = 1, lyapunov_transient: float | None = None) -> BatchRun:
        """Advance by ``n_steps`` steps of ``dt``; the states every ``every`` steps (start included).

        Each trajectory is ExactStepper stepped ``n_steps`` times. With ``tangent=True`` and
        ``lyapunov_transient`` given, the tangent vector is renormalised at each output sample and
        the log growth L(t) from that time [ω0·t after the run's start] on is fitted by least
        squares (:attr:`BatchRun.lyapunov`; :attr:`BatchRun.lyapunov_endpoint` the end-point average).
        """
        if n_steps < 0 or every < 1 or not (dt > 0 and math.isfinite(dt)):
            raise ValueError("n_steps must be >= 0, every >= 1 and dt finite and > 0")
        if dt != self._table_dt:
            self._build_step_tables(float(dt))
        return self.run_steps(np.full(n_steps, float(dt)), every=every, lyapunov_transient=lyapunov_transient)

    def run_steps(self, step_lengths: np.ndarray, *, every: int = 1,
                  lyapunov_transient: float | None = None) -> BatchRun:
        """As :meth:`run` over steps of the given lengths (any ≥ 0, e.g. a real-time node's jittering ticks);
        steps of the current table's length go through the table, the others through the exact path.

        Parameters
        ----------
        step_lengths : array_like, shape (N,)
            Step lengths [ω0·t], finite and ≥ 0; refused otherwise (:class:`ValueError`, state unchanged).
        every : int
            Record the states every ``every`` steps (the start included), ≥ 1.
        lyapunov_transient : float, optional
            With ``tangent=True``: fit the Lyapunov exponents from this time [ω0·t after the run's start].

        Returns
        -------
        BatchRun
            The recorded states, switch counts, divergence flags and (if fitted) the exponents.
        """
        dts = np.ascontiguousarray(step_lengths, dtype=float).ravel()
        if every < 1 or not np.all(np.isfinite(dts)) or np.any(dts < 0):
            raise ValueError("step lengths must be finite and >= 0, every >= 1")
        n_out = dts.size // every
        times = np.concatenate([[0.0], np.cumsum(dts)])
        t = self.t + times[::every][: n_out + 1]
        # trajectory-major: each kernel thread writes one contiguous block (the run's view is (N+1, B, 2n))
        states = np.empty((self.size, n_out + 1, 2 * self.n_dof))
        states[:, 0] = self._x
        transient = None if not self.track_tangent else lyapunov_transient
        sample_times = np.arange(n_out + 1) * (every * dts[0]) if dts.size and np.all(dts == dts[0]) \
            else times[::every][: n_out + 1].copy()
        fit = self._advance(dts, every, states, transient, sample_times)
        self.t += float(times[-1])
        if dts.size:
            self._forget_last_step()
        lam = lam_end = None
        if fit is not None:
            lam, lam_end = _fit_result(fit, self.diverged | ~self._modal_traj)
        return BatchRun(t, states.transpose(1, 0, 2), self.switch_count.copy(), self.diverged.copy(), lam, lam_end)

    def _advance(self, dts: np.ndarray, every: int, states: np.ndarray | None, transient: float | None,
                 sample_times: np.ndarray | None = None, parallel: bool = True) -> np.ndarray | None:
        record = states is not None
        if not record:
            states = np.zeros((1, 1, 2 * self.n_dof))
        for j, stepper in self._fallback.items():
            self._advance_delegated(j, stepper, dts, every, states if record else None)
        fit = np.zeros((self.size, kernels.FIT_COLUMNS))
        track = self.track_tangent and transient is not None
        if track and transient is not None:
            self.renormalize_tangent()
            for j in range(self.size):
                kernels.lyapunov_sample(fit, j, 0.0, 0.0, float(transient))
        active = np.flatnonzero(self._modal_traj).astype(np.int64)
        if active.size and dts.size:
            if math.isnan(self._table_dt):
                self._build_step_tables(float(dts.max()))
            args = (active, dts, float(self._table_dt), int(every), record, states, self._x, self._slot,
                    self.switch_count, self._status, self.enabled, self.offsets + self.half_widths,
                    self.offsets - self.half_widths, self.half_widths, self.offsets, int(self.dof),
                    self.divergence_bound,
                    (self._lam, self._w, self._winv, self._xp, self._a, self._bv, self._max_piece,
                     self._guard_sign, self._guard_edge, self._n_guards, self._mode_weight),
                    self._step_matrix, self._step_offset, self._step_pieces, self.track_tangent, self._v, fit,
                    -math.inf if transient is None else float(transient),
                    np.zeros(1) if sample_times is None else sample_times, *self._scratch(float(dts.max())))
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
                    kernels.advance_parallel(order, *args[1:])
                finally:
                    numba.set_num_threads(previous)
            else:
                kernels.advance_serial(*args)
            stuck = np.flatnonzero(self._status == kernels.STUCK)
            if stuck.size:
                self._status[stuck] = kernels.RUNNING
                raise StepperError(f"more than {MAX_SWITCHES_PER_STEP} switches in one step "
                                   f"(trajectories {stuck.tolist()}): sliding on a band edge (preload?)")
        newly = (self._status == kernels.DIVERGED) & ~np.isfinite(self._diverged_speed)
        self._diverged_speed[newly] = self.speeds[newly]
        return fit if track else None

    def _scratch(self, longest_step: float) -> tuple[np.ndarray, int]:
        """The kernels' per-trajectory working blocks (B, L), kept between calls and on 64-byte boundaries,
        and the piece-grid capacity they hold (enough points for a step of ``longest_step``)."""
        finite = self._max_piece[np.isfinite(self._max_piece)]
        cap = 2 + (int(math.ceil(longest_step / finite.min())) if finite.size else 1)
        block = self._block
        if block is None or self._block_cap < cap or self._block_rows != self._step_matrix.shape[1]:
            length = int(kernels.block_length(2 * self.n_dof, self._step_matrix.shape[1], cap))
            buffer = np.empty(self.size * length + CACHE_LINE_FLOATS)
            start = (-buffer.ctypes.data % (8 * CACHE_LINE_FLOATS)) // 8
            block = buffer[start:start + self.size * length].reshape(self.size, length)
            self._block, self._block_cap, self._block_rows = block, cap, self._step_matrix.shape[1]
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
            self._status[j] = kernels.DIVERGED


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


def _conjugate_pair_weights(lam: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Weight 2 on one mode of each complex-conjugate pair (eigenvalue and eigenvector both conjugate),
    0 on its partner, 1 on real modes; all 1 when the pairing is not exact."""
    weights = np.ones(lam.size)
    used = np.zeros(lam.size, dtype=bool)
    for k in np.flatnonzero(lam.imag > 0):
        partner = [m for m in np.flatnonzero((lam.imag < 0) & ~used)
                   if lam[m] == np.conj(lam[k]) and np.array_equal(w[:, m], np.conj(w[:, k]))]
        if not partner:
            return np.ones(lam.size)
        used[partner[0]] = True
        weights[k], weights[partner[0]] = 2.0, 0.0
    if np.any((lam.imag < 0) & ~used):
        return np.ones(lam.size)
    return weights


def _fit_result(fit: np.ndarray, invalid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares slope and end-point average of L(t) per trajectory (NaN where ``invalid``)."""
    k = kernels
    count = fit[:, k.FIT_COUNT]
    with np.errstate(invalid="ignore", divide="ignore"):
        den = count * fit[:, k.FIT_T2] - fit[:, k.FIT_T] ** 2
        slope = (count * fit[:, k.FIT_TL] - fit[:, k.FIT_T] * fit[:, k.FIT_L]) / den
        endpoint = (fit[:, k.FIT_L_LAST] - fit[:, k.FIT_L_FIRST]) / (fit[:, k.FIT_T_LAST] - fit[:, k.FIT_T_FIRST])
    bad = invalid | (count < 3) | ~np.isfinite(slope)
    return np.where(bad, np.nan, slope), np.where(bad, np.nan, endpoint)
