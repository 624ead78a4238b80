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
from dataclasses import dataclass

import numpy as np

from flutter_ros.integrate.contract import StepperStatus
from flutter_ros.integrate.exact import ExactStepper, StepperError
from flutter_ros.model.config import FinConfig
from flutter_ros.model.freeplay import ABOVE, BELOW, INSIDE
from flutter_ros.model.system import LINEAR, AeroelasticSystem, initial_state

__all__ = ["BatchStepper", "BatchRun"]

#: region of each table slot; slot = region + 1
_SLOT_REGIONS = (BELOW, INSIDE, ABOVE)
_N_SLOTS = 3
_MAX_PASSES_PER_STEP = 100_000
_NEWTON_ITERATIONS = 100
#: relative depth (in units of the state scale) below which an interior minimum is round-off
_DIP_TOLERANCE = 64 * np.finfo(float).eps
_EPS4 = 4 * np.finfo(float).eps
#: plain Newton iterations tried before the safeguarded iteration (secant start: ~4 reach round-off)
_PLAIN_NEWTON_ITERATIONS = 6
_GUARDS = np.array([0, 1])
#: pieces per window of the event-driven run(); each at most an eighth of the fastest period
_WINDOW_PIECES = 8
#: longest piece where a region has no oscillation (rate 0) [ω0·t]
_MAX_PIECE_CAP = 1.0
# same acceptance as RegionPropagator: a well-conditioned eigenbasis and a regular A
_MAX_COND_W = 1e7
_MAX_COND_A = 1e12


@dataclass(frozen=True)
class BatchRun:
    """Uniformly sampled states of a batch: ``states[k, j]`` is trajectory j at time ``t[k]``.

    ``t`` is non-dimensional time ω0·t (shape (N+1,)); ``states`` has shape (N+1, B, 2n) in the order
    [ξ..., ξ'...] (for the paper's modes [α, β, α', β'], rad and rad per unit ω0·t); ``switch_count``
    and ``diverged`` are per trajectory at the end. ``lyapunov`` / ``lyapunov_endpoint`` (B,) are
    the largest Lyapunov exponent estimates when requested (see :meth:`BatchStepper.run`).
    """

    t: np.ndarray
    states: np.ndarray
    switch_count: np.ndarray
    diverged: np.ndarray
    lyapunov: np.ndarray | None = None
    lyapunov_endpoint: np.ndarray | None = None


class BatchStepper:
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

    def _first_crossing(self, slots: np.ndarray, d: np.ndarray, z: np.ndarray, taus: np.ndarray,
                        h: np.ndarray, hd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Earliest switching time per trajectory from h, h' of both guards on the piece grid ``taus``.

        A piece brackets a crossing if h < 0 at its end, or if h' goes from < 0 to > 0 inside it
        and the minimum of h (Newton on h') is below the edge; a dip is dismissed without Newton
        when h ≥ min(h_k, h_k+1) − L²/8·max|h''| > 0 on the piece (a rigorous bound). Returns
        (found, tau, guard): the switching time by safeguarded Newton, to round-off, and the guard.
        ``d`` is x0 − x_p and ``z`` = W⁻¹ d; h, hd have shape (n, 2 guards, pieces + 1).
        """
        n, k_pieces = slots.size, taus.shape[1] - 1
        below = h[:, :, 1:] < 0
        first = np.where(below.any(axis=2), below.argmax(axis=2), k_pieces)               # (n, 2)
        dip = (hd[:, :, :-1] < 0) & (hd[:, :, 1:] > 0) & (np.arange(k_pieces) < first[:, :, None])
        k_lo = np.minimum(first, k_pieces - 1)
        row = np.arange(n)[:, None]
        flat_t = row * (k_pieces + 1) + k_lo                                                 # into taus
        flat_h = (row * 2 + _GUARDS) * (k_pieces + 1) + k_lo                                 # into h
        lo, hi = taus.take(flat_t), taus.take(flat_t + 1)
        h_lo, h_hi = h.take(flat_h), h.take(flat_h + 1)
        hd_lo, hd_hi = hd.take(flat_h), hd.take(flat_h + 1)
        c = self._wi.take(slots, axis=0) * z
        if dip.any():
            a, g, k = dip.nonzero()
            sa = slots.take(a)
            ca, lama = c.take(a, axis=0), self._lam.take(sa, axis=0)
            t0, t1 = taus[a, k], taus[a, k + 1]
            growth = np.exp(np.maximum(lama.real, 0.0) * t1[:, None])
            curvature = (np.abs(ca) * self._lam_abs2.take(sa, axis=0) * growth).sum(axis=1)
            hk, hk1 = h[a, g, k], h[a, g, k + 1]
            maybe = np.minimum(hk, hk1) <= 0.125 * (t1 - t0) ** 2 * curvature
            if maybe.any():
                a, g, k, t0, t1, sa = a[maybe], g[maybe], k[maybe], t0[maybe], t1[maybe], sa[maybe]
                ag = sa * 2 + g
                t_min, h_min = self._newton(ca[maybe], lama[maybe], self._xpi.take(sa), self._gs.take(ag),
                                            self._gc.take(ag), t0, t1, hd[a, g, k], hd[a, g, k + 1],
                                            derivative=True)
                # a dip counts only if deeper than the round-off of the modal reconstruction: starting
                # on an edge, x_p + W z differs from x0 by ~1e-19 rad and is no crossing
                scale = np.abs(self._gedge.take(ag)) + np.abs(d.take(a, axis=0)).max(axis=1)
                deep = h_min < -_DIP_TOLERANCE * scale
                if deep.any():
                    a, g, k, t0, t_min, h_min = a[deep], g[deep], k[deep], t0[deep], t_min[deep], h_min[deep]
                    # the earliest confirmed dip of each (trajectory, guard); nonzero order is (a, g, k)
                    keep = np.ones(a.size, dtype=bool)
                    keep[1:] = (a[1:] != a[:-1]) | (g[1:] != g[:-1])
                    a, g, k = a[keep], g[keep], k[keep]
                    first[a, g] = k
                    lo[a, g], hi[a, g] = t0[keep], t_min[keep]
                    h_lo[a, g], h_hi[a, g] = h[a, g, k], h_min[keep]
                    hd_lo[a, g], hd_hi[a, g] = hd[a, g, k], 0.0
        has = first < k_pieces
        found = has.any(axis=1)
        if not found.any():
            return found, np.full(n, np.inf), np.zeros(n, dtype=np.int64)
        flat = has.ravel().nonzero()[0]                                                      # a * 2 + g
        a = flat >> 1
        sa = slots.take(a)
        sg = sa * 2 + (flat & 1)
        t_root = self._switching_time(sa, c.take(a, axis=0), self._gs.take(sg), self._gc.take(sg),
                                      lo.take(flat), hi.take(flat), h_lo.take(flat), h_hi.take(flat),
                                      hd_lo.take(flat), hd_hi.take(flat))
        best = np.full(2 * n, np.inf)
        best.put(flat, t_root)
        best = best.reshape(n, 2)
        guard = best.argmin(axis=1)
        return found, best.min(axis=1), guard

    def _switching_time(self, slots: np.ndarray, c: np.ndarray, gs: np.ndarray, gc: np.ndarray,
                        lo: np.ndarray, hi: np.ndarray, h_lo: np.ndarray, h_hi: np.ndarray,
                        hd_lo: np.ndarray, hd_hi: np.ndarray) -> np.ndarray:
        """Root of h = gs·β − gc in [lo, hi] (h(lo) ≥ 0 > h(hi)) to round-off.

        Started at the first root in (lo, hi] of the cubic Hermite interpolant of h, h' at the
        bracket ends (which skips the root at lo of a bracket that starts on an edge), then plain
        Newton on the closed form; an iterate is accepted once the Newton error estimate
        |h''/(2h')|·Δ² (or the step) is at round-off, strictly inside the bracket with h falling.
        The others go to the safeguarded iteration (:meth:`_newton`).
        """
        lam = self._lam.take(slots, axis=0)
        xpi = self._xpi.take(slots)
        length = hi - lo
        u = _hermite_root(h_lo, h_hi, hd_lo * length, hd_hi * length)
        t = lo + u * length
        coef = (gs[:, None] * c)[:, :, None] * self._lampow.take(slots, axis=0)             # h − shift, h', h''
        shift = gs * xpi - gc
        floor = _EPS4 * (np.abs(gc) + np.abs(xpi) + np.abs(c).sum(axis=1))
        tol = 4e-16 * max(1.0, float(hi.max()))
        converged = np.zeros(lo.size, dtype=bool)
        slope = np.zeros(lo.size)
        for _ in range(_PLAIN_NEWTON_ITERATIONS):
            s = np.einsum("nm,nmk->nk", np.exp(lam * t[:, None]), coef).real
            f, slope = s[:, 0] + shift, s[:, 1]
            step = f / slope
            t = t - step
            # error after this step ≈ |h''/(2h')|·Δ² (quadratic convergence); or h at its round-off floor
            converged = (np.abs(s[:, 2] / (2.0 * slope)) * step * step <= tol) | (np.abs(f) <= floor)
            if converged.all():
                break
        out = t
        rest = ~(converged & (t > lo) & (t < hi) & (slope <= 0))
        if rest.any():
            r = rest.nonzero()[0]
            out[r], _ = self._newton(c.take(r, axis=0), lam.take(r, axis=0), xpi.take(r), gs.take(r), gc.take(r),
                                     lo.take(r), hi.take(r), h_lo.take(r), h_hi.take(r), derivative=False)
        return out

    def _newton(self, c: np.ndarray, lam: np.ndarray, xpi: np.ndarray, gs: np.ndarray, gc: np.ndarray,
                lo: np.ndarray, hi: np.ndarray, f_lo: np.ndarray, f_hi: np.ndarray,
                derivative: bool) -> tuple[np.ndarray, np.ndarray]:
        """Safeguarded Newton, vectorized, on h = gs·β − gc (or on h') in the bracket [lo, hi].

        For h: h(lo) ≥ 0 > h(hi); for h' (``derivative``): h'(lo) < 0 < h'(hi), stopped early once
        h < 0 (a crossing is then certain and [lo, t] brackets it). ``f_lo``, ``f_hi`` are the
        function at the bracket ends (for the secant start). Each iterate stays inside the
        shrinking bracket (bisection when Newton would leave it); the iteration stops when the
        step or the bracket reaches round-off (returning the last Newton iterate, never a stale
        bracket end) or when the function value is at its round-off floor with the crossing's
        direction. Returns the times and h there (for h', the minimum of h).
        """
        n = lo.size
        t_out = np.empty(n)
        h_out = np.full(n, np.nan)
        idx = np.arange(n)
        ac = np.abs(c)
        floor = _EPS4 * ((ac * np.abs(lam)).sum(axis=1) if derivative else np.abs(gc) + np.abs(xpi) + ac.sum(axis=1))
        t = lo + (hi - lo) * f_lo / (f_lo - f_hi)
        # the secant start only off the edge: from an edge (h(lo) ≈ 0) start at hi, as ExactStepper
        # does, so that round-off near lo is never taken for the crossing
        secant = (t > lo) & (t < hi)
        if not derivative:
            secant &= f_lo > 1e6 * floor
        t = np.where(secant, t, hi)
        powers = np.stack([np.ones_like(lam), lam, lam * lam], axis=2)                  # (n, 2n, 3)
        low_side = -1.0 if derivative else 1.0
        for _ in range(_NEWTON_ITERATIONS):
            s = np.einsum("nm,nmk->nk", c * np.exp(lam * t[:, None]), powers).real   # β − x_p, β', β''
            hv = gs * (xpi + s[:, 0]) - gc
            if derivative:
                f, df = gs * s[:, 1], gs * s[:, 2]
            else:
                f, df = hv, gs * s[:, 1]
            inside = low_side * f > 0
            lo = np.where(inside, t, lo)
            hi = np.where(inside, hi, t)
            t_new = t - f / df
            t_new = np.where((lo < t_new) & (t_new < hi), t_new, 0.5 * (lo + hi))
            # a round-off-level value is the root only with the crossing's direction (h falling;
            # h' rising at a minimum), never at the edge just left
            at_root = (np.abs(f) <= floor) & ((df >= 0) if derivative else (df <= 0))
            if derivative:
                at_root |= hv < 0
            done = (at_root | (np.abs(t_new - t) <= 4e-16 * np.maximum(1.0, np.abs(t)))
                    | (hi - lo <= 4e-16 * np.maximum(1.0, hi)))
            if done.any():
                t_done = t if derivative else np.where(at_root, t, t_new)
                t_out[idx[done]] = t_done[done]
                h_out[idx[done]] = hv[done]
                keep = ~done
                if not keep.any():
                    return t_out, h_out
                idx, t_new, lo, hi, floor = idx[keep], t_new[keep], lo[keep], hi[keep], floor[keep]
                c, lam, powers, xpi, gs, gc = c[keep], lam[keep], powers[keep], xpi[keep], gs[keep], gc[keep]
            t = t_new
        t_out[idx] = t
        return t_out, h_out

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

    # ---- event-driven recording ----
    def run(self, n_steps: int, dt: float, *, every: int = 1, lyapunov_transient: float | None = None) -> BatchRun:
        """Advance by ``n_steps`` steps of ``dt`` and return the states every ``every`` steps (start included).

        The same exact solution as :meth:`step` sampled on the same grid, computed event by event:
        each trajectory advances on its own from switch to switch (or by a window of
        ``_WINDOW_PIECES`` pieces of at most an eighth of the fastest period when no switch
        comes), and the output samples are evaluated from the closed form of the segment that
        contains them. Vectorized over the trajectories, this needs about one pass per switch of
        the busiest trajectory rather than several passes per output step.

        With ``tangent=True`` and ``lyapunov_transient`` given, the tangent vector is renormalised
        at every pass and the log growth L(t) from that time on is fitted by least squares
        (:attr:`BatchRun.lyapunov`, per unit ω0·t; :attr:`BatchRun.lyapunov_endpoint` is the
        end-point average).
        """
        if n_steps < 0 or every < 1 or not (dt > 0 and math.isfinite(dt)):
            raise ValueError("n_steps must be >= 0, every >= 1 and dt finite and > 0")
        n_out = n_steps // every
        h_out = every * dt
        total = n_steps * dt
        n2 = 2 * self.n_dof
        states = np.empty((n_out + 1, self.size, n2))
        states[0] = self._x
        t = self.t + h_out * np.arange(n_out + 1)
        lyap = _LyapunovFit(self.size, lyapunov_transient) if self.track_tangent and lyapunov_transient is not None \
            else None
        if n_steps == 0:
            return BatchRun(t, states, self.switch_count.copy(), self.diverged.copy())
        for j, st in self._fallback.items():
            k_out = 1
            for k in range(1, n_steps + 1):
                if not self.diverged[j]:
                    self.switch_count[j] += st.step(dt)
                    self.diverged[j] = st.diverged
                if k % every == 0:
                    states[k_out, j] = st.state
                    k_out += 1
            self._x[j] = st.state
            self._region[j] = st.region
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            self._run_events(states, total, h_out, n_out, lyap)
        self.t += total
        self._refresh_current(np.arange(self.size))
        lam = lam_end = None
        if lyap is not None:
            lam, lam_end = lyap.result(self.diverged | ~self._modal_traj)
        return BatchRun(t, states, self.switch_count.copy(), self.diverged.copy(), lam, lam_end)

    def _run_events(self, states: np.ndarray, total: float, h_out: float, n_out: int,
                    lyap: _LyapunovFit | None) -> None:
        n, n2 = self.n_dof, 2 * self.n_dof
        b = self.size
        s = np.zeros(b)
        k_next = np.ones(b, dtype=np.int64)
        held = self.diverged & self._modal_traj
        for j in held.nonzero()[0]:
            states[1:, j] = self._x[j]
        done = ~self._modal_traj | self.diverged
        if lyap is not None:
            self.renormalize_tangent()
            lyap.sample(np.arange(b), np.zeros(b), np.zeros(b))
        w1 = _WINDOW_PIECES + 1
        max_passes = 1000 + 20 * int(total / max(float(self._win_len.min()), 1e-9))
        for _ in range(max_passes):
            act = (~done).nonzero()[0]
            if act.size == 0:
                return
            slots = self._slot.take(act)
            x0 = self._x.take(act, axis=0)
            s0 = s.take(act)
            rem = total - s0
            xp = self._xp.take(slots, axis=0)
            d = x0 - xp
            z = _matvec(self._winv.take(slots, axis=0), d)
            lam = self._lam.take(slots, axis=0)
            full = self._win_len.take(slots) <= rem
            # β, β' on the piece grid: real window tables where a whole window fits, else the closed form
            if full.all():
                m = self._win_matrix.take(slots, axis=0)
                out = _matvec(m, d)
                beta, betad = out[:, n2: n2 + w1], out[:, n2 + w1:]
                taus = self._win_taus.take(slots, axis=0)
                x_free = xp + out[:, :n2]
                adv_free = self._win_len.take(slots)
                gc_shift = self._xpi.take(slots)
            else:
                lpiece = self._win_len.take(slots) / _WINDOW_PIECES
                horizon = np.minimum(rem, self._win_len.take(slots))
                pieces = np.maximum(np.ceil(horizon / lpiece - 1e-9), 1.0)
                k = np.arange(int(pieces.max()) + 1)
                taus = np.where(k >= pieces[:, None], horizon[:, None], k * (horizon / pieces)[:, None])
                c = self._wi.take(slots, axis=0) * z
                e = np.exp(lam[:, None, :] * taus[:, :, None])
                bb = np.einsum("nkm,nmj->nkj", e, c[:, :, None] * self._lampow.take(slots, axis=0)[:, :, :2]).real
                beta, betad = bb[:, :, 0], bb[:, :, 1]
                e_end = e[:, -1, :]
                x_free = xp + _matvec(self._w.take(slots, axis=0), z * e_end).real
                adv_free = horizon
                gc_shift = self._xpi.take(slots)
                m = None
            gs = self._gs.take(slots, axis=0)
            gc = self._gc.take(slots, axis=0) - gs * gc_shift[:, None]
            h = gs[:, :, None] * beta[:, None, :] - gc[:, :, None]
            hd = gs[:, :, None] * betad[:, None, :]
            flag = ((h[:, :, 1:] < 0) | ((hd[:, :, :-1] < 0) & (hd[:, :, 1:] > 0))).any(axis=(1, 2))
            found = np.zeros(act.size, dtype=bool)
            tau = np.zeros(act.size)
            guard = np.zeros(act.size, dtype=np.int64)
            sub = flag.nonzero()[0]
            if sub.size:
                found[sub], tau[sub], guard[sub] = self._first_crossing(
                    slots.take(sub), d.take(sub, axis=0), z.take(sub, axis=0), taus.take(sub, axis=0),
                    h.take(sub, axis=0), hd.take(sub, axis=0))
            adv = np.where(found, tau, adv_free)
            s1 = s0 + adv
            ends = ~found & ~full
            # output samples t_k in (s0, s1]; the run's last segment takes every sample up to the end
            k_last = np.minimum(np.floor(s1 / h_out * (1 + 1e-13)), n_out).astype(np.int64)
            k_last = np.where(ends, n_out, k_last)
            k_first = k_next.take(act)
            count = np.maximum(k_last - k_first + 1, 0)
            n_samples = int(count.sum())
            if n_samples:
                rep = np.repeat(np.arange(act.size), count)
                start = np.cumsum(count) - count
                kk = k_first.take(rep) + np.arange(n_samples) - start.take(rep)
                offset = kk * h_out - s0.take(rep)
                sr = slots.take(rep)
                ek = np.exp(lam.take(rep, axis=0) * offset[:, None])
                xs = self._xp.take(sr, axis=0) + _matvec(self._w.take(sr, axis=0), z.take(rep, axis=0) * ek).real
                states[kk, act.take(rep)] = xs
                sample_over = rep[~(np.abs(xs[:, :n]).max(axis=1) <= self.divergence_bound)]
                if lyap is not None:
                    zv = _matvec(self._winv.take(slots, axis=0), self._v.take(act, axis=0))
                    vs = _matvec(self._w.take(sr, axis=0), zv.take(rep, axis=0) * ek).real
                    lyap.sample(act.take(rep), kk * h_out, 0.5 * np.log(_row_norm2(vs)))
            else:
                sample_over = rep = np.zeros(0, dtype=np.int64)
            k_next[act] = np.maximum(k_last + 1, k_first)
            # new states: free advances, then the switches
            x_new = x_free
            if self.track_tangent:
                v0 = self._v.take(act, axis=0)
                if m is not None:
                    v_new = _matvec(m[:, :n2, :], v0)
                else:
                    zv = _matvec(self._winv.take(slots, axis=0), v0)
                    v_new = _matvec(self._w.take(slots, axis=0), zv * e_end).real
            sw = found.nonzero()[0]
            if sw.size:
                x_sw, e_sw, new_slots, region = self._land(act.take(sw), slots.take(sw), z.take(sw, axis=0),
                                                           tau.take(sw), guard.take(sw))
                x_new[sw] = x_sw
                if self.track_tangent:
                    v_sw = self._propagate_tangent(slots.take(sw), v0.take(sw, axis=0), e_sw)
                    v_new[sw] = self._saltation(slots.take(sw), new_slots, x_sw, v_sw)
                ts = act.take(sw)
                self._region[ts] = region
                self._slot[ts] = new_slots
                self.switch_count[ts] += 1
            s1 = np.where(ends, total, s1)
            self._x[act] = x_new
            s[act] = s1
            if self.track_tangent:
                self._v[act] = v_new
                if lyap is not None:
                    norm = np.sqrt(_row_norm2(v_new))
                    self._v[act] = v_new / np.where(norm > 0, norm, 1.0)[:, None]
                    lyap.renormalized(act, np.log(norm))
            big = ~(np.abs(x_new[:, :n]).max(axis=1) <= self.divergence_bound)
            big[sample_over] = True
            finished = s1 >= total
            if big.any():
                for jj in big.nonzero()[0]:
                    self._hold_divergent(int(act[jj]), states, int(k_first[jj]), int(k_next[act[jj]]))
                finished |= big
            done[act.take(finished.nonzero()[0])] = True
        raise StepperError(f"more than {max_passes} passes in run(): sliding on a band edge (preload?)")

    def _hold_divergent(self, j: int, states: np.ndarray, k_first: int, k_next: int) -> None:
        """Trajectory j passed the divergence bound in its last segment: hold it at the last output
        sample inside the bound (with ``every = 1`` the state its step started from, as ExactStepper)."""
        self.diverged[j] = True
        self._diverged_speed[j] = self.speeds[j]
        seg = states[k_first:k_next, j, : self.n_dof]
        over = (~(np.abs(seg).max(axis=1) <= self.divergence_bound)).nonzero()[0]
        k = k_first + int(over[0]) if over.size else k_next
        k = max(k, 1)
        held = states[k - 1, j].copy()
        states[k:, j] = held
        self._x[j] = held
        idx = np.array([j])
        self._region[idx] = self._classify(idx, held[None, :])
        self._slot[idx] = idx * _N_SLOTS + self._region[idx] + 1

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


def _matvec(a: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Row-wise a[k] @ v[k] for stacks (n, r, c) and (n, c): einsum is up to 2x faster than a stacked matmul."""
    return np.einsum("nij,nj->ni", a, v)


def _clip01(u: np.ndarray) -> np.ndarray:
    """np.clip(u, 0, 1) (NaN kept) without np.clip's per-call overhead (tens of µs: it is called per pass)."""
    return np.minimum(np.maximum(u, 0.0), 1.0)


def _row_norm2(v: np.ndarray) -> np.ndarray:
    """Squared Euclidean norm of each row (np.linalg.norm's per-call overhead is ~30 µs)."""
    return np.einsum("ij,ij->i", v, v)


def _hermite_root(h0: np.ndarray, h1: np.ndarray, d0: np.ndarray, d1: np.ndarray) -> np.ndarray:
    """First root u in (0, 1] of the cubic Hermite interpolant p with p(0) = h0 ≥ 0 > p(1) = h1 and
    slopes d0, d1 (per unit u): Newton on p from the secant point; for a bracket that starts on an
    edge (h0 at round-off) the smaller root in (0, 1] of p(u)/u, so that the start is not returned."""
    a = 2.0 * h0 + d0 - 2.0 * h1 + d1
    b = -3.0 * h0 - 2.0 * d0 + 3.0 * h1 - d1
    u = _clip01(h0 / (h0 - h1))
    for _ in range(3):
        u = _clip01(u - (((a * u + b) * u + d0) * u + h0) / ((3.0 * a * u + 2.0 * b) * u + d0))
    edge = np.abs(h0) <= 1e-9 * (np.abs(h1) + np.abs(d0) + np.abs(d1))
    if edge.any():
        sq = np.sqrt(np.maximum(b * b - 4.0 * a * d0, 0.0))
        r1, r2 = (-b - sq) / (2.0 * a), (-b + sq) / (2.0 * a)
        ok1, ok2 = (r1 > 1e-9) & (r1 <= 1.0), (r2 > 1e-9) & (r2 <= 1.0)
        r = np.where(ok1 & (~ok2 | (r1 < r2)), r1, np.where(ok2, r2, 1.0))
        u = np.where(edge, r, u)
    return np.where(np.isfinite(u) & (u > 0.0), u, 1.0)


class _LyapunovFit:
    """Streaming least-squares slope of the accumulated log growth L(t) of each trajectory, sampled on
    the uniform output grid from a transient time on (uniform sampling keeps the oscillation of the
    tangent norm along an orbit from biasing the slope)."""

    def __init__(self, size: int, transient: float) -> None:
        self.transient = float(transient)
        self.total = np.zeros(size)
        self.n = np.zeros(size)
        self.st = np.zeros(size)
        self.st2 = np.zeros(size)
        self.sl = np.zeros(size)
        self.stl = np.zeros(size)
        self.t0 = np.full(size, np.nan)
        self.l0 = np.full(size, np.nan)
        self.t1 = np.full(size, -np.inf)
        self.l1 = np.full(size, np.nan)

    def renormalized(self, traj: np.ndarray, log_norm: np.ndarray) -> None:
        """The tangent vectors of ``traj`` were scaled to unit length from length e^{log_norm}."""
        self.total[traj] += log_norm

    def sample(self, traj: np.ndarray, t: np.ndarray, log_norm: np.ndarray) -> None:
        """L(t) = accumulated log growth + log of the current (unrenormalised) tangent length."""
        use = t >= self.transient
        if not use.any():
            return
        j, tt = traj[use], t[use]
        ll = self.total[j] + log_norm[use]
        size = self.n.size
        self.n += np.bincount(j, minlength=size)
        self.st += np.bincount(j, tt, minlength=size)
        self.st2 += np.bincount(j, tt * tt, minlength=size)
        self.sl += np.bincount(j, ll, minlength=size)
        self.stl += np.bincount(j, tt * ll, minlength=size)
        first = np.isnan(self.t0[j])
        if first.any():
            # the earliest sample of each trajectory in this batch of samples
            order = np.lexsort((tt[first], j[first]))
            jf, tf, lf = j[first][order], tt[first][order], ll[first][order]
            keep = np.ones(jf.size, dtype=bool)
            keep[1:] = jf[1:] != jf[:-1]
            self.t0[jf[keep]], self.l0[jf[keep]] = tf[keep], lf[keep]
        later = tt >= self.t1[j]
        self.t1[j[later]], self.l1[j[later]] = tt[later], ll[later]

    def result(self, invalid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        with np.errstate(invalid="ignore", divide="ignore"):
            den = self.n * self.st2 - self.st * self.st
            slope = (self.n * self.stl - self.st * self.sl) / den
            endpoint = (self.l1 - self.l0) / (self.t1 - self.t0)
        bad = invalid | (self.n < 3) | ~np.isfinite(slope)
        return np.where(bad, np.nan, slope), np.where(bad, np.nan, endpoint)
