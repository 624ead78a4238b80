"""The freeplay as a general piecewise-linear moment: here on the pitch DOF α, bilinear, with preload.

Inside |α − c| ≤ δ the stiffness is 0.3 K̂_α, outside K̂_α, with a preload step p at the band edges:
the restoring moment jumps at the edges, so the vector field is discontinuous there (unlike the
paper's continuous freeplay) and a switching-time error would show at first order.
"""

from __future__ import annotations

import numpy as np
import pytest

from flutter_ros.integrate.exact import ExactStepper
from flutter_ros.integrate.henon import HenonRK4Stepper
from flutter_ros.model.config import FinConfig
from tests.integrate.reference_solutions import ivp_reference, mechanical_energy

CONFIG = FinConfig().replace_dotted(**{
    "freeplay.dof": "alpha", "freeplay.inner_stiffness_ratio": 0.3, "freeplay.preload": 3e-4,
    "freeplay.half_width": 0.002, "freeplay.offset": 2e-4,
    "initial.alpha": 0.0, "initial.alpha_dot": 0.02, "initial.beta": 0.001})


def test_pitch_freeplay_with_preload_conserves_energy_at_zero_speed() -> None:
    st = ExactStepper(CONFIG, speed_nd=0.0)
    assert st.system.nonlinear_dof == 0
    e0 = mechanical_energy(st.system, st.spring, st.state)
    worst = 0.0
    for _ in range(5000):
        st.step(0.01)
        worst = max(worst, abs(mechanical_energy(st.system, st.spring, st.state) - e0) / e0)
    assert st.switch_count > 60
    assert worst < 1e-11, worst


@pytest.mark.slow
def test_pitch_freeplay_with_preload_agrees_with_dop853_and_henon() -> None:
    speed = 5.0
    st = ExactStepper(CONFIG, speed_nd=speed)
    x0 = st.state
    times = np.array([2.5, 5.0])
    exact = []
    for _ in times:
        st.step(2.5)
        exact.append(st.state)
    exact = np.array(exact)
    ref, events = ivp_reference(st.system, speed, x0, times, spring=st.spring)
    assert len(events) == st.switch_count > 5
    size = np.max(np.abs(exact), axis=0)
    assert np.max(np.abs(ref - exact) / size) < 1e-9
    hn = HenonRK4Stepper(CONFIG, speed_nd=speed, step_size=1e-4, system=st.system)
    hn.step(5.0)
    assert hn.switch_count == st.switch_count
    assert np.max(np.abs(hn.state - exact[-1]) / size) < 1e-7
