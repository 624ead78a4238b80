"""The batch stepper base (integrate/batch_base.py, integrate/batch_dense.py), on the compiled batch and on a
batch of exact steppers: the dense output within the last step, live changes of the speed and of the freeplay
band, the status and the refusals, per-trajectory bands and starts, the output grid, each trajectory against an
ExactStepper (the independent single-trajectory implementation) given the same steps and changes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flutter_ros.integrate import make_batch
from flutter_ros.integrate.base import StepperStatus
from flutter_ros.integrate.batch_base import BatchStepper
from flutter_ros.integrate.exact import ExactStepper
from flutter_ros.model.config import FinConfig
from flutter_ros.model.system import LINEAR

#: the compiled batch (numba) and a batch of exact steppers (the base's bookkeeping around single steppers)
NAMES = ["compiled", "exact"]
DT = 0.01
DELTA = FinConfig().freeplay.half_width
#: damped, the LCO of Fig. 8, V = 0 (no eigenbasis inside the band: delegated to an ExactStepper), above the
#: linear flutter speed V_F = 115 (diverges within half a unit of t̂ from the configuration's initial state)
SPEEDS = (5.0, 25.0, 0.0, 120.0)


def _pair(name: str, speeds: tuple[float, ...]) -> tuple[BatchStepper, list[ExactStepper]]:
    batch = make_batch(name, FinConfig(), list(speeds))
    return batch, [ExactStepper(FinConfig(), v) for v in speeds]


def _step_both(batch: BatchStepper, exact: list[ExactStepper], dt: float) -> np.ndarray:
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
    assert isinstance(batch, BatchStepper)
    for _ in range(8):
        _step_both(batch, exact, 0.5)
    start = batch.states
    switches = _step_both(batch, exact, 3.0)
    assert switches[1] >= 2
    if name == "compiled":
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


# ---- side by side with the exact steppers over thousands of steps ----
CONTRACT_SPEEDS = (5.0, 25.0, 150.0)  # damped, the LCO of Fig. 8, above the linear flutter speed V_F = 115


def _stepped_together(name: str, speed_change_at: int | None) -> tuple[BatchStepper, list[ExactStepper]]:
    """A batch and one exact stepper per trajectory, 3000 steps of 0.01 t̂ side by side (the switches of every
    step compared); at step ``speed_change_at`` the LCO trajectory is slowed to the damped speed, live, on both."""
    batch = make_batch(name, FinConfig(), list(CONTRACT_SPEEDS))
    exact = [ExactStepper(FinConfig(), v) for v in CONTRACT_SPEEDS]
    for k in range(3000):
        if k == speed_change_at:
            slowed = [CONTRACT_SPEEDS[0], CONTRACT_SPEEDS[0], CONTRACT_SPEEDS[2]]
            assert batch.set_conditions(speed_nd=slowed).speed_nd.tolist() == slowed
            exact[1].set_conditions(speed_nd=CONTRACT_SPEEDS[0])
        assert batch.step(0.01).tolist() == [st.step(0.01) for st in exact]
    return batch, exact


@pytest.mark.parametrize("name", NAMES)
def test_batch_steppers_follow_the_batch_contract(name: str) -> None:
    """Each trajectory of a batch is the exact stepper at its conditions: the same switches step by step, the
    same states (the bound of tests/integrate/test_compiled), the same status (divergence above flutter) and
    conditions; ``t_old``/``t`` kept; ``reset`` back to t̂ = 0."""
    batch, exact = _stepped_together(name, None)
    assert batch.t_old == pytest.approx(29.99, abs=1e-9) and batch.t == pytest.approx(30.0, abs=1e-9)
    for j, st in enumerate(exact):
        np.testing.assert_allclose(batch.states[j], st.state, rtol=0, atol=1e-10, err_msg=f"V = {CONTRACT_SPEEDS[j]}")
        assert batch.status[j] is st.status, j
        assert batch.conditions.at(j) == st.conditions
    assert batch.status[2] is StepperStatus.DIVERGED
    assert batch.set_conditions(speed_nd=1.0).speed_nd.tolist() == [1.0] * 3
    assert batch.status[2] is StepperStatus.RUNNING  # a speed below the one it diverged at clears it
    batch.reset()
    assert (batch.t_old, batch.t) == (0.0, 0.0) and all(s is StepperStatus.RUNNING for s in batch.status)


@pytest.mark.parametrize("name", NAMES)
def test_batch_live_speed_change_is_the_exact_steppers(name: str) -> None:
    """After a live speed change (the LCO at V = 25 slowed to V = 5 at t̂ = 15) each trajectory of the batch
    is the exact stepper started there from the batch's own state at the new speed: same switches, states
    within the bound of tests/integrate/test_compiled over the next 15 t̂.

    The comparison starts from the batch's state because this transient amplifies any difference by about
    1e5: two exact steppers 8e-15 apart at the change (the round-off the batch and the exact stepper gather
    in 1500 steps of the limit cycle) end 6e-10 apart, which says nothing about the batch (asserted too).
    """
    batch = make_batch(name, FinConfig(), list(CONTRACT_SPEEDS))
    through = ExactStepper(FinConfig(), CONTRACT_SPEEDS[1])  # the exact stepper that lives through the change
    for _ in range(1500):
        batch.step(0.01)
        through.step(0.01)
    gathered = np.abs(batch.states[1] - through.state).max()
    assert gathered < 1e-12
    batch.set_conditions(speed_nd=[CONTRACT_SPEEDS[0], CONTRACT_SPEEDS[0], CONTRACT_SPEEDS[2]])
    through.set_conditions(speed_nd=CONTRACT_SPEEDS[0])
    exact = ExactStepper(FinConfig(), CONTRACT_SPEEDS[0])
    exact.set_state(batch.states[1])
    for _ in range(1500):
        assert batch.step(0.01)[1] == exact.step(0.01)
        through.step(0.01)
    np.testing.assert_allclose(batch.states[1], exact.state, rtol=0, atol=1e-10)
    if name == "compiled":
        # why from the batch's state: two exact steppers `gathered` apart at the change end far more apart
        # (the batch of exact steppers gathers nothing: it is them)
        assert np.abs(through.state - exact.state).max() > 1e3 * gathered


# ---- per-trajectory bands and starts, the linear system, the output grid ----
def _scalar_history(cfg, speed, n_steps, system, offset=None, state=None):
    st = ExactStepper(cfg, speed, system=system)
    if offset is not None:
        st.set_conditions(offset=offset)
    if state is not None:
        st.set_state(state)
    xs = [st.state]
    for _ in range(n_steps):
        st.step(DT)
        xs.append(st.state)
    return np.array(xs), st


@pytest.mark.slow
@pytest.mark.parametrize("name", NAMES)
def test_per_trajectory_offsets_and_initial_states(name: str) -> None:
    cfg = FinConfig()
    offsets = np.array([0.0, math.radians(0.05), math.radians(-0.3)])
    x0 = np.array([[0.0, math.radians(0.1), 0.0, 0.0],
                   [math.radians(0.2), 0.0, 0.0, 0.01],
                   [0.0, math.radians(0.5), -0.002, 0.0]])
    speeds = [30.0, 30.0, 50.0]
    batch = make_batch(name, cfg, speeds, offsets=offsets, initial_states=x0)
    run = batch.run(3000, DT)
    for j in range(3):
        xs, st = _scalar_history(cfg, speeds[j], 3000, batch.systems[0], offset=offsets[j], state=x0[j])
        assert batch.switch_count[j] == st.switch_count > 50
        np.testing.assert_allclose(run.states[:, j], xs, rtol=0, atol=1e-10)


@pytest.mark.parametrize("name", NAMES)
def test_linear_trajectories_and_zero_band_equal_the_linear_system(name: str) -> None:
    base = FinConfig()
    linear = base.replace_dotted(**{"freeplay.enabled": False})
    zero_band = base.replace_dotted(**{"freeplay.half_width": 0.0, "initial.beta": 0.002})
    lin = make_batch(name, linear, [30.0], initial_states=np.array([0.0, 0.002, 0.0, 0.0]))
    zb = make_batch(name, zero_band, [30.0])
    a, b = lin.run(2000, DT), zb.run(2000, DT)
    assert lin.regions[0] == LINEAR
    assert zb.switch_count[0] > 10
    np.testing.assert_allclose(a.states, b.states, rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", NAMES)
def test_start_on_the_edge_moving_outward_is_no_crossing(name: str) -> None:
    """At V = 69.21 the Table 1 start (β on the edge, zero rates) is classified outward; the
    round-off of the modal reconstruction there (~1e-19 rad) must not count as a dip below the edge."""
    cfg = FinConfig()
    batch = make_batch(name, cfg, [np.linspace(1, 120, 240)[137]])
    assert batch.regions[0] == 1
    assert batch.step(0.02)[0] == 0
    batch.run(100, 0.02)
    assert 0 < batch.switch_count[0] < 100


@pytest.mark.parametrize("name", NAMES)
def test_states_unchanged_by_tangent_tracking(name: str) -> None:
    cfg = FinConfig()
    ref = make_batch(name, cfg, [13.0, 60.0]).run(1500, DT)
    run = make_batch(name, cfg, [13.0, 60.0], tangent=True).run(1500, DT, lyapunov_transient=5.0)
    np.testing.assert_array_equal(run.states, ref.states)
    assert run.lyapunov.shape == (2,) and ref.lyapunov is None


@pytest.mark.parametrize("name", NAMES)
def test_run_output_every_and_time_bookkeeping(name: str) -> None:
    cfg = FinConfig()
    a = make_batch(name, cfg, [30.0, 130.0])
    full = a.run(1000, DT)
    b = make_batch(name, cfg, [30.0, 130.0])
    sparse = b.run(1000, DT, every=10)
    np.testing.assert_allclose(sparse.states[:, 0], full.states[::10, 0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(sparse.t, full.t[::10])
    assert a.t == pytest.approx(10.0) and b.t == pytest.approx(10.0)
    assert full.diverged.tolist() == sparse.diverged.tolist() == [False, True]
    # a divergent trajectory is held at its last sample inside the bound: with every = 1 the state its
    # step started from, exactly as ExactStepper holds it
    xs, st = _scalar_history(cfg, 130.0, 1000, a.systems[0])
    assert st.diverged
    np.testing.assert_allclose(full.states[:, 1], xs, rtol=0, atol=1e-10)
    for run in (full, sparse):
        assert np.abs(run.states[:, 1, :2]).max() <= math.radians(20.0)
        np.testing.assert_array_equal(run.states[-20:, 1], np.broadcast_to(run.states[-1, 1], (20, 4)))
