"""FreeplayPreload on the physics core with what a real-time loop has: the electromechanical actuator preset,
states every 2 ms (500 Hz) and 3 ms of command delay. The band and the flutter speed come from the paper
(LCO1 between V = 15 and 49, linear flutter at 115) and from the configured model."""

import math

import numpy as np
import pytest

from flutter_ros.controllers.laws import FreeplayPreload
from flutter_ros.fin.actuator import ELECTROMECHANICAL
from flutter_ros.model.config import FinConfig
from flutter_ros.model.system import AeroelasticSystem
from flutter_ros.studies.flutter import flutter_point
from flutter_ros.testing import run_core_loop

CFG = FinConfig()
DURATION = 12.0  #: [s]: 1 s watching, 2 s trimming, 1 s judging, 1 s release ramp at most, then steady
STEADY = 7.0  #: amplitudes from here [s]


def amplitude(law, speed_nd: float) -> float:
    r = run_core_loop(law, speed=CFG.reference.speed_to_si(speed_nd), duration=DURATION, period=0.002,
                      delay=0.003, actuator=ELECTROMECHANICAL, config=CFG)
    beta = r.beta[r.t >= STEADY]
    return float(0.5 * (beta.max() - beta.min()))


@pytest.mark.slow
@pytest.mark.parametrize("speed_nd", [15.0, 25.0, 35.0, 45.0])
def test_preload_cuts_the_lco_to_a_fifth_in_the_band(speed_nd):
    open_loop = amplitude(None, speed_nd)
    assert open_loop > CFG.freeplay.half_width  # a limit cycle beyond the band
    law = FreeplayPreload()
    assert amplitude(law, speed_nd) <= 0.2 * open_loop
    assert law.phase == "trimmed"


@pytest.mark.slow
@pytest.mark.parametrize("fraction", [5.0 / 115.0, 20.0 / 115.0, 0.95])
def test_preload_is_never_worse_than_open_loop_up_to_flutter(fraction):
    """V = 5 (damped), V = 20 (where the aerodynamic hinge stiffness at the trim vanishes: the law releases)
    and 95 % of the configured model's flutter speed."""
    speed_nd = fraction * flutter_point(AeroelasticSystem(CFG)).speed
    open_loop = amplitude(None, speed_nd)
    closed = amplitude(FreeplayPreload(), speed_nd)
    assert closed <= open_loop * 1.01 + 1e-3 * CFG.freeplay.half_width  # damped runs: both at round-off
    assert np.isfinite(closed)


def test_preload_law_phases_and_reset():
    law = FreeplayPreload(window=0.1, settle_time=0.1)
    from flutter_ros.controllers.laws import FinMeasurement

    assert law(FinMeasurement(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)) == 0.0 and law.phase == "watching"
    for k in range(1, 200):
        law(FinMeasurement(0.01 * k, 0.0, 0.0, 0.0, 0.0, 0.0))
    assert law.phase == "trimmed" and law(FinMeasurement(2.0, 0.0, 0.0, 0.0, 0.0, 0.0)) > 0  # integrating to 1 deg
    law.reset()
    assert law.phase == "watching" and law(FinMeasurement(3.0, 0.0, 0.0, 0.0, 0.0, 0.0)) == 0.0
    assert math.isclose(FreeplayPreload().target, math.radians(1.0))
