"""Body alone (the paper's ogive-cylinder with a wing of zero span): slender-body closed forms.

Munk–Jones: the section apparent mass is m(x) = π a(x)²; with U = 1, ρ = 2 q∞ and the modes
plunge ψ = 1 and pitch ψ = x − x_α (nose up), f = −(∂t + ∂x)(ρ m V), V = ḣ + θ + (x − x_α) θ̇:

* lift at incidence: ρ α m(L) — C_L = L/(q∞ π a_b²) = 2 per radian on the base area;
* nose-up moment about x_α: ρ α [Vol − (L − x_α) π a_b²]: Munk's moment ρ U² α Vol (about the base)
  minus the base lift's moment;
* rates: A_dot[h,h] = −2 π a_b², A_dot[h,θ] = −2 [Vol + (L − x_α) π a_b²],
  A_dot[θ,h] = 2 [Vol − (L − x_α) π a_b²], A_dot[θ,θ] = −2 (L − x_α)² π a_b² (pitch damping only from the
  base), A_ddot = −2 ∫ ψ_i ψ_j π a² dx (apparent mass of the body).

The ogive R = 2τx(1 − x) (x ≤ 0.5), τ/2 behind, has Vol = π τ² (1/15 + 1/8) = 23 π τ²/120 and
∫x πR² dx, ∫x² πR² dx in closed form below.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from flutter_ros.model.aero import generalized_matrices, pitch_mode, plunge_mode
from flutter_ros.model.config import FinConfig
from flutter_ros.model.geometry import Geometry, geometry_from_config


def _moments(tau: float) -> tuple[float, float, float]:
    """∫ x^k π R² dx, k = 0, 1, 2, for the paper's ogive-cylinder (exact polynomial integrals)."""
    # nose: ∫0^½ x^k 4τ² x²(1 − x)² dx
    def nose(k: int) -> float:
        h = 0.5
        return 4 * tau**2 * (h ** (k + 3) / (k + 3) - 2 * h ** (k + 4) / (k + 4) + h ** (k + 5) / (k + 5))

    def cyl(k: int) -> float:
        return (tau / 2) ** 2 * (1 - 0.5 ** (k + 1)) / (k + 1)

    return tuple(math.pi * (nose(k) + cyl(k)) for k in range(3))  # type: ignore[return-value]


def _body_alone(tau: float) -> Geometry:
    g = geometry_from_config(FinConfig().replace_dotted(**{"body.tau": tau}))
    # a wing of zero span: the local semi-span is the body radius everywhere
    return Geometry(g.radius, g.radius, g.x_leading, g.x_trailing, g.breakpoints)


@pytest.mark.parametrize("tau", (0.1, 0.2))
@pytest.mark.parametrize("x_alpha", (0.0, 0.5, 0.7))
def test_body_alone_matrices(tau: float, x_alpha: float) -> None:
    m = generalized_matrices(_body_alone(tau), [plunge_mode(), pitch_mode(x_alpha)], order=64)
    v0, v1, v2 = _moments(tau)
    assert v0 == pytest.approx(23 * math.pi * tau**2 / 120, rel=1e-14)
    base = math.pi * (tau / 2) ** 2
    lever = 1.0 - x_alpha
    h, th = 0, 1

    lift_slope = -m.stiffness[h, th] / base
    assert lift_slope == pytest.approx(2.0, rel=1e-12)
    munk = m.stiffness[th, th] / 2  # nose-up moment / (ρ U² α)
    assert munk == pytest.approx(v0 - lever * base, rel=1e-12)
    assert m.stiffness[h, h] == pytest.approx(0.0, abs=1e-15)
    assert m.stiffness[th, h] == pytest.approx(0.0, abs=1e-15)

    np.testing.assert_allclose(
        m.damping,
        [[-2 * base, -2 * (v0 + lever * base)], [2 * (v0 - lever * base), -2 * lever**2 * base]],
        rtol=1e-12, atol=1e-16)
    i_pitch = v2 - 2 * x_alpha * v1 + x_alpha**2 * v0
    np.testing.assert_allclose(
        m.mass, -2 * np.array([[v0, v1 - x_alpha * v0], [v1 - x_alpha * v0, i_pitch]]), rtol=1e-12, atol=1e-16)


def test_wing_adds_lift_on_top_of_the_body() -> None:
    """With the Table 1 fin the lift slope on the base area exceeds the body's 2 (sanity of the sign)."""
    cfg = FinConfig()
    m = generalized_matrices(geometry_from_config(cfg), [plunge_mode(), pitch_mode(0.5)])
    base = math.pi * (cfg.body.tau / 2) ** 2
    assert -m.stiffness[0, 1] / base > 2.5
