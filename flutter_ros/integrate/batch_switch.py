"""The step-by-step path of the numpy batch stepper: one common step for all trajectories, with switches.

:class:`SwitchPath` is a part of :class:`~flutter_ros.integrate.batch.BatchStepper` (the tables and the
state are its): a step goes through the current region's transition matrix for every trajectory at
once; the trajectories whose edge distance falls below zero on the step's piece grid (or approaches
and recedes) are found their crossing (:class:`~flutter_ros.integrate.batch_roots.CrossingSearch`),
propagated to it, landed on the edge, switched, and continued over the rest of the step, pass by pass.
The tangent vector goes through the same maps (the transition matrix, the saltation matrix at a switch).
"""

from __future__ import annotations

import numpy as np

from flutter_ros.integrate.batch_support import _MAX_PASSES_PER_STEP, _matvec

__all__ = ["SwitchPath"]


class SwitchPath:
    """:meth:`_step_active` and its switch-by-switch continuation, over the tables of the batch."""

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
        self._landings.append((traj, remaining, new_slots, x))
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

