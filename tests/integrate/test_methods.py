"""The steppers by name (integrate/methods.py) and the shared Hermite start (integrate/hermite.py): each method
is a stepper on the base classes, the same physics to its own accuracy; an unknown name is refused."""

from __future__ import annotations

import numpy as np
import pytest

from flutter_ros.integrate import METHODS, make_batch, make_stepper
from flutter_ros.integrate.base import Stepper
from flutter_ros.integrate.batch_base import BatchStepper
from flutter_ros.integrate.compiled import CompiledBatchStepper, CompiledStepper
from flutter_ros.integrate.compiled_segment import hermite_start
from flutter_ros.integrate.exact import ExactStepper
from flutter_ros.integrate.henon import HenonRK4Stepper
from flutter_ros.integrate.hermite import hermite_root
from flutter_ros.integrate.stepper_batch import StepperBatch
from flutter_ros.model.config import FinConfig


def test_every_method_builds_a_stepper_on_the_base() -> None:
    kinds = {"exact": ExactStepper, "henon": HenonRK4Stepper, "compiled": CompiledStepper}
    batches = {"exact": StepperBatch, "henon": StepperBatch, "compiled": CompiledBatchStepper}
    assert set(METHODS) == set(kinds)
    for method in METHODS:
        st = make_stepper(method, FinConfig(), 25.0)
        assert isinstance(st, Stepper) and type(st) is kinds[method]
        batch = make_batch(method, FinConfig(), [25.0, 40.0])
        assert isinstance(batch, BatchStepper) and type(batch) is batches[method]


@pytest.mark.parametrize("bad", ["Exact", "rk4", ""])
def test_an_unknown_method_is_refused(bad: str) -> None:
    with pytest.raises(ValueError, match="exact, henon, compiled"):
        make_stepper(bad, FinConfig(), 25.0)
    with pytest.raises(ValueError, match="exact, henon, compiled"):
        make_batch(bad, FinConfig(), [25.0])


def test_the_methods_integrate_the_same_limit_cycle() -> None:
    """V = 25 (the LCO of Fig. 8), 300 steps of 0.01 with the band crossed tens of times: the compiled stepper
    is the exact one to 1e-10 with the same switches, the Hénon RK4 stepper (h = 2.5e-4, a fiftieth of the fin's
    period) within its O(h⁴) and the same switches; each one's batch is the stepper itself, step by step."""
    steppers = {m: make_stepper(m, FinConfig(), 25.0, henon_step=2.5e-4) for m in METHODS}
    batches = {m: make_batch(m, FinConfig(), [25.0], henon_step=2.5e-4) for m in METHODS}
    switches = {m: 0 for m in METHODS}
    for _ in range(300):
        for m in METHODS:
            switches[m] += steppers[m].step(0.01)
            batches[m].step(0.01)
    exact = steppers["exact"].state
    assert switches["exact"] >= 20 and len(set(switches.values())) == 1
    np.testing.assert_allclose(steppers["compiled"].state, exact, rtol=0, atol=1e-10)
    np.testing.assert_allclose(steppers["henon"].state, exact, rtol=0, atol=1e-6 * np.abs(exact).max())
    for m in METHODS:
        np.testing.assert_allclose(batches[m].states[0], steppers[m].state, rtol=0, atol=1e-10)


def test_hermite_start_is_the_root_of_a_cubic() -> None:
    """The Hermite interpolant of a cubic is the cubic: for p(u) = −(u − 0.4)(u + 1)(u + 2), with p(0) = 0.8,
    p(1) = −3.6, p'(0) = −0.8, p'(1) = −9, the start is its root 0.4 (four Newton iterations from the secant
    point 0.18: within 1e-8, quadratic convergence); of a straight line, the secant root. The compiled kernels'
    start is the same function, bit for bit."""
    args = (0.8, -3.6, -0.8, -9.0)
    assert hermite_root(*args) == pytest.approx(0.4, abs=1e-8)
    assert hermite_root(0.3, -0.9, -1.2, -1.2) == pytest.approx(0.25, abs=1e-15)
    for case in (args, (0.3, -0.9, -1.2, -1.2), (1e-3, -2.0, 5.0, -7.0)):
        assert hermite_start(*case) == hermite_root(*case)
