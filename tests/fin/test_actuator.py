"""The fin actuator: closed forms of the second-order servo, its limits, and one stepping rule for the
node's FinSimulation and the kit's core loop (bit for bit)."""

import math

import numpy as np
import pytest

from flutter_ros.controllers.laws import FinMeasurement, PdHold
from flutter_ros.fin.actuator import ELECTROMECHANICAL, IDEAL, Actuator, ActuatorModel
from flutter_ros.fin.simulation import FinSimulation
from flutter_ros.model.config import FinConfig
from flutter_ros.testing.core_loop import run_core_loop


def test_ideal_actuator_is_the_command_at_once():
    a = Actuator(IDEAL)
    a.command(0.003)
    assert a.position == 0.003
    assert a.substeps(0.01) == [(0.01, 0.003)]


def test_second_order_step_response_is_the_closed_form():
    """Unit step of p'' = w^2 (u - p) - 2 zeta w p': 1 - e^{-zeta w t}(cos wd t + zeta/sqrt(1-zeta^2) sin wd t)."""
    model = ActuatorModel(bandwidth=20.0, damping=0.5)
    a = Actuator(model)
    a.command(1.0)
    w, z = 2 * math.pi * 20.0, 0.5
    wd = w * math.sqrt(1 - z * z)
    for k in range(1, 101):
        a.substeps(0.001)
        t = k * 0.001
        exact = 1 - math.exp(-z * w * t) * (math.cos(wd * t) + z / math.sqrt(1 - z * z) * math.sin(wd * t))
        rate = math.exp(-z * w * t) * w / math.sqrt(1 - z * z) * math.sin(wd * t)
        assert a.position == pytest.approx(exact, abs=1e-12)
        assert a.rate == pytest.approx(rate, abs=1e-9)


def test_second_order_frequency_response_gain_and_phase():
    """Steady sine through the servo: |H| = 1/sqrt((1-r^2)^2 + (2 zeta r)^2), phase -atan2(2 zeta r, 1 - r^2)."""
    model = ELECTROMECHANICAL
    f = 10.0
    a = Actuator(ActuatorModel(bandwidth=model.bandwidth, damping=model.damping, max_step=1e-4))
    dt = 1e-4
    t = np.arange(int(1.0 / dt)) * dt
    p = np.empty_like(t)
    for k, tk in enumerate(t):
        a.command(math.sin(2 * math.pi * f * tk))
        a.substeps(dt)
        p[k] = a.position
    steady = t > 0.5
    # the command is held over each step: a zero-order hold delays it by dt/2
    basis = np.column_stack([np.sin(2 * math.pi * f * (t + dt / 2)), np.cos(2 * math.pi * f * (t + dt / 2))])
    coef = np.linalg.lstsq(basis[steady], p[steady], rcond=None)[0]
    gain, phase = math.hypot(*coef), math.atan2(coef[1], coef[0])
    r = f / model.bandwidth
    z = model.damping
    assert gain == pytest.approx(1 / math.hypot(1 - r * r, 2 * z * r), rel=2e-3)
    assert phase == pytest.approx(-math.atan2(2 * z * r, 1 - r * r), abs=2e-3)


def test_rate_limit_makes_a_ramp_and_travel_limit_a_stop():
    model = ActuatorModel(rate_limit=2.0, travel_limit=0.05)
    a = Actuator(model)
    a.command(1.0)
    a.substeps(0.01)
    assert a.position == pytest.approx(0.02)  # 2 rad/s for 10 ms
    assert a.rate == pytest.approx(2.0)
    a.substeps(0.1)
    assert a.position == 0.05  # the stop
    assert a.rate == 0.0
    servo = Actuator(ActuatorModel(bandwidth=30.0, damping=0.7, rate_limit=0.5))
    servo.command(0.2)
    peak = 0.0
    for _ in range(100):
        servo.substeps(0.001)
        peak = max(peak, abs(servo.rate))
    assert peak <= 0.5


def test_bad_models_are_refused():
    for bad in ({"bandwidth": -1.0}, {"damping": 0.0}, {"rate_limit": 0.0}, {"travel_limit": -1.0},
                {"max_step": math.nan}):
        with pytest.raises(ValueError):
            ActuatorModel(**bad)


@pytest.mark.parametrize("model", [IDEAL, ELECTROMECHANICAL], ids=["ideal", "electromechanical"])
def test_node_simulation_and_core_loop_agree_bit_for_bit(model):
    """The node's FinSimulation stepped by the lockstep period and run_core_loop with that period: one rule."""
    cfg = FinConfig()
    period = 0.005
    speed = 20.0 * cfg.reference.omega0 * cfg.reference.length
    law = PdHold(kp=0.5, kd=0.002, filter_bandwidth=0.0)  # stateless, so it can drive both runs
    core = run_core_loop(law, speed=speed, duration=0.5, period=period, config=cfg, actuator=model)
    sim = FinSimulation(cfg, speed, divergence_bound=0.35, actuator=model)
    beta = [sim.sample(0).beta]
    offset = [sim.sample(0).offset]
    for k in range(int(round(0.5 / period))):
        s = sim.sample(0)
        sim.set_offset(law(FinMeasurement(k * period, s.alpha, s.beta, s.alpha_rate, s.beta_rate, s.hinge_moment)))
        sim.advance(round(period * 1e9))
        beta.append(sim.sample(0).beta)
        offset.append(sim.sample(0).offset)
    assert np.array_equal(core.beta, np.array(beta))
    assert np.array_equal(core.offset, np.array(offset))
    if not model.ideal:
        assert np.max(np.abs(np.diff(core.offset))) > 0  # the actuator moved
