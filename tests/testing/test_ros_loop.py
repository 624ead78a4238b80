"""Closed loops through DDS with the kit: the sim node on its own ROS domain, lockstep at 1 kHz.

Each test has its own ROS_DOMAIN_ID (100-119). The open-loop reference comes from the core
(test_core_laws.py); a lockstep run over ROS is the core loop bit for bit (tested below), so the
closed-loop numbers are the same either way.
"""

import math
import sys

import numpy as np
import pytest
from rclpy.parameter import Parameter

from flutter_ros.controllers import pd_hold
from flutter_ros.controllers.laws import LcoSuppressor, PdHold, ZeroOffset
from flutter_ros.testing import BetaKick, PitchImpulse, Profile, run_core_loop
from flutter_ros.testing.harness import ExternalController, NodeController

DELTA = math.radians(0.1)
LCO_SPEED = 200.0
QUIET_SPEED = 50.0
SUPPRESSION_RATIO = 0.1  # stated in docs/controller-testing.md; measured 1/43
DURATION = 3.0
SIGNALS = ("alpha", "beta", "alpha_rate", "beta_rate", "hinge_moment", "offset", "airspeed_mps")


@pytest.fixture(scope="module")
def open_loop_amplitude():
    return run_core_loop(ZeroOffset(), speed=LCO_SPEED, duration=DURATION).lco_amplitude()


def assert_same_run(ros, core) -> None:
    assert ros.t.size == core.t.size
    assert np.allclose(ros.t, core.t, rtol=0.0, atol=1e-12)  # ns stamps vs k * period
    for name in SIGNALS:
        assert np.array_equal(getattr(ros, name), getattr(core, name)), name


def test_suppressor_cuts_the_lco_over_dds(fin_sim, open_loop_amplitude):
    r = fin_sim.run(LcoSuppressor(), speed=LCO_SPEED, duration=DURATION)
    assert r.t.size == round(DURATION / 0.001) + 1 and r.t[0] == 0.0  # from the t = 0 state, no kick needed
    assert r.commands_sent == r.t.size - 1  # one command per state but the last
    ratio = r.lco_amplitude() / open_loop_amplitude
    assert ratio <= SUPPRESSION_RATIO, f"amplitude ratio {ratio:.3g}"


def test_command_delay_beyond_one_period_destroys_the_suppression(fin_sim, open_loop_amplitude):
    tolerated = fin_sim.run(LcoSuppressor(), speed=LCO_SPEED, duration=DURATION, delay=0.001)
    harmful = fin_sim.run(LcoSuppressor(), speed=LCO_SPEED, duration=DURATION, delay=0.003)
    assert tolerated.lco_amplitude() <= SUPPRESSION_RATIO * open_loop_amplitude
    assert harmful.lco_amplitude() > open_loop_amplitude
    assert harmful.lco_amplitude() > 10 * tolerated.lco_amplitude()


def test_lockstep_runs_are_byte_identical(fin_sim):
    first = fin_sim.run(LcoSuppressor(), speed=LCO_SPEED, duration=1.0, drop_rate=0.1, seed=7)
    second = fin_sim.run(LcoSuppressor(), speed=LCO_SPEED, duration=1.0, drop_rate=0.1, seed=7)
    assert first.commands_dropped > 50
    assert first.state_bytes() == second.state_bytes()


def test_lockstep_run_is_the_core_loop_bit_for_bit(fin_sim):
    """A speed step, kicks mid-run and drops: the run over DDS is the core loop's, value for value, so
    each kick acted at its own time and each speed change from its own step."""
    args = dict(speed=Profile.step(150.0, LCO_SPEED, at=0.3), duration=0.8, drop_rate=0.05, seed=3,
                disturbances=[BetaKick(2 * DELTA), PitchImpulse(0.4, 0.03), BetaKick(beta_rate=-0.05, at=0.55)])
    r = fin_sim.run(LcoSuppressor(), **args)
    assert_same_run(r, run_core_loop(LcoSuppressor(), **args))
    assert r.beta[0] == 2 * DELTA and r.airspeed_mps[400] == LCO_SPEED


@pytest.mark.fin_sim(launch="executable")
def test_controller_in_another_process_closes_the_loop(fin_sim, open_loop_amplitude):
    """Sim executable and controller are both child processes: the loop exists only through DDS."""
    controller = ExternalController([sys.executable, "-m", "flutter_ros.controllers.lco_suppressor",
                                     "--ros-args", "-p", "state_reliability:=reliable"])
    r = fin_sim.run(controller, speed=LCO_SPEED, duration=2.0)
    assert r.commands_sent == r.t.size - 1  # every step by a command of the controller, from the t = 0 state on
    assert r.lco_amplitude() <= SUPPRESSION_RATIO * open_loop_amplitude
    assert_same_run(r, run_core_loop(LcoSuppressor(), speed=LCO_SPEED, duration=2.0))


def test_below_onset_a_do_nothing_controller_leaves_it_decaying(fin_sim):
    r = fin_sim.run(ZeroOffset(), speed=QUIET_SPEED, duration=DURATION)
    assert r.regime().regime == "damped"
    assert r.window(2.0).lco_amplitude() < 1e-3 * DELTA


def test_below_onset_a_mid_run_pitch_impulse_decays(fin_sim):
    """50 m/s (V = 5), a 0.01 rad/s gust at t = 1 s: the pitch rate jumps by it at that very state, then the
    motion dies away window after window, and the fin stays where it rests on its band's edge (no rattle
    across the band, which a larger gust, 0.02 rad/s, starts at this speed)."""
    kick = PitchImpulse(1.0, 0.01)
    r = fin_sim.run(ZeroOffset(), speed=QUIET_SPEED, duration=DURATION, disturbances=[kick])
    calm = run_core_loop(ZeroOffset(), speed=QUIET_SPEED, duration=DURATION)  # the same run without the gust
    k = 1000  # t = 1.0 s
    assert r.t[k] == 1.0
    assert np.array_equal(r.alpha_rate[:k], calm.alpha_rate[:k]) and np.array_equal(r.alpha[:k + 1], calm.alpha[:k + 1])
    assert r.alpha_rate[k] - calm.alpha_rate[k] == pytest.approx(kick.alpha_rate, rel=1e-9)
    peaks = [float(np.max(np.abs(r.window(a, a + 0.5).alpha_rate))) for a in (1.0, 1.5, 2.0, 2.5)]
    assert all(b < a for a, b in zip(peaks, peaks[1:])), peaks
    assert peaks[-1] < 0.3 * peaks[0], peaks  # 0.25 measured
    after = r.window(1.0)
    assert np.ptp(after.beta) < 0.01 * DELTA and after.regime().regime == "damped"  # 0.0023 δ measured


def test_at_lco_speed_the_response_returns_to_the_lco_after_a_pitch_impulse(fin_sim):
    """200 m/s (V = 20, in the LCO₁ band), a gust at t = 1.5 s of a third of the cycle's own pitch-rate
    swing: the cycle is thrown off (pitch-rate swing up by more than 20 %), then the same limit cycle comes
    back within 2 s."""
    lco = run_core_loop(ZeroOffset(), speed=LCO_SPEED, duration=4.0)  # undisturbed

    def swing(resp, a, b):
        return float(np.ptp(resp.window(a, b).alpha_rate))

    kick = PitchImpulse(1.5, swing(lco, 1.0, 1.5) / 3)
    r = fin_sim.run(ZeroOffset(), speed=LCO_SPEED, duration=4.0, disturbances=[kick])

    assert swing(r, 1.5, 2.0) > 1.2 * swing(lco, 1.5, 2.0)  # thrown off
    late = r.window(3.5, 4.0)
    assert late.regime().regime == "limit_cycle"
    assert late.lco_amplitude() == pytest.approx(lco.window(3.5, 4.0).lco_amplitude(), rel=1e-3)
    assert swing(r, 3.5, 4.0) == pytest.approx(swing(lco, 3.5, 4.0), rel=1e-2)
    assert late.lco_amplitude() > DELTA  # still across the band: the cycle, not a decay


def test_pd_hold_node_tracks_a_step_target(fin_sim):
    """An rclpy node controller, relayed by the harness; with a mid-run gust it gives exactly the states
    of the same law called directly."""
    target = math.radians(1.0)
    node = NodeController(lambda ctx: pd_hold.make_node(context=ctx, parameter_overrides=[
        Parameter("target", value=target), Parameter("kp", value=1.0), Parameter("kd", value=0.001),
        Parameter("filter_bandwidth", value=0.0)]))
    gust = [PitchImpulse(0.5, 0.02)]
    r = fin_sim.run(node, speed=QUIET_SPEED, duration=1.0, disturbances=gust)
    assert abs(float(r.window(0.5).beta.mean()) - target) <= 0.55 * DELTA  # δ/(1 + kp) with kp = 1
    assert r.settling_time(target, DELTA) < 0.1
    assert r.commands_sent == r.t.size - 1
    law = PdHold(kp=1.0, kd=0.001, filter_bandwidth=0.0)
    law.target = target
    assert_same_run(r, run_core_loop(law, speed=QUIET_SPEED, duration=1.0, disturbances=gust))


@pytest.mark.fin_sim(mode="sim_time", real_time_factor=1.0)
def test_sim_time_mode_free_running_below_onset_decays(fin_sim):
    """Sim time: the sim steps on its own clock; the loop is not synchronous (so not for the suppressor)."""
    r = fin_sim.run(ZeroOffset(), speed=QUIET_SPEED, duration=1.0)
    assert r.t.size > 500 and (r.t[1:] > r.t[:-1]).all()
    assert r.regime().regime == "damped"


@pytest.mark.slow
@pytest.mark.fin_sim(mode="sim_time", real_time_factor=1.0)
def test_sim_time_mode_long_free_run_does_not_stall(fin_sim):
    """Ten seconds of a free-running 1 kHz sim reach the end (a reliable state reader once stalled after ~8 s).

    V = 25 (250 m/s) is inside the default model's first limit-cycle band, so the record must show β
    oscillating through the freeplay (half peak-to-peak at least the half width δ = 0.1°).
    """
    r = fin_sim.run(ZeroOffset(), speed=250.0, duration=10.0)
    assert r.t[-1] >= 10.0 - 1e-9 and (np.diff(r.t) > 0).all()
    late = r.t >= 5.0
    assert 0.5 * (r.beta[late].max() - r.beta[late].min()) >= math.radians(0.1)
