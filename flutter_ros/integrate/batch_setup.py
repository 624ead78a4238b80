"""The set-up shared by the numpy and the compiled batch steppers: arguments, region tables, state access.

:class:`BatchSetup` is the common base of :class:`~flutter_ros.integrate.batch.BatchStepper` and
:class:`~flutter_ros.integrate.compiled.CompiledBatchStepper`: it checks the constructor's arguments,
builds the per-(trajectory, region) tables both integrate from — the region matrices (A, b), their
eigen-decomposition λ, W, W⁻¹, the particular solution x_p = −A⁻¹ b, the longest piece of the
crossing search (an eighth of the fastest period) and whether the eigenbasis is well conditioned —
and keeps the tangent vectors and the trajectories delegated to an
:class:`~flutter_ros.integrate.exact.ExactStepper` (no well-conditioned eigenbasis in some region:
V = 0 inside the band, or exactly at a divergence speed).

It also holds what the two share of the stepper contract (:mod:`flutter_ros.integrate.contract`): the
live conditions, one array each, set through :meth:`BatchSetup.set_conditions` alone (a speed or band
change rebuilds the tables of the trajectories it changes; a moved band re-classifies their regions with
ExactStepper's edge rules), ``status``, ``t_old`` and the last step behind :meth:`BatchSetup.dense_output`
(:mod:`flutter_ros.integrate.batch_dense`). After construction the tables and condition arrays are
replaced, never written in place, so that a dense output keeps those of its step.

Trajectories with the same system, speed, offset, band half width and freeplay switch (a map over an
initial condition, a sweep repeated from other initial states) share one decomposition: it is
computed once and copied.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from flutter_ros.integrate.batch_dense import BatchDenseOutput, Evaluator, LastStep
from flutter_ros.integrate.contract import BatchConditions, DenseOutput, StepperStatus
from flutter_ros.integrate.exact import ExactStepper
from flutter_ros.model.config import FinConfig
from flutter_ros.model.freeplay import ABOVE, BELOW, INSIDE
from flutter_ros.model.system import LINEAR, AeroelasticSystem, initial_state

__all__ = ["BatchSetup", "N_SLOTS", "SLOT_REGIONS"]

#: region of each table slot of a trajectory (slot = 3·j + region + 1)
SLOT_REGIONS = (BELOW, INSIDE, ABOVE)
N_SLOTS = 3
# the same acceptance as RegionPropagator: a well-conditioned eigenbasis and a regular A
MAX_COND_W = 1e7
MAX_COND_A = 1e12
#: the per-slot region tables (replaced, never written in place, after construction)
_REGION_TABLES = ("_a", "_bv", "_lam", "_w", "_winv", "_xp", "_max_piece", "_slot_modal")
#: StepperStatus by ``diverged`` (False, True)
_STATUS = np.array([StepperStatus.RUNNING, StepperStatus.DIVERGED], dtype=object)


class BatchSetup:
    """Arguments, region tables, tangent vectors and delegated trajectories of a batch stepper."""

    config: FinConfig
    size: int
    n_dof: int
    dof: int
    speeds: np.ndarray
    offsets: np.ndarray
    half_widths: np.ndarray
    enabled: np.ndarray
    divergence_bound: float
    track_tangent: bool
    t: float
    t_old: float
    _diverged_speed: np.ndarray
    # each stepper's own: its divergence mask (B,); clearing the divergence of some trajectories (a lower
    # speed); (re)building every table of some trajectories; re-classifying their regions (a moved band);
    # delegating the trajectories without a well-conditioned eigenbasis (and dropping the others' delegates)
    _diverged_mask: Callable[[], np.ndarray]
    _release: Callable[[np.ndarray], None]
    _build_tables: Callable[[np.ndarray], None]
    _reclassify: Callable[[np.ndarray], None]
    _sync_fallback: Callable[[], None]
    _systems: list[AeroelasticSystem]
    _x: np.ndarray
    _v: np.ndarray
    _fallback: dict[int, ExactStepper]

    # ---- arguments ----
    def _configure(self, config: FinConfig, speeds: Sequence[float] | np.ndarray,
                   offsets: Sequence[float] | np.ndarray | None, half_widths: Sequence[float] | np.ndarray | None,
                   systems: Sequence[AeroelasticSystem] | None, divergence_bound: float, tangent: bool) -> None:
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

    def set_states(self, x: np.ndarray, which: np.ndarray | None = None) -> None:
        """Replace the states of trajectories ``which`` (default all); regions are re-classified, and the
        last step is dropped (``t_old`` = ``t``, as ExactStepper.set_state).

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
        self._reclassify(idx)
        self._forget_last_step()
        self._sync_fallback()

    # ---- the stepper contract (integrate/contract.py) ----
    @property
    def status(self) -> np.ndarray:
        """(B,) :class:`~flutter_ros.integrate.contract.StepperStatus` per trajectory, as ExactStepper's:
        RUNNING, or DIVERGED while the last state inside the divergence bound is held."""
        return _STATUS[self._diverged_mask().astype(np.int64)]

    @property
    def conditions(self) -> BatchConditions:
        """Each trajectory's live speed, offset and half width (copies; change them with :meth:`set_conditions`)."""
        return BatchConditions(self.speeds.copy(), self.offsets.copy(), self.half_widths.copy())

    def set_conditions(self, *, speed_nd: float | Sequence[float] | np.ndarray | None = None,
                       offset: float | Sequence[float] | np.ndarray | None = None,
                       half_width: float | Sequence[float] | np.ndarray | None = None) -> BatchConditions:
        """New conditions from the next step, as ExactStepper.set_conditions per trajectory; returns them.

        The states stay; the trajectories whose band moved are re-classified with the edge rules
        (on an edge: where the velocity, else the acceleration, points) and their region tables
        rebuilt, as are those of the trajectories whose speed changed. A speed below the one a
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
            diverged = self._diverged_mask()
            released = new_speed[diverged[new_speed] & (speeds[new_speed] < self._diverged_speed[new_speed])]
            # new arrays, not writes in place: the last step's dense output keeps the ones it ran with
            self.speeds, self.offsets, self.half_widths = speeds, offsets, half_widths
            self._diverged_speed[released] = math.inf
            self._release(released)
            self._build_tables(np.union1d(new_speed, moved))
            self._reclassify(moved)
            self._sync_fallback()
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

    def dense_output(self) -> BatchDenseOutput:
        """Every trajectory's solution within the last :meth:`step` [``t_old``, ``t``], from the closed
        form of each region it crossed (the constant held state for a held trajectory; a delegated
        trajectory's ExactStepper dense output). After a reset, new states or a ``run`` the interval is
        [t, t] and the states are the current ones.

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

    def _record_step(self, t_old: float, starts: np.ndarray, slots: np.ndarray, evaluate: Evaluator | None,
                     delegated: Mapping[int, DenseOutput]) -> None:
        """Keep the step just taken from ``t_old`` (states ``starts`` and region slots ``slots`` there)."""
        constant = self._diverged_mask().copy() if self.t > t_old else np.ones(self.size, dtype=bool)
        self.t_old = t_old
        self._last_step = LastStep(t_old, self.t, starts, slots, constant, delegated, evaluate)

    # ---- region tables ----
    def _allocate_region_tables(self) -> None:
        slots, n2 = self.size * N_SLOTS, 2 * self.n_dof
        self._a = np.zeros((slots, n2, n2))
        self._bv = np.zeros((slots, n2))
        self._lam = np.zeros((slots, n2), dtype=complex)
        self._w = np.zeros((slots, n2, n2), dtype=complex)
        self._winv = np.zeros((slots, n2, n2), dtype=complex)
        self._xp = np.zeros((slots, n2))
        self._max_piece = np.full(slots, math.inf)
        self._slot_modal = np.ones(slots, dtype=bool)

    def _build_region_tables(self, traj: np.ndarray) -> np.ndarray:
        """(A, b), eigen-decomposition, x_p, longest piece and conditioning of the trajectories ``traj``.

        Trajectories alike in system and conditions share one computation: returns the slots computed;
        ``_copied_slots`` (destination, source) are the slots copied from them."""
        if not hasattr(self, "_a"):
            self._allocate_region_tables()
        else:
            # copies, not writes in place: the last step's dense output reads the tables it ran with
            for name in _REGION_TABLES:
                setattr(self, name, getattr(self, name).copy())
        traj = np.asarray(traj, dtype=np.int64)
        keys = [(id(self._systems[j]), float(self.speeds[j]), float(self.offsets[j]), float(self.half_widths[j]),
                 bool(self.enabled[j])) for j in traj.tolist()]
        first: dict[tuple[int, float, float, float, bool], int] = {}
        source = np.array([first.setdefault(key, j) for key, j in zip(keys, traj.tolist())], dtype=np.int64)
        unique = np.array(sorted(first.values()), dtype=np.int64)
        for j in unique.tolist():
            system = self._systems[j]
            spring = system.spring(float(self.offsets[j]), float(self.half_widths[j]))
            for s, region in enumerate(SLOT_REGIONS):
                k = j * N_SLOTS + s
                if self.enabled[j]:
                    self._a[k], self._bv[k] = system.state_space(float(self.speeds[j]), region, spring)
                else:
                    self._a[k], self._bv[k] = system.state_space(float(self.speeds[j]), LINEAR)
        slots = (unique[:, None] * N_SLOTS + np.arange(N_SLOTS)).ravel()
        a = self._a[slots]
        lam, w = np.linalg.eig(a)
        rate = np.max(np.abs(lam), axis=1)
        modal = (np.linalg.cond(w) < MAX_COND_W) & (np.linalg.cond(a) < MAX_COND_A)
        self._lam[slots], self._w[slots], self._slot_modal[slots] = lam, w, modal
        self._max_piece[slots] = np.where(rate > 0, math.pi / (4.0 * np.where(rate > 0, rate, 1.0)), math.inf)
        ok = slots[modal]
        if ok.size:
            self._winv[ok] = np.linalg.inv(w[modal])
            self._xp[ok] = -np.linalg.solve(a[modal], self._bv[ok][..., None])[..., 0]
        copies = traj[source != traj]
        if copies.size:
            dst = (copies[:, None] * N_SLOTS + np.arange(N_SLOTS)).ravel()
            src = (source[source != traj][:, None] * N_SLOTS + np.arange(N_SLOTS)).ravel()
            for name in _REGION_TABLES:
                getattr(self, name)[dst] = getattr(self, name)[src]
        slot_ok = self._slot_modal.reshape(self.size, N_SLOTS)
        # linear trajectories use the middle slot only
        self._modal_traj = np.where(self.enabled, slot_ok.all(axis=1), slot_ok[:, 1])
        self._copied_slots = (dst, src) if copies.size else (np.zeros(0, dtype=np.int64),) * 2
        return slots

    # ---- delegated trajectories ----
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

    def _drop_delegates(self) -> None:
        for j in list(self._fallback):
            if self._modal_traj[j]:
                del self._fallback[j]

    # ---- access ----
    @property
    def systems(self) -> list[AeroelasticSystem]:
        """The system of each trajectory (one shared object when built from one configuration)."""
        return list(self._systems)

    @property
    def mode_names(self) -> tuple[str, ...]:
        """Names of the generalized coordinates ξ, e.g. ("alpha", "beta")."""
        return self._systems[0].mode_names

    @property
    def states(self) -> np.ndarray:
        """(B, 2n) array [ξ..., ξ'...] per trajectory (a copy)."""
        return self._x.copy()

    @property
    def tangent(self) -> np.ndarray:
        """(B, 2n) tangent vectors δx (NaN for delegated trajectories); see :meth:`renormalize_tangent`."""
        v = self._v.copy()
        v[~self._modal_traj] = np.nan
        return v

    def set_tangent(self, v: np.ndarray) -> None:
        self._v = np.broadcast_to(np.asarray(v, dtype=float), self._x.shape).copy()

    def renormalize_tangent(self) -> np.ndarray:
        """Scale every tangent vector to unit length; returns the log of the lengths before (B,)."""
        norm = np.linalg.norm(self._v, axis=1)
        self._v /= np.where(norm > 0, norm, 1.0)[:, None]
        with np.errstate(divide="ignore"):
            out = np.log(norm)
        out[~self._modal_traj] = np.nan
        return out

    def _initial_tangent(self) -> np.ndarray:
        v = np.zeros((self.size, 2 * self.n_dof))
        if self.track_tangent:
            v[:] = 1.0 / math.sqrt(2 * self.n_dof)
        return v
