"""Piecewise-linear restoring moment (freeplay, bilinear, preload) and the start rule on a band edge."""

from __future__ import annotations

import numpy as np
import pytest

from flutter_ros.integrate.exact import ExactStepper
from flutter_ros.integrate.henon import HenonRK4Stepper
from flutter_ros.model.config import FinConfig
from flutter_ros.model.freeplay import ABOVE, BELOW, INSIDE, PiecewiseLinearSpring
from flutter_ros.model.system import AeroelasticSystem

D, C0 = 0.002, 0.0005


def _reference_moment(q: float, d: float, c0: float, k_in: float, k_out: float, p: float) -> float:
    e = q - c0
    if abs(e) <= d:
        return k_in * e
    s = np.sign(e)
    return s * (k_in * d + p) + k_out * (e - s * d)


CASES = {
    "freeplay": dict(inner_stiffness=0.0, outer_stiffness=4.0, preload=0.0),
    "bilinear": dict(inner_stiffness=0.5, outer_stiffness=4.0, preload=0.0),
    "preload": dict(inner_stiffness=0.0, outer_stiffness=4.0, preload=0.003),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_moment_values_and_continuity(case: str) -> None:
    kw = CASES[case]
    sp = PiecewiseLinearSpring(dof=1, half_width=D, offset=C0, **kw)
    for q in np.linspace(C0 - 5 * D, C0 + 5 * D, 97):
        assert sp.moment(q) == pytest.approx(_reference_moment(q, D, C0, kw["inner_stiffness"],
                                                               kw["outer_stiffness"], kw["preload"]), abs=1e-15)
    # odd about the band centre
    for e in (0.3 * D, 1.7 * D, 4 * D):
        assert sp.moment(C0 + e) == pytest.approx(-sp.moment(C0 - e), abs=1e-15)
    # continuous at the edges except for the preload step, in each region's own affine law
    for edge, outside in ((sp.upper_edge, ABOVE), (sp.lower_edge, BELOW)):
        jump = sp.moment(edge, outside) - sp.moment(edge, INSIDE)
        assert jump == pytest.approx(np.sign(edge - C0) * kw["preload"], abs=1e-15)


def test_regions_and_guards() -> None:
    sp = PiecewiseLinearSpring(dof=1, half_width=D, offset=C0, inner_stiffness=0.0, outer_stiffness=1.0)
    assert sp.region_of(C0 + 2 * D) == ABOVE and sp.region_of(C0 - 2 * D) == BELOW
    assert sp.region_of(C0) == INSIDE and sp.region_of(sp.upper_edge) == INSIDE
    assert sp.on_edge(sp.upper_edge) == ABOVE and sp.on_edge(sp.lower_edge) == BELOW and sp.on_edge(C0) is None
    assert {g.target for g in sp.guards(INSIDE)} == {ABOVE, BELOW}
    assert [g.target for g in sp.guards(ABOVE)] == [INSIDE]


def _start(beta: float, beta_dot: float, speed: float, **extra) -> tuple[ExactStepper, FinConfig]:
    cfg = FinConfig().replace_dotted(**{"initial.beta": beta, "initial.beta_dot": beta_dot, **extra})
    return ExactStepper(cfg, speed_nd=speed), cfg


def test_edge_start_at_rest_without_flow_is_an_equilibrium() -> None:
    """β(0) = +δ, β' = 0, α = α' = 0, V = 0: the outside spring's moment K_β(β − δ) is exactly zero on
    the edge, there is no aerodynamic stiffness and K̂ has no α–β coupling, so the acceleration is
    exactly zero in either region: a tie, resolved to INSIDE, and the fin stays there for ever."""
    d = FinConfig().freeplay.half_width
    st, _ = _start(d, 0.0, 0.0)
    assert st.region == INSIDE
    np.testing.assert_array_equal(st.acceleration(), [0.0, 0.0])
    x0 = st.state
    st.step(5.0)
    np.testing.assert_array_equal(st.state, x0)
    assert st.switch_count == 0


@pytest.mark.parametrize("speed", (2.0, 13.0, 25.0))
def test_edge_start_at_rest_in_flow_follows_the_aerodynamic_moment(speed: float) -> None:
    """The paper's start (β(0) = 0.1° on the edge, β' = 0): with flow, ξ'' = M_eff⁻¹ V² A ξ/(2πμ) on the
    edge (the spring is silent there); with the hinge at 3/4 of the fin root chord, aft of the fin's
    centre of pressure, A_ββ > 0 and the fin is pushed outward: the start region is ABOVE."""
    sys_ = AeroelasticSystem(FinConfig())
    d = FinConfig().freeplay.half_width
    xi = np.array([0.0, d])
    acc = np.linalg.solve(sys_.mass_eff, speed**2 * sys_.aero.stiffness @ xi / sys_.two_pi_mu)
    assert sys_.aero.stiffness[1, 1] > 0 and acc[1] > 0
    st, cfg = _start(d, 0.0, speed)
    assert st.region == ABOVE
    assert HenonRK4Stepper(cfg, speed_nd=speed).region == ABOVE
    # deterministic: a second stepper gives the same trajectory bit for bit
    twin, _ = _start(d, 0.0, speed)
    st.step(3.0)
    twin.step(3.0)
    np.testing.assert_array_equal(st.state, twin.state)


@pytest.mark.parametrize(("edge_sign", "beta_dot", "expected"), [
    (1, 1e-3, ABOVE), (1, -1e-3, INSIDE), (-1, -1e-3, BELOW), (-1, 1e-3, INSIDE)])
def test_edge_start_with_velocity_follows_the_velocity(edge_sign: int, beta_dot: float, expected: int) -> None:
    d = FinConfig().freeplay.half_width
    st, cfg = _start(edge_sign * d, beta_dot, 2.0)
    assert st.region == expected
    assert HenonRK4Stepper(cfg, speed_nd=2.0).region == expected


def test_edge_start_with_preload_at_rest_goes_inside() -> None:
    """A preload p pushes inward on the outside of the edge (acceleration −p/J there): INSIDE at V = 0."""
    d = FinConfig().freeplay.half_width
    st, _ = _start(d, 0.0, 0.0, **{"freeplay.preload": 1e-3})
    assert st.region == INSIDE


def test_linear_system_ignores_the_band() -> None:
    cfg = FinConfig().replace_dotted(**{"freeplay.enabled": False})
    st = ExactStepper(cfg, speed_nd=5.0)
    st.step(2.0)
    assert st.switch_count == 0
