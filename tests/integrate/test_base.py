"""The single-trajectory stepper base (integrate/base.py): the exact, Hénon and compiled steppers derive from it;
dense output within the last step agrees with an independent DOP853 integration (restarted at every switch);
conditions live in one place and a band change reaches the integration; refusals leave the state."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flutter_ros.integrate import make_stepper
from flutter_ros.integrate.base import DenseOutput, StepConditions, Stepper, StepperStatus
from flutter_ros.integrate.exact import ExactStepper
from flutter_ros.model.config import FinConfig
from tests.integrate.reference_solutions import ivp_reference

OMEGA_FIN = 2 * math.pi * 13.25


def _norm(x: np.ndarray) -> float:
    n = x.size // 2
    return float(np.max(np.abs(np.concatenate([x[:n], x[n:] / OMEGA_FIN]))))


KINDS = ["exact", "henon", "compiled"]


def _steppers(speed_nd: float) -> list[Stepper]:
    exact = make_stepper("exact", FinConfig(), speed_nd)
    return [exact, make_stepper("henon", FinConfig(), speed_nd, system=exact.system, henon_step=2e-4),
            make_stepper("compiled", FinConfig(), speed_nd, system=exact.system)]


@pytest.mark.parametrize("kind", [0, 1, 2], ids=KINDS)
def test_steppers_follow_the_contract(kind: int) -> None:
    st = _steppers(25.0)[kind]
    assert isinstance(st, Stepper)
    assert st.status is StepperStatus.RUNNING
    assert st.conditions == StepConditions(25.0, 0.0, FinConfig().freeplay.half_width)
    st.step(0.5)
    assert (st.t_old, st.t) == (0.0, 0.5)
    dense = st.dense_output()
    assert isinstance(dense, DenseOutput)
    assert (dense.t_min, dense.t_max) == (0.0, 0.5)
    with pytest.raises(ValueError):
        dense(0.6)


@pytest.mark.parametrize(("kind", "tolerance"), [(0, 1e-9), (1, 1e-7), (2, 1e-9)], ids=KINDS)
def test_dense_output_within_a_step_with_switches_matches_dop853(kind: int, tolerance: float) -> None:
    """V = 25 (the LCO of Fig. 8): one long step of 3 t̂ crosses the band edges several times; the
    dense output at interior times (the exact stepper: the closed form of each region crossed; Hénon:
    cubic Hermite on the RK4 substeps; compiled: the kernels' closed form replayed) against DOP853 from the
    same start."""
    speed_nd = 25.0
    st = _steppers(speed_nd)[kind]
    st.step(4.0)
    x_start, t_start = st.state, st.t
    switches = st.step(3.0)
    assert switches >= 2
    dense = st.dense_output()
    times = np.linspace(0.05, 3.0, 37)
    ref, events = ivp_reference(st.system, speed_nd, x_start, times)
    assert len(events) == switches
    size = max(_norm(x) for x in ref)
    for tau, x_ref in zip(times, ref):
        assert _norm(dense(t_start + tau) - x_ref) < tolerance * size
    assert _norm(dense(st.t) - st.state) < 1e-12 * size
    assert _norm(dense(t_start) - x_start) < 1e-14 * size


def test_conditions_are_set_in_one_place_and_reach_the_integration() -> None:
    """A band change through set_conditions is what the stepper integrates with: the same run as a
    stepper built with that band (no stale copy in a config)."""
    wide = FinConfig().replace_dotted(**{"freeplay.half_width": 0.003})
    st = ExactStepper(FinConfig(), 25.0)
    st.set_conditions(half_width=0.003)
    fresh = ExactStepper(wide, 25.0)
    assert st.conditions == fresh.conditions
    assert st.spring == fresh.spring
    for _ in range(200):
        st.step(0.05)
        fresh.step(0.05)
    assert _norm(st.state - fresh.state) < 1e-12 * _norm(fresh.state)


@pytest.mark.parametrize("change", [{"speed_nd": -1.0}, {"speed_nd": math.nan}, {"offset": math.inf},
                                    {"half_width": -1e-3}])
def test_invalid_conditions_raise_and_change_nothing(change: dict[str, float]) -> None:
    for st in _steppers(10.0):
        before = st.conditions
        with pytest.raises(ValueError):
            st.set_conditions(**change)
        assert st.conditions == before


@pytest.mark.parametrize("kind", [0, 1, 2], ids=KINDS)
def test_a_lower_speed_releases_the_divergence_hold(kind: int) -> None:
    """Above the linear flutter speed (V_F = 115 for the default fin) the response grows past the bound
    and is held: the base's hold, for every stepper."""
    st = _steppers(130.0)[kind]
    for _ in range(4000):
        st.step(0.01)
        if st.status is StepperStatus.DIVERGED:
            break
    assert st.status is StepperStatus.DIVERGED
    held = st.state
    st.step(0.5)
    np.testing.assert_array_equal(st.state, held)
    np.testing.assert_array_equal(st.dense_output()(st.t - 0.25), held)
    st.set_conditions(speed_nd=20.0)
    assert st.status is StepperStatus.RUNNING


# ---- every member of the contract, on every single-trajectory stepper ----
@pytest.mark.parametrize("kind", [0, 1, 2], ids=KINDS)
def test_every_member_of_the_contract(kind: int) -> None:
    """``state`` is a copy; ``set_conditions`` validates, returns the conditions and leaves them intact on a
    refusal; ``set_state`` moves ``t`` and ``t_old`` together; ``reset`` goes back to t̂ = 0 and the
    configuration's initial state with the live conditions kept."""
    st = _steppers(25.0)[kind]
    x0 = st.state
    st.state[0] = 1.0
    np.testing.assert_array_equal(st.state, x0)
    assert st.set_conditions(offset=0.001) == st.conditions == StepConditions(25.0, 0.001,
                                                                              FinConfig().freeplay.half_width)
    with pytest.raises(ValueError):
        st.set_conditions(speed_nd=-1.0)
    with pytest.raises(ValueError):
        st.set_conditions(half_width=math.nan)
    assert st.conditions.speed_nd == 25.0
    assert st.step(0.25) >= 0 and st.t == 0.25
    x = np.array([0.0, 0.01, 0.0, 0.0])
    st.set_state(x, 3.0)
    assert (st.t_old, st.t) == (3.0, 3.0)
    np.testing.assert_array_equal(st.state, x)
    st.reset()
    assert (st.t_old, st.t) == (0.0, 0.0) and st.status is StepperStatus.RUNNING
    np.testing.assert_array_equal(st.state, x0)
    assert st.conditions.offset == 0.001  # the live conditions stay


