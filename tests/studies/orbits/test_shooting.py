"""Periodic orbits from multi-segment shooting checked by the exact stepper: one period returns to the
start, the monodromy is the flow's derivative over a period, the trivial multiplier is 1, and neighbours
converge to a stable orbit (depart from an unstable one) at the rate of the largest non-trivial multiplier."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flutter_ros.integrate.exact import ExactStepper
from flutter_ros.model.freeplay import Region
from flutter_ros.studies.orbits import OrbitError, OrbitNotConverged, ShootingProblem
from flutter_ros.studies.orbits.shooting import RESIDUAL_TOLERANCE, check_sequence
from flutter_ros.studies.orbits.starts import crossings_of
from tests.studies.orbits.helpers import DELTA, family, problem_of, simulated_orbit, unknowns

#: speeds of LCO₁ (symmetric, a complex pair), LCO₂ (asymmetric, real multipliers) and the near-sinusoidal
#: orbit of the upper speeds
SPEEDS = (25.0, 60.0, 100.0)


@pytest.mark.parametrize("speed", SPEEDS)
def test_newton_converges_from_the_simulated_crossings(speed: float) -> None:
    orbit = simulated_orbit(speed)
    assert orbit.residual <= RESIDUAL_TOLERANCE
    assert orbit.valid and orbit.stable
    assert math.isclose(orbit.speed, speed)


@pytest.mark.parametrize("speed", SPEEDS)
def test_one_period_of_the_exact_stepper_returns_to_the_start(speed: float) -> None:
    orbit = simulated_orbit(speed)
    fam = family()
    stepper = ExactStepper(fam.config, speed, system=fam.system)
    stepper.set_state(orbit.crossings[0].copy(), 0.0)
    stepper.step(orbit.period)
    scale = float(np.max(np.abs(orbit.crossings[0])))
    assert np.max(np.abs(stepper.state - orbit.crossings[0])) <= 1e-9 * scale


@pytest.mark.parametrize("speed", SPEEDS)
def test_trivial_multiplier_and_the_section_map(speed: float) -> None:
    """One multiplier of the monodromy is 1 (the flow direction, an eigenvector: M f = f); the other three
    are the eigenvalues of the Poincaré map on an edge, computed separately."""
    orbit = simulated_orbit(speed)
    assert abs(orbit.trivial_multiplier - 1.0) <= 1e-8
    f = family().at(speed).flows[orbit.regions[0]].field(orbit.crossings[0])
    assert np.allclose(orbit.monodromy @ f, f, rtol=1e-8, atol=1e-10 * np.max(np.abs(f)))
    rest = sorted(np.delete(orbit.multipliers, np.argmin(np.abs(orbit.multipliers - 1.0))),
                  key=lambda z: (abs(z), z.imag))
    assert np.allclose(rest, sorted(orbit.section_multipliers, key=lambda z: (abs(z), z.imag)), rtol=1e-8, atol=1e-10)


@pytest.mark.parametrize("speed", SPEEDS)
def test_monodromy_is_the_derivative_of_the_exact_flow_over_a_period(speed: float) -> None:
    """M = ∏ S_k e^{A_k t_k} (S = I: no preload) against central differences of the exact stepper's
    state after one period — an independent route (the stepper's own crossing search)."""
    orbit = simulated_orbit(speed)
    fam = family()
    derivative = np.zeros((4, 4))
    for j in range(4):
        h = 1e-6 * (DELTA if j < 2 else 10 * DELTA)
        ends = []
        for sign in (1.0, -1.0):
            stepper = ExactStepper(fam.config, speed, system=fam.system)
            x0 = orbit.crossings[0].copy()
            x0[j] += sign * h
            stepper.set_state(x0, 0.0)
            stepper.step(orbit.period)
            ends.append(stepper.state)
        derivative[:, j] = (ends[0] - ends[1]) / (2 * h)
    assert np.max(np.abs(derivative - orbit.monodromy)) <= 1e-4 * np.max(np.abs(orbit.monodromy))


@pytest.mark.parametrize("speed", SPEEDS)
def test_monodromy_is_the_exact_steppers_tangent_flow(speed: float) -> None:
    """The same monodromy from the exact stepper's own tangent flow (its region exponentials and saltation
    matrices over one period from the first crossing): the stepper's implementation, not this one."""
    orbit = simulated_orbit(speed)
    fam = family()
    stepper = ExactStepper(fam.config, speed, system=fam.system)
    stepper.set_state(orbit.crossings[0].copy(), 0.0)
    stepper.start_tangent()
    stepper.step(orbit.period)
    assert np.allclose(stepper.jacobian(), orbit.monodromy, rtol=1e-8, atol=1e-9 * np.max(np.abs(orbit.monodromy)))


def _returns(speed: float, x0: np.ndarray, orbit, count: int) -> np.ndarray:
    """Distances [band half widths] from the orbit's first crossing of the exact stepper's returns to it,
    from ``x0``: in each period the crossing of the same edge in the same direction nearest one period on."""
    fam = family()
    stepper = ExactStepper(fam.config, speed, system=fam.system)
    stepper.set_state(x0, 0.0)
    times, states = crossings_of(stepper, orbit.period * (count + 0.5), 10 ** 6)
    i, n = fam.index, fam.n_state // 2
    target = orbit.crossings[0]
    same = np.array([abs(x[i] - target[i]) <= 1e-15 and np.sign(x[n + i]) == np.sign(target[n + i]) for x in states])
    out = []
    for k in range(1, count + 1):
        near = np.flatnonzero(same & (np.abs(times - k * orbit.period) < 0.25 * orbit.period))
        if near.size == 0:  # gone: the neighbour of an unstable orbit has left it
            break
        best = near[np.argmin(np.abs(times[near] - k * orbit.period))]
        out.append(np.max(np.abs(states[best] - target)) / DELTA)
    return np.array(out)


@pytest.mark.parametrize("speed", [25.0, 60.0])
def test_a_neighbour_of_a_stable_orbit_converges_at_the_largest_multiplier(speed: float) -> None:
    orbit = simulated_orbit(speed)
    rate = abs(orbit.largest_multiplier())
    x0 = orbit.crossings[0].copy()
    x0[[0, 2, 3]] += 1e-3 * DELTA * np.array([1.0, 7.0, -5.0])
    d = _returns(speed, x0, orbit, 24)
    k0, k1 = 6, 22
    assert (d[k1] / d[k0]) ** (1.0 / (k1 - k0)) == pytest.approx(rate, rel=0.03)


def test_a_neighbour_of_an_unstable_orbit_departs_at_its_multiplier() -> None:
    """The symmetric orbit (IAIB) below its pitchfork at V ≈ 69 is a saddle: one real multiplier > 1."""
    from flutter_ros.studies.orbits.tracing import Seed, TraceSettings, trace_branch

    stable = simulated_orbit(100.0)
    trace = trace_branch(family(), Seed(stable.regions, unknowns(stable), 100.0, None, "test"),
                         TraceSettings(low=60.0, high=100.0), -1.0)
    orbit = [o for p in trace.pieces for o in p.orbits if o.speed <= 60.0 + 1e-9][0]
    prob = problem_of(orbit)
    y, residual, _ = prob.solve(unknowns(orbit), 60.0)
    orbit = prob.orbit(y, 60.0, residual=residual)
    mu = orbit.largest_multiplier()
    assert abs(mu) > 1.0 and mu.imag == 0.0
    x0 = orbit.crossings[0].copy()
    x0[[0, 2, 3]] += 1e-9 * DELTA * np.array([1.0, 3.0, 2.0])
    d = _returns(60.0, x0, orbit, 60)
    window = [k for k in range(len(d)) if 1e-7 < d[k] < 1e-3]
    k0, k1 = window[0], window[-1]
    assert k1 - k0 >= 5
    assert (d[k1] / d[k0]) ** (1.0 / (k1 - k0)) == pytest.approx(abs(mu), rel=0.03)


def test_a_start_that_does_not_converge_keeps_its_residual() -> None:
    orbit = simulated_orbit(25.0)
    prob = problem_of(orbit)
    y = unknowns(orbit).copy()
    y[-len(orbit.times):] *= 3.0  # flight times far off
    with pytest.raises(OrbitNotConverged) as info:
        prob.solve(y, 25.0, max_iterations=3)
    assert info.value.residual > RESIDUAL_TOLERANCE and info.value.iterations == 3


def test_sequences_must_share_edges() -> None:
    with pytest.raises(OrbitError):
        check_sequence([Region.ABOVE, Region.BELOW], DELTA)
    with pytest.raises(OrbitError):
        check_sequence([Region.ABOVE], DELTA)
    with pytest.raises(OrbitError):
        ShootingProblem(family(), [Region.INSIDE, Region.INSIDE])
    assert check_sequence([Region.ABOVE, Region.BELOW], 0.0) == (Region.ABOVE, Region.BELOW)
