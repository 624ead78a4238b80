"""The stepper's contract: any dt across any number of switches, speed/offset changes between steps."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flutter_ros.integrate.exact import ExactStepper
from flutter_ros.integrate.henon import HenonRK4Stepper
from flutter_ros.model.config import RAD_PER_DEG, FinConfig
from flutter_ros.model.freeplay import ABOVE, BELOW

OMEGA_FIN = 2 * math.pi * 13.25


def _norm(x: np.ndarray) -> float:
    n = x.size // 2
    return float(np.max(np.abs(np.r_[x[:n], x[n:] / OMEGA_FIN])))


@pytest.mark.slow
@pytest.mark.parametrize("speed", (25.0, 60.0))
def test_one_big_step_equals_many_small_steps(speed: float) -> None:
    big = ExactStepper(FinConfig(), speed_nd=speed)
    small = ExactStepper(FinConfig(), speed_nd=speed, system=big.system)
    n = 20 * 1024
    switches = big.step(20.0)
    size = 0.0
    for _ in range(n):
        small.step(1.0 / 1024)  # exactly representable: both end at t = 20 exactly
        size = max(size, _norm(small.state))
    assert big.t == small.t == 20.0
    assert switches == big.switch_count == small.switch_count > 150
    # round-off only (observed 6e-13 at V = 25, 4e-12 at V = 40 after ~800 switches)
    assert _norm(big.state - small.state) < 1e-11 * size


@pytest.mark.parametrize(("speed", "jitter"), ((25.0, False), (60.0, False), (60.0, True)))
def test_fast_path_agrees_with_the_switch_by_switch_path(speed: float, jitter: bool,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    """Steps without a switch go through one precomputed transition matrix (integrate.step_table.StepTable); the
    result must be the exact path's to round-off, with the same switches, and the fast path must
    really carry the steps between switches. With ``jitter`` the steps vary as a real-time node's
    ticks do (±30 %, and every 97th a five-fold overrun): the table's dt is then corrected by the
    closed form over the difference."""
    from flutter_ros.integrate import step_table as stepper_module

    taken = []
    advance = stepper_module.StepTable.advance

    def counting(self, x, step):
        out = advance(self, x, step)
        taken.append(out is not None)
        return out

    built = []
    init = stepper_module.StepTable.__init__

    def counting_init(self, *args):
        built.append(args[-1])
        init(self, *args)

    monkeypatch.setattr(stepper_module.StepTable, "advance", counting)
    monkeypatch.setattr(stepper_module.StepTable, "__init__", counting_init)
    fast = ExactStepper(FinConfig(), speed_nd=speed)
    exact = ExactStepper(FinConfig(), speed_nd=speed, system=fast.system)
    exact.fast_path = False
    rng = np.random.default_rng(7)
    steps = rng.uniform(0.007, 0.013, 3000) if jitter else np.full(3000, 0.01)
    if jitter:
        steps[50::97] = 0.05
    size = 0.0
    for dt in steps:
        assert fast.step(dt) == exact.step(dt)
        size = max(size, _norm(exact.state))
        assert _norm(fast.state - exact.state) < 1e-11 * size
    assert fast.switch_count == exact.switch_count > 300
    # a switch every few steps: most steps have none and take the fast path
    assert sum(taken) > 0.6 * len(taken)
    # one table per region visited (three regions), none for the one-off overrun steps, which take the
    # switch-by-switch path
    assert len(built) <= 3
    assert len(taken) == 3000 - (int(np.sum(steps == 0.05)) if jitter else 0)


def test_zero_and_invalid_steps() -> None:
    st = ExactStepper(FinConfig(), speed_nd=10.0)
    x0 = st.state
    assert st.step(0.0) == 0 and st.t == 0.0
    np.testing.assert_array_equal(st.state, x0)
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError):
            st.step(bad)
    with pytest.raises(ValueError):
        st.set_conditions(speed_nd=-1.0)


def test_speed_change_between_steps_takes_effect() -> None:
    st = ExactStepper(FinConfig(), speed_nd=20.0)
    st.step(5.0)
    x_mid, t_mid, r_mid = st.state, st.t, st.region
    st.set_conditions(speed_nd=30.0)
    st.step(5.0)
    fresh = ExactStepper(FinConfig(), speed_nd=30.0)
    fresh.set_state(x_mid, t_mid)
    assert fresh.region == r_mid
    fresh.step(5.0)
    assert fresh.t == st.t
    assert _norm(fresh.state - st.state) < 1e-13 * _norm(st.state)
    stay = ExactStepper(FinConfig(), speed_nd=20.0)
    stay.step(10.0)
    assert _norm(stay.state - st.state) > 1e-3 * _norm(st.state)


@pytest.mark.slow
def test_henon_speed_change_between_steps_takes_effect() -> None:
    hn = HenonRK4Stepper(FinConfig(), speed_nd=20.0, step_size=2e-4)
    hn.step(2.0)
    x_mid = hn.state
    hn.set_conditions(speed_nd=30.0)
    hn.step(2.0)
    fresh = HenonRK4Stepper(FinConfig(), speed_nd=30.0, step_size=2e-4)
    fresh.set_state(x_mid, 2.0)
    fresh.step(2.0)
    np.testing.assert_array_equal(fresh.state, hn.state)


@pytest.mark.slow
@pytest.mark.parametrize(("offset", "side"), [(0.5 * RAD_PER_DEG, ABOVE), (-0.5 * RAD_PER_DEG, BELOW)])
def test_offset_moves_the_equilibrium_onto_the_shifted_band_edge(offset: float, side: int) -> None:
    """V = 2 is damped outside the band; inside, the free fin is statically divergent (real eigenvalue
    ≈ +1.1), so the fin comes to rest on a band edge. The aerodynamic hinge moment acts on the absolute
    β and pushes it away from zero: with the band centred on c > δ it rests just outside the upper
    edge c + δ (the equilibrium below the lower edge would lie inside the band), and symmetrically for
    c < −δ. The rest point is the region's x_eq = −A⁻¹ b, within 0.1 % of c ± δ (aerodynamic softening)."""
    speed = 2.0
    st = ExactStepper(FinConfig(), speed_nd=speed)
    st.step(5.0)
    st.set_conditions(offset=offset)
    assert st.conditions.offset == offset
    for _ in range(300):
        st.step(1.0)
    assert st.region == side
    a, b = st.system.state_space(speed, side, st.spring)
    x_eq = -np.linalg.solve(a, b)
    delta = st.spring.half_width
    assert abs(st.state[1] - x_eq[1]) < 1e-5 * delta
    edge = offset + (delta if side == ABOVE else -delta)
    assert abs(x_eq[1] - edge) < 1e-3 * abs(edge)
    assert np.sign(x_eq[1] - edge) == np.sign(edge)  # pushed outward by the flow
    # the other edge's equilibrium is not admissible (it lies inside the band)
    other = BELOW if side == ABOVE else ABOVE
    a2, b2 = st.system.state_space(speed, other, st.spring)
    beta_other = -np.linalg.solve(a2, b2)[1]
    assert st.spring.lower_edge < beta_other < st.spring.upper_edge
