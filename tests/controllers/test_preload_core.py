"""FreeplayPreload on the physics core with what a real-time loop has: the electromechanical actuator preset,
states every 2 ms (500 Hz) and 3 ms of command delay. The band and the flutter speed come from the paper
(LCO1 between V = 15 and 49, linear flutter at 115) and from the configured model (LCO1 from 17 to 45); the
speed where no trim preloads the stop is the closed form of test_contact_stiffness."""


import pytest

from flutter_ros.controllers.laws import FreeplayPreload
from flutter_ros.fin.actuator import ELECTROMECHANICAL
from flutter_ros.model.config import FinConfig
from flutter_ros.model.system import AeroelasticSystem
from flutter_ros.studies.flutter import flutter_point
from flutter_ros.testing import run_core_loop

CFG = FinConfig()
DELTA = CFG.freeplay.half_width
DURATION = 12.0  #: [s]: 1 s watching, up to 4 approaches of 2 s (1.5 s trim, 0.5 s judge), then steady
STEADY = 9.5  #: amplitudes from here [s]


def amplitude(law, speed_nd: float) -> float:
    r = run_core_loop(law, speed=CFG.reference.speed_to_si(speed_nd), duration=DURATION, period=0.002,
                      delay=0.003, actuator=ELECTROMECHANICAL, config=CFG)
    beta = r.beta[r.t >= STEADY]
    return float(0.5 * (beta.max() - beta.min()))


@pytest.mark.slow
@pytest.mark.parametrize("speed_nd", [20.0, 22.0, 30.0, 45.0])
@pytest.mark.parametrize("window", [1.0, 1.0131])  # the trim starts at another phase of the cycle
def test_preload_cuts_the_lco_to_a_fifth_in_the_band(speed_nd, window):
    open_loop = amplitude(None, speed_nd)
    assert open_loop > DELTA  # a limit cycle beyond the band
    law = FreeplayPreload(window=window)
    assert amplitude(law, speed_nd) <= 0.2 * open_loop
    assert law.phase == "trimmed"


@pytest.mark.slow
@pytest.mark.parametrize("fraction", [5.0 / 115.0, 19.0 / 115.0, 0.95])
def test_preload_is_never_worse_than_open_loop_up_to_flutter(fraction):
    """V = 5 (damped: the law rests), V = 19 (the contact stiffness about vanishes: out of reach, the law
    holds zero) and 95 % of the configured model's flutter speed (a 15 δ cycle, trimmed out of the band)."""
    speed_nd = fraction * flutter_point(AeroelasticSystem(CFG)).speed
    open_loop = amplitude(None, speed_nd)
    law = FreeplayPreload()
    closed = amplitude(law, speed_nd)
    if law.phase in ("resting", "out_of_reach"):
        assert closed == open_loop  # the offset never left 0: the open loop itself
    else:
        assert closed <= open_loop * 1.01 + 1e-3 * DELTA
