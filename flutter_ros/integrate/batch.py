"""Exact propagation of many trajectories of the piecewise-linear aeroelastic system at once.

The same physics and switching logic as :class:`flutter_ros.integrate.exact.ExactStepper`, vectorized over
B trajectories (each with its own speed V, actuator offset, band half width δ and initial state):
in each region x' = A x + b is solved in modal form x(τ) = x_p + W e^{Λτ} W⁻¹ (x0 − x_p), with the
eigen-decomposition computed once per (trajectory, region) from the same
:class:`~flutter_ros.model.system.AeroelasticSystem` matrices. Time is cut into pieces shorter than an
eighth of the fastest period; a sign change of the edge distance, or an interior minimum below
the edge, brackets a crossing, and a vectorized safeguarded Newton iteration (started at the
root of the cubic Hermite interpolant of the bracket) finds the switching time to round-off.
Trajectories land exactly on the edge and switch region.

The class is split along its seams: the crossing search (:mod:`~flutter_ros.integrate.batch_roots`), the
event-driven :meth:`BatchStepper.run` (:mod:`~flutter_ros.integrate.batch_events`) and shared helpers
(:mod:`~flutter_ros.integrate.batch_support`). This numpy implementation is kept as the independent
cross-check of the compiled batch (:mod:`flutter_ros.integrate.compiled`) in the tests.

Two drivers share these pieces. :meth:`BatchStepper.step` advances every trajectory by one common
dt, looping until all have finished the step (the node-like interface). :meth:`BatchStepper.run`
records a fixed output grid event by event: each trajectory goes on from switch to switch (or by
a window of 8 pieces) and the samples are evaluated in closed form inside the segments, which
needs about one vectorized pass per switch of the busiest trajectory. Optionally a tangent vector
is carried along (the region transition matrix and, at a switch, the saltation matrix) for
Lyapunov exponents.

One deliberate difference from ExactStepper: an interior minimum of the edge distance deeper
than zero only by the round-off of the modal reconstruction (~1e-19 rad) is not a crossing.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from flutter_ros.integrate.batch_events import EventRecorder
from flutter_ros.integrate.batch_roots import CrossingSearch
from flutter_ros.integrate.batch_support import (
    _MAX_COND_A,
    _MAX_COND_W,
    _MAX_PASSES_PER_STEP,
    _MAX_PIECE_CAP,
    _N_SLOTS,
    _SLOT_REGIONS,
    _WINDOW_PIECES,
    BatchRun,
    _matvec,
)
from flutter_ros.integrate.contract import StepperStatus
from flutter_ros.integrate.exact import ExactStepper
from flutter_ros.model.config import FinConfig
from flutter_ros.model.freeplay import ABOVE, BELOW, INSIDE
from flutter_ros.model.system import LINEAR, AeroelasticSystem, initial_state

__all__ = ["BatchStepper", "BatchRun"]


class BatchStepper(CrossingSearch, EventRecorder):
    """B exact piecewise-linear trajectories: :meth:`step` by a common dt, :meth:`run` on an output grid.

    Parameters
    ----------
    config : FinConfig
        Shared configuration (modes, mass, aerodynamics, freeplay law, divergence rule).
    speeds : array_like, shape (B,)
        Non-dimensional flight speed V = U∞/(ω0 L) of each trajectory.
    offsets, half_widths : array_like, shape (B,), optional
        Actuator offset (band centre) and band half width δ [rad]; default the configuration's.
    initial_states : array_like, shape (B, 2n) or (2n,), optional
        Initial [ξ, ξ'] of each trajectory; default the configuration's ``initial`` section.
    systems : sequence of AeroelasticSystem, optional
        One system per trajectory, for batches whose configurations differ in geometry, mass or
        stiffness (all with the same modes and freeplay law); default one system from ``config``.
    divergence_bound : float
        |ξ| [rad] beyond which a trajectory is declared divergent and held, as in ExactStepper.
    tangent : bool
        Also propagate a tangent vector per trajectory (see :attr:`tangent`).

    Trajectories whose region matrices have no well-conditioned eigenbasis (V = 0 inside the band,
    or exactly at a divergence speed) are delegated to an :class:`ExactStepper` each; they carry no
    tangent vector.
    """

    def __init__(self, config: FinConfig, speeds: Sequence[float] | np.ndarray, *,
                 offsets: Sequence[float] | np.ndarray | None = None,
                 half_widths: Sequence[float] | np.ndarray | None = None,
                 initial_states: np.ndarray | None = None,
                 systems: Sequence[AeroelasticSystem] | None = None,
                 divergence_bound: float = math.radians(20.0),
                 tangent: bool = False) -> None:
        self.config = config
        speeds = np.atleast_1d(np.asarray(speeds, dtype=float))
        if speeds.ndim != 1 or speeds.size == 0 or not np.all(np.isfinite(speeds)) or np.any(speeds < 0):
            raise ValueError("speeds must be a non-empty 1-D array of finite values >= 0")
        self.size = b = speeds.size
        if systems is None:
            shared = AeroelasticSystem(config)
            self._systems = [shared] * b
        else:
            if len(systems) != b:
                raise ValueError(f"systems must have one entry per trajectory ({b}), got {len(systems)}")
            self._systems = list(systems)
        first = self._systems[0]
        self.n_dof = n = first.n_dof
        self.dof = first.nonlinear_dof
        for s in self._systems:
            if s.n_dof != n or s.nonlinear_dof != self.dof:
                raise ValueError("all systems of a batch must have the same modes and freeplay degree of freedom")
        self.enabled = np.array([s.config.freeplay.enabled for s in self._systems])
        self.offsets = self._per_trajectory(offsets, [s.config.freeplay.offset for s in self._systems], "offsets")
        self.half_widths = self._per_trajectory(half_widths, [s.config.freeplay.half_width for s in self._systems],
                                                "half_widths")
        if np.any(self.half_widths < 0):
            raise ValueError("half_widths must be >= 0")
        self.divergence_bound = float(divergence_bound)
        self.speeds = speeds.copy()
        self.track_tangent = bool(tangent)
        self._dt: float | None = None
        self._build_tables(np.arange(b))
        if initial_states is None:
            x0 = np.stack([initial_state(s.config, n) for s in self._systems])
        else:
            x0 = np.broadcast_to(np.asarray(initial_states, dtype=float), (b, 2 * n)).copy()
        self.reset(x0)

    # ---- construction ----
    def _per_trajectory(self, values: Sequence[float] | np.ndarray | None, default: list[float],
                        name: str) -> np.ndarray:
        if values is None:
            return np.array(default, dtype=float)
        arr = np.broadcast_to(np.asarray(values, dtype=float), (self.size,)).copy()
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be finite")
        return arr

    def _build_tables(self, traj: np.ndarray) -> None:
        """Region matrices, eigen-decompositions and guards of trajectories ``traj`` (all when first built)."""
        b, n2 = self.size, 2 * self.n_dof
        if not hasattr(self, "_a"):
            s = b * _N_SLOTS
            self._a = np.zeros((s, n2, n2))
            self._bv = np.zeros((s, n2))
            self._lam = np.zeros((s, n2), dtype=complex)
            self._w = np.zeros((s, n2, n2), dtype=complex)
            self._winv = np.zeros((s, n2, n2), dtype=complex)
            self._xp = np.zeros((s, n2))
            self._max_piece = np.full(s, math.inf)
            self._slot_modal = np.ones(s, dtype=bool)
            self._gs = np.zeros((s, 2))
            self._gc = np.zeros((s, 2))
            self._gedge = np.zeros((s, 2))
            self._land_edge = np.zeros((s, 2), dtype=np.int64)
            self._land_inside = np.zeros((s, 2), dtype=np.int64)
            self._land_outward = np.zeros((s, 2))
        slots = (traj[:, None] * _N_SLOTS + np.arange(_N_SLOTS)).ravel()
        for j in traj:
            sysj = self._systems[j]
            spring = sysj.spring(float(self.offsets[j]), float(self.half_widths[j]))
            for r, region in enumerate(_SLOT_REGIONS):
                k = j * _N_SLOTS + r
                if self.enabled[j]:
                    a, bv = sysj.state_space(float(self.speeds[j]), region, spring)
                else:
                    a, bv = sysj.state_space(float(self.speeds[j]), LINEAR)
                self._a[k], self._bv[k] = a, bv
            up, lo = spring.upper_edge, spring.lower_edge
            # h = sign·(β − edge) ≥ 0 holds the region (freeplay.Guard): below, inside (2 guards), above
            base = j * _N_SLOTS
            # stored as h = gs·β − gc with gc = gs·edge; an absent guard has gs = 0, gc = −1 (h ≡ 1)
            sign = np.array([(-1.0, 0.0), (-1.0, 1.0), (1.0, 0.0)]) * (1.0 if self.enabled[j] else 0.0)
            edge = np.array([(lo, 0.0), (up, lo), (up, 0.0)])
            self._gs[base: base + 3] = sign
            self._gc[base: base + 3] = np.where(sign != 0.0, sign * edge, -1.0)
            self._gedge[base: base + 3] = edge
            # landing on a guard's edge: the outer region there, the outward direction, and where an
            # inward motion goes (inside the band, or across it when δ = 0)
            self._land_edge[base: base + 3] = ((BELOW, BELOW), (ABOVE, BELOW), (ABOVE, ABOVE))
            self._land_outward[base: base + 3] = ((-1.0, -1.0), (1.0, -1.0), (1.0, 1.0))
            if self.half_widths[j] > 0:
                self._land_inside[base: base + 3] = INSIDE
            else:
                self._land_inside[base: base + 3] = ((ABOVE, ABOVE), (BELOW, ABOVE), (BELOW, BELOW))
        a = self._a[slots]
        lam, w = np.linalg.eig(a)
        rate = np.max(np.abs(lam), axis=1)
        modal = (np.linalg.cond(w) < _MAX_COND_W) & (np.linalg.cond(a) < _MAX_COND_A)
        self._lam[slots] = lam
        self._w[slots] = w
        self._slot_modal[slots] = modal
        self._max_piece[slots] = np.where(rate > 0, math.pi / (4.0 * np.where(rate > 0, rate, 1.0)), math.inf)
        ok = slots[modal]
        if ok.size:
            self._winv[ok] = np.linalg.inv(w[modal])
            self._xp[ok] = -np.linalg.solve(a[modal], self._bv[ok][..., None])[..., 0]
        # contiguous copies: take() on a strided view first copies the whole table
        self._wi = np.ascontiguousarray(self._w[:, self.dof, :])
        self._xpi = np.ascontiguousarray(self._xp[:, self.dof])
        self._lam_abs2 = np.abs(self._lam) ** 2
        self._lampow = np.stack([np.ones_like(self._lam), self._lam, self._lam ** 2], axis=2)  # (S, 2n, 3)
        n = self.n_dof
        self._acc_row = np.ascontiguousarray(self._a[:, n + self.dof, :])
        self._acc_const = np.ascontiguousarray(self._bv[:, n + self.dof])
        self._build_window_tables(slots)
        slot_ok = self._slot_modal.reshape(b, _N_SLOTS)
        # linear trajectories use slot 1 only
        self._modal_traj = np.where(self.enabled, slot_ok.all(axis=1), slot_ok[:, 1])
        self._dt = None

    def _build_window_tables(self, slots: np.ndarray) -> None:
        """Φ over one window and the β, β' rows of Φ on its piece grid (k·L, L ≤ 1/8 of the fastest period)."""
        i, n, w1 = self.dof, self.n_dof, _WINDOW_PIECES + 1
        if not hasattr(self, "_win_matrix"):
            s_all = self.size * _N_SLOTS
            self._win_matrix = np.zeros((s_all, 2 * n + 2 * w1, 2 * n))
            self._win_taus = np.zeros((s_all, w1))
            self._win_len = np.ones(s_all)
        piece = np.minimum(self._max_piece[slots], _MAX_PIECE_CAP)
        taus = piece[:, None] * np.arange(w1)
        lam, w, winv = self._lam[slots], self._w[slots], self._winv[slots]
        e = np.exp(lam[:, None, :] * taus[:, :, None])
        rows = np.stack([w[:, i, :], w[:, n + i, :]], axis=1)
        grid = np.einsum("srm,skm,smc->skrc", rows, e, winv).real
        phi = np.einsum("sam,sm,smc->sac", w, e[:, -1, :], winv).real
        self._win_matrix[slots] = np.concatenate([phi, grid[:, :, 0, :], grid[:, :, 1, :]], axis=1)
        self._win_taus[slots] = taus
        self._win_len[slots] = taus[:, -1]

    def _build_step_tables(self, dt: float) -> None:
        """Real transition matrix Φ(dt) and the β, β' rows of Φ at the interior points of the piece grid
        of a full step, per slot (the grid's ends are the start state and Φ's own rows)."""
        i, n = self.dof, self.n_dof
        pieces = np.maximum(np.ceil(dt / self._max_piece), 1).astype(int)
        pmax = int(pieces.max())
        k = np.arange(pmax + 1)
        taus = np.where(k[None, :] >= pieces[:, None], dt, dt * k[None, :] / pieces[:, None])
        e = np.exp(self._lam[:, None, :] * taus[:, :, None])                           # (S, P+1, 2n)
        rows = np.stack([self._w[:, i, :], self._w[:, n + i, :]], axis=1)               # (S, 2, 2n)
        grid = np.einsum("srm,skm,smc->skrc", rows, e[:, 1:-1], self._winv).real        # (S, P-1, 2, 2n)
        phi = np.einsum("sam,sm,smc->sac", self._w, e[:, -1, :], self._winv).real       # (S, 2n, 2n)
        # one contiguous (rows, 2n) block per slot: copying a trajectory's block is one short memcpy
        self._step_matrix = np.ascontiguousarray(np.concatenate(
            [phi, grid[:, :, 0, :], grid[:, :, 1, :]], axis=1))                         # (S, 2n + 2(P-1), 2n)
        self._step_taus = taus
        self._pmax = pmax
        self._dt = dt
        self._refresh_current(np.arange(self.size))

    def _refresh_current(self, traj: np.ndarray) -> None:
        """Copy the current region's step data of ``traj`` into the per-trajectory fast-path arrays."""
        if self._dt is None:
            return
        if not hasattr(self, "_cur_m") or self._cur_m.shape[1:] != self._step_matrix.shape[1:]:
            self._cur_m = np.zeros((self.size,) + self._step_matrix.shape[1:])
            self._cur_xp = np.zeros((2 * self.n_dof, self.size))
            self._cur_gs = np.zeros((2, self.size))
            self._cur_gc = np.zeros((2, self.size))
        slots = self._slot.take(traj)
        self._cur_m[traj] = self._step_matrix.take(slots, axis=0)
        self._cur_xp[:, traj] = self._xp.take(slots, axis=0).T
        gs = self._gs.take(slots, axis=0)
        self._cur_gs[:, traj] = gs.T
        self._cur_gc[:, traj] = (self._gc.take(slots, axis=0) - gs * self._xpi.take(slots)[:, None]).T

    # ---- state ----
    def reset(self, initial_states: np.ndarray | None = None) -> None:
        """Back to t = 0 with ``initial_states`` (default: the configuration's initial conditions)."""
        n = self.n_dof
        if initial_states is None:
            initial_states = np.stack([initial_state(s.config, n) for s in self._systems])
        x = np.broadcast_to(np.asarray(initial_states, dtype=float), (self.size, 2 * n)).copy()
        if not np.all(np.isfinite(x)):
            raise ValueError("initial states must be finite")
        self._x = x
        self.t = 0.0
        self.switch_count = np.zeros(self.size, dtype=np.int64)
        self.diverged = np.zeros(self.size, dtype=bool)
        self._diverged_speed = np.full(self.size, math.inf)
        self._region = self._classify(np.arange(self.size), x)
        self._slot = np.arange(self.size) * _N_SLOTS + self._region + 1
        self._refresh_current(np.arange(self.size))
        self._v = np.zeros((self.size, 2 * n))
        if self.track_tangent:
            self._v[:, :] = 1.0 / math.sqrt(2 * n)
        self._fallback: dict[int, ExactStepper] = {}
        self._sync_fallback()

    def _sync_fallback(self) -> None:
        for index in np.flatnonzero(~self._modal_traj):
            j = int(index)
            st = self._fallback.get(j)
            if st is None:
                sysj = self._systems[j]
                st = ExactStepper(sysj.config, float(self.speeds[j]), divergence_bound=self.divergence_bound,
                                  system=sysj)
                self._fallback[j] = st
            st.set_conditions(speed_nd=float(self.speeds[j]), offset=float(self.offsets[j]),
                              half_width=float(self.half_widths[j]))
            st.set_state(self._x[j], self.t)
            st.set_status(StepperStatus.DIVERGED if self.diverged[j] else StepperStatus.RUNNING)
            self._region[j] = st.region
            self._slot[j] = j * _N_SLOTS + st.region + 1
        for kept in list(self._fallback):
            if self._modal_traj[kept]:
                del self._fallback[kept]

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
    def regions(self) -> np.ndarray:
        """(B,) region per trajectory: −1 below the band, 0 inside, +1 above, 2 linear (freeplay disabled)."""
        return np.where(self.enabled, self._region, LINEAR)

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
        safe = np.where(norm > 0, norm, 1.0)
        self._v /= safe[:, None]
        with np.errstate(divide="ignore"):
            out = np.log(norm)
        out[~self._modal_traj] = np.nan
        return out

    def set_states(self, x: np.ndarray, which: np.ndarray | None = None) -> None:
        """Replace the states of trajectories ``which`` (default all); regions are re-classified."""
        idx = np.arange(self.size) if which is None else np.atleast_1d(np.asarray(which, dtype=int))
        x = np.broadcast_to(np.asarray(x, dtype=float), (idx.size, 2 * self.n_dof))
        if not np.all(np.isfinite(x)):
            raise ValueError("states must be finite")
        self._x[idx] = x
        self._region[idx] = self._classify(idx, self._x[idx])
        self._slot[idx] = idx * _N_SLOTS + self._region[idx] + 1
        self._refresh_current(idx)
        self._sync_fallback()

    def set_speeds(self, speeds: Sequence[float] | np.ndarray) -> None:
        """New speeds from the next step (tables rebuilt for the trajectories that changed).

        As in ExactStepper, a speed below the one at which a trajectory diverged clears its divergence.
        """
        speeds = np.broadcast_to(np.asarray(speeds, dtype=float), (self.size,))
        if not np.all(np.isfinite(speeds)) or np.any(speeds < 0):
            raise ValueError("speeds must be finite and >= 0")
        changed = np.flatnonzero(speeds != self.speeds)
        if changed.size == 0:
            return
        self.speeds[changed] = speeds[changed]
        self.diverged[changed] &= ~(speeds[changed] < self._diverged_speed[changed])
        self._build_tables(changed)
        self._sync_fallback()

    # ---- region logic ----
    def _classify(self, traj: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Regions of states ``x`` of trajectories ``traj``, with ExactStepper's rule on an edge.

        On an edge: where the velocity points, else where the acceleration (in the outer region)
        points, inside on a tie. With δ = 0 the 'inside' outcome is the opposite outer region.
        """
        i, n = self.dof, self.n_dof
        q, qd = x[:, i], x[:, n + i]
        up = self.offsets[traj] + self.half_widths[traj]
        lo = self.offsets[traj] - self.half_widths[traj]
        zero_width = self.half_widths[traj] == 0
        region = np.where(q > up, ABOVE, np.where(q < lo, BELOW, INSIDE))
        region = np.where(zero_width & (q == self.offsets[traj]), ABOVE, region)
        on_upper, on_lower = q == up, (q == lo) & (q != up)
        on_edge = on_upper | on_lower
        if np.any(on_edge):
            edge = np.where(on_upper, ABOVE, BELOW)
            outward = np.where(on_upper, 1.0, -1.0)
            slots = traj * _N_SLOTS + edge + 1
            acc = np.einsum("sc,sc->s", self._a[slots, n + i, :], x) + self._bv[slots, n + i]
            drive = np.where(qd != 0.0, qd, acc)
            inside_region = np.where(zero_width, np.where(on_upper, BELOW, ABOVE), INSIDE)
            on_region = np.where(outward * drive > 0, edge, inside_region)
            region = np.where(on_edge, on_region, region)
        return np.where(self.enabled[traj], region, INSIDE).astype(np.int64)

    # ---- stepping ----
    def step(self, dt: float) -> np.ndarray:
        """Advance every trajectory by dt (non-dimensional, ≥ 0) exactly; returns switches per trajectory (B,)."""
        if not (dt >= 0 and math.isfinite(dt)):
            raise ValueError(f"dt must be finite and >= 0, got {dt!r}")
        switches = np.zeros(self.size, dtype=np.int64)
        if dt == 0:
            return switches
        if self._dt != dt:
            self._build_step_tables(float(dt))
        x_start = self._x.copy()
        for j, st in self._fallback.items():
            if not self.diverged[j]:
                switches[j] = st.step(dt)
                self._x[j] = st.state
                self._region[j] = st.region
                if st.diverged:
                    self.diverged[j] = True
                    self._diverged_speed[j] = self.speeds[j]
        active = self._modal_traj & ~self.diverged
        if active.any():
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                self._step_active(active, float(dt), switches)
            self._check_divergence(active, x_start)
        self.t += dt
        self.switch_count += switches
        return switches

    def _check_divergence(self, active: np.ndarray, x_start: np.ndarray) -> None:
        """Active trajectories with |ξ| above the bound (or a non-finite state) after this step are
        divergent: as in ExactStepper they are held at the last state inside the bound, the one the
        step started from."""
        ax = np.abs(self._x)
        big = ~(ax[:, : self.n_dof].max(axis=1) <= self.divergence_bound) | ~np.isfinite(ax.max(axis=1))
        big &= active
        if big.any():
            d = big.nonzero()[0]
            self.diverged[d] = True
            self._diverged_speed[d] = self.speeds[d]
            self._x[d] = x_start[d]
            self._set_regions(d, self._classify(d, self._x[d]))

    def _set_regions(self, traj: np.ndarray, regions: np.ndarray) -> None:
        self._region[traj] = regions
        self._slot[traj] = traj * _N_SLOTS + regions + 1
        self._refresh_current(traj)

    def _step_active(self, active: np.ndarray, dt: float, switches: np.ndarray) -> None:
        """One step of the trajectories ``active`` (a boolean mask over the batch)."""
        n, n2, inner = self.n_dof, 2 * self.n_dof, self._pmax - 1
        i = self.dof
        x0 = self._x
        d = x0 - self._cur_xp.T
        out = np.einsum("brc,bc->rb", self._cur_m, d, order="C")                        # (rows, B), C order
        # β − x_p and β' on the piece grid: the start, the interior rows, the end (rows of Φ)
        beta = np.concatenate([d[:, i][None], out[n2: n2 + inner], out[i][None]])
        betad = np.concatenate([d[:, n + i][None], out[n2 + inner:], out[n + i][None]])
        h = self._cur_gs[:, None, :] * beta[None] - self._cur_gc[:, None, :]             # (2, P+1, B)
        hd = self._cur_gs[:, None, :] * betad[None]
        x_new = self._cur_xp.T + out[:n2].T
        all_active = active.all()
        self._x = x_new if all_active else np.where(active[:, None], x_new, x0)
        if self.track_tangent:
            v0 = self._v
            v_new = np.einsum("brc,bc->br", self._cur_m[:, :n2], v0)
            self._v = v_new if all_active else np.where(active[:, None], v_new, v0)
        flag = ((h[:, 1:] < 0) | ((hd[:, :-1] < 0) & (hd[:, 1:] > 0))).any(axis=(0, 1))
        if not all_active:
            flag &= active
        traj = flag.nonzero()[0]
        if traj.size == 0:
            return
        slots = self._slot.take(traj)
        d = d.take(traj, axis=0)
        z = _matvec(self._winv.take(slots, axis=0), d)
        found, tau, guard = self._first_crossing(slots, d, z, self._step_taus.take(slots, axis=0),
                                                 h.take(traj, axis=2).transpose(2, 0, 1),
                                                 hd.take(traj, axis=2).transpose(2, 0, 1))
        if not found.any():
            return
        keep = found.nonzero()[0]
        traj, slots, z, tau, guard = traj.take(keep), slots.take(keep), z.take(keep, axis=0), tau.take(keep), \
            guard.take(keep)
        if self.track_tangent:
            self._v[traj] = v0.take(traj, axis=0)
        first = traj
        remaining = np.full(traj.size, dt)
        for _ in range(_MAX_PASSES_PER_STEP):
            traj, slots, z, remaining, tau, guard = self._switch_and_continue(
                traj, slots, z, remaining, tau, guard, switches)
            if traj.size == 0:
                self._refresh_current(first)
                return
        raise RuntimeError(f"more than {_MAX_PASSES_PER_STEP} switches in one step at t = {self.t}: "
                           "sliding on a band edge (preload?)")

    def _switch_and_continue(self, traj: np.ndarray, slots: np.ndarray, z: np.ndarray, remaining: np.ndarray,
                             tau: np.ndarray, guard: np.ndarray, switches: np.ndarray) -> tuple[np.ndarray, ...]:
        """Propagate to the switching time, land exactly on the edge, switch region, and go on over
        the rest of the step; returns the data of the trajectories that switch again in this step."""
        x, e, new_slots, region = self._land(traj, slots, z, tau, guard)
        if self.track_tangent:
            v = self._saltation(slots, new_slots, x, self._propagate_tangent(slots, self._v.take(traj, axis=0), e))
        self._region[traj] = region
        self._slot[traj] = new_slots
        switches[traj] += 1
        remaining = remaining - tau
        more = remaining > 0
        if not more.all():
            done = (~more).nonzero()[0]
            self._x[traj.take(done)] = x.take(done, axis=0)
            if self.track_tangent:
                self._v[traj.take(done)] = v.take(done, axis=0)
            keep = more.nonzero()[0]
            traj, new_slots, remaining, x = traj.take(keep), new_slots.take(keep), remaining.take(keep), \
                x.take(keep, axis=0)
            if self.track_tangent:
                v = v.take(keep, axis=0)
            if traj.size == 0:
                return (traj,) * 6
        slots = new_slots
        lam = self._lam.take(slots, axis=0)
        pieces = np.maximum(np.ceil(remaining / self._max_piece.take(slots)), 1.0)
        k = np.arange(int(pieces.max()) + 1)
        taus = np.where(k >= pieces[:, None], remaining[:, None], k * (remaining / pieces)[:, None])
        d = x - self._xp.take(slots, axis=0)
        z = _matvec(self._winv.take(slots, axis=0), d)
        c = self._wi.take(slots, axis=0) * z
        e = np.exp(lam[:, None, :] * taus[:, :, None])                                  # (m, K+1, 2n)
        # β − x_p, β'
        bb = np.einsum("nkm,nmj->nkj", e, c[:, :, None] * self._lampow.take(slots, axis=0)[:, :, :2]).real
        gs = self._gs.take(slots, axis=0)
        gc = self._gc.take(slots, axis=0) - gs * self._xpi.take(slots)[:, None]
        h = gs[:, :, None] * bb[:, None, :, 0] - gc[:, :, None]
        hd = gs[:, :, None] * bb[:, None, :, 1]
        flag = ((h[:, :, 1:] < 0) | ((hd[:, :, :-1] < 0) & (hd[:, :, 1:] > 0))).any(axis=(1, 2))
        found = np.zeros(traj.size, dtype=bool)
        tau = np.full(traj.size, np.inf)
        guard = np.zeros(traj.size, dtype=np.int64)
        sub = flag.nonzero()[0]
        if sub.size:
            found[sub], tau[sub], guard[sub] = self._first_crossing(
                slots.take(sub), d.take(sub, axis=0), z.take(sub, axis=0), taus.take(sub, axis=0),
                h.take(sub, axis=0), hd.take(sub, axis=0))
        e_end = e[:, -1, :]
        free = (~found).nonzero()[0]
        if free.size:
            tf, sf = traj.take(free), slots.take(free)
            ef = e_end.take(free, axis=0)
            self._x[tf] = self._xp.take(sf, axis=0) + _matvec(self._w.take(sf, axis=0), z.take(free, axis=0) * ef).real
            if self.track_tangent:
                zv = _matvec(self._winv.take(sf, axis=0), v.take(free, axis=0))
                self._v[tf] = _matvec(self._w.take(sf, axis=0), zv * ef).real
        if free.size == traj.size:
            return (traj[:0],) * 6
        cont = found.nonzero()[0]
        tc = traj.take(cont)
        self._x[tc] = x.take(cont, axis=0)
        if self.track_tangent:
            self._v[tc] = v.take(cont, axis=0)
        return (tc, slots.take(cont), z.take(cont, axis=0), remaining.take(cont), tau.take(cont),
                guard.take(cont))

    def _saltation(self, old: np.ndarray, new: np.ndarray, x: np.ndarray, v: np.ndarray) -> np.ndarray:
        """v ← S v, S = I + (f⁺ − f⁻) nᵀ/(nᵀ f⁻) with n = ±e_β the edge normal (its sign cancels)."""
        i = self.dof
        f_minus = _matvec(self._a.take(old, axis=0), x) + self._bv.take(old, axis=0)
        f_plus = _matvec(self._a.take(new, axis=0), x) + self._bv.take(new, axis=0)
        rate = f_minus[:, i]
        scale = np.where(rate != 0.0, v[:, i] / np.where(rate != 0.0, rate, 1.0), 0.0)
        return v + (f_plus - f_minus) * scale[:, None]

    def _land(self, traj: np.ndarray, slots: np.ndarray, z: np.ndarray, tau: np.ndarray,
              guard: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """State at the switching time, put exactly on the edge, and the region after the switch
        (ExactStepper's rule on an edge: where the velocity, else the acceleration, points).
        Returns (x, e^{λτ}, new slots, new regions)."""
        n, i = self.n_dof, self.dof
        e = np.exp(self._lam.take(slots, axis=0) * tau[:, None])
        x = self._xp.take(slots, axis=0) + _matvec(self._w.take(slots, axis=0), z * e).real
        sg = slots * 2 + guard
        x[:, i] = self._gedge.take(sg)
        land_edge = self._land_edge.take(sg)
        base = slots - self._region.take(traj) - 1
        edge_slot = base + land_edge + 1
        qd = x[:, n + i]
        acc = (self._acc_row.take(edge_slot, axis=0) * x).sum(axis=1) + self._acc_const.take(edge_slot)
        outward = self._land_outward.take(sg) * np.where(qd != 0.0, qd, acc)
        region = np.where(outward > 0, land_edge, self._land_inside.take(sg))
        return x, e, base + region + 1, region

    def _propagate_tangent(self, slots: np.ndarray, v: np.ndarray, e: np.ndarray) -> np.ndarray:
        zv = _matvec(self._winv.take(slots, axis=0), v)
        return _matvec(self._w.take(slots, axis=0), zv * e).real

