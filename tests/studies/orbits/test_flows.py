"""The exact region flow against scipy's matrix exponential, and its parameter derivative against a
difference quotient of the flow."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

from flutter_ros.model.freeplay import Region
from tests.studies.orbits.helpers import family


@pytest.mark.parametrize("region", [Region.ABOVE, Region.INSIDE, Region.BELOW])
@pytest.mark.parametrize("speed", [5.0, 60.0, 114.0])
def test_flow_is_the_augmented_exponential(region: Region, speed: float) -> None:
    """x(t) = e^{At} x0 + Γ(t) b from one exponential of [[A, b], [0, 0]] (periodic_orbits.md, checked)."""
    flow = family().at(speed).flows[region]
    x0 = np.array([1e-3, 1.8e-3, -2e-2, 3e-2])
    for t in (0.0, 0.013, 0.4, 1.7):
        big = expm(np.block([[flow.a, flow.b[:, None]], [np.zeros((1, 5))]]) * t)
        end, phi = flow.flow(x0, t)
        assert np.allclose(end, big[:4, :4] @ x0 + big[:4, 4], rtol=1e-11, atol=1e-15)
        assert np.allclose(phi, big[:4, :4], rtol=1e-11, atol=1e-13)
        ends, phis = flow.flows(np.array([x0, x0]), np.array([t, t]))
        assert np.allclose(ends[1], end, rtol=1e-13, atol=1e-16) and np.allclose(phis[0], phi, rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("region", [Region.ABOVE, Region.INSIDE])
def test_speed_derivative_of_the_flow(region: Region) -> None:
    """∂x(t)/∂V by the Fréchet derivative equals the central difference of the flow over V ± 1e-4."""
    fam = family()
    x0 = np.array([1e-3, 1.8e-3, -2e-2, 3e-2])
    speed, h = 40.0, 1e-4
    for t in (0.05, 0.6):
        exact = fam.at(speed).flows[region].flow_derivative(x0, t)
        plus = fam.at(speed + h).flows[region].flow(x0, t)[0]
        minus = fam.at(speed - h).flows[region].flow(x0, t)[0]
        assert np.allclose(exact, (plus - minus) / (2 * h), rtol=1e-6, atol=1e-12)
        batch = fam.at(speed).flows[region].flow_derivatives(np.array([x0]), np.array([t]))[0]
        assert np.allclose(batch, exact, rtol=1e-12, atol=1e-18)


def test_the_outer_regions_share_their_matrix() -> None:
    """Above and below the band the spring is the same (k_out): one A, opposite forcings without offset."""
    rs = family().at(30.0)
    assert np.array_equal(rs.flows[Region.ABOVE].a, rs.flows[Region.BELOW].a)
    assert np.allclose(rs.flows[Region.ABOVE].b, -rs.flows[Region.BELOW].b, rtol=1e-15, atol=0)
