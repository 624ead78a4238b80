"""Switching exactness of the exact stepper: energy at V = 0, switches on the band edge, Poincaré points.

The stepper is driven through its public API only (``step``, ``state``, ``region``,
``switch_count``). For a step with one switch, the switching instant is recovered twice from the
step's end points with an independent expm/brentq flow (``core_reference.AugmentedFlow``): forward
from the step's start in the old region (the true crossing of β = edge) and backward from the
step's end in the new region (the instant the stepper actually switched: its new-region piece
starts on the edge). The two agree to round-off only if the stepper landed on the edge at the
true crossing time.
"""

from __future__ import annotations

import numpy as np
import pytest

from flutter_ros.integrate.exact import ExactStepper
from flutter_ros.model.config import FinConfig
from flutter_ros.model.freeplay import ABOVE, INSIDE
from tests.integrate.reference_solutions import AugmentedFlow, classify, mechanical_energy

EPS = np.finfo(float).eps

RATTLE = {"initial.beta": 0.0, "initial.beta_dot": 0.3, "initial.alpha": 0.001}


@pytest.mark.slow
def test_energy_conserved_over_thousands_of_switches_at_zero_speed() -> None:
    """V = 0: no aerodynamic stiffness or damping, only the apparent mass; the fin rattles in the band."""
    st = ExactStepper(FinConfig().replace_dotted(**RATTLE), speed_nd=0.0)
    e0 = mechanical_energy(st.system, st.spring, st.state)
    n_steps, worst = 10_000, 0.0
    for _ in range(n_steps):
        st.step(0.01)
        worst = max(worst, abs(mechanical_energy(st.system, st.spring, st.state) - e0) / e0)
    assert st.switch_count > 3000
    # round-off: a few eps per propagation (observed ~2e-16 per step or switch, a slow systematic
    # drift from the eigen-decomposition's round-off real parts, Re λ ≈ −1e-16 |λ|)
    assert worst < 4 * EPS * (n_steps + st.switch_count), worst


def _check_single_switch_steps(config: FinConfig, speed: float, dt: float, n_steps: int,
                               min_checked: int) -> int:
    st = ExactStepper(config, speed_nd=speed)
    flow = AugmentedFlow(st.system, speed, st.spring)
    sp, i = st.spring, st.system.nonlinear_dof
    delta = sp.half_width
    checked = 0
    for _ in range(n_steps):
        x0, r0 = st.state, st.region
        switches = st.step(dt)
        if switches != 1:
            continue
        x1, r1 = st.state, st.region
        edge = sp.upper_edge if ABOVE in (r0, r1) else sp.lower_edge
        tau_true = flow.crossing(r0, x0, edge, 0.0, dt)
        back = flow.crossing(r1, x1, edge, -dt, 0.0)
        assert tau_true is not None and back is not None
        tau_switch = dt + back
        landing = flow.propagate(r0, x0, tau_switch)
        speed_on_edge = abs(landing[st.system.n_dof + i])
        # on the edge at the switching instant, to round-off of β
        assert abs(landing[i] - edge) <= 64 * EPS * delta, (landing[i] - edge) / delta
        assert abs(tau_switch - tau_true) * speed_on_edge <= 64 * EPS * delta
        # the new region is the one the velocity points into on the edge
        on_edge = landing.copy()
        on_edge[i] = edge
        assert r1 == classify(st.system, speed, sp, on_edge)
        checked += 1
    assert checked >= min_checked
    return checked


def test_every_switch_lands_on_the_band_edge_while_rattling_at_zero_speed() -> None:
    _check_single_switch_steps(FinConfig().replace_dotted(**RATTLE), 0.0, 0.005, 1000, 200)


@pytest.mark.parametrize("speed", (13.0, 40.0))
def test_every_switch_lands_on_the_band_edge_in_flow(speed: float) -> None:
    _check_single_switch_steps(FinConfig(), speed, 0.005, 800, 20)


def test_poincare_points_of_a_periodic_lco_coincide() -> None:
    """V = 25, the paper's Fig. 8: an LCO₁ with "two closed orbits (two fixed points)" — per period β
    crosses the edge +δ upwards twice, at two distinct states. After the transient the Poincaré points
    on β = +δ (β' > 0) fall on exactly two points, each to round-off; wrong switching times would
    scatter them by ~1e-4 (fake chaos)."""
    speed, dt = 25.0, 0.01
    st = ExactStepper(FinConfig(), speed_nd=speed)
    flow = AugmentedFlow(st.system, speed, st.spring)
    edge = st.spring.upper_edge
    points = []
    for _ in range(12000):
        x0, r0 = st.state, st.region
        t0 = st.t
        if st.step(dt) == 1 and r0 == INSIDE and st.region == ABOVE:
            tau = flow.crossing(INSIDE, x0, edge, 0.0, dt)
            points.append(np.r_[t0 + tau, flow.propagate(INSIDE, x0, tau)])
    points = np.array(points)
    late = points[points[:, 0] > 60.0]
    assert len(late) >= 50
    # component scales: positions in δ, velocities in their own amplitude on the section
    scale = np.array([edge, edge, np.max(np.abs(late[:, 3])), np.max(np.abs(late[:, 4]))])
    section = late[:, 1:] / scale
    assert np.max(np.abs(section[:, 1] - 1.0)) < 1e-14  # every point lies on β = +δ
    # two fixed points: the crossings alternate between them, each repeating to round-off
    for phase in (0, 1):
        own = section[phase::2]
        assert np.all(np.max(np.abs(own - own[-1]), axis=0) < 1e-11)
    assert np.max(np.abs(section[0] - section[1])) > 1e-3  # and the two are distinct
    periods = np.diff(late[::2, 0])
    assert np.ptp(periods) < 1e-11 * periods.mean()
    # the section really is transversal: β' > 0 at every point
    assert np.all(late[:, 4] > 0)
