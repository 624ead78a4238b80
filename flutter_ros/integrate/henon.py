"""The paper's integrator: fixed-step RK4 with Hénon's method landing on the freeplay switching surface.

Hénon (1982, Physica D 5:412) and Conner, Tang, Dowell & Virgin (1997, J. Fluids Struct. 11:89): when
an RK4 step in t changes the sign of the edge distance, go back to x(t_n), take the freeplay
coordinate β as the independent variable (dx/dβ = f/f_β, dt/dβ = 1/f_β) and make one RK4 step of
Δβ = edge − β(t_n); that lands on β = edge and gives the switching time. Then switch region and finish
the step in t. An independent check of :class:`flutter_ros.integrate.exact.ExactStepper`, accurate to O(h⁴);
its tangent map is the RK4 maps' Jacobians with the saltation matrix at each switch, as accurate.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from flutter_ros.integrate.base import PiecewiseDenseOutput, Stepper, saltation_matrix
from flutter_ros.model.config import FinConfig
from flutter_ros.model.freeplay import ABOVE, BELOW, INSIDE, Region
from flutter_ros.model.system import AeroelasticSystem

__all__ = ["HenonRK4Stepper", "HenonError"]

#: how many times a substep may be halved when Hénon's step does not land inside it (grazing)
_MAX_SPLIT_DEPTH = 40


class HenonError(RuntimeError):
    """The switching point cannot be resolved (a grazing contact below the smallest substep)."""


class HenonRK4Stepper(Stepper):
    """Fixed-step RK4 with Hénon's switching-point step, on the :class:`~flutter_ros.integrate.base.Stepper`
    base (its divergence hold included).

    Parameters
    ----------
    config : FinConfig
        Model configuration; its ``freeplay`` section gives the initial offset and half width, and
        (through ``system``) its ``initial`` section the initial state.
    speed_nd : float
        Non-dimensional flight speed V = U∞/(ω0 L).
    step_size : float
        RK4 substep h in units of ω0 t; ``step(dt)`` takes ceil(dt/h) equal substeps.
    divergence_bound : float
        |ξ| [rad] beyond which the response is declared divergent (the base's hold).
    system : AeroelasticSystem, optional
        Prebuilt matrices (to share between steppers).
    """

    def __init__(self, config: FinConfig, speed_nd: float = 0.0, *, step_size: float = 1e-3,
                 divergence_bound: float = math.radians(20.0), system: AeroelasticSystem | None = None) -> None:
        if not (step_size > 0 and math.isfinite(step_size)):
            raise ValueError(f"step_size must be finite and > 0, got {step_size!r}")
        self.step_size = float(step_size)
        self._clock = 0.0
        #: the last step's substeps (t0, duration, x0, x1, region) for the dense output and the tangent map
        self._substeps: list[tuple[float, float, np.ndarray, np.ndarray, Region]] = []
        self._switches_this_step = 0
        super().__init__(config, speed_nd, divergence_bound=divergence_bound, system=system)

    def _forget_last_step(self) -> None:
        self._substeps = []

    # ---- regions ----
    def _edges(self, region: Region) -> tuple[float, ...]:
        """Band edges that bound ``region``."""
        spring = self.spring
        if region == INSIDE:
            return (spring.upper_edge, spring.lower_edge)
        if region == ABOVE:
            return (spring.upper_edge,)
        if region == BELOW:
            return (spring.lower_edge,)
        return ()

    def _crossed_edge(self, region: Region, x_old: np.ndarray, x_new: np.ndarray) -> float | None:
        """The edge whose distance changed sign between x_old and x_new (region's side → other side)."""
        i = self.system.nonlinear_dof
        for edge in self._edges(region):
            d_old, d_new = x_old[i] - edge, x_new[i] - edge
            if d_old * d_new < 0 or (d_old == 0 and d_new != 0 and self._leaves(region, edge, d_new)):
                return edge
        return None

    def _leaves(self, region: Region, edge: float, d_new: float) -> bool:
        """Whether ending at signed distance ``d_new`` from ``edge`` is outside ``region``."""
        if region == INSIDE:
            return d_new > 0 if edge == self.spring.upper_edge else d_new < 0
        return d_new < 0 if region == ABOVE else d_new > 0

    # ---- integration ----
    def _rk4_t(self, region: Region, x: np.ndarray, h: float) -> np.ndarray:
        k1 = self._rhs(region, x)
        k2 = self._rhs(region, x + 0.5 * h * k1)
        k3 = self._rhs(region, x + 0.5 * h * k2)
        k4 = self._rhs(region, x + h * k3)
        return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)

    def _rk4_beta(self, region: Region, x: np.ndarray, d_beta: float, travel: float,
                  ) -> tuple[np.ndarray, float] | None:
        """Hénon's step: one RK4 step of size Δβ on dX/dβ = f/f_β, dt/dβ = 1/f_β. Returns (x*, Δt).

        ``travel`` is the sign of β' across the edge. None when some stage's β' has the other sign (a
        turning point of β inside the step, where β is no admissible independent variable).
        """
        i = self.system.nonlinear_dof

        def g(z: np.ndarray) -> np.ndarray | None:
            f = self._rhs(region, z[:-1])
            rate = f[i]  # dβ/dt = β' = f_β
            if not travel * rate > 0:
                return None
            return np.append(f, 1.0) / rate

        z0 = np.append(x, 0.0)
        k1 = g(z0)
        k2 = None if k1 is None else g(z0 + 0.5 * d_beta * k1)
        k3 = None if k2 is None else g(z0 + 0.5 * d_beta * k2)
        k4 = None if k3 is None else g(z0 + d_beta * k3)
        if k1 is None or k2 is None or k3 is None or k4 is None:
            return None
        z = z0 + (d_beta / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        if not np.all(np.isfinite(z)):
            return None
        return z[:-1], float(z[-1])

    def _landing(self, region: Region, x: np.ndarray, x_new: np.ndarray, edge: float, h: float,
                 ) -> tuple[np.ndarray, float] | None:
        """State on the edge and time after x of the crossing found inside the step x → x_new of size h.

        Hénon's step runs from x(t_n) forward (Conner et al.) or from the trial x(t_n + h) backward
        (Hénon's original form), from whichever end moves faster in β: near a grazing contact the
        other end lies close to a turning point of β, where dt/dβ is singular.
        """
        i, n = self.system.nonlinear_dof, self.system.n_dof
        travel = math.copysign(1.0, x_new[i] - x[i])
        ends = sorted(((x, 0.0), (x_new, h)), key=lambda e: -abs(e[0][n + i]))
        for start, t_start in ends:
            hit = self._rk4_beta(region, start, edge - start[i], travel)
            if hit is None:
                continue
            x_hit, dt = hit
            t_hit = t_start + dt
            if 0.0 < t_hit <= h * (1 + 1e-12):
                return x_hit, min(t_hit, h)
        return None

    def _substep(self, x: np.ndarray, h: float, depth: int = 0) -> np.ndarray:
        """Advance by h from x in ``self.region``, switching (possibly several times) on the way."""
        i = self.system.nonlinear_dof
        remaining = h
        while remaining > 0:
            region = self.region
            x_new = self._rk4_t(region, x, remaining)
            edge = None if region == Region.LINEAR else self._crossed_edge(region, x, x_new)
            if edge is None:
                self._record(x, x_new, remaining, region)
                return x_new
            landing = self._landing(region, x, x_new, edge, remaining)
            if landing is None:
                # β turns round on both sides of the crossing within this step: halve it
                if depth >= _MAX_SPLIT_DEPTH:
                    raise HenonError(f"cannot resolve the switching point near t = {self.t} (grazing contact)")
                x = self._substep(x, 0.5 * remaining, depth + 1)
                return self._substep(x, 0.5 * remaining, depth + 1)
            x_hit, dt_hit = landing
            x_hit[i] = edge
            self._record(x, x_hit, dt_hit, region)
            x = x_hit
            self.region = self._classify(x)
            self._switches_this_step += 1
            remaining = remaining - dt_hit
        return x

    def _record(self, x0: np.ndarray, x1: np.ndarray, duration: float, region: Region) -> None:
        """One completed substep, for the dense output."""
        self._substeps.append((self._clock, duration, x0, x1, region))
        self._clock += duration

    def _step_impl(self, dt: float) -> tuple[np.ndarray, int]:
        """ceil(dt/h) equal RK4 substeps, each switching (possibly several times) on the way."""
        self._switches_this_step = 0
        self._substeps = []
        self._clock = self.t
        n_sub = max(1, math.ceil(dt / self.step_size * (1 - 1e-12)))
        h = dt / n_sub
        x = self._x
        for _ in range(n_sub):
            x = self._substep(x, h)
        return x, self._switches_this_step

    def _dense_impl(self) -> PiecewiseDenseOutput:
        """On each RK4 substep (and each piece of one cut at a switch) the cubic Hermite interpolant of its
        end states and their rates x' = A_r x + b_r in the substep's region (third order, as RK4's own
        interpolant)."""
        # the substeps' own clock sums their lengths; the last one ends at t exactly
        breaks = [sub[0] for sub in self._substeps] + [self.t]
        pieces = [_hermite_piece(t0, t1, x0, x1, self._rhs(region, x0), self._rhs(region, x1))
                  for (t0, _, x0, x1, region), t1 in zip(self._substeps, breaks[1:])]
        return PiecewiseDenseOutput(breaks, pieces)

    def _step_transition(self) -> np.ndarray:
        """The RK4 map's Jacobian P(hA_r) = Σ_{k≤4} (hA_r)^k/k! of each substep (piece) and the saltation
        matrix where the region changes: the exact tangent flow to the integrator's O(h⁴)."""
        index = self.system.nonlinear_dof
        phi = np.eye(self._x.size)
        previous: Region | None = None
        for _, duration, x0, _, region in self._substeps:
            if previous is not None and region != previous:
                phi = saltation_matrix(self._rhs(previous, x0), self._rhs(region, x0), index) @ phi
            phi = _rk4_jacobian(self.matrices(region)[0], duration) @ phi
            previous = region
        return phi


def _rk4_jacobian(a: np.ndarray, h: float) -> np.ndarray:
    """∂x1/∂x0 of one classical RK4 step of length h on x' = A x + b: I + hA + (hA)²/2 + (hA)³/6 + (hA)⁴/24."""
    ha = h * a
    out = np.eye(a.shape[0]) + ha / 4.0
    for k in (3.0, 2.0, 1.0):
        out = np.eye(a.shape[0]) + (ha @ out) / k
    return out


def _hermite_piece(t0: float, t1: float, x0: np.ndarray, x1: np.ndarray, rate0: np.ndarray, rate1: np.ndarray,
                   ) -> Callable[[float], np.ndarray]:
    """The cubic Hermite interpolant on [t0, t1] of the end states and rates."""
    length = t1 - t0

    def state(t: float) -> np.ndarray:
        if length <= 0.0:
            return x1.copy()
        u = (t - t0) / length
        h00 = (1 + 2 * u) * (1 - u) ** 2
        h10 = u * (1 - u) ** 2
        h01 = u * u * (3 - 2 * u)
        h11 = u * u * (u - 1)
        return h00 * x0 + h10 * length * rate0 + h01 * x1 + h11 * length * rate1

    return state
