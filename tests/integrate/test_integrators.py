"""Three independent integrations of the piecewise-linear system agree: exact stepper, Hénon RK4, DOP853.

Reference: scipy ``solve_ivp`` (DOP853, rtol 1e-12, atol 1e-15) restarted at every switch, the switch
located by brentq on the dense output (``core_reference.ivp_reference``). Runs: V = 2 (Fig. 5: the fin
settles onto the band edge, with many near-grazing contacts of depth ~1e-5 δ) and V = 25 (the LCO of
Fig. 8). States are compared in the norm max(|Δα|, |Δβ|, |Δα'|/ω_f, |Δβ'|/ω_f), ω_f = 2π·13.25 the fin
frequency, relative to the same norm of the trajectory: positions and velocities on one scale.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from flutter_ros.integrate.exact import ExactStepper
from flutter_ros.integrate.henon import HenonRK4Stepper
from flutter_ros.model.config import FinConfig
from tests.integrate.reference_solutions import ivp_reference

OMEGA_FIN = 2 * math.pi * 13.25
RUNS = {2.0: 10.0, 25.0: 20.0}
#: Hénon RK4 (h = 2e-4) vs exact: V = 2 has small motions; V = 25 a strongly unstable in-band mode
HENON_TOLERANCE = {2.0: 1e-8, 25.0: 1e-6}


def _norm(x: np.ndarray) -> np.ndarray:
    x = np.atleast_2d(x)
    n = x.shape[1] // 2
    return np.max(np.abs(np.hstack([x[:, :n], x[:, n:] / OMEGA_FIN])), axis=1)


@pytest.fixture(scope="module")
def exact_runs() -> dict[float, tuple[ExactStepper, np.ndarray, np.ndarray]]:
    out = {}
    for speed, duration in RUNS.items():
        st = ExactStepper(FinConfig(), speed_nd=speed)
        times = np.arange(1.0, duration + 0.5)
        states = []
        for _ in times:
            st.step(1.0)
            states.append(st.state)
        out[speed] = (st, times, np.array(states))
    return out


@pytest.mark.slow
@pytest.mark.parametrize("speed", sorted(RUNS))
def test_exact_stepper_matches_restarted_dop853(speed: float, exact_runs) -> None:
    st, times, exact = exact_runs[speed]
    ref, events = ivp_reference(st.system, speed, ExactStepper(FinConfig(), speed_nd=speed).state, times)
    size = np.max(_norm(exact))
    err = np.max(_norm(exact - ref)) / size
    assert err < 2e-9, err
    assert len(events) == st.switch_count


@pytest.mark.slow
def test_dop853_converges_towards_the_exact_stepper(exact_runs) -> None:
    """The residual difference above is solve_ivp's own error: it shrinks with solve_ivp's tolerance
    (V = 25, where the band's unstable real eigenvalue ≈ +13 amplifies integration errors most)."""
    st, times, exact = exact_runs[25.0]
    x0 = ExactStepper(FinConfig(), speed_nd=25.0).state
    size = np.max(_norm(exact))
    errors = []
    for rtol, atol in ((1e-10, 1e-13), (1e-13, 1e-16)):
        ref, _ = ivp_reference(st.system, 25.0, x0, times[:5], rtol=rtol, atol=atol)
        errors.append(np.max(_norm(ref - exact[:5])) / size)
    assert errors[1] < errors[0] / 100 and errors[1] < 2e-11, errors


@pytest.mark.slow
@pytest.mark.parametrize("speed", sorted(RUNS))
def test_henon_rk4_matches_exact_stepper(speed: float, exact_runs) -> None:
    st, times, exact = exact_runs[speed]
    hn = HenonRK4Stepper(FinConfig(), speed_nd=speed, step_size=2e-4, system=st.system)
    states = []
    for _ in times:
        hn.step(1.0)
        states.append(hn.state)
    err = np.max(_norm(np.array(states) - exact)) / np.max(_norm(exact))
    assert err < HENON_TOLERANCE[speed], err
    assert hn.switch_count == st.switch_count


def test_henon_rk4_error_is_fourth_order() -> None:
    """V = 25 over the first 2 time units (~25 transversal switches): halving h divides the error by ~16."""
    cfg = FinConfig()
    st = ExactStepper(cfg, speed_nd=25.0)
    dt, n = 0.05, 40
    exact = []
    for _ in range(n):
        st.step(dt)
        exact.append(st.state)
    exact = np.array(exact)
    errors = []
    for h in (2e-4, 1e-4, 5e-5):
        hn = HenonRK4Stepper(cfg, speed_nd=25.0, step_size=h, system=st.system)
        traj = []
        for _ in range(n):
            hn.step(dt)
            traj.append(hn.state)
        errors.append(np.max(_norm(np.array(traj) - exact)))
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    assert 11 < ratios[0] < 21 and 13 < ratios[1] < 19, (errors, ratios)
