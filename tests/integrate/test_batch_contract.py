"""The batch steppers' side of the stepper contract (integrate/contract.py, integrate/batch_dense.py): the dense
output within the last step, live changes of the freeplay band, the status and the refusals, each trajectory
against an ExactStepper (the independent single-trajectory implementation) given the same steps and changes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flutter_ros.integrate.batch import BatchStepper
from flutter_ros.integrate.compiled import CompiledBatchStepper
from flutter_ros.integrate.contract import BatchContract, StepperStatus
from flutter_ros.integrate.exact import ExactStepper
from flutter_ros.model.config import FinConfig

BATCHES = {"numpy": BatchStepper, "compiled": CompiledBatchStepper}
NAMES = list(BATCHES)
DELTA = FinConfig().freeplay.half_width
#: damped, the LCO of Fig. 8, V = 0 (no eigenbasis inside the band: delegated to an ExactStepper), above the
#: linear flutter speed V_F = 115 (diverges within half a unit of t̂ from the configuration's initial state)
SPEEDS = (5.0, 25.0, 0.0, 120.0)


def _pair(name: str, speeds: tuple[float, ...]) -> tuple[BatchStepper | CompiledBatchStepper, list[ExactStepper]]:
    batch = BATCHES[name](FinConfig(), list(speeds))
    return batch, [ExactStepper(FinConfig(), v) for v in speeds]


def _step_both(batch: BatchStepper | CompiledBatchStepper, exact: list[ExactStepper], dt: float) -> np.ndarray:
    switches = batch.step(dt)
    assert switches.tolist() == [st.step(dt) for st in exact]
    return switches


@pytest.mark.parametrize("name", NAMES)
def test_dense_output_within_a_step_is_the_exact_steppers(name: str) -> None:
    """One long step of 3 t̂ (several band crossings on the LCO): the dense output at interior times is the
    exact steppers' dense output at the same times; at t_old it is the stored state the step started from,
    at t the stored state it ended at; a held (divergent) trajectory is constant, a delegated one its
    ExactStepper's."""
    batch, exact = _pair(name, SPEEDS)
    assert isinstance(batch, BatchContract)
    for _ in range(8):
        _step_both(batch, exact, 0.5)
    start = batch.states
    switches = _step_both(batch, exact, 3.0)
    assert switches[1] >= 2
    assert np.isnan(batch.tangent[2]).all()  # V = 0: delegated
    assert [s for s in batch.status] == [st.status for st in exact]
    assert batch.status[3] is StepperStatus.DIVERGED
    dense = batch.dense_output()
    assert (dense.t_min, dense.t_max) == (batch.t_old, batch.t) == (4.0, 7.0)
    np.testing.assert_array_equal(dense(batch.t_old), start)
    np.testing.assert_allclose(dense(batch.t), batch.states, rtol=0, atol=1e-14)
    for t in np.linspace(4.0, 7.0, 25)[1:-1]:
        states = dense(t)
        for j, st in enumerate(exact):
            np.testing.assert_allclose(states[j], st.dense_output()(t), rtol=0, atol=1e-10, err_msg=f"{j} at {t}")
            np.testing.assert_array_equal(dense.trajectory(j)(t), states[j])
        np.testing.assert_array_equal(states[3], batch.states[3])  # held
    with pytest.raises(ValueError, match="outside the last step"):
        dense(7.5)
    with pytest.raises(ValueError, match="trajectory index"):
        dense.trajectory(len(SPEEDS))


@pytest.mark.parametrize("name", NAMES)
def test_dense_output_stays_that_of_the_step_taken(name: str) -> None:
    """A change of speed and band after a step (the tables rebuilt) leaves the last step's dense output as it
    was, as the exact stepper's does; the next step's is over the new interval."""
    batch, exact = _pair(name, (25.0, 25.0))
    _step_both(batch, exact, 4.0)
    _step_both(batch, exact, 3.0)
    before = batch.dense_output()
    times = np.linspace(4.0, 7.0, 7)
    values = [before(t) for t in times]
    batch.set_conditions(speed_nd=[30.0, 25.0], offset=[0.0, 0.001], half_width=[0.002, DELTA])
    exact[0].set_conditions(speed_nd=30.0, half_width=0.002)
    exact[1].set_conditions(offset=0.001)
    after = batch.dense_output()
    for t, value in zip(times, values):
        np.testing.assert_array_equal(before(t), value)
        np.testing.assert_array_equal(after(t), value)
        for j, st in enumerate(exact):
            np.testing.assert_allclose(value[j], st.dense_output()(t), rtol=0, atol=1e-10)
    _step_both(batch, exact, 0.5)
    assert (batch.dense_output().t_min, batch.dense_output().t_max) == (7.0, 7.5)


#: per trajectory: speed, then the band (offset, half width) set live at t̂ = 10; the last keeps its band
#: (the first moves the band above the LCO's state, the third over the damped one's, the fifth below the LCO's)
BAND_CHANGES = ((25.0, 0.002, 0.0015), (25.0, 0.001, DELTA), (5.0, -0.001, 0.003), (60.0, 0.0, 0.001),
                (25.0, -0.0015, 0.0019), (25.0, 0.0, DELTA))


@pytest.mark.parametrize("name", NAMES)
def test_live_band_change_is_the_exact_steppers(name: str) -> None:
    """A live change of offset and half width per trajectory at t̂ = 10: every trajectory then is an exact stepper
    given the same change at the same time (the same regions at once, the same switches step by step, the
    states to 1e-10 over the next 15 t̂), and the conditions are the batch's own, the new ones."""
    speeds = tuple(c[0] for c in BAND_CHANGES)
    batch, exact = _pair(name, speeds)
    for _ in range(1000):
        _step_both(batch, exact, 0.01)
    regions_before = batch.regions.copy()
    offsets, widths = [c[1] for c in BAND_CHANGES], [c[2] for c in BAND_CHANGES]
    conditions = batch.set_conditions(offset=offsets, half_width=widths)
    for j, st in enumerate(exact):
        st.set_conditions(offset=offsets[j], half_width=widths[j])
        assert conditions.at(j) == batch.conditions.at(j) == st.conditions
    assert batch.regions.tolist() == [int(st.region) for st in exact]
    assert (batch.regions != regions_before).tolist() == [True, False, True, False, True, False]
    total = np.zeros(len(speeds), dtype=np.int64)
    for _ in range(1500):
        total += _step_both(batch, exact, 0.01)
    assert (total > 0).all()
    for j, st in enumerate(exact):
        np.testing.assert_allclose(batch.states[j], st.state, rtol=0, atol=1e-10, err_msg=f"trajectory {j}")
        assert batch.switch_count[j] == st.switch_count


@pytest.mark.parametrize("name", NAMES)
def test_band_change_onto_a_state_reclassifies_with_the_edge_rules(name: str) -> None:
    """States put exactly on the upper edge of the new band (β = 2⁻⁹ rad, a band of half width 2⁻⁹ about 0):
    the region is where the velocity points, at rest where the outer acceleration points (inside on a tie),
    as the exact stepper decides; then the same switches and states."""
    edge = 2.0 ** -9
    states = np.array([[0.0, edge, 0.0, 0.01], [0.0, edge, 0.0, -0.01], [0.01, edge, 0.0, 0.0],
                       [-0.01, edge, 0.0, 0.0]])
    batch, exact = _pair(name, (25.0,) * 4)
    batch.set_states(states)
    batch.set_conditions(half_width=edge)
    for j, st in enumerate(exact):
        st.set_state(states[j])
        st.set_conditions(half_width=edge)
    assert batch.regions.tolist() == [int(st.region) for st in exact]
    assert {1, 0} <= set(batch.regions.tolist())
    for _ in range(300):
        _step_both(batch, exact, 0.01)
    np.testing.assert_allclose(batch.states, [st.state for st in exact], rtol=0, atol=1e-10)


@pytest.mark.parametrize("name", NAMES)
def test_status_is_the_exact_steppers(name: str) -> None:
    """Above flutter (V = 120) the trajectory diverges at the step the exact stepper does and is held (a constant
    dense output over that step); the LCO keeps running; a lower speed releases the hold, as for the exact
    stepper."""
    batch, exact = _pair(name, (25.0, 120.0))
    diverged_at = None
    for k in range(200):
        before = batch.states
        _step_both(batch, exact, 0.01)
        assert [s for s in batch.status] == [st.status for st in exact], k
        if diverged_at is None and batch.status[1] is StepperStatus.DIVERGED:
            diverged_at = k
            dense = batch.dense_output()
            np.testing.assert_array_equal(batch.states[1], before[1])
            np.testing.assert_array_equal(dense(0.5 * (batch.t_old + batch.t))[1], before[1])
    assert diverged_at is not None and batch.status[0] is StepperStatus.RUNNING
    batch.set_conditions(speed_nd=[25.0, 100.0])
    exact[1].set_conditions(speed_nd=100.0)
    assert [s for s in batch.status] == [st.status for st in exact] == [StepperStatus.RUNNING] * 2


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("change", [{"half_width": -1e-3}, {"half_width": [0.001, -0.001]}, {"offset": math.nan},
                                    {"offset": [0.0, math.inf]}, {"half_width": [0.001] * 3},
                                    {"offset": [[0.0, 0.0]]}, {"speed_nd": [10.0, 20.0, 30.0]},
                                    {"speed_nd": 10.0, "half_width": math.nan}])
def test_invalid_conditions_are_refused_and_change_nothing(name: str, change: dict[str, object]) -> None:
    """A negative half width, a non-finite offset, the wrong number of values: ValueError naming the value, and
    the states, conditions, regions, status and last step as they were (a valid speed given along with an
    invalid band is not applied either)."""
    batch, _ = _pair(name, (25.0, 25.0))
    batch.step(4.0)
    batch.step(1.0)
    t_mid = batch.t - 0.5
    before = (batch.states, batch.conditions, batch.regions.copy(), list(batch.status), batch.t_old,
              batch.dense_output()(t_mid))
    with pytest.raises(ValueError, match="|".join(change)):
        batch.set_conditions(**change)  # type: ignore[arg-type]
    after = (batch.states, batch.conditions, batch.regions, list(batch.status), batch.t_old,
             batch.dense_output()(t_mid))
    np.testing.assert_array_equal(after[0], before[0])
    for field in ("speed_nd", "offset", "half_width"):
        np.testing.assert_array_equal(getattr(after[1], field), getattr(before[1], field))
    np.testing.assert_array_equal(after[2], before[2])
    assert after[3:5] == before[3:5]
    np.testing.assert_array_equal(after[5], before[5])


@pytest.mark.parametrize("name", NAMES)
def test_t_old_after_a_step_new_states_a_run_and_a_reset(name: str) -> None:
    """``t_old`` is the start of the last step; new states or a run leave no last step (``t_old`` = ``t``, the
    dense output the current states), as the exact stepper's ``set_state``; a reset goes back to t̂ = 0."""
    batch, _ = _pair(name, (25.0, 40.0))
    batch.step(0.25)
    assert (batch.t_old, batch.t) == (0.0, 0.25)
    batch.set_states(batch.states[::-1].copy())
    assert batch.t_old == batch.t == 0.25
    np.testing.assert_array_equal(batch.dense_output()(0.25), batch.states)
    batch.step(0.0)
    assert (batch.t_old, batch.t) == (0.25, 0.25)
    batch.run(10, 0.01)
    assert batch.t_old == batch.t == pytest.approx(0.35)
    np.testing.assert_array_equal(batch.dense_output()(batch.t), batch.states)
    batch.reset()
    assert (batch.t_old, batch.t) == (0.0, 0.0)
