"""Exact propagation of the piecewise-linear aeroelastic system across freeplay switches.

In each region x' = A x + b is linear and solved in closed form (:mod:`flutter_ros.integrate.propagator`).
A switch is the first τ at which the freeplay coordinate reaches a band edge, found to round-off on the
analytic solution (:mod:`flutter_ros.integrate.switching`); steps without a switch go through one
precomputed transition matrix (:mod:`flutter_ros.integrate.step_table`). The stepper lands on the edge,
switches region and continues, any number of times per step. The tangent map of a step is the
product of the region exponentials and of the saltation matrices at its switches.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from flutter_ros.integrate.base import (
    PiecewiseDenseOutput,
    StepConditions,
    Stepper,
    StepperError,
    saltation_matrix,
)
from flutter_ros.integrate.propagator import RegionPropagator
from flutter_ros.integrate.step_table import StepTable
from flutter_ros.integrate.switching import first_exit
from flutter_ros.model.config import FinConfig
from flutter_ros.model.freeplay import Region
from flutter_ros.model.system import AeroelasticSystem

__all__ = ["ExactStepper", "StepperError"]

_MAX_SWITCHES_PER_STEP = 100_000


class ExactStepper(Stepper):
    """The exact piecewise-linear stepper, on the :class:`~flutter_ros.integrate.base.Stepper` base (after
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
        self._cache: dict[Region, RegionPropagator] = {}
        #: propagators at the current speed, whose A is reused when only the band moves (A does not depend on
        #: the offset, the half width or the preload: only b does)
        self._by_speed: dict[Region, RegionPropagator] = {}
        #: step tables at the current speed, re-bound to a moved band's b on their next use
        self._step_tables: dict[Region, list[StepTable]] = {}
        self._speed_just_changed = False  # no table is built in the first step at a new speed
        self._last_dt: float | None = None
        #: the last step's pieces (start t̂, region propagator, start state) and their durations (t̂)
        self._pieces: list[tuple[float, RegionPropagator, np.ndarray]] = []
        self._durations: list[float] = []
        #: the fast path for steps without a switch (see :class:`StepTable`); off only in tests
        self.fast_path = True
        super().__init__(config, speed_nd, divergence_bound=divergence_bound, system=system)

    def _forget_last_step(self) -> None:
        self._pieces = []

    def _conditions_changed(self, old: StepConditions, new: StepConditions) -> None:
        if new.speed_nd != old.speed_nd:
            self._by_speed.clear()
            self._step_tables.clear()
            self._speed_just_changed = True
        self._cache.clear()

    # ---- region logic ----
    def propagator(self, region: Region) -> RegionPropagator:
        """The closed form of ``region`` at the live conditions (cached).

        Parameters
        ----------
        region : Region
            The freeplay region (LINEAR for the system without freeplay).
        """
        prop = self._cache.get(region)
        if prop is None:
            known = self._by_speed.get(region)
            if known is not None:  # the band moved: the same A, a new b
                prop = known.with_b(self.system.forcing(region, self._spring))
            else:
                a, b = self.system.state_space(self._conditions.speed_nd, region, self._spring)
                prop = self._by_speed[region] = RegionPropagator(a, b)
            self._cache[region] = prop
        return prop

    def matrices(self, region: Region) -> tuple[np.ndarray, np.ndarray]:
        """(A_r, b_r) of x' = A_r x + b_r in ``region`` (the propagator's own).

        Parameters
        ----------
        region : Region
            The freeplay region (LINEAR for the system without freeplay).
        """
        prop = self.propagator(region)
        return prop.a, prop.b

    # ---- stepping ----
    def _step_impl(self, dt: float) -> tuple[np.ndarray, int]:
        t_end = self.t + dt
        x = self._x
        pieces = [(self.t, self.propagator(self.region), x)]
        durations: list[float] = []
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
            self._speed_just_changed = False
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
            durations.append(crossing.tau)
            # the region after landing: the guard's target, unless the flow points straight back
            self.region = self._classify(x)
            pieces.append((t_end - remaining, self.propagator(self.region), x))
            switches += 1
            if switches > _MAX_SWITCHES_PER_STEP:
                raise StepperError(f"more than {_MAX_SWITCHES_PER_STEP} switches in one step at t = {self.t}: "
                                   "sliding on a band edge (preload?)")
        durations.append(remaining if durations else dt)
        self._pieces = pieces
        self._durations = durations
        return x, switches

    def _dense_impl(self) -> PiecewiseDenseOutput:
        """The state within the last step from the closed form of each region it crossed (exact to round-off)."""
        breaks = [start for start, _, _ in self._pieces] + [self.t]
        return PiecewiseDenseOutput(breaks, [_closed_form_piece(prop, x0, t0) for t0, prop, x0 in self._pieces])

    def _step_transition(self) -> np.ndarray:
        """e^{A_r τ} of each piece and the saltation matrix at each landing, multiplied in order."""
        index = self.system.nonlinear_dof
        phi = self._pieces[0][1].transition(self._durations[0])
        for (_, before, _), (_, after, x), tau in zip(self._pieces, self._pieces[1:], self._durations[1:]):
            jump = saltation_matrix(before.a @ x + before.b, after.a @ x + after.b, index)
            phi = after.transition(tau) @ (jump @ phi)
        return phi

    def _step_table(self, region: Region, dt: float) -> StepTable | None:
        """A table of the region that covers dt (within one piece of its own dt, so a real-time node's
        jittering ticks share one), or None for a one-off dt (an overrun tick): a new table is built
        only for the region's first step at this speed or a dt that the previous step had too, so that a late
        tick does not pay for a table it will not use again; none in the first step after a speed change (the
        tick that shows a speed command takes the switch-by-switch path, 0.03-0.04 ms, rather than build one,
        about 0.1 ms, and the next step builds it). A table made before the band moved is re-bound
        to the new b (:meth:`StepTable.rebind`: one product, not the exponentials). At most three are kept
        per region."""
        tables = self._step_tables.setdefault(region, [])
        prop = self.propagator(region)
        guards = () if not self._freeplay_enabled else self._guards[region]
        for k, table in enumerate(tables):
            if table.covers(dt):
                if table.prop is not prop:
                    table = tables[k] = table.rebind(prop, guards)
                return table
        last = self._last_dt
        if tables and not (last is not None and abs(dt - last) <= min(prop.max_piece, dt)):
            return None
        if self._speed_just_changed:  # the step that shows a speed command: the exact path, the table next step
            return None
        table = StepTable(prop, guards, self.system.nonlinear_dof, dt)
        tables.insert(0, table)
        del tables[3:]
        return table


def _closed_form_piece(prop: RegionPropagator, x0: np.ndarray, t0: float) -> Callable[[float], np.ndarray]:
    """The state at absolute time t of the trajectory that leaves x0 at t0 in ``prop``'s region."""
    return lambda t: prop.propagate(x0, t - t0)
