"""Multi-segment shooting on the switching surfaces: the orbit equations, their exact Jacobian, Newton's
method, and the orbit's analysis (segment checks, amplitudes, monodromy and Floquet multipliers).

Unknowns y = (x_1 … x_m, t_1 … t_m); for k = 1 … m (cyclically)
    x_{k+1} − (e^{A_k t_k} x_k + Γ_k(t_k) b_k) = 0,    β(x_{k+1}) − edge_{k+1} = 0,
5m equations in 5m unknowns for the 4-state fin, no phase condition (each x_k lies on its edge).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from flutter_ros.model.freeplay import Region
from flutter_ros.studies.orbits.problem import FinFamily, OrbitError, RegionSet
from flutter_ros.studies.orbits.records import Orbit, OrbitNotConverged
from flutter_ros.studies.orbits.segments import orbit_extrema

__all__ = ["ShootingProblem", "check_sequence"]

#: Newton stops when its step is below this, relative to the state scale (and in the times)
NEWTON_TOLERANCE = 1e-12
#: residual a converged orbit must reach (relative to the state scale)
RESIDUAL_TOLERANCE = 1e-10


def check_sequence(regions: Sequence[Region], half_width: float) -> tuple[Region, ...]:
    """The region sequence of an orbit, checked: neighbours (cyclically) must share an edge.

    Parameters
    ----------
    regions : sequence of Region
        The region of each segment.
    half_width : float
        The band half width δ [rad] (0: no region inside the band).

    Raises
    ------
    OrbitError
        Fewer than two segments, an unknown region or two neighbours without a common edge.
    """
    seq = tuple(Region(r) for r in regions)
    if len(seq) < 2:
        raise OrbitError(f"an orbit needs at least two segments, got {len(seq)}")
    allowed = (Region.BELOW, Region.INSIDE, Region.ABOVE) if half_width > 0 else (Region.BELOW, Region.ABOVE)
    for k, r in enumerate(seq):
        nxt = seq[(k + 1) % len(seq)]
        if r not in allowed or nxt == r or (half_width > 0 and abs(int(r) - int(nxt)) != 1):
            raise OrbitError(f"segments {k} ({r.name}) and {(k + 1) % len(seq)} ({nxt.name}) share no edge")
    return seq


class ShootingProblem:
    """The orbit equations of one region sequence (pacopy's problem: residual, Jacobian, parameter
    derivative), and the analysis of a solution.

    Parameters
    ----------
    family : FinFamily
        The fin's region flows against the parameter.
    regions : sequence of Region
        The region of each segment (checked by :func:`check_sequence`).
    """

    def __init__(self, family: FinFamily, regions: Sequence[Region]) -> None:
        self.family = family
        self.regions = check_sequence(regions, family.system.spring().half_width)
        self.m = len(self.regions)
        self.n = family.n_state
        self.index = family.index
        self.size = self.m * (self.n + 1)
        #: edge sign per crossing: +1 when the crossing into segment k goes up (β' > 0)
        self.directions = np.array([self._direction(self.regions[k - 1], self.regions[k]) for k in range(self.m)])
        self._next = (np.arange(self.m) + 1) % self.m
        self._arange = np.arange(self.m)
        self._groups = [(r, np.array([k for k in range(self.m) if self.regions[k] == r]))
                        for r in dict.fromkeys(self.regions)]
        #: without a preload the hinge moment is continuous at the edges: every saltation matrix is I
        self._continuous = family.config.freeplay.preload == 0.0

    @staticmethod
    def _direction(before: Region, after: Region) -> float:
        return 1.0 if int(after) > int(before) else -1.0

    # ---- unknowns ----
    def pack(self, crossings: np.ndarray, times: np.ndarray) -> np.ndarray:
        """y from the ``crossings`` states (m, n) [rad, rad per unit ω0·t] and flight ``times`` (m,) [ω0·t]."""
        return np.concatenate([np.asarray(crossings, dtype=float).ravel(), np.asarray(times, dtype=float)])

    def unpack(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(crossings (m, n), times (m,)) of the unknowns ``y`` (views)."""
        mn = self.m * self.n
        return y[:mn].reshape(self.m, self.n), y[mn:]

    def scale(self, value: float) -> float:
        """The state scale [rad] at the parameter ``value``: the band half width (the system is homogeneous
        in it), or 1e-3 without a band."""
        rs = self.family.at(value)
        width = 0.5 * (rs.upper - rs.lower)
        return width if width > 0 else 1e-3

    # ---- the equations (pacopy's f, jacobian, df_dlmbda) ----
    def linearize(self, y: np.ndarray, value: float, *, parameter: bool = True,
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Residual F(y, p), Jacobian ∂F/∂y and (with ``parameter``) ∂F/∂p, all exact.

        The state rows are divided by the state scale (:meth:`scale`), so that the residual reads in
        band half widths whatever δ is.

        Parameters
        ----------
        y : ndarray, shape (size,)
            Crossing states and flight times (:meth:`pack`).
        value : float
            The parameter p.
        parameter : bool
            Also ∂F/∂p (else None).
        """
        rs = self.family.at(value)
        scale = self.scale(value)
        m, n, i = self.m, self.n, self.index
        x, t = self.unpack(y)
        mn = m * n
        ends = np.empty((m, n))
        phis = np.empty((m, n, n))
        fields = np.empty((m, n))
        dends = np.empty((m, n)) if parameter else None
        for region, idx in self._groups:
            flow = rs.flows[region]
            e, p = flow.flows(x[idx], t[idx])
            ends[idx] = e
            phis[idx] = p
            fields[idx] = e @ flow.a.T + flow.b
            if dends is not None:
                dends[idx] = flow.flow_derivatives(x[idx], t[idx])
        nxt, ar = self._next, self._arange
        edges = np.array([rs.edge(self.regions[k], self.regions[(k + 1) % m]) for k in range(m)])
        f = np.empty(self.size)
        f[:mn] = ((x[nxt] - ends) / scale).ravel()
        f[mn:] = (x[nxt, i] - edges) / scale
        jac = np.zeros((self.size, self.size))
        blocks = jac[:mn, :mn].reshape(m, n, m, n)
        blocks[ar, :, ar, :] = -phis / scale
        blocks[ar, :, nxt, :] += np.eye(n) / scale
        jac[:mn, mn:].reshape(m, n, m)[ar, :, ar] = -fields / scale
        jac[mn + ar, nxt * n + i] = 1.0 / scale
        fp = None
        if dends is not None:
            fp = np.empty(self.size)
            fp[:mn] = (-dends / scale).ravel()
            fp[mn:] = -np.array([rs.edge_rate(self.regions[k], self.regions[(k + 1) % m]) for k in range(m)]) / scale
        return f, jac, fp

    def residual(self, y: np.ndarray, value: float) -> np.ndarray:
        """F(y, p) at the unknowns ``y`` and the parameter ``value`` (states in units of the state scale)."""
        return self.linearize(y, value, parameter=False)[0]

    def jacobian(self, y: np.ndarray, value: float) -> np.ndarray:
        """∂F/∂y at the unknowns ``y`` and the parameter ``value``."""
        return self.linearize(y, value, parameter=False)[1]

    def parameter_derivative(self, y: np.ndarray, value: float) -> np.ndarray:
        """∂F/∂p at the unknowns ``y`` and the parameter ``value``."""
        fp = self.linearize(y, value)[2]
        assert fp is not None
        return fp

    # ---- Newton at a fixed parameter ----
    def solve(self, y0: np.ndarray, value: float, *, max_iterations: int = 40) -> tuple[np.ndarray, float, int]:
        """Newton's method on F(·, p) = 0: (y, residual, iterations).

        Steps that would make a flight time negative are shortened (to half the way to zero).

        Parameters
        ----------
        y0 : ndarray
            The first guess (e.g. a simulation's crossings and the times between them).
        value : float
            The parameter p.
        max_iterations : int
            Iterations before giving up.

        Raises
        ------
        OrbitNotConverged
            No convergence within ``max_iterations``, a singular Jacobian or a non-finite iterate; the
            error carries the residual reached.
        """
        y = np.array(y0, dtype=float)
        scale = self.scale(value)
        res = math.inf
        for it in range(1, max_iterations + 1):
            f, jac, _ = self.linearize(y, value, parameter=False)
            res = float(np.max(np.abs(f)))
            if not math.isfinite(res):
                raise OrbitNotConverged("Newton diverged (non-finite residual)", res, it)
            try:
                step = np.linalg.solve(jac, -f)
            except np.linalg.LinAlgError:
                raise OrbitNotConverged("singular Jacobian of the orbit equations", res, it) from None
            step = self._limit(y, step)
            y = y + step
            if self._small(step, scale):
                self._snap(y, value)
                f = self.residual(y, value)
                res = float(np.max(np.abs(f)))
                if res <= RESIDUAL_TOLERANCE:
                    return y, res, it
        raise OrbitNotConverged(f"no convergence in {max_iterations} Newton iterations", res, max_iterations)

    def _snap(self, y: np.ndarray, value: float) -> None:
        """Put each crossing's β exactly on its edge (Newton leaves it within an ulp), as the stepper lands."""
        rs = self.family.at(value)
        x, _ = self.unpack(y)
        for k in range(self.m):
            x[k, self.index] = rs.edge(self.regions[k - 1], self.regions[k])

    def _limit(self, y: np.ndarray, step: np.ndarray) -> np.ndarray:
        """Shorten a step so that every flight time stays positive."""
        t = y[self.m * self.n:]
        dt = step[self.m * self.n:]
        shrink = dt < -t
        if np.any(shrink):
            factor = float(np.min(-0.5 * t[shrink] / dt[shrink]))
            return step * factor
        return step

    def _small(self, step: np.ndarray, scale: float) -> bool:
        mn = self.m * self.n
        return bool(np.max(np.abs(step[:mn])) <= NEWTON_TOLERANCE * 1e2 * scale
                    and np.max(np.abs(step[mn:])) <= NEWTON_TOLERANCE * 1e2)

    # ---- analysis of a solution ----
    def transitions(self, y: np.ndarray, value: float) -> list[np.ndarray]:
        """e^{A_k t_k} of each segment of the orbit ``y`` at the parameter ``value``."""
        rs = self.family.at(value)
        x, t = self.unpack(y)
        return [rs.flows[self.regions[k]].flow(x[k], float(t[k]))[1] for k in range(self.m)]

    def floquet(self, y: np.ndarray, value: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(monodromy from the first crossing, its n multipliers, the n − 1 non-trivial multipliers) of the
        orbit ``y`` at the parameter ``value``."""
        rs = self.family.at(value)
        x, _ = self.unpack(y)
        phis = self.transitions(y, value)
        monodromy = self.monodromy(rs, x, phis, start=0)
        if not np.all(np.isfinite(monodromy)):
            nan = np.full(self.n, complex(math.nan, math.nan))
            return monodromy, nan, nan[1:]
        return monodromy, _sorted(np.linalg.eigvals(monodromy)), self.section_multipliers(rs, x, phis)

    def checks(self, y: np.ndarray, value: float) -> tuple[np.ndarray, np.ndarray]:
        """(margins, crossing rates) of :class:`Orbit` for the orbit ``y`` at the parameter ``value``: > 0
        everywhere on a valid orbit."""
        rs = self.family.at(value)
        x, t = self.unpack(y)
        i, half = self.index, self.n // 2
        extrema = orbit_extrema([rs.flows[r] for r in self.regions], x, i, t)
        return self._margins(rs, extrema), self.directions * x[:, half + i]

    def _margins(self, rs: RegionSet, extrema: list[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
        margins = np.full(self.m, math.inf)
        for k, (_, values) in enumerate(extrema):
            if values.size:
                lo, hi = self.bounds(rs, self.regions[k])
                margins[k] = float(np.min(np.minimum(values - lo, hi - values)))
        return margins

    def orbit(self, y: np.ndarray, value: float, *, residual: float = math.nan, iterations: int = 0,
              alpha: bool = True) -> Orbit:
        """The :class:`Orbit` of a solution: segment checks, amplitudes, monodromy, multipliers.

        Parameters
        ----------
        y : ndarray
            The solution's unknowns.
        value : float
            The parameter p.
        residual : float
            Its residual, as reported.
        iterations : int
            Newton iterations it took.
        alpha : bool
            Also the amplitude of α (else NaN).
        """
        rs = self.family.at(value)
        x, t = self.unpack(y)
        x, t = x.copy(), t.copy()
        i = self.index
        alpha_index = 0 if i != 0 else 1
        amp_beta = float(np.max(np.abs(x[:, i])))
        amp_alpha = float(np.max(np.abs(x[:, alpha_index]))) if alpha else math.nan
        flows = [rs.flows[r] for r in self.regions]
        beta_extrema = orbit_extrema(flows, x, i, t)
        margins = self._margins(rs, beta_extrema)
        extrema: list[tuple[float, float]] = []
        starts = np.concatenate([[0.0], np.cumsum(t)[:-1]])
        for k, (taus, values) in enumerate(beta_extrema):
            if values.size:
                amp_beta = max(amp_beta, float(np.max(np.abs(values))))
                extrema.extend(zip((starts[k] + taus).tolist(), values.tolist()))
        if alpha:
            for _, values in orbit_extrema(flows, x, alpha_index, t):
                if values.size:
                    amp_alpha = max(amp_alpha, float(np.max(np.abs(values))))
        rates = self.directions * x[:, self.n // 2 + i]
        monodromy, multipliers, section = self.floquet(y, value)
        return Orbit(parameter=float(value), speed=rs.speed, regions=self.regions, crossings=x, times=t,
                     residual=residual, iterations=iterations, monodromy=monodromy, multipliers=multipliers,
                     section_multipliers=section, margins=margins, crossing_rates=rates,
                     amplitude_beta=amp_beta, amplitude_alpha=amp_alpha,
                     extrema_beta=np.array(extrema).reshape(-1, 2))

    @staticmethod
    def bounds(rs: RegionSet, region: Region) -> tuple[float, float]:
        """(lowest, highest) β [rad] the ``region`` allows, with the edges of ``rs``."""
        if region == Region.ABOVE:
            return rs.upper, math.inf
        if region == Region.BELOW:
            return -math.inf, rs.lower
        return rs.lower, rs.upper

    def saltation(self, rs: RegionSet, k: int, x: np.ndarray) -> np.ndarray:
        """The saltation matrix S = I + (f⁺ − f⁻) n̂ᵀ/(n̂ᵀ f⁻), n̂ = e_β: the identity where the hinge moment
        is continuous across the edge.

        Parameters
        ----------
        rs : RegionSet
            The region flows.
        k : int
            The crossing (into segment k).
        x : ndarray
            The state there.
        """
        before, after = self.regions[k - 1], self.regions[k]
        f_minus = rs.flows[before].field(x)
        f_plus = rs.flows[after].field(x)
        jump = f_plus - f_minus
        s = np.eye(self.n)
        # a jump at round-off is a continuous hinge moment (no preload): the identity
        if float(np.max(np.abs(jump))) > 1e-12 * float(np.max(np.abs(f_minus))):
            s[:, self.index] += jump / f_minus[self.index]
        return s

    def monodromy(self, rs: RegionSet, x: np.ndarray, phis: Sequence[np.ndarray], start: int = 0) -> np.ndarray:
        """M = S_start e^{A t} … S_{start+1} e^{A t}: one period from just after a crossing.

        Parameters
        ----------
        rs : RegionSet
            The region flows.
        x : ndarray, shape (m, n)
            The crossing states.
        phis : sequence of ndarray
            e^{A_k t_k} of each segment.
        start : int
            The crossing the period starts after.
        """
        m = self.m
        out = np.eye(self.n)
        for j in range(m):
            k = (start + j) % m
            out = phis[k] @ out
            if not self._continuous:
                out = self.saltation(rs, (k + 1) % m, x[(k + 1) % m]) @ out
        return out

    def section_multipliers(self, rs: RegionSet, x: np.ndarray, phis: Sequence[np.ndarray]) -> np.ndarray:
        """The n − 1 non-trivial multipliers: the Poincaré map on the edge of the most transversal
        crossing, P M restricted to δβ = 0 with P = I − f n̂ᵀ/(n̂ᵀ f) the projection along the flow.

        Parameters
        ----------
        rs : RegionSet
            The region flows.
        x : ndarray, shape (m, n)
            The crossing states.
        phis : sequence of ndarray
            e^{A_k t_k} of each segment.
        """
        n, i = self.n, self.index
        speeds = np.array([abs(rs.flows[self.regions[k]].field(x[k])[i]) for k in range(self.m)])
        k = int(np.argmax(speeds))
        mono = self.monodromy(rs, x, phis, start=k)
        f = rs.flows[self.regions[k]].field(x[k])
        proj = np.eye(n) - np.outer(f, np.eye(n)[i]) / f[i]
        keep = [j for j in range(n) if j != i]
        d = (proj @ mono)[np.ix_(keep, keep)]
        if not np.all(np.isfinite(d)):
            return np.full(n - 1, complex(math.nan, math.nan))
        return _sorted(np.linalg.eigvals(d))


def _sorted(values: np.ndarray) -> np.ndarray:
    """Largest modulus first; ties by the imaginary part (a conjugate pair: + first)."""
    values = np.asarray(values, dtype=complex)
    order = np.lexsort((-values.imag, -np.abs(values)))
    return values[order]
