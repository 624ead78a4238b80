"""Where a segment of an orbit goes between its crossings: the interior extrema of one coordinate, from
the closed form on a grid and refined by safeguarded Newton steps (vectorized over the brackets)."""

from __future__ import annotations

import math

import numpy as np

from flutter_ros.studies.orbits.flows import RegionFlow

__all__ = ["interior_extrema", "GRID_PER_PERIOD"]

#: points of the bracketing grid per fastest period 2π/max|λ| of the region
GRID_PER_PERIOD = 16
_NEWTON_STEPS = 12


def interior_extrema(flow: RegionFlow, x0: np.ndarray, index: int, duration: float) -> tuple[np.ndarray, np.ndarray]:
    """Times τ in (0, duration) where x_i' = 0 on the segment from ``x0``, and x_i there.

    Parameters
    ----------
    flow : RegionFlow
        The segment's region.
    x0 : ndarray, shape (n,)
        The state at the segment's start.
    index : int
        The coordinate i.
    duration : float
        The segment's flight time [units of ω0·t]; ≤ 0 gives no extrema.

    Returns
    -------
    taus, values : ndarray
        The interior extrema in time order.
    """
    if not duration > 0:
        return np.empty(0), np.empty(0)
    rate = flow.rate if flow.rate > 0 else 1.0
    count = max(8, int(math.ceil(duration * rate * GRID_PER_PERIOD / (2 * math.pi))))
    taus = np.linspace(0.0, duration, count + 1)
    if not flow.modal:
        return _extrema_sampled(flow, x0, index, taus)
    c = flow.w[index] * (flow.w_inv @ (x0 - flow.equilibrium))
    lam = flow.eigenvalues
    c1, c2 = c * lam, c * lam * lam
    e = np.exp(np.outer(taus, lam))
    r = (e @ c1).real
    brackets = np.flatnonzero(r[1:] * r[:-1] < 0)
    if brackets.size == 0:
        return np.empty(0), np.empty(0)
    lo, hi = taus[brackets], taus[brackets + 1]
    r_lo, r_hi = r[brackets], r[brackets + 1]
    tau = lo - r_lo * (hi - lo) / (r_hi - r_lo)
    for _ in range(_NEWTON_STEPS):
        ee = np.exp(np.outer(tau, lam))
        rv = (ee @ c1).real
        av = (ee @ c2).real
        same = np.sign(rv) == np.sign(r_lo)
        lo = np.where(same, tau, lo)
        r_lo = np.where(same, rv, r_lo)
        hi = np.where(same, hi, tau)
        with np.errstate(divide="ignore", invalid="ignore"):
            nxt = tau - rv / av
        inside = np.isfinite(nxt) & (nxt > lo) & (nxt < hi)
        nxt = np.where(inside, nxt, 0.5 * (lo + hi))
        if np.all(np.abs(nxt - tau) <= 1e-15 * max(duration, 1.0)):
            tau = nxt
            break
        tau = nxt
    values = flow.equilibrium[index] + (np.exp(np.outer(tau, lam)) @ c).real
    keep = (tau > 0) & (tau < duration)
    return tau[keep], values[keep]


def _extrema_sampled(flow: RegionFlow, x0: np.ndarray, index: int, taus: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The defective/singular case: the expm path on the grid, roots of x_i' by bisection."""
    from scipy.optimize import brentq

    value, rate = flow.coordinate(x0, index, taus)
    out_t, out_v = [], []

    def rate_at(tau: float) -> float:
        return float(flow.coordinate(x0, index, np.array([tau]))[1][0])

    for j in np.flatnonzero(rate[1:] * rate[:-1] < 0):
        tau = brentq(rate_at, float(taus[j]), float(taus[j + 1]), xtol=1e-15, rtol=1e-15)
        out_t.append(tau)
        out_v.append(float(flow.coordinate(x0, index, np.array([tau]))[0][0]))
    return np.array(out_t), np.array(out_v)


def orbit_extrema(flows: list[RegionFlow], x0s: np.ndarray, index: int, durations: np.ndarray,
                  ) -> list[tuple[np.ndarray, np.ndarray]]:
    """:func:`interior_extrema` of every segment of an orbit at once (one grid in the fraction of each
    segment's flight time, fine enough for the fastest region; the brackets refined together).

    Parameters
    ----------
    flows : list of RegionFlow
        Each segment's region.
    x0s : ndarray, shape (m, n)
        Each segment's start.
    index : int
        The coordinate i.
    durations : ndarray, shape (m,)
        Flight times [units of ω0·t].

    Returns
    -------
    list of (taus, values)
        Per segment, its interior extrema in time order.
    """
    m = len(flows)
    if not all(f.modal for f in flows) or not np.all(durations > 0):
        return [interior_extrema(f, x, index, float(t)) for f, x, t in zip(flows, x0s, durations)]
    lam = np.array([f.eigenvalues for f in flows])
    c = np.array([f.w[index] * (f.w_inv @ (x - f.equilibrium)) for f, x in zip(flows, x0s)])
    base = np.array([f.equilibrium[index] for f in flows])
    rates = np.array([f.rate if f.rate > 0 else 1.0 for f in flows])
    count = int(min(max(8, np.max(np.ceil(durations * rates * GRID_PER_PERIOD / (2 * math.pi)))), 4096))
    u = np.linspace(0.0, 1.0, count + 1)
    taus = durations[:, None] * u[None, :]
    c1, c2 = c * lam, c * lam * lam
    e = np.exp(lam[:, None, :] * taus[:, :, None])
    r = np.einsum("kjn,kn->kj", e, c1).real
    seg, j = np.nonzero(r[:, 1:] * r[:, :-1] < 0)
    out: list[tuple[np.ndarray, np.ndarray]] = [(np.empty(0), np.empty(0)) for _ in range(m)]
    if seg.size == 0:
        return out
    lo, hi = taus[seg, j], taus[seg, j + 1]
    r_lo, r_hi = r[seg, j], r[seg, j + 1]
    lam_b, c1_b, c2_b = lam[seg], c1[seg], c2[seg]
    tau = lo - r_lo * (hi - lo) / (r_hi - r_lo)
    for _ in range(_NEWTON_STEPS):
        ee = np.exp(lam_b * tau[:, None])
        rv = np.einsum("bn,bn->b", ee, c1_b).real
        av = np.einsum("bn,bn->b", ee, c2_b).real
        same = np.sign(rv) == np.sign(r_lo)
        lo = np.where(same, tau, lo)
        r_lo = np.where(same, rv, r_lo)
        hi = np.where(same, hi, tau)
        with np.errstate(divide="ignore", invalid="ignore"):
            nxt = tau - rv / av
        nxt = np.where(np.isfinite(nxt) & (nxt > lo) & (nxt < hi), nxt, 0.5 * (lo + hi))
        done = bool(np.all(np.abs(nxt - tau) <= 1e-15 * np.maximum(durations[seg], 1.0)))
        tau = nxt
        if done:
            break
    values = base[seg] + np.einsum("bn,bn->b", np.exp(lam_b * tau[:, None]), c[seg]).real
    keep = (tau > 0) & (tau < durations[seg])
    for k in range(m):
        mine = keep & (seg == k)
        if np.any(mine):
            order = np.argsort(tau[mine])
            out[k] = (tau[mine][order], values[mine][order])
    return out
