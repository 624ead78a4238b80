"""The one trajectory record (analysis/trajectory.py): simulate returns it, its views and analyses
agree with independent computations, the SI constructor holds conditions onto the sample times, and the
closed-loop kit's record is one."""

from __future__ import annotations

import csv
import io
import math

import numpy as np
import pytest

from flutter_ros.analysis.conditions import ConditionHistory, StepFunction
from flutter_ros.analysis.trajectory import Trajectory
from flutter_ros.model.config import FinConfig
from flutter_ros.model.freeplay import Region
from flutter_ros.model.system import AeroelasticSystem
from flutter_ros.studies.simulate import simulate
from flutter_ros.testing.response import ClosedLoopResponse

LINEAR = FinConfig().replace_dotted(**{"freeplay.enabled": False, "initial.beta": 0.01})


def test_simulate_returns_a_nondimensional_trajectory_with_named_views() -> None:
    run = simulate(LINEAR, 0.0, duration=5.0, dt=0.01)
    assert isinstance(run, Trajectory) and run.units == "nondim"
    assert run.t.shape == (501,) and run.states.shape == (501, 4)
    assert run.mode_names == ("alpha", "beta")
    assert run.beta[0] == 0.01 and run.alpha[0] == 0.0
    np.testing.assert_array_equal(run.beta_rate, run.states[:, 3])
    assert set(run.region.tolist()) == {int(Region.LINEAR)}
    assert run.speed_nd is not None and np.all(run.speed_nd == 0.0)
    assert run.time_label == "t \u03c90"


def test_dominant_frequency_of_the_free_linear_fin_is_an_eigenfrequency() -> None:
    """V = 0, no freeplay: the undamped fin oscillates at the modal frequencies |Im λ|/2π of the state
    matrix (np.linalg.eigvals, independent of the time integration); the PSD's strongest peak is one of
    them within its frequency resolution."""
    run = simulate(LINEAR, 0.0, duration=400.0, dt=0.02)
    a, _ = AeroelasticSystem(LINEAR).state_space(0.0, Region.LINEAR)
    modal = np.unique(np.round(np.abs(np.linalg.eigvals(a).imag) / (2 * math.pi), 12))
    spectrum = run.psd("beta", discard_transient=False)
    peak = float(spectrum.frequency[np.argmax(spectrum.psd)])
    assert np.min(np.abs(modal - peak)) <= 2 * spectrum.resolution
    portrait = run.phase_portrait("beta")
    np.testing.assert_array_equal(portrait.x, run.beta)


def test_csv_holds_the_arrays_with_documented_columns() -> None:
    run = simulate(FinConfig(), 25.0, duration=2.0, dt=0.01)
    stream = io.StringIO()
    run.write_csv(stream)
    rows = list(csv.reader(io.StringIO(stream.getvalue())))
    assert rows[0] == ["t_hat", "alpha_rad", "alpha_dot_rad", "beta_rad", "beta_dot_rad",
                       "hinge_moment_nondim", "region"]
    table = np.array([[float(v) for v in row] for row in rows[1:]])
    np.testing.assert_array_equal(table[:, 0], run.t)
    np.testing.assert_array_equal(table[:, 3], run.beta)
    np.testing.assert_array_equal(table[:, 5], run.hinge_moment)
    np.testing.assert_array_equal(table[:, 6].astype(int), run.region)


def test_from_fin_arrays_holds_conditions_onto_the_sample_times() -> None:
    t = np.linspace(0.0, 2.0, 201)
    zeros = np.zeros_like(t)
    run = Trajectory.from_fin_arrays(t, zeros, zeros, np.sin(t), np.cos(t), zeros, speed_t=[0.0, 1.0],
                                     airspeed_mps=[100.0, 150.0], offset_t=[0.5], offset=[0.002],
                                     signals={"speed_cmd": (np.array([1.0]), np.array([150.0]))})
    assert run.units == "si" and run.time_label == "t [s]"
    np.testing.assert_array_equal(run.airspeed_mps, np.where(t >= 1.0, 150.0, 100.0))
    np.testing.assert_array_equal(run.offset, np.full(t.size, 0.002))
    np.testing.assert_array_equal(run.beta_rate, np.cos(t))
    part = run.window(0.5, 1.5)
    assert part.t[0] >= 0.5 and part.t[-1] <= 1.5 and part.states.shape == (part.t.size, 4)
    assert part.signals["speed_cmd"][1].tolist() == [150.0]


def test_resample_puts_the_record_on_a_uniform_grid_within_the_spline_bound() -> None:
    """Jittered stamps (sorted after a shuffle, one repeated) of β = A sin ωt, β̇ = Aω cos ωt: the cubic
    resampling is within 5/384 h⁴ A ω⁴ (Hall & Meyer; 2x at the ends) of the closed form, a rate not recorded
    stays NaN, the conditions are held from the sample at or before each grid time."""
    rng = np.random.default_rng(3)
    t = np.sort(np.arange(400) * 0.01 + rng.uniform(-0.003, 0.003, 400))
    t = np.concatenate([t[:200], t[199:]])  # a repeated stamp: the first sample of it is kept
    amplitude, omega = 0.02, 2 * math.pi * 1.5
    beta, beta_rate = amplitude * np.sin(omega * t), amplitude * omega * np.cos(omega * t)
    offset = np.where(t >= 2.0, 0.003, 0.001)
    shuffled = rng.permutation(t.size)
    run = Trajectory.from_fin_arrays(t[shuffled], np.zeros(t.size), np.full(t.size, np.nan), beta[shuffled],
                                     beta_rate[shuffled], hinge_moment=2.0 * beta[shuffled], offset=offset[shuffled],
                                     metadata={"bag": "b"})
    grid = run.resample(0.01)
    assert np.allclose(np.diff(grid.t), 0.01) and grid.t[0] == t[0] and grid.t[-1] <= t[-1]
    h = float(np.max(np.diff(np.unique(t))))
    bound = 2 * 5 / 384 * h**4 * amplitude * omega**4
    assert np.max(np.abs(grid.beta - amplitude * np.sin(omega * grid.t))) <= bound
    assert np.max(np.abs(grid.beta_rate - amplitude * omega * np.cos(omega * grid.t))) <= bound * omega
    assert np.max(np.abs(grid.hinge_moment - 2.0 * amplitude * np.sin(omega * grid.t))) <= 2 * bound
    assert np.all(np.isnan(grid.alpha_rate)) and np.all(grid.alpha == 0.0)
    held = np.array([offset[np.flatnonzero(t <= s)[-1]] for s in grid.t])  # the last sample at or before
    np.testing.assert_array_equal(grid.offset, held)
    assert grid.metadata == {"bag": "b"} and grid.units == "si"
    linear = run.resample(0.01, method="linear", t_start=1.0, t_stop=2.0)
    assert linear.t[0] == 1.0 and linear.t[-1] <= 2.0
    assert np.max(np.abs(linear.beta - amplitude * np.sin(omega * linear.t))) <= h**2 / 8 * amplitude * omega**2


def test_head_tail_and_a_new_time_origin() -> None:
    t = np.linspace(10.0, 12.0, 201)
    zeros = np.zeros_like(t)
    run = Trajectory.from_fin_arrays(t, zeros, zeros, np.sin(t), np.cos(t),
                                     signals={"speed_cmd": (np.array([11.0]), np.array([150.0]))},
                                     conditions=ConditionHistory({"flight.speed": StepFunction([-np.inf, 11.5],
                                                                                         [100.0, 150.0])}))
    assert run.head(5).t.tolist() == t[:5].tolist() and run.tail(5).t.tolist() == t[-5:].tolist()
    assert run.tail(500).t.size == t.size and run.head(0).t.size == 0
    moved = run.relative_to(10.0)
    np.testing.assert_array_equal(moved.t, t - 10.0)
    assert moved.signal("speed_cmd")[0].tolist() == [1.0]
    assert moved.conditions["flight.speed"].times.tolist() == [-np.inf, 1.5]
    assert moved.condition("flight.speed")[-1] == 150.0 and moved.condition("flight.speed")[0] == 100.0
    closed = ClosedLoopResponse(t, zeros, np.sin(t), zeros, np.cos(t), zeros, zeros, zeros + 200.0)
    assert type(closed.resample()) is Trajectory and type(closed.tail(3)) is Trajectory


def test_shapes_are_checked() -> None:
    with pytest.raises(ValueError):
        Trajectory(np.arange(3.0), np.zeros((3, 3)))
    with pytest.raises(ValueError):
        Trajectory(np.arange(3.0), np.zeros((3, 4)), hinge_moment=np.zeros(2))


def test_the_closed_loop_record_is_a_trajectory() -> None:
    t = np.linspace(0.0, 1.0, 101)
    ones = np.ones_like(t)
    run = ClosedLoopResponse(t, 0 * ones, 0.01 * np.sin(40 * t), 0 * ones, 0.4 * np.cos(40 * t), ones, 0 * ones,
                             200 * ones, commands_sent=7)
    assert isinstance(run, Trajectory)
    np.testing.assert_array_equal(run.airspeed_mps, 200 * ones)
    assert run.commands_sent == 7 and run.bag is None
    part = run.window(0.5)
    assert isinstance(part, ClosedLoopResponse) and part.commands_sent == 7


def test_the_reader_returns_a_trajectory_of_a_recorded_bag(tmp_path) -> None:
    """A bag written with a flight condition every 10th state (speed 300 + k m/s at state k): the record
    holds the states as read, the speed held onto every state stamp, and the speed as a step function."""
    from flutter_ros.fin.run_reader import read_fin_run
    from tests.bag.bag_helpers import write_sample_bag

    write_sample_bag(tmp_path / "run", n=60)
    run = read_fin_run(tmp_path / "run")
    assert isinstance(run, Trajectory) and run.units == "si"
    np.testing.assert_array_equal(run.t, np.arange(60) * 1_000_000 / 1e9)  # the stamps, one rounding
    np.testing.assert_array_equal(run.airspeed_mps, 300.0 + 10 * (np.arange(60) // 10))
    np.testing.assert_array_equal(run.condition("airspeed_mps"), run.airspeed_mps)
    assert run.state_rate == pytest.approx(1000.0)
    assert run.conditions["airspeed_mps"].changes[0] == (pytest.approx(0.01), 310.0)
    assert run.window(0.02).conditions is run.conditions


def test_the_reader_over_a_log_time_span_keeps_what_was_logged_within_it(tmp_path) -> None:
    """The sample bag: state k logged at t0 + k ms (its moment 1 ns later), a flight condition at every 10th
    state (speed 300 + k m/s), commands at every 25th. Over the log times of states 15..44: those states,
    their moments, the speed in force at state 15 (that of state 10, logged before the span) and its changes,
    and the commands logged within the span only."""
    from flutter_ros.fin.run_reader import read_fin_run
    from tests.bag.bag_helpers import write_sample_bag

    t0 = 1_700_000_000_000_000_000
    write_sample_bag(tmp_path / "run", n=60)
    span = (t0 + 15_000_000, t0 + 44_000_000 + 1)
    run = read_fin_run(tmp_path / "run", log_span=span)
    k = np.arange(15, 45)
    np.testing.assert_array_equal(run.t, k * 1_000_000 / 1e9)
    np.testing.assert_array_equal(run.beta, -0.002 * k)
    np.testing.assert_array_equal(run.hinge_moment, 0.1 * k - 2.0)
    np.testing.assert_array_equal(run.airspeed_mps, 300.0 + 10 * (k // 10))
    airspeed = run.conditions["airspeed_mps"]
    assert airspeed.initial == 310.0 and [v for _t, v in airspeed.changes] == [320.0, 330.0, 340.0]
    assert run.signal("speed_cmd")[1].tolist() == [275.0]
    assert run.signal("offset_cmd")[1].tolist() == [pytest.approx(0.05)]
    assert run.metadata["log_span"] == span
    assert read_fin_run(tmp_path / "run", log_span=(1, 0)).t.size == 0  # an empty span: no samples


def test_a_step_function_restricted_to_a_span_equals_it_there() -> None:
    from flutter_ros.analysis.conditions import StepFunction

    speed = StepFunction(np.array([-math.inf, 1.0, 2.0, 3.0]), np.array([100.0, 110.0, 120.0, 130.0]))
    part = speed.restricted(1.5, 2.5)
    assert part.initial == 110.0 and part.changes == [(2.0, 120.0)] and part.times[0] == 1.5
    grid = np.linspace(1.5, 2.5, 11)
    np.testing.assert_array_equal(part.at(grid), speed.at(grid))
    assert speed.restricted(2.0, 3.0).changes == [(3.0, 130.0)]  # a change at the start is its value there
    assert speed.restricted(-5.0, 0.5).initial == 100.0
