"""The laws on the physics core directly (no ROS): the physical numbers the ROS tests then reproduce.

Table 1 configuration, reference scales L = 1 m, ω0 = 10 rad/s (U = 200 m/s is V = 20), 1 kHz loop.
"""

import math

import pytest

from flutter_ros.controllers.laws import LcoSuppressor, PdHold, ZeroOffset
from flutter_ros.testing import BetaKick, CommandLink, PitchImpulse, Profile, run_core_loop

DELTA = math.radians(0.1)  #: freeplay half width δ of Table 1 [rad]
LCO_SPEED = 200.0  #: U [m/s] (V = 20): the open loop limit-cycles (LCO onset from Table 1's β(0) = δ: 80-90 m/s)
QUIET_SPEED = 50.0  #: U [m/s] (V = 5): below the onset
#: stated suppression: the closed-loop β amplitude is at most this share of the open loop's (measured 1/43)
SUPPRESSION_RATIO = 0.1
TOLERATED_DELAY = 0.001  #: [s] one control period: still suppressed
HARMFUL_DELAY = 0.002  #: [s] two periods: the switching law resonates with the fin mode


@pytest.fixture(scope="module")
def open_loop():
    return run_core_loop(ZeroOffset(), speed=LCO_SPEED, duration=6.0)


def test_open_loop_limit_cycles_at_the_test_speed(open_loop):
    assert open_loop.regime().regime in ("limit_cycle", "chaotic")
    assert open_loop.lco_amplitude() > DELTA  # β leaves the band: beyond ±δ
    assert 10.0 < open_loop.dominant_frequency() < 20.0  # Hz; 13.7 measured (1.37 cycles per unit ω0 t)


def test_suppressor_cuts_the_beta_amplitude(open_loop):
    closed = run_core_loop(LcoSuppressor(), speed=LCO_SPEED, duration=6.0)
    ratio = closed.lco_amplitude() / open_loop.lco_amplitude()
    assert ratio <= SUPPRESSION_RATIO, f"amplitude ratio {ratio:.3g}"
    assert closed.peak_hinge_moment(after=3.0) < 0.2 * open_loop.peak_hinge_moment(after=3.0)


def test_suppressor_tolerates_one_period_of_delay_and_not_two(open_loop):
    ok = run_core_loop(LcoSuppressor(), speed=LCO_SPEED, duration=6.0, delay=TOLERATED_DELAY)
    bad = run_core_loop(LcoSuppressor(), speed=LCO_SPEED, duration=6.0, delay=HARMFUL_DELAY)
    assert ok.lco_amplitude() <= SUPPRESSION_RATIO * open_loop.lco_amplitude()
    assert bad.lco_amplitude() > open_loop.lco_amplitude()  # worse than no control at all (measured 60x)


def test_below_onset_doing_nothing_decays():
    r = run_core_loop(ZeroOffset(), speed=QUIET_SPEED, duration=6.0)
    assert r.regime().regime == "damped"
    assert r.window(4.0).lco_amplitude() < 1e-3 * DELTA


def test_below_onset_a_pitch_impulse_decays():
    r = run_core_loop(ZeroOffset(), speed=QUIET_SPEED, duration=6.0, disturbances=[PitchImpulse(1.0, 0.001)])
    early, late = r.window(1.0, 2.0), r.window(5.0)
    assert max(abs(early.alpha_rate)) > 0.5 * 0.001  # the impulse is there
    assert max(abs(late.alpha_rate)) < 0.15 * max(abs(early.alpha_rate))  # 0.08 measured


def test_pd_hold_tracks_a_step_target():
    pd = PdHold(kp=1.0, kd=0.001, filter_bandwidth=0.0)  # unfiltered: stable on the 1 kHz lockstep loop (tuning)
    target = math.radians(1.0)

    def law(m):
        pd.target = target if m.t >= 0.5 else 0.0
        return pd(m)

    r = run_core_loop(law, speed=QUIET_SPEED, duration=2.0)
    late = r.window(1.5)
    error = abs(float(late.beta.mean()) - target)
    assert error <= DELTA / (1.0 + pd.kp) * 1.05  # the freeplay error δ/(1 + kp), halved by kp = 1
    assert r.settling_time(target, DELTA, after=0.5) < 0.6  # within δ 0.1 s after the step


def test_beta_kick_sets_the_initial_fin_angle():
    r = run_core_loop(None, speed=QUIET_SPEED, duration=0.01, disturbances=[BetaKick(3 * DELTA)])
    assert r.beta[0] == 3 * DELTA


def test_a_mid_run_kick_jumps_the_rate_at_its_own_state():
    """A kick at t is in the state at t (as the lockstep run over ROS has it): the rate jumps, the angles not."""
    calm = run_core_loop(None, speed=QUIET_SPEED, duration=0.1)
    r = run_core_loop(None, speed=QUIET_SPEED, duration=0.1,
                      disturbances=[BetaKick(beta_rate=0.05, at=0.05), PitchImpulse(0.05, 0.01)])
    k = 50
    assert (r.beta[: k + 1] == calm.beta[: k + 1]).all() and (r.beta_rate[:k] == calm.beta_rate[:k]).all()
    assert r.beta_rate[k] - calm.beta_rate[k] == pytest.approx(0.05, rel=1e-9)
    assert r.alpha_rate[k] - calm.alpha_rate[k] == pytest.approx(0.01, rel=1e-9)


def test_a_deflection_is_only_an_initial_condition():
    with pytest.raises(ValueError, match="initial condition"):
        BetaKick(DELTA, at=1.0)
    with pytest.raises(ValueError, match="at must be"):
        PitchImpulse(-1.0, 0.01)


def test_profiles():
    ramp = Profile.ramp_up_down(50.0, 200.0, start=1.0, ramp=2.0, dwell=1.0)
    assert [ramp(t) for t in (0.0, 2.0, 3.5, 5.0, 9.0)] == [50.0, 125.0, 200.0, 125.0, 50.0]
    step = Profile.step(0.0, 1.0, at=0.5)
    assert (step(0.499), step(0.5)) == (0.0, 1.0)
    assert Profile.hold(3.0).then(Profile.step(3.0, 4.0, at=2.0))(2.5) == 4.0


def test_link_delays_and_drops():
    link = CommandLink(delay=0.002, drop_rate=0.5, seed=1)
    seen = []
    for k in range(1000):
        link.send(k * 0.001, float(k))
        seen.append(link.output(k * 0.001))
    assert seen[:2] == [0.0, 0.0]  # nothing has arrived yet: the initial offset
    assert all(seen[k] <= k - 2 for k in range(2, 1000))  # at least 2 ms old
    assert all(b >= a for a, b in zip(seen, seen[1:]))  # a dropped command holds the previous one
    assert 400 < link.dropped < 600
