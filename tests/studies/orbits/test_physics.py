"""Checks from the physics: homogeneity in the band half width, the describing-function (equivalent
stiffness) amplitude near flutter, and the multipliers at the special points the continuation locates."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from flutter_ros.studies.flutter import flutter_point
from flutter_ros.studies.orbits import BifurcationKind
from flutter_ros.studies.orbits.tracing import Seed, TraceSettings, trace_branch
from tests.studies.orbits.helpers import DELTA, family, problem_of, simulated_orbit, unknowns


def _doubled(speed: float):
    """The orbit of :func:`simulated_orbit` solved again with the band twice as wide, from its states doubled."""
    orbit = simulated_orbit(speed)
    prob = problem_of(orbit, 2 * DELTA)
    y0 = unknowns(orbit)
    y0[: orbit.crossings.size] *= 2.0
    y, residual, _ = prob.solve(y0, speed)
    return orbit, prob.orbit(y, speed, residual=residual)


@pytest.mark.parametrize("speed", [25.0, 60.0, 100.0])
def test_doubling_the_band_doubles_the_orbit(speed: float) -> None:
    """With no preload and no offset, (x, δ) → (2x, 2δ) maps orbits to orbits: amplitudes double, periods
    and multipliers do not change."""
    orbit, wide = _doubled(speed)
    assert wide.regions == orbit.regions
    assert np.allclose(wide.crossings, 2 * orbit.crossings, rtol=1e-9, atol=1e-9 * 2 * DELTA)
    assert np.allclose(wide.times, orbit.times, rtol=1e-9, atol=0)
    assert wide.amplitude_beta == pytest.approx(2 * orbit.amplitude_beta, rel=1e-9)
    assert wide.amplitude_alpha == pytest.approx(2 * orbit.amplitude_alpha, rel=1e-9)
    assert np.allclose(wide.multipliers, orbit.multipliers, rtol=1e-9, atol=1e-9)


def test_doubling_the_band_leaves_the_bifurcation_speeds() -> None:
    """LCO₁'s branch, followed over 10-70 with δ and with 2δ: the same folds and Neimark–Sacker points."""
    orbit, wide = _doubled(25.0)
    speeds = []
    for half_width, o in ((DELTA, orbit), (2 * DELTA, wide)):
        trace = trace_branch(family(half_width), Seed(o.regions, unknowns(o), 25.0, None, "test"),
                             TraceSettings(low=10.0, high=70.0), 1.0)
        assert trace.end == "closed"
        speeds.append(sorted((e.kind.value, e.value) for e in trace.events))
    kinds = [k for k, _ in speeds[0]]
    assert kinds == [k for k, _ in speeds[1]] and kinds.count("fold") == 2 and kinds.count("neimark_sacker") == 2
    assert np.allclose([v for _, v in speeds[0]], [v for _, v in speeds[1]], rtol=1e-9, atol=0)


def _equivalent_stiffness(amplitude: float) -> float:
    """K_eq/K of a dead band of half width δ for β = A sin ωt (A ≥ δ): the describing function
    1 − (2/π)[asin(δ/A) + (δ/A)√(1 − δ²/A²)]."""
    r = DELTA / amplitude
    return 1.0 - 2.0 / math.pi * (math.asin(r) + r * math.sqrt(1.0 - r * r))


@pytest.mark.parametrize("ratio", [1.2, 3.0, 10.0])
def test_describing_function_is_the_first_harmonic(ratio: float) -> None:
    """The closed form above against the first Fourier coefficient of the spring's moment, by quadrature."""
    amplitude = ratio * DELTA

    def moment(theta: float) -> float:
        beta = amplitude * math.sin(theta)
        return math.copysign(max(abs(beta) - DELTA, 0.0), beta)

    corners = [math.asin(1 / ratio), math.pi - math.asin(1 / ratio), math.pi + math.asin(1 / ratio),
               2 * math.pi - math.asin(1 / ratio)]
    first = quad(lambda th: moment(th) * math.sin(th), 0, 2 * math.pi, points=corners, limit=200)[0]
    assert _equivalent_stiffness(amplitude) == pytest.approx(first / (math.pi * amplitude), rel=1e-12)


def _describing_function_amplitude(speed: float) -> float:
    """The amplitude at which the linear fin with K_β replaced by its equivalent stiffness flutters at V."""
    system = family().system

    def flutter_speed(ratio: float) -> float:
        scaled = copy.copy(system)
        scaled.support = system.support.copy()
        scaled.support[1, 1] *= ratio
        return flutter_point(scaled, v_max=400.0, n_grid=800).speed

    return brentq(lambda a: flutter_speed(_equivalent_stiffness(a)) - speed, 2.5 * DELTA, 1e3 * DELTA, xtol=1e-12)


def test_near_sinusoidal_orbits_approach_the_describing_function() -> None:
    """Above V ≈ 80 the orbit is near-sinusoidal and its amplitude approaches the describing-function
    estimate as V nears V_F: an independent model gives simulated/estimated 1.09 at V = 85, 1.04 at 100 and
    1.01 at 110."""
    seed = simulated_orbit(100.0)
    trace = trace_branch(family(), Seed(seed.regions, unknowns(seed), 100.0, None, "test"),
                         TraceSettings(low=80.0, high=112.0), 1.0)
    points = [o for p in trace.pieces for o in p.orbits]
    back = trace_branch(family(), Seed(seed.regions, unknowns(seed), 100.0, None, "test"),
                        TraceSettings(low=80.0, high=112.0), -1.0)
    points += [o for p in back.pieces for o in p.orbits]
    ratios = []
    for speed, expected in ((85.0, 1.09), (100.0, 1.04), (110.0, 1.01)):
        near = min(points, key=lambda o: abs(o.speed - speed))
        prob = problem_of(near)
        y, residual, _ = prob.solve(unknowns(near), speed)
        orbit = prob.orbit(y, speed, residual=residual)
        assert orbit.stable and len(orbit.regions) == 4  # the near-sinusoidal IAIB orbit
        ratio = orbit.amplitude_beta / _describing_function_amplitude(speed)
        assert ratio == pytest.approx(expected, abs=0.005)
        ratios.append(ratio)
    assert ratios[0] > ratios[1] > ratios[2] > 1.0


def test_multipliers_at_the_located_points() -> None:
    """At a fold a real non-trivial multiplier is +1, at a Neimark–Sacker point a complex pair has modulus
    1, at a period doubling a real multiplier is −1 (each located by bisection on its test function)."""
    checked = set()
    for speed, sign in ((25.0, 1.0), (60.0, 1.0)):
        seed = simulated_orbit(speed)
        trace = trace_branch(family(), Seed(seed.regions, unknowns(seed), speed, None, "test"),
                             TraceSettings(low=10.0, high=100.0, max_steps=400), sign)
        for event in trace.events:
            if event.kind is BifurcationKind.GRAZING:
                continue  # at a grazing the multipliers are not smooth
            mu = event.orbit.section_multipliers
            if event.kind is BifurcationKind.FOLD:
                assert np.min(np.abs(mu - 1.0)) < 1e-4
            elif event.kind is BifurcationKind.PITCHFORK:
                assert np.min(np.abs(mu - 1.0)) < 1e-3
            elif event.kind is BifurcationKind.NEIMARK_SACKER:
                k = int(np.argmin(np.abs(np.abs(mu) - 1.0)))
                assert abs(abs(mu[k]) - 1.0) < 1e-5 and abs(mu[k].imag) > 1e-3
            elif event.kind is BifurcationKind.PERIOD_DOUBLING:
                assert np.min(np.abs(mu + 1.0)) < 1e-5
            checked.add(event.kind)
    assert {BifurcationKind.FOLD, BifurcationKind.NEIMARK_SACKER, BifurcationKind.PERIOD_DOUBLING} <= checked
