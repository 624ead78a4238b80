"""Closed loops through DDS with the kit: the sim node on its own ROS domain, lockstep at 1 kHz.

Each test has its own ROS_DOMAIN_ID (100-119). The open-loop reference comes from the core
(test_core_laws.py shows both agree); the closed-loop numbers come from the run over ROS.
"""

import math
import sys

import pytest
from rclpy.parameter import Parameter

from flutter_ros.controllers import pd_hold
from flutter_ros.controllers.laws import LcoSuppressor, ZeroOffset
from flutter_ros.testing import run_core_loop
from flutter_ros.testing.harness import ExternalController, NodeController

DELTA = math.radians(0.1)
LCO_SPEED = 200.0
QUIET_SPEED = 50.0
SUPPRESSION_RATIO = 0.1  # stated in docs/controller-testing.md; measured 1/43
DURATION = 3.0


@pytest.fixture(scope="module")
def open_loop_amplitude():
    return run_core_loop(ZeroOffset(), speed=LCO_SPEED, duration=DURATION).lco_amplitude()


@pytest.mark.ros_domain(100)
def test_suppressor_cuts_the_lco_over_dds(fin_sim, open_loop_amplitude):
    r = fin_sim.run(LcoSuppressor(), speed=LCO_SPEED, duration=DURATION)
    assert r.t.size == round(DURATION / 0.001)
    ratio = r.lco_amplitude() / open_loop_amplitude
    assert ratio <= SUPPRESSION_RATIO, f"amplitude ratio {ratio:.3g}"


@pytest.mark.ros_domain(101)
def test_command_delay_beyond_one_period_destroys_the_suppression(fin_sim, open_loop_amplitude):
    tolerated = fin_sim.run(LcoSuppressor(), speed=LCO_SPEED, duration=DURATION, delay=0.001)
    harmful = fin_sim.run(LcoSuppressor(), speed=LCO_SPEED, duration=DURATION, delay=0.003)
    assert tolerated.lco_amplitude() <= SUPPRESSION_RATIO * open_loop_amplitude
    assert harmful.lco_amplitude() > open_loop_amplitude
    assert harmful.lco_amplitude() > 10 * tolerated.lco_amplitude()


@pytest.mark.ros_domain(102)
def test_lockstep_runs_are_byte_identical(fin_sim):
    first = fin_sim.run(LcoSuppressor(), speed=LCO_SPEED, duration=1.0, drop_rate=0.1, seed=7)
    second = fin_sim.run(LcoSuppressor(), speed=LCO_SPEED, duration=1.0, drop_rate=0.1, seed=7)
    assert first.commands_dropped > 50
    assert first.state_bytes() == second.state_bytes()


@pytest.mark.ros_domain(103)
@pytest.mark.fin_sim(launch="executable")
def test_controller_in_another_process_closes_the_loop(fin_sim, open_loop_amplitude):
    """Sim executable and controller are both child processes: the loop exists only through DDS."""
    controller = ExternalController([sys.executable, "-m", "flutter_ros.controllers.lco_suppressor",
                                     "--ros-args", "-p", "state_reliability:=reliable"])
    r = fin_sim.run(controller, speed=LCO_SPEED, duration=2.0)
    # every step but the kick-off (repeated if the controller missed the first state) by a command from it
    assert r.commands_sent >= r.t.size - 3
    assert r.lco_amplitude() <= SUPPRESSION_RATIO * open_loop_amplitude


@pytest.mark.ros_domain(104)
def test_below_onset_a_do_nothing_controller_leaves_it_decaying(fin_sim):
    r = fin_sim.run(ZeroOffset(), speed=QUIET_SPEED, duration=DURATION)
    assert r.regime().regime == "damped"
    assert r.window(2.0).lco_amplitude() < 1e-3 * DELTA


@pytest.mark.ros_domain(105)
def test_pd_hold_node_tracks_a_step_target(fin_sim):
    target = math.radians(1.0)
    node = NodeController(lambda ctx: pd_hold.make_node(context=ctx, parameter_overrides=[
        Parameter("target", value=target)]))
    r = fin_sim.run(node, speed=QUIET_SPEED, duration=1.0)
    assert abs(float(r.window(0.5).beta.mean()) - target) <= 0.55 * DELTA  # δ/(1 + kp) with kp = 1
    assert r.settling_time(target, DELTA) < 0.1


@pytest.mark.ros_domain(106)
@pytest.mark.fin_sim(mode="sim_time", real_time_factor=1.0)
def test_sim_time_mode_free_running_below_onset_decays(fin_sim):
    """Sim time: the sim steps on its own clock; the loop is not synchronous (so not for the suppressor)."""
    r = fin_sim.run(ZeroOffset(), speed=QUIET_SPEED, duration=1.0)
    assert r.t.size > 500 and (r.t[1:] > r.t[:-1]).all()
    assert r.regime().regime == "damped"
