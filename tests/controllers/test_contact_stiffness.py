"""The fin's static contact stiffness, from which FreeplayPreload picks its trim: the Schur complement of the
in-band stiffness against an independent static solve on the band edge, and its sign change against the
closed form of the two-DOF (pitch, fin) slender-body matrices."""

import math

import numpy as np
import pytest

from flutter_ros.controllers.laws import FinMeasurement, FreeplayPreload, contact_stiffness
from flutter_ros.model.config import FinConfig
from flutter_ros.model.freeplay import Region
from flutter_ros.model.system import AeroelasticSystem

CFG = FinConfig()
SYSTEM = AeroelasticSystem(CFG)
DELTA = CFG.freeplay.half_width


def sign_change_speed() -> float:
    """V* where k_c = 0 for ξ = (α, β), K = S − s A with s = V²/(2πμ) and no fin spring inside the band:
    k_c = −s a_ββ − s² a_βα a_αβ / (K_α − s a_αα) = 0  ⇒  s* = a_ββ K_α / (a_ββ a_αα − a_βα a_αβ)."""
    a = SYSTEM.aero.stiffness
    k_alpha = SYSTEM.support[0, 0]
    s = a[1, 1] * k_alpha / (a[1, 1] * a[0, 0] - a[1, 0] * a[0, 1])
    return math.sqrt(s * SYSTEM.two_pi_mu)


def test_the_sign_change_is_the_closed_form_one():
    assert SYSTEM.mode_names == ("alpha", "beta") and CFG.freeplay.inner_stiffness_ratio == 0.0
    v_star = sign_change_speed()
    assert 18.5 < v_star < 20.0  # where the trim loses its grip (docs/controller-testing.md)
    assert contact_stiffness(SYSTEM, v_star * 0.98) < 0 < contact_stiffness(SYSTEM, v_star * 1.02)
    scale = abs(contact_stiffness(SYSTEM, 25.0))
    assert abs(contact_stiffness(SYSTEM, v_star)) < 1e-9 * scale


@pytest.mark.parametrize("speed_nd", [5.0, 15.0, 18.0, 20.0, 25.0, 45.0, 110.0])
def test_contact_moment_is_the_stiffness_times_the_trim(speed_nd):
    """The fin at rest on an edge (full static solve of the edge region, offset 1°): the structural contact
    moment equals −k_c β, on the stop k_c's sign says (outer below V*, inner above)."""
    offset = math.radians(1.0)
    spring = SYSTEM.spring(offset=offset)
    k_c = contact_stiffness(SYSTEM, speed_nd)
    solutions = []
    for region in (Region.ABOVE, Region.BELOW):
        m = SYSTEM.second_order(speed_nd, region, spring)
        q = np.linalg.solve(m.stiffness, m.force)
        if spring.region_of(q[1]) == region:
            solutions.append((region, q))
    assert len(solutions) == 1
    region, q = solutions[0]
    assert region == (Region.ABOVE if k_c < 0 else Region.BELOW)  # outer stop below V*, inner above
    assert spring.moment(q[1], region) == pytest.approx(-k_c * q[1], rel=1e-9)


def test_trim_angles_follow_the_contact_stiffness():
    law = FreeplayPreload()
    to_si = CFG.reference.speed_to_si
    assert law.trim_angle(to_si(19.0)) is None  # |k_c| too small: out of reach
    theta_20 = law.trim_angle(to_si(20.0))
    assert theta_20 == law.max_trim  # the least preload needs 5.2°, the wanted one more
    for v in (22.0, 25.0):
        k_c = abs(contact_stiffness(SYSTEM, v))
        theta = law.trim_angle(to_si(v))
        assert theta * k_c == pytest.approx(law.preload * 4.0 * DELTA, rel=1e-9)  # K_β = 4 (Table 1)
    assert law.trim_angle(to_si(45.0)) == law.min_trim
    assert law.trim_angle(to_si(45.0), open_amplitude=0.1) is None  # a cycle too large to trim out of


def _feed(law, beta, t0, t1, period=0.002, speed=250.0):
    out = []
    for k in range(int(round((t1 - t0) / period))):
        t = t0 + k * period
        out.append(law(FinMeasurement(t, 0.0, beta(t), 0.0, 0.0, 0.0, speed)))
    return out


def test_law_rests_when_the_fin_is_at_rest_and_holds_zero_out_of_reach():
    rest = FreeplayPreload()
    assert set(_feed(rest, lambda t: 1e-7, 0.0, 5.0)) == {0.0} and rest.phase == "resting"
    far = FreeplayPreload()
    cycle = lambda t: 1.2 * DELTA * math.sin(2 * math.pi * 10.6 * t)  # noqa: E731
    assert set(_feed(far, cycle, 0.0, 5.0, speed=190.0)) == {0.0} and far.phase == "out_of_reach"


def test_law_alternates_stops_and_then_releases():
    law = FreeplayPreload()
    cycle = lambda t: 1.2 * DELTA * math.sin(2 * math.pi * 10.6 * t)  # noqa: E731 - a cycle no trim removes
    offsets = _feed(law, cycle, 0.0, 1.0 + law.attempts * 2.0 + 1.5)
    assert law.phase == "released" and law.attempt == law.attempts - 1
    assert max(offsets) > 0.05 and min(offsets) < -0.05  # both stops were tried
    assert offsets[-1] == 0.0  # back to the open loop
    law.reset()
    assert law.phase == "watching" and law.attempt == 0 and law.target == 0.0
