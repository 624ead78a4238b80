"""The tangent flow of the stepper base (integrate/base.py): the state-transition matrix against the physics —
the matrix exponential on a linear region, the finite-difference Jacobian of the flow map across freeplay
crossings (with and without a preload, where the saltation matrix is the identity or not), and the monodromy
matrix of a limit cycle, whose trivial Floquet multiplier (the flow direction) is 1."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.optimize import brentq

from flutter_ros.integrate import make_stepper
from flutter_ros.integrate.base import Stepper, saltation_matrix
from flutter_ros.integrate.exact import ExactStepper
from flutter_ros.model.config import FinConfig

#: the bilinear fin spring with a preload step: the hinge moment jumps at the edges (f⁺ ≠ f⁻ there)
PRELOAD = {"freeplay.inner_stiffness_ratio": 0.25, "freeplay.preload": 2e-4, "initial.beta": 0.004}


def _relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / np.abs(b).max())


def _flow(st: Stepper, x0: np.ndarray, duration: float) -> tuple[np.ndarray, int]:
    """The flow map x0 ↦ x(duration) in one step, and the switches it takes."""
    st.set_state(x0, 0.0)
    switches = st.step(duration)
    return st.state, switches


def _finite_difference_jacobian(st: Stepper, x0: np.ndarray, duration: float) -> np.ndarray:
    """Central differences of the flow map, perturbations small enough to keep the switch count."""
    n = x0.size
    _, switches = _flow(st, x0, duration)
    h = 1e-7 * np.maximum(np.abs(x0), 1e-4)
    out = np.zeros((n, n))
    for k in range(n):
        e = np.zeros(n)
        e[k] = h[k]
        x_plus, s_plus = _flow(st, x0 + e, duration)
        x_minus, s_minus = _flow(st, x0 - e, duration)
        assert s_plus == switches == s_minus, f"perturbation {k} changes the switches"
        out[:, k] = (x_plus - x_minus) / (2 * h[k])
    return out


def _on_the_cycle(cfg: FinConfig, speed: float, transient: float = 400.0) -> ExactStepper:
    st = ExactStepper(cfg, speed)
    for _ in range(int(round(transient / 0.01))):
        st.step(0.01)
    return st


@pytest.mark.parametrize("method", ["exact", "compiled"])
def test_linear_region_tangent_is_the_matrix_exponential(method: str) -> None:
    """Without freeplay the flow is x' = A x + b: Φ(t) = e^{At} (scipy.linalg.expm) to 1e-12, over steps
    of a fixed and of a jittering length (the exact stepper's step tables and their residual steps)."""
    cfg = FinConfig().replace_dotted(**{"freeplay.enabled": False, "initial.beta": 0.01})
    st = make_stepper(method, cfg, 40.0)
    st.start_tangent()
    steps = np.concatenate([np.full(50, 0.02), 0.02 * (1 + np.random.default_rng(3).uniform(-0.05, 0.05, 50))])
    for dt in steps:
        st.step(float(dt))
    a, _ = st.system.state_space(40.0, st.region)
    assert _relative(st.jacobian(), expm(a * steps.sum())) < 1e-12
    assert _relative(st.step_jacobian(), expm(a * steps[-1])) < 1e-12


def test_tangent_inside_one_region_of_the_freeplay_system_is_its_exponential() -> None:
    """Above the band and moving outward, a short step (a fifteenth of the fin's period) stays in the region:
    Φ = e^{A_above τ}."""
    cfg = FinConfig()
    delta = cfg.freeplay.half_width
    st = ExactStepper(cfg, 30.0)
    st.set_state(np.array([0.0, 10 * delta, 0.0, 0.02]))
    st.start_tangent()
    assert st.step(0.005) == 0
    a, _ = st.matrices(st.region)
    assert _relative(st.jacobian(), expm(a * 0.005)) < 1e-12


def test_across_crossings_without_preload_the_tangent_is_the_flow_maps_jacobian() -> None:
    """The paper's fin (no preload) on its limit cycle at V = 25, one step of 0.6 t̂ with several switches:
    the saltation matrices are the identity (the hinge moment is continuous across the edges), and the
    product of region exponentials equals the central-difference Jacobian of the flow map to 1e-7."""
    st = _on_the_cycle(FinConfig(), 25.0, transient=5.0)
    x0 = st.state
    st.start_tangent()
    _, switches = _flow(st, x0, 0.6)
    assert switches >= 3
    jacobian = st.step_jacobian()
    assert _relative(jacobian, _finite_difference_jacobian(st, x0, 0.6)) < 1e-7
    # the saltation at a landing: f⁺ = f⁻ on the edge, S = I to round-off
    landing = st._pieces[1]
    before, after, x = st._pieces[0][1], landing[1], landing[2]
    jump = saltation_matrix(before.a @ x + before.b, after.a @ x + after.b, st.system.nonlinear_dof)
    assert np.abs(jump - np.eye(4)).max() < 1e-9


@pytest.mark.parametrize("duration", [0.2, 0.5])
def test_with_a_preload_the_saltation_matters_and_the_tangent_is_the_jacobian(duration: float) -> None:
    """With a preload the hinge moment jumps at the edges: each saltation matrix differs from I, the product
    of region exponentials alone misses the Jacobian by more than 10 %, and with the saltations it equals
    the central-difference Jacobian of the flow map to 1e-7."""
    st = _on_the_cycle(FinConfig().replace_dotted(**PRELOAD), 60.0, transient=30.0)
    x0 = st.state
    st.start_tangent()
    _, switches = _flow(st, x0, duration)
    assert switches >= 2
    jacobian = st.step_jacobian()
    assert _relative(jacobian, _finite_difference_jacobian(st, x0, duration)) < 1e-7
    _flow(st, x0, duration)
    pieces, durations = st._pieces, st._durations
    flows_only = pieces[0][1].transition(durations[0])
    for (_, before, _), (_, after, x), tau in zip(pieces, pieces[1:], durations[1:]):
        jump = saltation_matrix(before.a @ x + before.b, after.a @ x + after.b, st.system.nonlinear_dof)
        assert np.abs(jump - np.eye(4)).max() > 1e-3
        flows_only = after.transition(tau) @ flows_only
    assert _relative(flows_only, jacobian) > 0.1


def _monodromy(st: ExactStepper) -> tuple[np.ndarray, np.ndarray, float, int]:
    """From a limit cycle: the section β' = 0 (β at a maximum) crossed, the return to it nearest that point
    within 40 crossings (the period: several β maxima per cycle), and Φ over that period from the point, in
    one step. Returns (Φ, the cycle's point, the period, the switches in it)."""
    nd, i = st.system.n_dof, st.system.nonlinear_dof

    def next_maximum() -> tuple[float, np.ndarray]:
        while True:
            rate_before = st.state[nd + i]
            st.step(0.01)
            if rate_before > 0 >= st.state[nd + i]:
                dense = st.dense_output()
                t_c = brentq(lambda t, dense=dense: dense(t)[nd + i], st.t_old, st.t, xtol=1e-15, rtol=1e-15)
                return t_c, dense(t_c)

    _, x_first = next_maximum()
    st.set_state(x_first, 0.0)  # times from here: the period to round-off of itself, not of the transient
    returns = [next_maximum() for _ in range(40)]
    period, _ = min(returns, key=lambda r: float(np.abs(r[1] - x_first).max()))
    st.set_state(x_first, 0.0)
    st.start_tangent()
    switches = st.step(period)
    assert _relative(st.state, x_first) < 1e-9  # the cycle closes (the period found to ~1e-14)
    return st.jacobian(), x_first, period, switches


@pytest.mark.parametrize(("overrides", "speed"), [({}, 40.0), ({}, 100.0), (PRELOAD, 60.0)],
                         ids=["V40", "V100", "preload-V60"])
def test_monodromy_of_a_limit_cycle_has_the_trivial_multiplier(overrides: dict, speed: float) -> None:
    """Over one period of a stable limit cycle the state-transition matrix (the monodromy) maps the flow
    direction onto itself, M f(x0) = f(x0): one Floquet multiplier is 1 (to 1e-8), the others are inside the
    unit circle (the cycle attracts)."""
    st = _on_the_cycle(FinConfig().replace_dotted(**overrides), speed)
    monodromy, x0, period, switches = _monodromy(st)
    assert switches >= 2 and period > 0
    multipliers = np.linalg.eigvals(monodromy)
    trivial = int(np.argmin(np.abs(multipliers - 1.0)))
    assert abs(multipliers[trivial] - 1.0) < 1e-8
    assert np.all(np.abs(np.delete(multipliers, trivial)) < 1.0)
    st.set_state(x0)
    field = st.rate()
    assert _relative(monodromy @ field, field) < 1e-8


def test_henon_tangent_is_consistent_to_the_steppers_own_accuracy() -> None:
    """The RK4 maps' Jacobians with the saltations: over one step with six switches, the Hénon stepper's tangent
    differs from the exact stepper's by no more than ten times the Hénon state's own error, and both fall
    at least fourfold when h is halved (third to fourth order: RK4 and Hénon's landing step)."""
    cfg = FinConfig()
    st = _on_the_cycle(cfg, 25.0, transient=5.0)
    x0 = st.state
    st.start_tangent()
    _, switches = _flow(st, x0, 0.6)
    exact, x_exact = st.step_jacobian(), st.state
    errors = []
    for h in (1e-3, 5e-4):
        henon = make_stepper("henon", cfg, 25.0, henon_step=h, system=st.system)
        henon.start_tangent()
        assert _flow(henon, x0, 0.6)[1] == switches
        tangent_error, state_error = _relative(henon.step_jacobian(), exact), _relative(henon.state, x_exact)
        assert tangent_error < 10 * max(state_error, 1e-9), h
        errors.append(tangent_error)
    assert errors[1] < 1e-6 and errors[0] / errors[1] > 4.0


def test_compiled_stepper_tangent_is_the_exact_ones() -> None:
    """The kernels' tangent vectors (one trajectory per column of Φ) against the exact stepper's product of
    exponentials and saltations, over steps with switches, with a preload."""
    cfg = FinConfig().replace_dotted(**PRELOAD)
    exact = ExactStepper(cfg, 60.0)
    compiled = make_stepper("compiled", cfg, 60.0, system=exact.system)
    for st in (exact, compiled):
        for _ in range(3000):
            st.step(0.01)
        st.start_tangent()
    total = 0
    for _ in range(50):
        total += exact.step(0.01)
        compiled.step(0.01)
    assert total >= 2
    assert _relative(compiled.jacobian(), exact.jacobian()) < 1e-9


def test_tangent_api() -> None:
    """Vectors carried as Φ·V0; a zero step leaves Φ; reset and new states restart it at I; a divergent
    (held) step makes it NaN; without a tangent nothing is carried and jacobian() refuses."""
    st = ExactStepper(FinConfig(), 25.0)
    with pytest.raises(ValueError):
        st.jacobian()
    assert st.tangent is None and not st.tracks_tangent
    v0 = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0], [0.5, 0.0]])
    st.start_tangent(v0)
    for _ in range(30):
        st.step(0.02)
    phi = st.jacobian()
    np.testing.assert_allclose(st.tangent, phi @ v0, rtol=0, atol=1e-15)
    st.step(0.0)
    np.testing.assert_array_equal(st.jacobian(), phi)
    np.testing.assert_array_equal(st.step_jacobian(), np.eye(4))
    st.set_state(st.state)
    np.testing.assert_array_equal(st.jacobian(), np.eye(4))
    with pytest.raises(ValueError):
        st.start_tangent(np.ones(3))
    with pytest.raises(ValueError):
        st.start_tangent(np.full(4, math.nan))
    st.stop_tangent()
    assert st.tangent is None
    above = ExactStepper(FinConfig(), 130.0)
    above.start_tangent()
    while not above.diverged:
        above.step(0.01)
    assert np.isnan(above.jacobian()).all()
    above.reset()
    np.testing.assert_array_equal(above.jacobian(), np.eye(4))
