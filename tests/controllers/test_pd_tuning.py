"""The PD hold's gains (controllers/tuning.py): the sampled on-edge loop's decay rate against the model's own
eigenvalues with no feedback, the old gains' instability at the default 500 Hz states against a simulation
of the exact stepper, and the defaults stable over the speeds, periods, delays and actuators they are for."""

import math

import numpy as np
import pytest

from flutter_ros.controllers.laws import PdHold
from flutter_ros.controllers.tuning import hold_loop_decay
from flutter_ros.fin.actuator import ELECTROMECHANICAL, IDEAL
from flutter_ros.model.config import FinConfig
from flutter_ros.model.freeplay import Region
from flutter_ros.model.system import AeroelasticSystem
from flutter_ros.testing import run_core_loop

CFG = FinConfig()
SYSTEM = AeroelasticSystem(CFG)
DELTA = CFG.freeplay.half_width
W0 = CFG.reference.omega0
SPEEDS = (5.0, 10.0, 15.0, 20.0, 25.0, 35.0, 45.0, 60.0, 80.0, 100.0, 110.0)


@pytest.mark.parametrize("speed_nd", [5.0, 25.0, 110.0])
@pytest.mark.parametrize("period", [0.001, 0.002])
def test_no_feedback_decays_as_the_edge_system(speed_nd, period):
    """kp = kd = 0: the one-period map is exp(A h), so its decay is max Re λ(A) of the edge region [1/s]."""
    a, _ = SYSTEM.state_space(speed_nd, Region.ABOVE)
    expected = float(np.max(np.linalg.eigvals(a).real)) * W0
    assert hold_loop_decay(SYSTEM, speed_nd, 0.0, 0.0, period) == pytest.approx(expected, rel=1e-6)
    assert hold_loop_decay(SYSTEM, speed_nd, 0.0, 0.0, period, 1, ELECTROMECHANICAL) == pytest.approx(
        expected, rel=1e-6)  # a loop that feeds nothing back leaves the fin as it is


def test_default_gains_are_stable_wherever_they_are_for():
    law = PdHold()
    for speed_nd in SPEEDS:
        for period in (0.001, 0.002):
            for delay in (0, 1):
                for actuator in (IDEAL, ELECTROMECHANICAL):
                    decay = hold_loop_decay(SYSTEM, speed_nd, law.kp, law.kd, period, delay, actuator,
                                            law.filter_bandwidth)
                    assert decay < 0, (speed_nd, period, delay, actuator)


@pytest.mark.slow
def test_old_gains_diverge_at_500_hz_and_the_defaults_hold():
    """kp = 1, kd = 1 ms unfiltered at V = 25, states every 2 ms, ideal actuator: the analysis says the edge
    loop grows, and the exact stepper's closed loop leaves the band by far; the defaults keep the fin
    within a few half widths of the 1° target."""
    speed = CFG.reference.speed_to_si(25.0)
    assert hold_loop_decay(SYSTEM, 25.0, 1.0, 0.001, 0.002) > 0
    target = math.radians(1.0)

    def run(pd):
        def law(m):
            pd.target = target if m.t >= 0.5 else 0.0
            return pd(m)
        return run_core_loop(law, speed=speed, duration=3.0, period=0.002, config=CFG)

    old = run(PdHold(kp=1.0, kd=0.001, filter_bandwidth=0.0))
    assert np.max(np.abs(old.beta - target)[old.t >= 1.0]) > 20 * DELTA
    new = run(PdHold())
    late = new.beta[new.t >= 2.0]
    assert np.max(np.abs(late - target)) < 2 * DELTA  # on its stop near the target: δ + the aerodynamic set
    assert 0.5 * (late.max() - late.min()) < 0.01 * DELTA  # and at rest there
