"""Largest Lyapunov exponent with the exact stepper and the switching saltation: closed-form cases
and the two-trajectory separation estimate."""

import numpy as np
import pytest

from flutter_ros.integrate import make_batch
from flutter_ros.model.config import FinConfig
from flutter_ros.model.freeplay import ABOVE
from flutter_ros.model.system import LINEAR, AeroelasticSystem
from flutter_ros.studies.lyapunov import largest_lyapunov, region_exponent, run_with_lyapunov, separation_lyapunov


@pytest.mark.parametrize("speed", [20.0, 60.0])
def test_linear_damped_system_gives_max_real_eigenvalue(speed):
    cfg = FinConfig().replace_dotted(**{"freeplay.enabled": False})
    exact = region_exponent(AeroelasticSystem(cfg), speed, LINEAR)
    assert exact < 0
    # the two damped branches differ by ~0.1 in decay rate: wait for the slower one to dominate
    got = largest_lyapunov(cfg, [speed], duration=300.0, transient_time=100.0)[0]
    assert got == pytest.approx(exact, rel=1e-4)


@pytest.mark.parametrize("method", ["compiled", "exact"])
def test_switching_with_equal_stiffness_keeps_the_linear_exponent(method):
    """Bilinear spring with inner = outer stiffness: the flow switches regions across the band but is
    linear, so the saltation-corrected tangent must give the linear system's max Re λ."""
    cfg = FinConfig().replace_dotted(**{"freeplay.inner_stiffness_ratio": 1.0, "initial.beta": 0.01})
    batch = make_batch(method, cfg, [40.0], tangent=True)
    run, res = run_with_lyapunov(batch, 10000, 0.02, transient_time=20.0)
    assert run.switch_count[0] > 20
    exact = region_exponent(AeroelasticSystem(cfg), 40.0, ABOVE)
    assert res.exponent[0] == pytest.approx(exact, rel=2e-3)


def test_periodic_limit_cycle_has_zero_exponent():
    cfg = FinConfig()
    lam = largest_lyapunov(cfg, [25.0, 60.0], duration=300.0, transient_time=75.0)
    assert np.all(np.abs(lam) < 2e-4)


@pytest.mark.slow
@pytest.mark.parametrize("speed", [2.0, 25.0])
def test_tangent_and_two_trajectory_estimates_agree(speed):
    cfg = FinConfig()
    tangent = largest_lyapunov(cfg, [speed], duration=300.0, transient_time=60.0)[0]
    separation = separation_lyapunov(cfg, speed, duration=300.0, transient_time=60.0)
    assert abs(tangent - separation) < 5e-4 + 0.02 * abs(tangent)


def test_divergent_trajectory_has_no_exponent():
    lam = largest_lyapunov(FinConfig(), [130.0], duration=20.0, transient_time=5.0)
    assert np.isnan(lam[0])
