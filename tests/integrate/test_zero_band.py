"""A zero-width band with equal stiffness inside and out is the linear system: the stepper still switches
regions at q = offset (the two edges coincide), and the trajectory must equal the linear one."""

import numpy as np
import pytest

from flutter_ros.integrate.exact import ExactStepper
from flutter_ros.model.config import FinConfig


@pytest.mark.parametrize("speed", [13.0, 40.0])
def test_zero_band_equals_the_linear_system(speed: float) -> None:
    zero_band = ExactStepper(FinConfig().replace_dotted(**{"freeplay.half_width": 0.0}), speed)
    linear = ExactStepper(FinConfig().replace_dotted(**{"freeplay.enabled": False}), speed)
    scale = np.array([1.0, 1.0, 1 / (2 * np.pi * 13.25), 1 / (2 * np.pi * 13.25)])
    peak = 0.0
    for _ in range(1000):
        zero_band.step(0.01)
        linear.step(0.01)
        peak = max(peak, float(np.max(np.abs(linear.state * scale))))
    assert zero_band.switch_count > 10  # it did cross q = offset, each time landing and switching
    assert np.max(np.abs((zero_band.state - linear.state) * scale)) <= 1e-12 * max(peak, 1e-300)
