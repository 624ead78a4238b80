"""The batch stepper base: B trajectories on one time grid, each a single stepper given the same changes.

:class:`BatchStepper` owns what every batch shares, in the shape of the single-trajectory base
(:class:`~flutter_ros.integrate.base.Stepper`): ``t``, ``t_old``, ``states`` (one row per trajectory),
``status`` per trajectory with the divergence hold, the live conditions as per-trajectory arrays
(:class:`BatchConditions`, set through ``set_conditions`` alone: one value for all or one per trajectory,
validated before anything is applied), ``reset``/``set_states``, ``dense_output()`` of the last step
for every trajectory (:class:`~flutter_ros.integrate.batch_dense.BatchDenseOutput`), one tangent vector
per trajectory (the Lyapunov runs), and ``run(...)`` on an output grid with the largest Lyapunov
exponents fitted from the tangent. A subclass integrates through its hooks (:meth:`BatchStepper._step_impl`,
:meth:`BatchStepper._run_impl`, ...): :class:`~flutter_ros.integrate.compiled.CompiledBatchStepper` (numba
kernels) and :class:`~flutter_ros.integrate.stepper_batch.StepperBatch` (B single steppers of any method).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from flutter_ros.integrate.base import DenseOutput, StepConditions, StepperStatus
from flutter_ros.integrate.batch_dense import BatchDenseOutput, Evaluator, LastStep
from flutter_ros.model.config import FinConfig
from flutter_ros.model.system import AeroelasticSystem, initial_state

__all__ = ["BatchConditions", "BatchRun", "BatchStepper", "DIVERGED", "RUNNING", "STUCK", "fit_result",
           "lyapunov_sample"]

#: status codes per trajectory (the compiled kernels write them)
RUNNING, DIVERGED, STUCK = 0, 1, 2
#: columns of the per-trajectory Lyapunov accumulator: samples, Σt, Σt², ΣL, ΣtL, first (t, L), last (t, L),
#: and the log growth accumulated by the renormalisations
FIT_COUNT, FIT_T, FIT_T2, FIT_L, FIT_TL, FIT_T_FIRST, FIT_L_FIRST, FIT_T_LAST, FIT_L_LAST, FIT_TOTAL = range(10)
FIT_COLUMNS = 10
#: StepperStatus by status code (STUCK never outlives a step)
_STATUS = np.array([StepperStatus.RUNNING, StepperStatus.DIVERGED], dtype=object)


@dataclass(frozen=True, eq=False)
class BatchConditions:
    """Live conditions of a batch, one entry per trajectory (copies), in the core's units.

    Attributes
    ----------
    speed_nd : ndarray, shape (B,)
        Non-dimensional flight speed V = U∞/(ω0 L) of each trajectory.
    offset : ndarray, shape (B,)
        Actuator offset, the centre of each trajectory's freeplay band [rad].
    half_width : ndarray, shape (B,)
        Freeplay half width δ of each trajectory [rad].
    """

    speed_nd: np.ndarray
    offset: np.ndarray
    half_width: np.ndarray

    def at(self, j: int) -> StepConditions:
        """Trajectory ``j``'s conditions as a single stepper holds them.

        Parameters
        ----------
        j : int
            Trajectory index, 0 <= j < B.
        """
        return StepConditions(float(self.speed_nd[j]), float(self.offset[j]), float(self.half_width[j]))


@dataclass(frozen=True)
class BatchRun:
    """Sampled states of a batch: ``states[k, j]`` is trajectory j at time ``t[k]``.

    Attributes
    ----------
    t : ndarray, shape (N+1,)
        Sample times, non-dimensional ω0·t.
    states : ndarray, shape (N+1, B, 2n)
        [ξ..., ξ'...] per sample and trajectory (for the paper's modes [α, β, α', β'], rad and rad per
        unit ω0·t).
    switch_count : ndarray of int, shape (B,)
        Freeplay switches per trajectory at the end.
    diverged : ndarray of bool, shape (B,)
        Whether each trajectory passed the divergence bound (and is held).
    lyapunov, lyapunov_endpoint : ndarray, shape (B,), optional
        The largest Lyapunov exponent estimates when requested (see :meth:`BatchStepper.run`), per unit ω0·t.
    """

    t: np.ndarray
    states: np.ndarray
    switch_count: np.ndarray
    diverged: np.ndarray
    lyapunov: np.ndarray | None = None
    lyapunov_endpoint: np.ndarray | None = None


def lyapunov_sample(fit: np.ndarray, j: int, t: float, log_growth: float, transient: float) -> None:
    """Add L(t) of trajectory j to its streaming least-squares fit (from ``transient`` on); the compiled kernels
    inline this same function.

    Parameters
    ----------
    fit : ndarray, shape (B, FIT_COLUMNS)
        The accumulator (columns ``FIT_*``), updated in place.
    j : int
        Trajectory index (the row).
    t : float
        Sample time [ω0·t after the run's start].
    log_growth : float
        L(t), the log growth of the tangent vector accumulated up to ``t``.
    transient : float
        Samples before this time are not fitted.
    """
    if t < transient:
        return
    if fit[j, FIT_COUNT] == 0:
        fit[j, FIT_T_FIRST] = t
        fit[j, FIT_L_FIRST] = log_growth
    fit[j, FIT_COUNT] += 1
    fit[j, FIT_T] += t
    fit[j, FIT_T2] += t * t
    fit[j, FIT_L] += log_growth
    fit[j, FIT_TL] += t * log_growth
    fit[j, FIT_T_LAST] = t
    fit[j, FIT_L_LAST] = log_growth


def fit_result(fit: np.ndarray, invalid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares slope and end-point average of L(t) per trajectory (NaN where ``invalid`` or < 3 samples).

    Parameters
    ----------
    fit : ndarray, shape (B, FIT_COLUMNS)
        The accumulated sums (columns ``FIT_*``).
    invalid : ndarray of bool, shape (B,)
        Trajectories without an exponent (diverged, or without a tangent).

    Returns
    -------
    slope, endpoint : ndarray, shape (B,)
        [per unit ω0·t].
    """
    count = fit[:, FIT_COUNT]
    with np.errstate(invalid="ignore", divide="ignore"):
        den = count * fit[:, FIT_T2] - fit[:, FIT_T] ** 2
        slope = (count * fit[:, FIT_TL] - fit[:, FIT_T] * fit[:, FIT_L]) / den
        endpoint = (fit[:, FIT_L_LAST] - fit[:, FIT_L_FIRST]) / (fit[:, FIT_T_LAST] - fit[:, FIT_T_FIRST])
    bad = invalid | (count < 3) | ~np.isfinite(slope)
    return np.where(bad, np.nan, slope), np.where(bad, np.nan, endpoint)


class BatchStepper:
    """Base of the batch steppers: B exact piecewise-linear trajectories, :meth:`step` by a common dt,
    :meth:`run` on an output grid.

    Parameters
    ----------
    config : FinConfig
        Shared configuration (modes, mass, aerodynamics, freeplay law).
    speeds : array_like, shape (B,)
        Non-dimensional flight speed V = U∞/(ω0 L) of each trajectory, ≥ 0.
    offsets, half_widths : array_like, shape (B,), optional
        Actuator offset (band centre) and band half width δ [rad]; default each system's configuration's.
    systems : sequence of AeroelasticSystem, optional
        One system per trajectory (same modes and freeplay degree of freedom); default one from ``config``.
    divergence_bound : float
        |ξ| [rad] beyond which a trajectory is divergent: it is held at the start of the step that
        crossed it, as a single stepper is.
    tangent : bool
        Also propagate a tangent vector per trajectory (Lyapunov exponents, :meth:`run`).

    A subclass sets up its own tables after ``super().__init__`` and then calls :meth:`reset`.
    """

    def __init__(self, config: FinConfig, speeds: Sequence[float] | np.ndarray, *,
                 offsets: Sequence[float] | np.ndarray | None = None,
                 half_widths: Sequence[float] | np.ndarray | None = None,
                 systems: Sequence[AeroelasticSystem] | None = None,
                 divergence_bound: float = math.radians(20.0), tangent: bool = False) -> None:
        self.config = config
        speeds = np.atleast_1d(np.asarray(speeds, dtype=float))
        if speeds.ndim != 1 or speeds.size == 0 or not np.all(np.isfinite(speeds)) or np.any(speeds < 0):
            raise ValueError("speeds must be a non-empty 1-D array of finite values >= 0")
        self.size = b = speeds.size
        if systems is None:
            self._systems = [AeroelasticSystem(config)] * b
        else:
            if len(systems) != b:
                raise ValueError(f"systems must have one entry per trajectory ({b}), got {len(systems)}")
            self._systems = list(systems)
        first = self._systems[0]
        self.n_dof = first.n_dof
        self.dof = first.nonlinear_dof
        for system in self._systems:
            if system.n_dof != self.n_dof or system.nonlinear_dof != self.dof:
                raise ValueError("all systems of a batch must have the same modes and freeplay degree of freedom")
        if not (divergence_bound > 0 and math.isfinite(divergence_bound)):
            raise ValueError(f"divergence_bound must be finite and > 0, got {divergence_bound!r}")
        self.enabled = np.array([s.config.freeplay.enabled for s in self._systems])
        self.offsets = self._per_trajectory(offsets, "offsets", [s.config.freeplay.offset for s in self._systems])
        self.half_widths = self._per_trajectory(half_widths, "half_widths",
                                                [s.config.freeplay.half_width for s in self._systems],
                                                nonnegative=True)
        self.divergence_bound = float(divergence_bound)
        self.speeds = speeds.copy()
        self.track_tangent = bool(tangent)
        self.t = 0.0
        self.t_old = 0.0
        self._last_step: LastStep | None = None

    def _per_trajectory(self, values: float | Sequence[float] | np.ndarray | None, name: str,
                        current: Sequence[float] | np.ndarray, *, nonnegative: bool = False) -> np.ndarray:
        """A new (B,) array of ``values`` (one value for all, or one per trajectory), checked finite (and
        ≥ 0 with ``nonnegative``); ``current`` (copied) when None. A refusal raises ValueError."""
        if values is None:
            return np.array(current, dtype=float)
        arr = np.asarray(values, dtype=float)
        if arr.ndim > 1 or (arr.ndim == 1 and arr.size != self.size):
            raise ValueError(f"{name} must be one value or one per trajectory ({self.size}), got shape {arr.shape}")
        arr = np.broadcast_to(arr, (self.size,)).copy()
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be finite, got {arr.tolist()}")
        if nonnegative and np.any(arr < 0):
            raise ValueError(f"{name} must be >= 0, got {arr.tolist()}")
        return arr

    def _initial_states(self, initial_states: np.ndarray | None) -> np.ndarray:
        """(B, 2n) finite initial states (default: each configuration's ``initial`` section)."""
        n = self.n_dof
        if initial_states is None:
            initial_states = np.stack([initial_state(s.config, n) for s in self._systems])
        x = np.broadcast_to(np.asarray(initial_states, dtype=float), (self.size, 2 * n)).copy()
        if not np.all(np.isfinite(x)):
            raise ValueError("initial states must be finite")
        return x

    # ---- state ----
    def reset(self, initial_states: np.ndarray | None = None) -> None:
        """Back to t = 0 with ``initial_states`` (default: the configurations' initial conditions).

        Parameters
        ----------
        initial_states : array_like, shape (B, 2n) or (2n,), optional
            Finite states [ξ..., ξ'...] (rad, rad per unit ω0·t).
        """
        self._x = self._initial_states(initial_states)
        self.t = 0.0
        self._forget_last_step()
        self.switch_count = np.zeros(self.size, dtype=np.int64)
        self._status = np.zeros(self.size, dtype=np.int64)
        self._diverged_speed = np.full(self.size, math.inf)
        self._v = self._initial_tangent()
        self._reset_impl()

    def set_states(self, x: np.ndarray, which: np.ndarray | None = None) -> None:
        """Replace the states of trajectories ``which`` (default all); regions are re-classified, and the
        last step is dropped (``t_old`` = ``t``, as a single stepper's ``set_state``).

        Parameters
        ----------
        x : ndarray, shape (len(which), 2n) or (2n,)
            Finite states [ξ..., ξ'...].
        which : ndarray of int, optional
            Trajectory indices; default all.
        """
        idx = np.arange(self.size) if which is None else np.atleast_1d(np.asarray(which, dtype=int))
        x = np.broadcast_to(np.asarray(x, dtype=float), (idx.size, 2 * self.n_dof))
        if not np.all(np.isfinite(x)):
            raise ValueError("states must be finite")
        self._x[idx] = x
        self._forget_last_step()
        self._states_replaced(idx)

    @property
    def states(self) -> np.ndarray:
        """(B, 2n) array [ξ..., ξ'...] per trajectory (a copy)."""
        return self._x.copy()

    @property
    def state(self) -> np.ndarray:
        """The same as :attr:`states` (scipy's OdeSolver name)."""
        return self.states

    @property
    def status(self) -> np.ndarray:
        """(B,) :class:`~flutter_ros.integrate.base.StepperStatus` per trajectory, as a single stepper's:
        RUNNING, or DIVERGED while the last state inside the divergence bound is held."""
        return _STATUS[self.diverged.astype(np.int64)]

    @property
    def diverged(self) -> np.ndarray:
        """(B,) True where the trajectory passed the divergence bound and is held."""
        return self._status == DIVERGED

    def set_status(self, status: StepperStatus, which: np.ndarray | None = None) -> None:
        """Impose a status on trajectories ``which`` (default all), as a single stepper's ``set_status``:
        DIVERGED holds their current states, RUNNING releases them.

        Parameters
        ----------
        status : StepperStatus
            The status from now on.
        which : ndarray of int, optional
            Trajectory indices; default all.
        """
        idx = np.arange(self.size) if which is None else np.atleast_1d(np.asarray(which, dtype=int))
        if StepperStatus(status) is StepperStatus.RUNNING:
            self._status[idx] = RUNNING
            self._diverged_speed[idx] = math.inf
        else:
            self._status[idx] = DIVERGED
            self._diverged_speed[idx] = self.speeds[idx]

    @property
    def regions(self) -> np.ndarray:
        """(B,) region per trajectory: −1 below the band, 0 inside, +1 above, 2 linear (freeplay disabled)."""
        raise NotImplementedError

    @property
    def systems(self) -> list[AeroelasticSystem]:
        """The system of each trajectory (one shared object when built from one configuration)."""
        return list(self._systems)

    @property
    def mode_names(self) -> tuple[str, ...]:
        """Names of the generalized coordinates ξ, e.g. ("alpha", "beta")."""
        return self._systems[0].mode_names

    # ---- conditions ----
    @property
    def conditions(self) -> BatchConditions:
        """Each trajectory's live speed, offset and half width (copies; change them with :meth:`set_conditions`)."""
        return BatchConditions(self.speeds.copy(), self.offsets.copy(), self.half_widths.copy())

    def set_conditions(self, *, speed_nd: float | Sequence[float] | np.ndarray | None = None,
                       offset: float | Sequence[float] | np.ndarray | None = None,
                       half_width: float | Sequence[float] | np.ndarray | None = None) -> BatchConditions:
        """New conditions from the next step, as a single stepper's ``set_conditions`` per trajectory; returns them.

        The states stay; the trajectories whose band moved are re-classified with the edge rules
        (on an edge: where the velocity, else the acceleration, points). A speed below the one a
        trajectory diverged at clears its divergence. Invalid values raise ValueError and change
        nothing. The last step's :meth:`dense_output` stays that of the step taken.

        Parameters
        ----------
        speed_nd : float or array_like, shape (B,), optional
            Non-dimensional speeds V = U∞/(ω0 L), finite and ≥ 0 (one for all, or one per trajectory).
        offset : float or array_like, shape (B,), optional
            Actuator offsets, the centres of the bands [rad], finite.
        half_width : float or array_like, shape (B,), optional
            Freeplay half widths δ [rad], finite and ≥ 0.

        Returns
        -------
        BatchConditions
            The live conditions after the change.
        """
        speeds = self._per_trajectory(speed_nd, "speed_nd", self.speeds, nonnegative=True)
        offsets = self._per_trajectory(offset, "offset", self.offsets)
        half_widths = self._per_trajectory(half_width, "half_width", self.half_widths, nonnegative=True)
        new_speed = np.flatnonzero(speeds != self.speeds)
        moved = np.flatnonzero((offsets != self.offsets) | (half_widths != self.half_widths))
        if new_speed.size or moved.size:
            diverged = self.diverged
            released = new_speed[diverged[new_speed] & (speeds[new_speed] < self._diverged_speed[new_speed])]
            # new arrays, not writes in place: the last step's dense output keeps the ones it ran with
            self.speeds, self.offsets, self.half_widths = speeds, offsets, half_widths
            self._diverged_speed[released] = math.inf
            self._status[released] = RUNNING
            self._conditions_changed(np.union1d(new_speed, moved), moved)
        return self.conditions

    def set_speeds(self, speeds: float | Sequence[float] | np.ndarray) -> None:
        """New speeds from the next step: :meth:`set_conditions` with ``speed_nd`` alone.

        Parameters
        ----------
        speeds : float or array_like, shape (B,)
            Non-dimensional speeds V, finite and ≥ 0 (a speed below the one a trajectory diverged at
            clears its divergence).
        """
        self.set_conditions(speed_nd=speeds)

    # ---- stepping ----
    def step(self, dt: float) -> np.ndarray:
        """Advance every trajectory by dt (non-dimensional, ≥ 0) exactly; returns switches per trajectory (B,).

        Parameters
        ----------
        dt : float
            Step length in t̂ = ω0 t, finite and ≥ 0.
        """
        if not (dt >= 0 and math.isfinite(dt)):
            raise ValueError(f"dt must be finite and >= 0, got {dt!r}")
        before = self.switch_count.copy()
        t_old, starts = self.t, self._x.copy()
        evaluate, delegated = self._step_impl(float(dt), starts)
        self.t += dt
        diverged = self._status == DIVERGED
        self._note_divergence(diverged)
        constant = diverged if self.t > t_old else np.ones(self.size, dtype=bool)
        self.t_old = t_old
        self._last_step = LastStep(t_old, self.t, starts, constant, delegated, evaluate)
        return self.switch_count - before

    def run(self, n_steps: int, dt: float, *, every: int = 1, lyapunov_transient: float | None = None) -> BatchRun:
        """Advance by ``n_steps`` steps of ``dt``; the states every ``every`` steps (start included).

        Each trajectory is its single stepper stepped ``n_steps`` times. With ``tangent=True`` and
        ``lyapunov_transient`` given, the tangent vector is renormalised at each output sample and
        the log growth L(t) from that time [ω0·t after the run's start] on is fitted by least
        squares (:attr:`BatchRun.lyapunov`; :attr:`BatchRun.lyapunov_endpoint` the end-point average).

        Parameters
        ----------
        n_steps : int
            Steps, ≥ 0.
        dt : float
            Step length [ω0·t], finite and > 0.
        every : int
            Record the states every ``every`` steps (the start included), ≥ 1.
        lyapunov_transient : float, optional
            With ``tangent=True``: fit the Lyapunov exponents from this time [ω0·t after the run's start].
        """
        if n_steps < 0 or every < 1 or not (dt > 0 and math.isfinite(dt)):
            raise ValueError("n_steps must be >= 0, every >= 1 and dt finite and > 0")
        self._before_run(float(dt))
        return self.run_steps(np.full(n_steps, float(dt)), every=every, lyapunov_transient=lyapunov_transient)

    def run_steps(self, step_lengths: np.ndarray, *, every: int = 1,
                  lyapunov_transient: float | None = None) -> BatchRun:
        """As :meth:`run` over steps of the given lengths (any ≥ 0, e.g. a real-time node's jittering ticks).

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
        transient = None if not self.track_tangent else lyapunov_transient
        sample_times = np.arange(n_out + 1) * (every * dts[0]) if dts.size and np.all(dts == dts[0]) \
            else times[::every][: n_out + 1].copy()
        states, fit = self._run_impl(dts, every, transient, sample_times)
        self.t += float(times[-1])
        if dts.size:
            self._forget_last_step()
        self._note_divergence(self.diverged)
        lam = lam_end = None
        if fit is not None:
            lam, lam_end = fit_result(fit, self.diverged | ~self._tangent_valid())
        return BatchRun(t, states, self.switch_count.copy(), self.diverged.copy(), lam, lam_end)

    def _note_divergence(self, diverged: np.ndarray) -> None:
        """Keep the speed each newly diverged trajectory diverged at (a lower one releases it)."""
        newly = diverged & (self._diverged_speed == math.inf)
        if newly.any():
            self._diverged_speed[newly] = self.speeds[newly]

    def dense_output(self) -> BatchDenseOutput:
        """Every trajectory's solution within the last :meth:`step` [``t_old``, ``t``] (the constant held
        state for a held trajectory). After a reset, new states or a ``run`` the interval is [t, t] and the
        states are the current ones.

        Returns
        -------
        BatchDenseOutput
            ``dense(t)`` is the (B, 2n) states at t̂ = ``t``; ``dense.trajectory(j)`` one trajectory's.
        """
        step = self._last_step
        if step is None:
            step = LastStep.held(self.t, self._x)
        return BatchDenseOutput(step)

    def _forget_last_step(self) -> None:
        """No last step after a reset, new states or a run: ``t_old`` = ``t``, the dense output constant."""
        self.t_old = self.t
        self._last_step = None

    # ---- tangent vectors ----
    @property
    def tangent(self) -> np.ndarray:
        """(B, 2n) tangent vectors δx (NaN for trajectories without one); see :meth:`renormalize_tangent`."""
        v = self._v.copy()
        v[~self._tangent_valid()] = np.nan
        return v

    def set_tangent(self, v: np.ndarray) -> None:
        """Replace the tangent vectors.

        Parameters
        ----------
        v : array_like, shape (B, 2n) or (2n,)
            Tangent vectors δx, one per trajectory or one for all.
        """
        self._v = np.broadcast_to(np.asarray(v, dtype=float), self._x.shape).copy()

    def renormalize_tangent(self) -> np.ndarray:
        """Scale every tangent vector to unit length; returns the log of the lengths before (B,)."""
        norm = np.linalg.norm(self._v, axis=1)
        self._v /= np.where(norm > 0, norm, 1.0)[:, None]
        with np.errstate(divide="ignore"):
            out = np.log(norm)
        out[~self._tangent_valid()] = np.nan
        return out

    def _initial_tangent(self) -> np.ndarray:
        v = np.zeros((self.size, 2 * self.n_dof))
        if self.track_tangent:
            v[:] = 1.0 / math.sqrt(2 * self.n_dof)
        return v

    def _tangent_valid(self) -> np.ndarray:
        """(B,) trajectories that carry a tangent vector (all, unless the subclass says otherwise)."""
        return np.ones(self.size, dtype=bool)

    # ---- hooks ----
    def _before_run(self, dt: float) -> None:
        """:meth:`run` is about to take steps of ``dt`` (the compiled batch builds that length's table)."""

    def _reset_impl(self) -> None:
        """After :meth:`reset` replaced the states, times, counters and tangent vectors."""

    def _states_replaced(self, which: np.ndarray) -> None:
        """The states of trajectories ``which`` were replaced from outside (re-classify their regions)."""

    def _conditions_changed(self, changed: np.ndarray, moved: np.ndarray) -> None:
        """The conditions of trajectories ``changed`` changed (``moved``: their band moved)."""

    def _step_impl(self, dt: float, starts: np.ndarray) -> tuple[Evaluator | None, Mapping[int, DenseOutput]]:
        """Advance every running trajectory by ``dt`` ≥ 0 from ``starts`` (a copy of the states) in place,
        with its divergence hold, switch counts and (with a tangent) tangent vector: returns the evaluator of
        the step's closed form (``evaluate(tau, which)``, or None) and the dense outputs of trajectories that
        come from elsewhere."""
        raise NotImplementedError

    def _run_impl(self, dts: np.ndarray, every: int, transient: float | None, sample_times: np.ndarray,
                  ) -> tuple[np.ndarray, np.ndarray | None]:
        """The steps ``dts``: the states every ``every`` steps (N_out + 1, B, 2n) and, with ``transient``,
        the Lyapunov accumulator (B, FIT_COLUMNS) of L(t) sampled at ``sample_times`` from ``transient`` on."""
        raise NotImplementedError
