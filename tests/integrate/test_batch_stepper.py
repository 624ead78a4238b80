"""BatchStepper against the scalar ExactStepper: same physics, state by state, switch by switch."""

import math

import numpy as np
import pytest

from flutter_ros.integrate.batch import BatchStepper
from flutter_ros.integrate.exact import ExactStepper
from flutter_ros.model.config import FinConfig
from flutter_ros.model.system import LINEAR

DT = 0.01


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
@pytest.mark.parametrize("engine", ["run", "step"])
def test_batch_matches_exact_stepper_over_hundreds_of_switches(engine):
    """``run`` (event by event) and ``step`` (step-synchronous) against the scalar stepper, sample by sample."""
    cfg = FinConfig()
    speeds = [25.0, 40.0, 60.0, 85.0]
    n_steps = 6000
    batch = BatchStepper(cfg, speeds)
    if engine == "run":
        states = batch.run(n_steps, DT).states
    else:
        states = [batch.states]
        for _ in range(n_steps):
            batch.step(DT)
            states.append(batch.states)
        states = np.array(states)
    system = batch.systems[0]
    for j, v in enumerate(speeds):
        xs, st = _scalar_history(cfg, v, n_steps, system)
        assert st.switch_count >= 300
        assert batch.switch_count[j] == st.switch_count
        assert batch.regions[j] == st.region
        np.testing.assert_allclose(states[:, j], xs, rtol=0, atol=1e-10)


@pytest.mark.slow
def test_per_trajectory_offsets_and_initial_states():
    cfg = FinConfig()
    offsets = np.array([0.0, math.radians(0.05), math.radians(-0.3)])
    x0 = np.array([[0.0, math.radians(0.1), 0.0, 0.0],
                   [math.radians(0.2), 0.0, 0.0, 0.01],
                   [0.0, math.radians(0.5), -0.002, 0.0]])
    speeds = [30.0, 30.0, 50.0]
    batch = BatchStepper(cfg, speeds, offsets=offsets, initial_states=x0)
    run = batch.run(3000, DT)
    for j in range(3):
        xs, st = _scalar_history(cfg, speeds[j], 3000, batch.systems[0], offset=offsets[j], state=x0[j])
        assert batch.switch_count[j] == st.switch_count > 50
        np.testing.assert_allclose(run.states[:, j], xs, rtol=0, atol=1e-10)


@pytest.mark.slow
def test_speed_change_and_divergence_follow_exact_stepper():
    cfg = FinConfig()
    batch = BatchStepper(cfg, [40.0, 130.0])
    scalar = [ExactStepper(cfg, v, system=batch.systems[0]) for v in (40.0, 130.0)]
    for k in range(4000):
        if k == 2000:
            batch.set_speeds([70.0, 130.0])
            scalar[0].set_conditions(speed_nd=70.0)
        batch.step(DT)
        for st in scalar:
            st.step(DT)
    assert batch.diverged.tolist() == [s.diverged for s in scalar] == [False, True]
    for j, st in enumerate(scalar):
        np.testing.assert_allclose(batch.states[j], st.state, rtol=0, atol=1e-10)
        assert batch.switch_count[j] == st.switch_count


def test_linear_trajectories_and_zero_band_equal_the_linear_system():
    base = FinConfig()
    linear = base.replace_dotted(**{"freeplay.enabled": False})
    zero_band = base.replace_dotted(**{"freeplay.half_width": 0.0, "initial.beta": 0.002})
    lin = BatchStepper(linear, [30.0], initial_states=[0.0, 0.002, 0.0, 0.0])
    zb = BatchStepper(zero_band, [30.0])
    a, b = lin.run(2000, DT), zb.run(2000, DT)
    assert lin.regions[0] == LINEAR
    assert zb.switch_count[0] > 10
    np.testing.assert_allclose(a.states, b.states, rtol=0, atol=1e-12)


def test_start_on_the_edge_moving_outward_is_no_crossing():
    """At V = 69.21 the Table 1 start (β on the edge, zero rates) is classified outward; the
    round-off of the modal reconstruction there (~1e-19 rad) must not count as a dip below the edge."""
    cfg = FinConfig()
    batch = BatchStepper(cfg, [np.linspace(1, 120, 240)[137]])
    assert batch.regions[0] == 1
    assert batch.step(0.02)[0] == 0
    batch.run(100, 0.02)
    assert 0 < batch.switch_count[0] < 100


def test_states_unchanged_by_tangent_tracking():
    cfg = FinConfig()
    ref = BatchStepper(cfg, [13.0, 60.0]).run(1500, DT)
    run = BatchStepper(cfg, [13.0, 60.0], tangent=True).run(1500, DT, lyapunov_transient=5.0)
    np.testing.assert_array_equal(run.states, ref.states)
    assert run.lyapunov.shape == (2,) and ref.lyapunov is None


def test_run_output_every_and_time_bookkeeping():
    cfg = FinConfig()
    a = BatchStepper(cfg, [30.0, 130.0])
    full = a.run(1000, DT)
    b = BatchStepper(cfg, [30.0, 130.0])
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
