"""Orbits of the default fin for the tests: from a simulation (the exact stepper past its transient), so
that no test starts from numbers the solver produced itself."""

from __future__ import annotations

import math
from functools import cache

import numpy as np

from flutter_ros.integrate.exact import ExactStepper
from flutter_ros.model.config import FinConfig
from flutter_ros.studies.orbits import FinFamily, Orbit, ShootingProblem
from flutter_ros.studies.orbits.starts import start_from_state

DELTA = math.radians(0.1)


@cache
def family(half_width: float = DELTA) -> FinFamily:
    """The default fin (Table 1) continued in speed, with the band half width ``half_width`` [rad]."""
    cfg = FinConfig() if half_width == DELTA else FinConfig().replace_dotted(**{"freeplay.half_width": half_width})
    return FinFamily(cfg)


def simulated_state(speed: float, initial: tuple[float, float] = (0.0, DELTA), duration: float = 300.0,
                    half_width: float = DELTA) -> np.ndarray:
    """The exact stepper's state after ``duration`` from (α, β) = ``initial`` at rest."""
    fam = family(half_width)
    stepper = ExactStepper(fam.config, speed, system=fam.system)
    x0 = np.zeros(fam.n_state)
    x0[0], x0[1] = initial
    stepper.set_state(x0, 0.0)
    for _ in range(int(duration / 0.1)):
        stepper.step(0.1)
    return stepper.state


@cache
def simulated_orbit(speed: float, initial: tuple[float, float] = (0.0, DELTA)) -> Orbit:
    """The stable orbit a simulation from ``initial`` reaches at ``speed``, solved by Newton."""
    start = start_from_state(family(), speed, simulated_state(speed, initial))
    assert start.orbit is not None, (start.outcome, start.residual, start.message)
    return start.orbit


def problem_of(orbit: Orbit, half_width: float = DELTA) -> ShootingProblem:
    """The shooting problem of an orbit's sequence."""
    return ShootingProblem(family(half_width), orbit.regions)


def unknowns(orbit: Orbit) -> np.ndarray:
    """y = (crossings, times) of an orbit."""
    return np.concatenate([orbit.crossings.ravel(), orbit.times])
