"""The numpy batch stepper's crossing search: the earliest switching time per trajectory on a piece
grid, by vectorized safeguarded Newton on the closed-form solution (a mixin of
:class:`flutter_ros.integrate.batch.BatchStepper`, which owns the tables it reads)."""

from __future__ import annotations

import numpy as np

from flutter_ros.integrate.batch_support import (
    _DIP_TOLERANCE,
    _EPS4,
    _GUARDS,
    _NEWTON_ITERATIONS,
    _PLAIN_NEWTON_ITERATIONS,
    _hermite_root,
)

__all__ = ["CrossingSearch"]


class CrossingSearch:
    """Root finding of :class:`~flutter_ros.integrate.batch.BatchStepper` (uses its region tables)."""

    _wi: np.ndarray
    _lam: np.ndarray
    _lam_abs2: np.ndarray
    _lampow: np.ndarray
    _xpi: np.ndarray
    _gs: np.ndarray
    _gc: np.ndarray
    _gedge: np.ndarray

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
        best_flat = np.full(2 * n, np.inf)
        best_flat.put(flat, t_root)
        best = best_flat.reshape(n, 2)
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
