"""The paper's integrator: fixed-step RK4 with Hénon's method landing on the freeplay switching surface.

Hénon (1982, Physica D 5:412) and Conner, Tang, Dowell & Virgin (1997, J. Fluids Struct. 11:89): when
an RK4 step in t changes the sign of the edge distance, go back to x(t_n), take the freeplay
coordinate β as the independent variable (dx/dβ = f/f_β, dt/dβ = 1/f_β) and make one RK4 step of
Δβ = edge − β(t_n); that lands on β = edge and gives the switching time. Then switch region and finish
the step in t. An independent check of :class:`flutter_ros.integrate.exact.ExactStepper`, accurate to O(h⁴).
"""

from __future__ import annotations

import math

import numpy as np

from flutter_ros.model.config import FinConfig
from flutter_ros.model.freeplay import ABOVE, BELOW, INSIDE, PiecewiseLinearSpring
from flutter_ros.model.system import LINEAR, AeroelasticSystem

__all__ = ["HenonRK4Stepper", "HenonError"]

#: how many times a substep may be halved when Hénon's step does not land inside it (grazing)
_MAX_SPLIT_DEPTH = 40


class HenonError(RuntimeError):
    """The switching point cannot be resolved (a grazing contact below the smallest substep)."""


class HenonRK4Stepper:
    """Fixed-step RK4 with Hénon's switching-point step; same surface as ``ExactStepper`` where sensible.

    Parameters
    ----------
    config : FinConfig
        Model configuration; its ``initial`` section gives the initial state.
    speed : float
        Non-dimensional flight speed V = U∞/(ω0 L).
    step_size : float
        RK4 substep h in units of ω0 t; ``step(dt)`` takes ceil(dt/h) equal substeps.
    system : AeroelasticSystem, optional
        Prebuilt matrices (to share between steppers).
    """

    def __init__(self, config: FinConfig, speed: float = 0.0, *, step_size: float = 1e-3,
                 system: AeroelasticSystem | None = None) -> None:
        if not (step_size > 0 and math.isfinite(step_size)):
            raise ValueError(f"step_size must be finite and > 0, got {step_size!r}")
        self.system = system if system is not None else AeroelasticSystem(config)
        self.config = config
        self.step_size = float(step_size)
        self._speed = float(speed)
        self._offset = config.freeplay.offset
        self._half_width = config.freeplay.half_width
        self._matrices: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self.reset()

    # ---- state ----
    def reset(self) -> None:
        """Back to the configuration's initial conditions at t = 0."""
        self._x = self.system.initial_state()
        self.t = 0.0
        self.switch_count = 0
        self._switches_this_step = 0
        self.region = self._classify(self._x)

    @property
    def state(self) -> np.ndarray:
        """[ξ..., ξ'...]: for the paper's modes [α, β, α', β'] (rad, rad per unit ω0 t). A copy."""
        return self._x.copy()

    def set_state(self, x: np.ndarray, t: float | None = None) -> None:
        x = np.asarray(x, dtype=float)
        if x.shape != self._x.shape or not np.all(np.isfinite(x)):
            raise ValueError(f"state must be {self._x.shape} finite, got {x!r}")
        self._x = x.copy()
        if t is not None:
            self.t = float(t)
        self.region = self._classify(self._x)

    @property
    def speed(self) -> float:
        return self._speed

    @property
    def offset(self) -> float:
        return self._offset

    def set_speed(self, speed: float) -> None:
        """New non-dimensional speed from the next step."""
        if not math.isfinite(speed) or speed < 0:
            raise ValueError(f"speed must be finite and >= 0, got {speed!r}")
        self._speed = float(speed)
        self._matrices.clear()

    def set_offset(self, offset: float) -> None:
        """Actuator offset [rad] (centre of the band) from the next step."""
        if not math.isfinite(offset):
            raise ValueError(f"offset must be finite, got {offset!r}")
        self._offset = float(offset)
        self._matrices.clear()
        self.region = self._classify(self._x)

    @property
    def spring(self) -> PiecewiseLinearSpring:
        return self.system.spring(self._offset, self._half_width)

    # ---- regions ----
    def matrices(self, region: int) -> tuple[np.ndarray, np.ndarray]:
        """(A_r, b_r) of x' = A_r x + b_r in ``region``."""
        ab = self._matrices.get(region)
        if ab is None:
            ab = self._matrices[region] = self.system.state_space(self._speed, region, self.spring)
        return ab

    def _rhs(self, region: int, x: np.ndarray) -> np.ndarray:
        a, b = self.matrices(region)
        return a @ x + b

    def _classify(self, x: np.ndarray) -> int:
        """Region of x. Exactly on an edge: where β' points; at β' = 0 where the outside region's
        acceleration points; inside on a tie (the rule of ``ExactStepper``)."""
        if not self.config.freeplay.enabled:
            return LINEAR
        sp = self.spring
        i, n = sp.dof, self.system.n_dof
        return sp.start_region(x[i], x[n + i], lambda region: self._rhs(region, x)[n + i])

    def _edges(self, region: int) -> tuple[float, ...]:
        """Band edges that bound ``region``."""
        sp = self.spring
        if region == INSIDE:
            return (sp.upper_edge, sp.lower_edge)
        if region == ABOVE:
            return (sp.upper_edge,)
        if region == BELOW:
            return (sp.lower_edge,)
        return ()

    def _crossed_edge(self, region: int, x_old: np.ndarray, x_new: np.ndarray) -> float | None:
        """The edge whose distance changed sign between x_old and x_new (region's side → other side)."""
        i = self.system.nonlinear_dof
        for edge in self._edges(region):
            d_old, d_new = x_old[i] - edge, x_new[i] - edge
            if d_old * d_new < 0 or (d_old == 0 and d_new != 0 and self._leaves(region, edge, d_new)):
                return edge
        return None

    def _leaves(self, region: int, edge: float, d_new: float) -> bool:
        """Whether ending at signed distance ``d_new`` from ``edge`` is outside ``region``."""
        sp = self.spring
        if region == INSIDE:
            return d_new > 0 if edge == sp.upper_edge else d_new < 0
        return d_new < 0 if region == ABOVE else d_new > 0

    # ---- integration ----
    def _rk4_t(self, region: int, x: np.ndarray, h: float) -> np.ndarray:
        k1 = self._rhs(region, x)
        k2 = self._rhs(region, x + 0.5 * h * k1)
        k3 = self._rhs(region, x + 0.5 * h * k2)
        k4 = self._rhs(region, x + h * k3)
        return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)

    def _rk4_beta(self, region: int, x: np.ndarray, d_beta: float, travel: float,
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
        if k4 is None:
            return None
        z = z0 + (d_beta / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        if not np.all(np.isfinite(z)):
            return None
        return z[:-1], float(z[-1])

    def _landing(self, region: int, x: np.ndarray, x_new: np.ndarray, edge: float, h: float,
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
            edge = None if region == LINEAR else self._crossed_edge(region, x, x_new)
            if edge is None:
                return x_new
            landing = self._landing(region, x, x_new, edge, remaining)
            if landing is None:
                # β turns round on both sides of the crossing within this step: halve it
                if depth >= _MAX_SPLIT_DEPTH:
                    raise HenonError(f"cannot resolve the switching point near t = {self.t} (grazing contact)")
                x = self._substep(x, 0.5 * remaining, depth + 1)
                return self._substep(x, 0.5 * remaining, depth + 1)
            x, dt_hit = landing
            x[i] = edge
            self.region = self._classify(x)
            self.switch_count += 1
            self._switches_this_step += 1
            remaining = remaining - dt_hit
        return x

    def step(self, dt: float) -> int:
        """Advance by dt (non-dimensional, ≥ 0) in ceil(dt/h) equal RK4 substeps; returns the switches taken."""
        if not (dt >= 0 and math.isfinite(dt)):
            raise ValueError(f"dt must be finite and >= 0, got {dt!r}")
        self._switches_this_step = 0
        if dt == 0:
            return 0
        n_sub = max(1, math.ceil(dt / self.step_size * (1 - 1e-12)))
        h = dt / n_sub
        x = self._x
        for _ in range(n_sub):
            x = self._substep(x, h)
        self._x = x
        self.t += dt
        return self._switches_this_step
