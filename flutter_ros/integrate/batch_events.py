"""The numpy batch stepper's event-driven recording: :meth:`run` advances each trajectory from switch to
switch (or by a window of pieces), evaluates the output samples in closed form inside the segments
and optionally fits the Lyapunov exponent from the tangent vector (a mixin of
:class:`flutter_ros.integrate.batch.BatchStepper`)."""

from __future__ import annotations

import math

import numpy as np

from flutter_ros.integrate.batch_setup import N_SLOTS
from flutter_ros.integrate.batch_support import _WINDOW_PIECES, BatchRun, _matvec, _row_norm2
from flutter_ros.integrate.exact import StepperError

__all__ = ["EventRecorder", "LyapunovFit"]


class EventRecorder:
    """:meth:`run` of :class:`~flutter_ros.integrate.batch.BatchStepper` (uses its tables and state)."""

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
        lyap = LyapunovFit(self.size, lyapunov_transient) if self.track_tangent and lyapunov_transient is not None \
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
        self._forget_last_step()
        self._refresh_current(np.arange(self.size))
        lam = lam_end = None
        if lyap is not None:
            lam, lam_end = lyap.result(self.diverged | ~self._modal_traj)
        return BatchRun(t, states, self.switch_count.copy(), self.diverged.copy(), lam, lam_end)

    def _run_events(self, states: np.ndarray, total: float, h_out: float, n_out: int,
                    lyap: LyapunovFit | None) -> None:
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
        self._slot[idx] = idx * N_SLOTS + self._region[idx] + 1


class LyapunovFit:
    """Streaming least-squares slope of the accumulated log growth L(t) of each trajectory, sampled on
    the uniform output grid from a transient time on (uniform sampling keeps the oscillation of the
    tangent norm along an orbit from biasing the slope).

    Parameters
    ----------
    size : int
        Number of trajectories B.
    transient : float
        Samples before this time [ω0·t after the run's start] are not fitted.
    """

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
        """Add the samples L(t) = accumulated log growth + log of the current (unrenormalised) tangent length.

        Parameters
        ----------
        traj : ndarray of int, shape (m,)
            Trajectory indices sampled (several samples of one trajectory may appear).
        t : ndarray, shape (m,)
            Their sample times [ω0·t after the run's start]; those before the transient are skipped.
        log_norm : ndarray, shape (m,)
            Log of each tangent vector's current length.
        """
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
