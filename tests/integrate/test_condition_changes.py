"""A speed or band change between steps: the next step equals a stepper freshly built at the new conditions and the
region's closed form x(τ) = e^{Aτ} x0 + Γ(τ) b (the augmented matrix exponential of the model's own A and b); a
moved band builds nothing (the step table keeps e^{A dt} and Γ(dt) and forms Γ(dt) b), a new speed the region's
closed form (in the first step) and table (in the second) once."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest
from scipy.linalg import expm

from flutter_ros.integrate import exact as exact_module
from flutter_ros.integrate import step_table as table_module
from flutter_ros.integrate.exact import ExactStepper
from flutter_ros.integrate.step_table import StepTable
from flutter_ros.model.config import RAD_PER_DEG, FinConfig
from flutter_ros.model.freeplay import INSIDE

DT = 0.01  # the node's 1 kHz tick at ω0 = 10 rad/s
OMEGA_FIN = 2 * math.pi * 13.25


def _norm(x: np.ndarray) -> float:
    n = x.size // 2
    return float(np.max(np.abs(np.r_[x[:n], x[n:] / OMEGA_FIN])))


def _closed_form(stepper: ExactStepper, x0: np.ndarray, tau: float) -> np.ndarray:
    """x(τ) in the stepper's current region from the model's (A, b) at its live conditions: [x; 1] advanced by
    expm([[A, b], [0, 0]] τ)."""
    c = stepper.conditions
    a, b = stepper.system.state_space(c.speed_nd, stepper.region, stepper.system.spring(c.offset, c.half_width))
    n = a.shape[0]
    augmented = np.zeros((n + 1, n + 1))
    augmented[:n, :n], augmented[:n, n] = a, b
    return (expm(augmented * tau) @ np.append(x0, 1.0))[:n]


@pytest.fixture
def builds(monkeypatch: pytest.MonkeyPatch) -> Iterator[list[str]]:
    """Names of what is built from scratch (a region's eigendecomposition, a step table's exponentials)."""
    built: list[str] = []
    prop_init = exact_module.RegionPropagator.__init__
    table_init = table_module.StepTable.__init__

    def counting_prop(self: object, *args: object) -> None:
        built.append("propagator")
        prop_init(self, *args)  # type: ignore[arg-type]

    def counting_table(self: object, *args: object) -> None:
        built.append("table")
        table_init(self, *args)  # type: ignore[arg-type]

    monkeypatch.setattr(exact_module.RegionPropagator, "__init__", counting_prop)
    monkeypatch.setattr(table_module.StepTable, "__init__", counting_table)
    yield built


def _settled_inside(speed: float) -> ExactStepper:
    """A stepper on the limit cycle, stopped at a tick inside the band with no switch in the next step (so that
    the next step goes through the table)."""
    st = ExactStepper(FinConfig(), speed_nd=speed)
    st.step(5.0)
    while True:
        probe = ExactStepper(FinConfig(), speed_nd=speed, system=st.system)
        probe.set_state(st.state, st.t)
        if st.region == INSIDE and probe.step(DT) == 0:
            return st
        st.step(DT)


@pytest.mark.parametrize("change", [{"offset": 0.02 * RAD_PER_DEG}, {"offset": -0.03 * RAD_PER_DEG},
                                    {"half_width": 0.12 * RAD_PER_DEG}, {"speed_nd": 25.5}, {"speed_nd": 20.0}])
def test_step_after_a_change_is_the_fresh_steppers_and_the_closed_forms(change: dict[str, float],
                                                                        builds: list[str]) -> None:
    st = _settled_inside(25.0)
    st.step(DT)
    x0, t0 = st.state, st.t
    builds.clear()
    st.set_conditions(**change)
    made_at_change = list(builds)
    fresh = ExactStepper(FinConfig(), speed_nd=st.conditions.speed_nd, system=st.system)
    fresh.set_conditions(offset=st.conditions.offset, half_width=st.conditions.half_width)
    fresh.set_state(x0, t0)
    assert fresh.region == st.region == INSIDE
    expected = _closed_form(st, x0, DT)
    builds.clear()
    assert st.step(DT) == 0
    builds_in_step = list(builds)
    fresh.step(DT)
    # round-off of a 4×4 exponential (observed ≤ 3e-15 of the state's size)
    assert _norm(st.state - fresh.state) < 1e-13 * _norm(x0)
    assert _norm(st.state - expected) < 1e-13 * _norm(x0)
    # a moved band re-binds the region's closed form and table to the new b (no eigendecomposition, no
    # exponential); a new speed builds the region's closed form in the step, its table in the next one
    assert made_at_change == []
    assert builds_in_step == (["propagator"] if "speed_nd" in change else [])
    builds.clear()
    st.step(DT)
    assert builds == (["table"] if "speed_nd" in change else [])


def test_closed_loop_offset_at_every_other_step(builds: list[str], monkeypatch: pytest.MonkeyPatch) -> None:
    """A controller's offset at every other 1 kHz tick (a command at each 500 Hz state) on the limit cycle at
    V = 25, across hundreds of switches: step for step the switch-by-switch path's states and switches to
    round-off, with most steps through a re-bound table and no table built after the first few."""
    taken: list[bool] = []
    advance = StepTable.advance

    def counting(self: StepTable, x: np.ndarray, step: float) -> np.ndarray | None:
        out = advance(self, x, step)
        taken.append(out is not None)
        return out

    monkeypatch.setattr(StepTable, "advance", counting)
    fast = ExactStepper(FinConfig(), speed_nd=25.0)
    exact = ExactStepper(FinConfig(), speed_nd=25.0, system=fast.system)
    exact.fast_path = False
    size = 0.0
    for k in range(4000):
        if k % 2 == 0:
            offset = 0.05 * RAD_PER_DEG * math.sin(0.013 * k)  # within the band's half width of 0.1°
            fast.set_conditions(offset=offset)
            exact.set_conditions(offset=offset)
        assert fast.step(DT) == exact.step(DT)
        size = max(size, _norm(exact.state))
        assert _norm(fast.state - exact.state) < 1e-11 * size
    assert fast.switch_count == exact.switch_count > 300
    assert sum(taken) > 0.6 * len(taken)
    assert builds.count("table") <= 3  # one per region visited, at the first step in it


def test_a_table_is_rebound_only_to_its_own_state_matrix() -> None:
    st = ExactStepper(FinConfig(), speed_nd=25.0)
    table = StepTable(st.propagator(INSIDE), (), st.system.nonlinear_dof, DT)
    st.set_conditions(speed_nd=30.0)
    with pytest.raises(ValueError, match="same state matrix"):
        table.rebind(st.propagator(INSIDE), ())
