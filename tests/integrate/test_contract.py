"""The stepper contract (integrate/contract.py): both steppers follow it; dense output within the last
step agrees with an independent DOP853 integration (restarted at every switch); conditions live in one
place and a band change reaches the integration."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flutter_ros.integrate.contract import Conditions, DenseOutput, Stepper, StepperStatus
from flutter_ros.integrate.exact import ExactStepper
from flutter_ros.integrate.henon import HenonRK4Stepper
from flutter_ros.model.config import FinConfig
from tests.integrate.reference_solutions import ivp_reference

OMEGA_FIN = 2 * math.pi * 13.25


def _norm(x: np.ndarray) -> float:
    n = x.size // 2
    return float(np.max(np.abs(np.concatenate([x[:n], x[n:] / OMEGA_FIN]))))


def _steppers(speed_nd: float) -> list[ExactStepper | HenonRK4Stepper]:
    exact = ExactStepper(FinConfig(), speed_nd)
    return [exact, HenonRK4Stepper(FinConfig(), speed_nd, step_size=2e-4, system=exact.system)]


@pytest.mark.parametrize("kind", [0, 1], ids=["exact", "henon"])
def test_steppers_follow_the_contract(kind: int) -> None:
    st = _steppers(25.0)[kind]
    assert isinstance(st, Stepper)
    assert st.status is StepperStatus.RUNNING
    assert st.conditions == Conditions(25.0, 0.0, FinConfig().freeplay.half_width)
    st.step(0.5)
    assert (st.t_old, st.t) == (0.0, 0.5)
    dense = st.dense_output()
    assert isinstance(dense, DenseOutput)
    assert (dense.t_min, dense.t_max) == (0.0, 0.5)
    with pytest.raises(ValueError):
        dense(0.6)


@pytest.mark.parametrize(("kind", "tolerance"), [(0, 1e-9), (1, 1e-7)], ids=["exact", "henon"])
def test_dense_output_within_a_step_with_switches_matches_dop853(kind: int, tolerance: float) -> None:
    """V = 25 (the LCO of Fig. 8): one long step of 3 t̂ crosses the band edges several times; the
    dense output at interior times (the exact stepper: the closed form of each region crossed; Hénon:
    cubic Hermite on the RK4 substeps) against DOP853 from the same start."""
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


def test_a_lower_speed_releases_the_divergence_hold() -> None:
    """Above the linear flutter speed (V_F = 115 for the default fin) the response grows past the bound
    and is held."""
    st = ExactStepper(FinConfig(), 130.0)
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


# ---- every member of the contract, on both single-trajectory steppers ----
@pytest.mark.parametrize("kind", [0, 1], ids=["exact", "henon"])
def test_every_member_of_the_contract(kind: int) -> None:
    """``state`` is a copy; ``set_conditions`` validates, returns the conditions and leaves them intact on a
    refusal; ``set_state`` moves ``t`` and ``t_old`` together; ``reset`` goes back to t̂ = 0 and the
    configuration's initial state with the live conditions kept."""
    st = _steppers(25.0)[kind]
    x0 = st.state
    st.state[0] = 1.0
    np.testing.assert_array_equal(st.state, x0)
    assert st.set_conditions(offset=0.001) == st.conditions == Conditions(25.0, 0.001, FinConfig().freeplay.half_width)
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


# ---- the batch steppers, through BatchAdapter ----
def _batches() -> list[tuple[str, object]]:
    from flutter_ros.integrate.batch import BatchStepper
    from flutter_ros.integrate.compiled import CompiledBatchStepper

    return [("numpy", BatchStepper), ("compiled", CompiledBatchStepper)]


SPEEDS = (5.0, 25.0, 150.0)  # damped, the LCO of Fig. 8, above the linear flutter speed V_F = 115


def _stepped_together(name: str, speed_change_at: int | None) -> tuple[object, list[ExactStepper]]:
    """A batch (through BatchAdapter) and one exact stepper per trajectory, 3000 steps of 0.01 t̂ side by
    side (the switches of every step compared); at step ``speed_change_at`` the LCO trajectory is slowed
    to the damped speed, live, on both."""
    from flutter_ros.integrate.contract import BatchAdapter

    batch = BatchAdapter(dict(_batches())[name](FinConfig(), list(SPEEDS)))
    exact = [ExactStepper(FinConfig(), v) for v in SPEEDS]
    for k in range(3000):
        if k == speed_change_at:
            assert batch.set_conditions(speed_nd=[SPEEDS[0], SPEEDS[0], SPEEDS[2]]).speed_nd.tolist() == \
                [SPEEDS[0], SPEEDS[0], SPEEDS[2]]
            exact[1].set_conditions(speed_nd=SPEEDS[0])
        assert batch.step(0.01).tolist() == [st.step(0.01) for st in exact]
    return batch, exact


@pytest.mark.parametrize("name", ["numpy", "compiled"])
def test_batch_steppers_follow_the_batch_contract(name: str) -> None:
    """Each trajectory of a batch, seen through BatchAdapter, is the exact stepper at its conditions: the
    same switches step by step, the same states (the bound of tests/integrate/test_batch_compiled), the same
    status (divergence above flutter) and conditions; ``t_old``/``t`` kept; ``reset`` back to t̂ = 0."""
    from flutter_ros.integrate.contract import BatchContract

    batch, exact = _stepped_together(name, None)
    assert isinstance(batch, BatchContract)
    assert batch.t_old == pytest.approx(29.99, abs=1e-9) and batch.t == pytest.approx(30.0, abs=1e-9)
    for j, st in enumerate(exact):
        np.testing.assert_allclose(batch.states[j], st.state, rtol=0, atol=1e-10, err_msg=f"V = {SPEEDS[j]}")
        assert batch.status[j] is st.status, j
        assert batch.conditions.at(j) == st.conditions
    assert batch.status[2] is StepperStatus.DIVERGED
    assert batch.set_conditions(speed_nd=1.0).speed_nd.tolist() == [1.0] * 3
    assert batch.status[2] is StepperStatus.RUNNING  # a speed below the one it diverged at clears it
    batch.reset()
    assert (batch.t_old, batch.t) == (0.0, 0.0) and all(s is StepperStatus.RUNNING for s in batch.status)


@pytest.mark.parametrize("name", ["numpy", "compiled"])
def test_batch_live_speed_change_is_the_exact_steppers(name: str) -> None:
    """After a live speed change (the LCO at V = 25 slowed to V = 5 at t̂ = 15) each trajectory of the batch
    is the exact stepper started there from the batch's own state at the new speed: same switches, states
    within the bound of tests/integrate/test_batch_compiled over the next 15 t̂.

    The comparison starts from the batch's state because this transient amplifies any difference by about
    1e5: two exact steppers 8e-15 apart at the change (the round-off the batch and the exact stepper gather
    in 1500 steps of the limit cycle) end 6e-10 apart, which says nothing about the batch (asserted too).
    """
    from flutter_ros.integrate.contract import BatchAdapter

    batch = BatchAdapter(dict(_batches())[name](FinConfig(), list(SPEEDS)))
    through = ExactStepper(FinConfig(), SPEEDS[1])  # the exact stepper that lives through the change
    for _ in range(1500):
        batch.step(0.01)
        through.step(0.01)
    gathered = np.abs(batch.states[1] - through.state).max()
    assert gathered < 1e-12
    batch.set_conditions(speed_nd=[SPEEDS[0], SPEEDS[0], SPEEDS[2]])
    through.set_conditions(speed_nd=SPEEDS[0])
    exact = ExactStepper(FinConfig(), SPEEDS[0])
    exact.set_state(batch.states[1])
    for _ in range(1500):
        assert batch.step(0.01)[1] == exact.step(0.01)
        through.step(0.01)
    np.testing.assert_allclose(batch.states[1], exact.state, rtol=0, atol=1e-10)
    # why from the batch's state: two exact steppers `gathered` apart at the change end far more apart
    assert np.abs(through.state - exact.state).max() > 1e3 * gathered
