"""freeplay_preload as users run it: `sim` in its default real-time mode with the actuator preset and
`freeplay_preload` as another process, over DDS on a leased domain, default rates. V = 20 is the hardest
speed of the LCO1 band (the contact stiffness is a tenth of V = 25's: the trim is the largest the sim's
offset limit allows). A real-time run is a sample of a distribution, so the requirement is statistical:
amplitude ≤ 1/5 of open loop in at least 2 of 3 runs, and no run worse than open loop. A failure says how
well each run kept real time (``timing_report``), so that a slow machine shows as such."""

import math

import numpy as np
import pytest

from flutter_ros.model.config import FinConfig
from flutter_ros.testing.realtime import python_module, repeat_real_time, run_real_time, timing_report

CFG = FinConfig()
DELTA = CFG.freeplay.half_width
AFTER = 9.5  #: [s] the law watches 1 s and makes up to 4 approaches of 2 s first


@pytest.mark.ros
@pytest.mark.slow
def test_freeplay_preload_cuts_the_lco_at_v20_in_real_time(tmp_path) -> None:
    options = {"speed": CFG.reference.speed_to_si(20.0), "duration": 12.0,
               "sim_parameters": {"actuator.preset": "electromechanical"}}
    open_run = run_real_time(None, bag_folder=tmp_path, run_name="open", **options)
    open_loop = open_run.amplitude(AFTER)
    assert open_loop > DELTA, timing_report([open_run])  # the limit cycle is there to cut
    runs = repeat_real_time(3, python_module("flutter_ros.controllers.freeplay_preload"),
                            bag_folder=tmp_path / "closed", **options)
    ratios = np.array([r.amplitude(AFTER) / open_loop for r in runs])
    assert np.sum(ratios <= 0.2) >= 2, f"{ratios}; {timing_report(runs)}"
    # a released law is the open loop (run-to-run spread of its cycle)
    assert np.all(ratios <= 1.1), f"{ratios}; {timing_report(runs)}"
    for r in runs:  # the trim is the model's, within the offset limit
        late = r.response.offset[r.response.t >= r.response.t[0] + AFTER]
        assert np.all(np.abs(late) <= 0.1 + 1e-9)
        assert math.isfinite(r.response.delay_summary()["p50"])
