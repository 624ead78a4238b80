"""Private kernels on the C1 cubic Hermite interpolant of (x, ẋ), interval by interval.

The interpolant is :class:`scipy.interpolate.CubicHermiteSpline` (same coefficients, same local
variable u = t - t_i), but its extrema and level crossings are found with vectorized closed forms
or a vectorized Newton iteration over the sample intervals, without building the global piecewise
polynomial and scanning it with a root finder per interval: a sweep classifies thousands of
records, and those scans were a large share of its cost.
"""

from __future__ import annotations

import numpy as np


def hermite_coefficients(t: np.ndarray, x: np.ndarray, xd: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Coefficients of p_i(u) = c3 u³ + c2 u² + c1 u + c0 on each interval [t_i, t_{i+1}], u = t - t_i,
    computed as :class:`scipy.interpolate.CubicHermiteSpline` does.

    Parameters
    ----------
    t, x, xd : ndarray, shape (n,)
        Strictly increasing times, samples and recorded derivative.

    Returns
    -------
    c3, c2, c1, c0 : ndarray, shape (n - 1,)
    """
    dx = np.diff(t)
    slope = np.diff(x) / dx
    k = (xd[:-1] + xd[1:] - 2 * slope) / dx
    return k / dx, (slope - xd[:-1]) / dx - k, xd[:-1], x[:-1]


def unique_sorted(r: np.ndarray, scale: float) -> np.ndarray:
    """Sorted finite values of ``r``, each value within 1e-9 ``scale`` of the previous one dropped.

    Parameters
    ----------
    r : ndarray, shape (k,)
        Values (roots), NaN allowed.
    scale : float
        Length the tolerance is relative to (the record's duration).

    Returns
    -------
    ndarray
    """
    r = np.sort(r[np.isfinite(r)])
    if r.size < 2:
        return r
    return r[np.concatenate(([True], np.diff(r) > 1e-9 * scale))]


def hermite_extrema(t: np.ndarray, x: np.ndarray, xd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Times, values and second derivatives of the interpolant where its derivative vanishes.

    The derivative is the quadratic 3 c3 u² + 2 c2 u + c1 on each interval; its real roots in
    [0, h_i] (closed, a root at a sample found from both sides is kept once, as are roots closer
    than 1e-9 of the record's duration) are the candidates, like
    ``CubicHermiteSpline(t, x, xd).derivative().roots(discontinuity=False, extrapolate=False)``.
    Value and curvature are those of the interval holding the root (the right one at a sample).
    Intervals where the interpolant is constant give no extremum (their curvature is zero).

    Parameters
    ----------
    t, x, xd : ndarray, shape (n,)
        Strictly increasing times, finite samples and recorded derivative.

    Returns
    -------
    tc, xc, curvature : ndarray, shape (k,)
        Sorted root times, interpolant values and second derivatives there.
    """
    c3, c2, c1, c0 = hermite_coefficients(t, x, xd)
    h = np.diff(t)
    # the derivative q(u) = a u² + b u + c can vanish in [0, h] only where it changes sign between the ends
    # (q(0) = ẋ_i; q(h) = ẋ_{i+1}, also as the coefficients give it) or where it has real roots and its
    # vertex lies in [0, h]; only those intervals (a few per oscillation) go through the closed form
    a, b, c = 3.0 * c3, 2.0 * c2, c1
    with np.errstate(invalid="ignore", divide="ignore"):
        disc = b * b - 4.0 * a * c
        vertex = -b / (2.0 * a)
        q_end = (a * h + b) * h + c
        k = np.flatnonzero((c * xd[1:] <= 0.0) | (c * q_end <= 0.0) | (a == 0.0)
                           | ((vertex >= 0.0) & (vertex <= h) & (disc >= 0.0)))
        a, b, c, disc, h, start = a[k], b[k], c[k], disc[k], h[k], t[:-1][k]
        quad = (a != 0.0) & (disc >= 0.0)
        sq = np.sqrt(np.where(quad, disc, 0.0))
        q = -0.5 * (b + np.copysign(sq, b))
        r1 = np.where(quad, q / a, np.where((a == 0.0) & (b != 0.0), -c / b, np.nan))
        r2 = np.where(quad & (q != 0.0), c / q, np.where(quad, r1, np.nan))
    roots = []
    for r in (r1, r2):
        inside = (r >= 0.0) & (r <= h)
        roots.append(start[inside] + r[inside])
    if xd[-1] == 0.0:  # a root at the end of the last interval (elsewhere u = 0 of the next one finds it)
        roots.append(t[-1:])
    tc = unique_sorted(np.concatenate(roots), float(t[-1] - t[0]))
    tc = tc[(tc >= t[0]) & (tc <= t[-1])]
    i = np.clip(np.searchsorted(t, tc, side="right") - 1, 0, t.size - 2)
    u = tc - t[i]
    xc = ((c3[i] * u + c2[i]) * u + c1[i]) * u + c0[i]
    curvature = 6.0 * c3[i] * u + 2.0 * c2[i]
    return tc, xc, curvature


def hermite_level_crossings(t: np.ndarray, x: np.ndarray, xd: np.ndarray, y: float
                            ) -> tuple[np.ndarray, np.ndarray]:
    """Roots of the cubic Hermite interpolant of (x, ẋ) minus ``y`` in the sample intervals whose ends
    straddle ``y`` (the same roots as the global interpolant's there, found interval by interval with a
    vectorized safeguarded Newton iteration, so a long record costs O(crossings), not O(samples));
    a double root inside one interval (a graze of the level) is not a crossing.

    Parameters
    ----------
    t, x, xd : ndarray, shape (n,)
        Strictly increasing times, finite samples and recorded derivative.
    y : float
        Level.

    Returns
    -------
    tc, vc : ndarray, shape (k,)
        Crossing times and the interpolant's derivative there.
    """
    a, b = x[:-1] - y, x[1:] - y
    i = np.flatnonzero(((a < 0.0) & (b >= 0.0)) | ((a > 0.0) & (b <= 0.0)))
    h = t[i + 1] - t[i]
    f0, f1, m0, m1 = a[i], b[i], xd[i] * h, xd[i + 1] * h
    # p(s) = c0 + c1 s + c2 s² + c3 s³ on s ∈ [0, 1]
    c0, c1 = f0, m0
    c2 = -3 * f0 + 3 * f1 - 2 * m0 - m1
    c3 = 2 * f0 - 2 * f1 + m0 + m1
    s = np.where(f0 != f1, f0 / np.where(f0 != f1, f0 - f1, 1.0), 0.5)
    # Newton steps inside the bracket [lo, hi], else its false-position point (Illinois: the value kept at an
    # end that stays twice is halved; the midpoint if that point is not inside either); the work arrays hold
    # the intervals whose root has not converged yet
    idx = np.arange(h.size)
    w = [s.copy(), np.zeros_like(h), np.ones_like(h), f0.copy(), f1.copy(), np.zeros(h.size, dtype=bool),
         np.sign(f0), c0, c1, c2, c3]
    for _ in range(60):
        sa, lo, hi, p_lo, p_hi, was_below, sign0, d0, d1, d2, d3 = w
        ps = ((d3 * sa + d2) * sa + d1) * sa + d0
        dps = (3 * d3 * sa + 2 * d2) * sa + d1
        below = (np.sign(ps) == sign0) & (ps != 0)
        lo, p_lo = np.where(below, sa, lo), np.where(below, ps, np.where(was_below, p_lo, 0.5 * p_lo))
        hi, p_hi = np.where(below, hi, sa), np.where(below, np.where(was_below, 0.5 * p_hi, p_hi), ps)
        with np.errstate(divide="ignore", invalid="ignore"):
            newton = sa - ps / dps
            secant = lo - p_lo * (hi - lo) / (p_hi - p_lo)
        fallback = np.where((secant > lo) & (secant < hi), secant, 0.5 * (lo + hi))
        s_new = np.where((newton > lo) & (newton < hi), newton, fallback)
        s_new = np.where(ps == 0, sa, s_new)
        going = np.abs(s_new - sa) > 4e-16
        w = [s_new, lo, hi, p_lo, p_hi, below, sign0, d0, d1, d2, d3]
        if not going.all():
            s[idx] = s_new
            if not going.any():
                break
            idx = idx[going]
            w = [a[going] for a in w]
    else:
        s[idx] = w[0]
    tc = t[i] + s * h
    vc = ((3 * c3 * s + 2 * c2) * s + c1) / h
    return tc, vc
