"""The SI adapter's unit conversions: a kick at t = 0 written into the configuration's initial rates starts the
model in the same state as the same kick applied to the running simulation (FinSimulation.disturb); the adapter
runs any stepper method with the same results to the method's accuracy."""

from __future__ import annotations

import pytest

from flutter_ros.fin.simulation import FinSimulation, initial_rates_with_jumps
from flutter_ros.model.config import FinConfig


def test_initial_rates_are_per_unit_omega0_t() -> None:
    config = FinConfig().replace_dotted(**{"reference.omega0": 20.0, "initial.alpha_dot": 0.1,
                                           "initial.beta_dot": -0.2})
    # 4 rad/s at ω0 = 20 rad/s is 0.2 rad per unit ω0 t
    assert initial_rates_with_jumps(config, 4.0, -2.0) == pytest.approx((0.3, -0.3), rel=1e-15)


@pytest.mark.parametrize(("alpha_rate", "beta_rate"), [(0.5, 0.0), (0.0, -3.0), (1.25, 2.5)])
def test_kick_in_the_initial_rates_equals_a_disturbance_at_start(alpha_rate: float, beta_rate: float) -> None:
    config = FinConfig()
    alpha_dot, beta_dot = initial_rates_with_jumps(config, alpha_rate, beta_rate)
    started = FinSimulation(config.replace_dotted(**{"initial.alpha_dot": alpha_dot, "initial.beta_dot": beta_dot}),
                            250.0, divergence_bound=0.35)
    kicked = FinSimulation(config, 250.0, divergence_bound=0.35)
    kicked.disturb(alpha_rate, beta_rate)
    a, b = started.sample(0), kicked.sample(0)
    assert (a.alpha_rate, a.beta_rate) == pytest.approx((b.alpha_rate, b.beta_rate), rel=1e-15, abs=1e-15)
    for sim in (started, kicked):
        sim.advance(1_000_000)
    assert started.sample(0).beta == pytest.approx(kicked.sample(0).beta, rel=1e-12, abs=1e-15)


@pytest.mark.parametrize(("method", "tolerance"), [("compiled", 1e-10), ("henon", 2e-5)])
def test_every_stepper_method_behind_the_adapter(method: str, tolerance: float) -> None:
    """The node's adapter with the compiled or the Hénon stepper inside: 2000 ticks of 1 ms on the limit cycle
    at 250 m/s (V = 25) give the exact stepper's states (to 1e-10; the RK4's O(h⁴) at h = 1e-3 of ω0 t, a
    twelfth of a radian of the fin's 83 rad per unit: (ω h)⁴ ≈ 5e-5) and switches."""
    config = FinConfig()
    exact = FinSimulation(config, 250.0, divergence_bound=0.35)
    other = FinSimulation(config, 250.0, divergence_bound=0.35, method=method)
    for _ in range(2000):
        exact.advance(1_000_000)
        other.advance(1_000_000)
    a, b = exact.sample(exact.sim_ns), other.sample(other.sim_ns)
    assert other.switch_count == exact.switch_count > 20
    scale = max(abs(a.beta), abs(a.alpha))
    assert (b.alpha, b.beta) == pytest.approx((a.alpha, a.beta), rel=0, abs=tolerance * max(scale, 1e-3))


def test_an_unknown_method_is_refused() -> None:
    with pytest.raises(ValueError, match="method"):
        FinSimulation(FinConfig(), 250.0, divergence_bound=0.35, method="rk45")
