"""A recorded real-time run read back from its bag is classified as the core classifies the same conditions
(`flutter-ros figure`'s path, the core at 1 kHz), in each regime the default model has: damped, limit
cycle and divergent. Short recordings (6 s of real time each)."""

import time

import pytest

from flutter_ros.fin.run_reader import read_fin_run
from flutter_ros.model.config import FinConfig
from flutter_ros.model.system import AeroelasticSystem
from flutter_ros.runs.report import analyze_fin_run
from flutter_ros.studies.figures import response_regime, simulate_response
from flutter_ros.studies.flutter import flutter_point
from tests.ros.rosharness import RosHarness, harness_fixture

pytestmark = [pytest.mark.ros, pytest.mark.slow]
ros = harness_fixture()
RECORD_S = 6.0


@pytest.mark.parametrize("speed_nd", [5.0, 25.0, None], ids=["damped", "limit_cycle", "divergent"])
def test_recorded_real_time_run_is_classified_as_the_core_does(ros: RosHarness, tmp_path, speed_nd) -> None:
    cfg = FinConfig()
    if speed_nd is None:  # 10 % above the configured model's linear flutter speed
        speed_nd = 1.1 * flutter_point(AeroelasticSystem(cfg)).speed
    node = ros.sim(**{"flight.speed": cfg.reference.speed_to_si(speed_nd), "record.enabled": True,
                      "record.folder": str(tmp_path), "record.run_name": "run"})
    time.sleep(RECORD_S)
    ros.stop_sim(node)
    run = read_fin_run(tmp_path / "run")
    report = analyze_fin_run(run, unit="rad")
    beta = report.channels[0]
    assert report.sampling.resolved  # the default 500 Hz states resolve the model's modes
    duration = float(run.t[-1] - run.t[0])
    core = simulate_response(cfg, speed_nd, duration=duration * cfg.reference.omega0, dt=0.01)
    core_result = response_regime(core)
    gap = report.spacing.max_gap
    oscillating = not core.diverged and core_result.regime in ("limit_cycle", "chaotic")
    if oscillating and gap > 0.25 / (core_result.dominant_frequency * cfg.reference.omega0):
        pytest.skip(f"the machine starved the real-time sim: states up to {gap * 1e3:.0f} ms apart, a quarter of "
                    "the response's period or more (the report notes it); nothing to compare")
    assert beta.regime.regime == ("divergent" if core.diverged else core_result.regime)
    if core_result.regime == "limit_cycle" and not core.diverged:
        f_hz = core_result.dominant_frequency * cfg.reference.omega0
        if report.spacing.max_gap < 0.05 / f_hz:  # no late tick long enough to blur the Poincaré points
            assert beta.regime.period_multiple == core_result.period_multiple
        assert beta.regime.dominant_frequency == pytest.approx(core_result.dominant_frequency * cfg.reference.omega0,
                                                               abs=2 * beta.characteristic.resolution)
