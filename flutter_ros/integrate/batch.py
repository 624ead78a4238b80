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
dt, looping until all have finished the step (the node-like interface, the batch form of the stepper
contract; its landings on the edges are kept for :meth:`~BatchSetup.dense_output`, the modal closed
form of each region crossed: :class:`~flutter_ros.integrate.batch_dense.ModalPieces`). :meth:`BatchStepper.run`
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

from flutter_ros.integrate.batch_dense import ModalPieces
from flutter_ros.integrate.batch_events import EventRecorder
from flutter_ros.integrate.batch_roots import CrossingSearch
from flutter_ros.integrate.batch_setup import N_SLOTS, BatchSetup
from flutter_ros.integrate.batch_support import (
    _MAX_PIECE_CAP,
    _WINDOW_PIECES,
    BatchRun,
)
from flutter_ros.integrate.batch_switch import SwitchPath
from flutter_ros.integrate.exact import ExactStepper
from flutter_ros.model.config import FinConfig
from flutter_ros.model.freeplay import ABOVE, BELOW, INSIDE
from flutter_ros.model.system import LINEAR, AeroelasticSystem

__all__ = ["BatchStepper", "BatchRun"]


class BatchStepper(BatchSetup, SwitchPath, CrossingSearch, EventRecorder):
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
        self._configure(config, speeds, offsets, half_widths, systems, divergence_bound, tangent)
        self._dt: float | None = None
        #: (trajectories, time left in the step, slots, landed states) of each pass of landings in a step
        self._landings: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
        self._build_tables(np.arange(self.size))
        self.reset(self._initial_states(initial_states))

    # ---- construction ----
    def _build_tables(self, traj: np.ndarray) -> None:
        """Region tables (:class:`BatchSetup`) and guards of trajectories ``traj`` (all when first built)."""
        if not hasattr(self, "_gs"):
            s = self.size * N_SLOTS
            self._gs = np.zeros((s, 2))
            self._gc = np.zeros((s, 2))
            self._gedge = np.zeros((s, 2))
            self._land_edge = np.zeros((s, 2), dtype=np.int64)
            self._land_inside = np.zeros((s, 2), dtype=np.int64)
            self._land_outward = np.zeros((s, 2))
        self._build_region_tables(traj)
        slots = (np.asarray(traj)[:, None] * N_SLOTS + np.arange(N_SLOTS)).ravel()
        for j in np.asarray(traj).tolist():
            up = float(self.offsets[j] + self.half_widths[j])
            lo = float(self.offsets[j] - self.half_widths[j])
            # h = sign·(β − edge) ≥ 0 holds the region (freeplay.Guard): below, inside (2 guards), above
            base = j * N_SLOTS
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
        # contiguous copies: take() on a strided view first copies the whole table
        self._wi = np.ascontiguousarray(self._w[:, self.dof, :])
        self._xpi = np.ascontiguousarray(self._xp[:, self.dof])
        self._lam_abs2 = np.abs(self._lam) ** 2
        self._lampow = np.stack([np.ones_like(self._lam), self._lam, self._lam ** 2], axis=2)  # (S, 2n, 3)
        n = self.n_dof
        self._acc_row = np.ascontiguousarray(self._a[:, n + self.dof, :])
        self._acc_const = np.ascontiguousarray(self._bv[:, n + self.dof])
        self._build_window_tables(slots)
        self._dt = None

    def _build_window_tables(self, slots: np.ndarray) -> None:
        """Φ over one window and the β, β' rows of Φ on its piece grid (k·L, L ≤ 1/8 of the fastest period)."""
        i, n, w1 = self.dof, self.n_dof, _WINDOW_PIECES + 1
        if not hasattr(self, "_win_matrix"):
            s_all = self.size * N_SLOTS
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
        x = self._x = self._initial_states(initial_states)
        self.t = 0.0
        self._forget_last_step()
        self.switch_count = np.zeros(self.size, dtype=np.int64)
        self.diverged = np.zeros(self.size, dtype=bool)
        self._diverged_speed = np.full(self.size, math.inf)
        self._region = self._classify(np.arange(self.size), x)
        self._slot = np.arange(self.size) * N_SLOTS + self._region + 1
        self._refresh_current(np.arange(self.size))
        self._v = self._initial_tangent()
        self._fallback: dict[int, ExactStepper] = {}
        self._sync_fallback()

    def _sync_fallback(self) -> None:
        for j in np.flatnonzero(~self._modal_traj).tolist():
            region = self._delegate(j, bool(self.diverged[j])).region
            self._region[j] = region
            self._slot[j] = j * N_SLOTS + region + 1
        self._drop_delegates()

    @property
    def regions(self) -> np.ndarray:
        """(B,) region per trajectory: −1 below the band, 0 inside, +1 above, 2 linear (freeplay disabled)."""
        return np.where(self.enabled, self._region, LINEAR)

    def _diverged_mask(self) -> np.ndarray:
        return self.diverged

    def _release(self, traj: np.ndarray) -> None:
        self.diverged[traj] = False

    def _reclassify(self, traj: np.ndarray) -> None:
        self._set_regions(traj, self._classify(traj, self._x[traj]))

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
            slots = traj * N_SLOTS + edge + 1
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
        t_old, x_start, slot_start = self.t, self._x.copy(), self._slot.copy()
        self._landings = []
        if dt > 0:
            self._advance(float(dt), x_start, switches)
        self.t += dt
        self.switch_count += switches
        delegated = {j: st.dense_output() for j, st in self._fallback.items()}
        landings = [(traj, dt - left, slots, x) for traj, left, slots, x in self._landings]
        self._record_step(t_old, x_start, slot_start,
                          ModalPieces((self._lam, self._w, self._winv, self._xp), x_start, slot_start, landings),
                          delegated)
        return switches

    def _advance(self, dt: float, x_start: np.ndarray, switches: np.ndarray) -> None:
        if self._dt != dt:
            self._build_step_tables(dt)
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
                self._step_active(active, dt, switches)
            self._check_divergence(active, x_start)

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
        self._slot[traj] = traj * N_SLOTS + regions + 1
        self._refresh_current(traj)
