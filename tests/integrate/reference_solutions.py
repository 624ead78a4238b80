"""Independent reference computations for the core tests (no code shared with the exact stepper).

* :class:`AugmentedFlow` — the region's affine flow through ``scipy.linalg.expm`` of the augmented
  matrix [[A, b], [0, 0]] and crossing times by ``brentq`` on it;
* :func:`ivp_reference` — scipy ``solve_ivp`` (DOP853) restarted at every switch, with the switch
  located on its dense output;
* :func:`classify` — the documented start rule on a band edge, written out again;
* :func:`mechanical_energy` — kinetic + support + freeplay potential at V = 0.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp
from scipy.linalg import expm
from scipy.optimize import brentq, minimize_scalar

from flutter_ros.model.freeplay import ABOVE, BELOW, INSIDE, PiecewiseLinearSpring
from flutter_ros.model.system import AeroelasticSystem

#: brentq's smallest admissible relative tolerance (4 eps)
_RTOL = 4.0 * np.finfo(float).eps


def classify(system: AeroelasticSystem, speed: float, spring: PiecewiseLinearSpring, x: np.ndarray) -> int:
    """Region of x: strict inside/outside; on an edge where β' points, at β' = 0 where the outside
    region's acceleration points, inside on a tie."""
    i, n = system.nonlinear_dof, system.n_dof
    q = x[i]
    if q > spring.upper_edge:
        return ABOVE
    if q < spring.lower_edge:
        return BELOW
    if q not in (spring.upper_edge, spring.lower_edge):
        return INSIDE
    outside = ABOVE if q == spring.upper_edge else BELOW
    outward = 1.0 if outside == ABOVE else -1.0
    if x[n + i] != 0.0:
        return outside if outward * x[n + i] > 0 else INSIDE
    a, b = system.state_space(speed, outside, spring)
    return outside if outward * (a @ x + b)[n + i] > 0 else INSIDE


def guards(spring: PiecewiseLinearSpring, region: int) -> list[tuple[float, float]]:
    """(sign, edge) pairs: the region holds while sign·(β − edge) ≥ 0."""
    if region == INSIDE:
        return [(-1.0, spring.upper_edge), (1.0, spring.lower_edge)]
    if region == ABOVE:
        return [(1.0, spring.upper_edge)]
    return [(-1.0, spring.lower_edge)]


class AugmentedFlow:
    """x(τ) = [I 0] expm([[A, b], [0, 0]] τ) [x0; 1] for every region at one speed."""

    def __init__(self, system: AeroelasticSystem, speed: float, spring: PiecewiseLinearSpring) -> None:
        self.system = system
        self.speed = speed
        self.spring = spring
        self._aug: dict[int, np.ndarray] = {}

    def augmented(self, region: int) -> np.ndarray:
        if region not in self._aug:
            a, b = self.system.state_space(self.speed, region, self.spring)
            n = a.shape[0]
            m = np.zeros((n + 1, n + 1))
            m[:n, :n] = a
            m[:n, n] = b
            self._aug[region] = m
        return self._aug[region]

    def propagate(self, region: int, x: np.ndarray, tau: float) -> np.ndarray:
        return (expm(self.augmented(region) * tau) @ np.append(x, 1.0))[:-1]

    def crossing(self, region: int, x: np.ndarray, edge: float, t_lo: float, t_hi: float,
                 samples: int = 16) -> float | None:
        """First τ in (t_lo, t_hi] where β(τ) − edge changes sign (brentq on the expm flow)."""
        i = self.system.nonlinear_dof

        def g(t: float) -> float:
            return self.propagate(region, x, t)[i] - edge

        ts = np.linspace(t_lo, t_hi, samples + 1)
        gs = np.array([g(t) for t in ts])
        for k in range(samples):
            if gs[k] == 0.0 and k > 0:
                return float(ts[k])
            if gs[k] * gs[k + 1] < 0:
                return float(brentq(g, ts[k], ts[k + 1], xtol=1e-300, rtol=_RTOL, maxiter=200))
        return None


def ivp_reference(system: AeroelasticSystem, speed: float, x0: np.ndarray, t_out: np.ndarray,
                  spring: PiecewiseLinearSpring | None = None, rtol: float = 1e-12, atol: float = 1e-15,
                  samples: int = 8) -> tuple[np.ndarray, list[tuple[float, np.ndarray, int]]]:
    """States at the times ``t_out`` (ascending, > 0) by DOP853 restarted at each switch.

    On each integration from the last switch (or output time) the dense output is sampled ``samples``
    times per step; the first sample outside the region brackets the switch, found by brentq on the
    dense output. A start on the edge that leaves again before the first sample is bracketed from the
    sample's interior maximum of the edge distance. Returns (states, [(t, x, new_region), ...]).
    """
    spring = spring or system.spring()
    i = system.nonlinear_dof
    mats = {r: system.state_space(speed, r, spring) for r in (BELOW, INSIDE, ABOVE)}
    t, x = 0.0, np.array(x0, dtype=float)
    region = classify(system, speed, spring, x)
    out = []
    events: list[tuple[float, np.ndarray, int]] = []
    for t_next in t_out:
        while t < t_next:
            a, b = mats[region]
            sol = solve_ivp(lambda _t, y, a=a, b=b: a @ y + b, (t, t_next), x, method="DOP853",
                            rtol=rtol, atol=atol, dense_output=True)
            grid = np.unique(np.concatenate([np.linspace(p, q, samples + 1)
                                             for p, q in zip(sol.t[:-1], sol.t[1:])]))
            beta = sol.sol(grid)[i]
            hit: tuple[float, float] | None = None
            for sign, edge in guards(spring, region):
                h = sign * (beta - edge)
                bad = np.nonzero(h[1:] < 0)[0]
                if bad.size == 0:
                    continue
                j = bad[0] + 1
                lo, hi = grid[j - 1], grid[j]

                def dist(s: float, sign: float = sign, edge: float = edge, dense=sol.sol) -> float:
                    return sign * (dense(s)[i] - edge)

                if dist(lo) <= 0:
                    lo = minimize_scalar(lambda s: -dist(s), bounds=(lo, hi), method="bounded",
                                         options={"xatol": 1e-15}).x
                te = float(brentq(dist, lo, hi, xtol=1e-300, rtol=_RTOL, maxiter=200))
                if hit is None or te < hit[0]:
                    hit = (te, edge)
            if hit is None:
                t, x = t_next, sol.y[:, -1].copy()
                break
            t = hit[0]
            x = sol.sol(t).copy()
            x[i] = hit[1]
            region = classify(system, speed, spring, x)
            events.append((t, x.copy(), region))
        out.append(x.copy())
    return np.array(out), events


def mechanical_energy(system: AeroelasticSystem, spring: PiecewiseLinearSpring, x: np.ndarray) -> float:
    """½ ξ'ᵀ M_eff ξ' + ½ ξᵀ K̂ ξ (support springs without the freeplay DOF) + freeplay potential.

    M_eff = Ĵ − A_ddot/(2πμ) includes the apparent mass; at V = 0 the aerodynamic damping and
    stiffness vanish, so this is conserved. The freeplay potential is ∫ M(q) dq from the band
    centre: inner ½ k_in e² inside, outer ½ k_out (|e| − δ)² + (k_in δ + p)(|e| − δ) + ½ k_in δ².
    """
    n, i = system.n_dof, system.nonlinear_dof
    q, qd = x[:n], x[n:]
    k = system.support.copy()
    k[i, i] = 0.0
    e = q[i] - spring.offset
    d = spring.half_width
    if abs(e) <= d:
        v_fp = 0.5 * spring.inner_stiffness * e * e
    else:
        r = abs(e) - d
        v_fp = (0.5 * spring.inner_stiffness * d * d + (spring.inner_stiffness * d + spring.preload) * r
                + 0.5 * spring.outer_stiffness * r * r)
    return float(0.5 * qd @ system.mass_eff @ qd + 0.5 * q @ k @ q + v_fp)
