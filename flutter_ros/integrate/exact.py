"""Exact propagation of the piecewise-linear aeroelastic system across freeplay switches.

In each region x' = A x + b is linear and solved in closed form (:mod:`flutter_ros.integrate.propagator`).
A switch is the first τ at which the freeplay coordinate reaches a band edge, found to round-off on the
analytic solution (:mod:`flutter_ros.integrate.switching`); steps without a switch go through one
precomputed transition matrix (:mod:`flutter_ros.integrate.step_table`). The stepper lands on the edge,
switches region and continues, any number of times per step. It follows the stepper contract of
:mod:`flutter_ros.integrate.contract`.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from flutter_ros.integrate.contract import Conditions, PiecewiseDenseOutput, SingleTrajectoryState, StepperStatus
from flutter_ros.integrate.propagator import RegionPropagator
from flutter_ros.integrate.step_table import StepTable
from flutter_ros.integrate.switching import first_exit
from flutter_ros.model.config import FinConfig
from flutter_ros.model.freeplay import Guard, PiecewiseLinearSpring, Region
from flutter_ros.model.system import AeroelasticSystem

__all__ = ["ExactStepper", "StepperError"]

_MAX_SWITCHES_PER_STEP = 100_000


class StepperError(RuntimeError):
    """The stepper cannot continue (for example a sliding motion on a band edge with preload)."""


class ExactStepper(SingleTrajectoryState):
    """Stateful exact stepper (the contract of :class:`~flutter_ros.integrate.contract.Stepper`, after
    :class:`scipy.integrate.OdeSolver`): ``step(dt)`` takes any number of switches.

    Parameters
    ----------
    config : FinConfig
        Model configuration; its ``freeplay`` section gives the initial offset and half width, and
        (through ``system``) its ``initial`` section the initial state.
    speed_nd : float
        Non-dimensional flight speed V = U∞/(ω0 L).
    divergence_bound : float
        |ξ| [rad] beyond which the response is declared divergent: the last state inside the bound
        (the start of the step that crossed it) is then held, never inf/NaN, until :meth:`reset` or
        a lower speed.
    system : AeroelasticSystem, optional
        Prebuilt matrices (to share between steppers).
    """

    def __init__(self, config: FinConfig, speed_nd: float = 0.0, *, divergence_bound: float = math.radians(20.0),
                 system: AeroelasticSystem | None = None) -> None:
        self.system = system if system is not None else AeroelasticSystem(config)
        self.divergence_bound = divergence_bound
        self._freeplay_enabled = config.freeplay.enabled
        self._conditions = Conditions(float(speed_nd), config.freeplay.offset, config.freeplay.half_width)
        self._cache: dict[Region, RegionPropagator] = {}
        #: propagators at the current speed, whose A is reused when only the band moves (A does not depend on
        #: the offset or the half width)
        self._by_speed: dict[Region, RegionPropagator] = {}
        self._steps_at_offset = 2  # steps since the offset last moved (< 2: moving, e.g. an actuator; no tables)
        self._step_tables: dict[Region, list[StepTable]] = {}
        self._last_dt: float | None = None
        #: the fast path for steps without a switch (see :class:`StepTable`); off only in tests
        self.fast_path = True
        self._invalidate()
        self.reset()

    # ---- state ----
    def reset(self) -> None:
        """Back to the configuration's initial conditions at t = 0 (the live conditions stay)."""
        self._x = self.system.initial_state()
        self.t = 0.0
        self.t_old = 0.0
        self._pieces: list[tuple[float, RegionPropagator, np.ndarray]] = []
        self.switch_count = 0
        self._status = StepperStatus.RUNNING
        self._diverged_speed = math.inf
        self.region = self._classify(self._x)

    def _forget_last_step(self) -> None:
        self._pieces = []

    @property
    def status(self) -> StepperStatus:
        """RUNNING, or DIVERGED while the last state inside the divergence bound is held."""
        return self._status

    def set_status(self, status: StepperStatus) -> None:
        """Impose a status from outside (a batch stepper that delegates a trajectory to this one holds
        the divergence itself): DIVERGED holds the current state, RUNNING releases it."""
        self._status = StepperStatus(status)
        if self._status is StepperStatus.RUNNING:
            self._diverged_speed = math.inf

    @property
    def diverged(self) -> bool:
        """``status is StepperStatus.DIVERGED``."""
        return self._status is StepperStatus.DIVERGED

    @property
    def conditions(self) -> Conditions:
        """The live speed, offset and half width (the only copy: change them with :meth:`set_conditions`)."""
        return self._conditions

    def set_conditions(self, *, speed_nd: float | None = None, offset: float | None = None,
                       half_width: float | None = None) -> Conditions:
        """New conditions from the next step (None keeps one); returns them. Invalid values raise
        ValueError and change nothing. A speed below the one that diverged clears the divergence.

        Parameters
        ----------
        speed_nd : float, optional
            Non-dimensional speed V = U∞/(ω0 L), ≥ 0.
        offset : float, optional
            Actuator offset, the centre of the band [rad].
        half_width : float, optional
            Freeplay half width δ [rad], ≥ 0.
        """
        new = self._conditions.updated(speed_nd=speed_nd, offset=offset, half_width=half_width)
        old, self._conditions = self._conditions, new
        if new == old:
            return new
        if new.speed_nd != old.speed_nd:
            self._by_speed.clear()
        if new.offset != old.offset:
            self._steps_at_offset = 0
        self._invalidate()
        if new.speed_nd != old.speed_nd and self.diverged and new.speed_nd < self._diverged_speed:
            self._status = StepperStatus.RUNNING
        if (new.offset, new.half_width) != (old.offset, old.half_width):
            self.region = self._classify(self._x)
        return new

    @property
    def spring(self) -> PiecewiseLinearSpring:
        """The freeplay spring at the live offset and half width."""
        return self._spring

    def _invalidate(self) -> None:
        """Speed, offset or band changed: rebuild the spring, its guards and the region propagators."""
        self._cache.clear()
        self._step_tables.clear()
        self._spring = self.system.spring(self._conditions.offset, self._conditions.half_width)
        self._guards: dict[Region, tuple[Guard, ...]] = {
            r: self._spring.guards(r) for r in self.system.regions() if r != Region.LINEAR}

    # ---- region logic ----
    def propagator(self, region: Region) -> RegionPropagator:
        """The closed form of ``region`` at the live conditions (cached)."""
        prop = self._cache.get(region)
        if prop is None:
            a, b = self.system.state_space(self._conditions.speed_nd, region, self.spring)
            known = self._by_speed.get(region)
            if known is not None and np.array_equal(known.a, a):
                prop = known.with_b(b)
            else:
                prop = self._by_speed[region] = RegionPropagator(a, b)
            self._cache[region] = prop
        return prop

    def _classify(self, x: np.ndarray) -> Region:
        """Region of x; exactly on an edge: where the velocity, else the acceleration, points (inside on a tie)."""
        if not self._freeplay_enabled:
            return Region.LINEAR
        index, n_dof = self._spring.dof, self.system.n_dof
        return self._spring.start_region(x[index], x[n_dof + index],
                                         lambda region: self._acceleration(x, region)[index])

    def _acceleration(self, x: np.ndarray, region: Region) -> np.ndarray:
        prop = self.propagator(region)
        return (prop.a @ x + prop.b)[self.system.n_dof:]

    # ---- stepping ----
    def step(self, dt: float) -> int:
        """Advance by dt (non-dimensional, ≥ 0) exactly; returns the number of switches in this step."""
        if not (dt >= 0 and math.isfinite(dt)):
            raise ValueError(f"dt must be finite and >= 0, got {dt!r}")
        t_start = self.t
        t_end = t_start + dt
        self.t_old = t_start
        self._steps_at_offset += 1
        if self.diverged or dt == 0:
            self.t = t_end
            self._pieces = []
            return 0
        x = self._x
        pieces = [(t_start, self.propagator(self.region), x)]
        remaining = dt
        switches = 0
        index = self.system.nonlinear_dof
        linear = not self._freeplay_enabled
        if self.fast_path:
            table = self._step_table(self.region, dt)
            x_fast = None if table is None else table.advance(x, dt)
            if x_fast is not None:
                x = x_fast
                remaining = 0.0
            self._last_dt = dt
        while remaining > 0:
            prop = self.propagator(self.region)
            seg = prop.segment(x, index)
            crossing = None if linear else first_exit(seg, self._guards[self.region], remaining)
            if crossing is None:
                x = seg.state(remaining)
                break
            x = seg.state(crossing.tau)
            x[index] = crossing.guard.edge
            remaining -= crossing.tau
            # the region after landing: the guard's target, unless the flow points straight back
            self.region = self._classify(x)
            pieces.append((t_end - remaining, self.propagator(self.region), x))
            switches += 1
            if switches > _MAX_SWITCHES_PER_STEP:
                raise StepperError(f"more than {_MAX_SWITCHES_PER_STEP} switches in one step at t = {self.t}: "
                                   "sliding on a band edge (preload?)")
        if self._out_of_bounds(x):
            # hold the last state inside the bound (the one this step started from), never inf/NaN
            self._status = StepperStatus.DIVERGED
            self._diverged_speed = self._conditions.speed_nd
            self.region = self._classify(self._x)
            self._pieces = []
        else:
            self._x = x
            self._pieces = pieces
        self.t = t_end
        self.switch_count += switches
        return switches

    def dense_output(self) -> PiecewiseDenseOutput:
        """The state within the last step [``t_old``, ``t``] from the closed form of each region it
        crossed (exact to round-off); a held or zero step gives the constant current state."""
        if not self._pieces:
            held = self._x.copy()
            return PiecewiseDenseOutput([self.t_old, self.t], [lambda t: held.copy()])
        breaks = [start for start, _, _ in self._pieces] + [self.t]
        return PiecewiseDenseOutput(breaks, [_closed_form_piece(prop, x0, t0) for t0, prop, x0 in self._pieces])

    def _out_of_bounds(self, x: np.ndarray) -> bool:
        """A non-finite state, or |ξ| beyond the divergence bound (scalar code: this runs every step)."""
        values = x.tolist()
        n_dof, bound = self.system.n_dof, self.divergence_bound
        return (not all(abs(v) <= bound for v in values[:n_dof])) or not all(math.isfinite(v) for v in values[n_dof:])

    def _step_table(self, region: Region, dt: float) -> StepTable | None:
        """A table of the region that covers dt (within one piece of its own dt, so a real-time node's
        jittering ticks share one), or None for a one-off dt (an overrun tick): a new table is built
        only for the region's first step or a dt that the previous step had too, so that a late tick
        does not pay for a table it will not use again; none either for the first step after the offset moved
        (a moving actuator would pay for one per step). At most three are kept per region."""
        tables = self._step_tables.setdefault(region, [])
        for table in tables:
            if table.covers(dt):
                return table
        if self._steps_at_offset < 2:  # the offset moved before this step (an actuator in motion)
            return None
        last = self._last_dt
        if tables and not (last is not None and abs(dt - last) <= min(self.propagator(region).max_piece, dt)):
            return None
        guards = () if not self._freeplay_enabled else self._guards[region]
        table = StepTable(self.propagator(region), guards, self.system.nonlinear_dof, dt)
        tables.insert(0, table)
        del tables[3:]
        return table

    # ---- outputs (non-dimensional, units m0 L^3 omega0^2) ----
    def support_moment(self, name: str) -> float:
        """Structural moment of DOF ``name``'s own support: the piecewise-linear spring (in the current
        region) on the freeplay DOF, the linear K̂_ii ξ_i on the others."""
        index = self.system.mode_names.index(name)
        if self._freeplay_enabled and index == self.system.nonlinear_dof:
            return float(self.spring.moment(self._x[index], self.region))
        return float(self.system.support[index, index] * self._x[index])

    def hinge_moment(self) -> float:
        """Structural moment through the actuator: the fin root spring's moment on β."""
        return self.support_moment("beta")

    def pitch_moment(self) -> float:
        """Structural pitch-support moment (K̂_α α, or the band's spring if the freeplay is on α)."""
        return self.support_moment("alpha")

    def acceleration(self) -> np.ndarray:
        """ξ'' of the current state in the current region."""
        return self._acceleration(self._x, self.region)

    def aero_hinge_moment(self) -> float:
        """Aerodynamic generalized force on the freeplay DOF, Q/(m0 L³ ω0²)."""
        q = self.system.aero_generalized_force(self._conditions.speed_nd, self._x, self.acceleration())
        return float(q[self.system.nonlinear_dof])


def _closed_form_piece(prop: RegionPropagator, x0: np.ndarray, t0: float) -> Callable[[float], np.ndarray]:
    """The state at absolute time t of the trajectory that leaves x0 at t0 in ``prop``'s region."""
    return lambda t: prop.propagate(x0, t - t0)
