"""Θ(a0/s0) of eq. (24): the five stability derivatives of a conical wing/body from the generalized matrices.

Conical configuration (Sacks, NACA TN 3283): cone of base radius a0 = σ s0 and a delta wing of
semi-span s0, both from the apex, length c = 1. Every section is the same shape, so the section
translating as a whole has apparent mass m(x) = π s(x)² (1 − σ² + σ⁴) = π s0² Θ x² (Spreiter's
π(s² − a² + a⁴/s²)).

Derivation (slender-body, momentum form; U = 1, ρ = 2 q∞, w positive down, lift up, moment nose-up,
about the centroid x_c = 2c/3). With w = h + (x − x_c) θ the section's normal velocity is
V = ḣ + (x − x_c) θ̇ + θ and the section force (down) f = −(∂t + ∂x)(ρ m V). Then

* steady incidence α (θ = α, or ḣ = α): lift = ρ m(c) α            → C_Lα = 2 π s0² Θ/S = (π/2) A Θ;
* plunge acceleration (α̇ = ḧ): lift = ρ ḧ ∫m dx = ρ π s0² Θ/3 · α̇  → C_Lα̇ = (π/6) A Θ;
  moment = −ρ ḧ ∫(x − x_c) m dx = −ρ π s0² Θ/36 · α̇             → C_Mα̇ = −(π/72) A Θ;
* steady pitch rate q at zero incidence (V = (x − x_c) q):
  lift = ρ m(c)(c − x_c) q = ρ π s0² Θ/3 · q                      → C_Lq = (π/6) A Θ;
  moment = −ρ ∫(x − x_c) ∂x[m (x − x_c)] dx q = ρ(−m(c)/9 + π s0²Θ/36) q = −ρ π s0² Θ/12 · q
                                                                  → C_Mq = −(π/24) A Θ;
* C_Mα about the centroid: −∫(x − x_c) m' dx = −m(c)/3 + ∫m dx = 0 (so the paper's "C_Mα" in eq. (24)
  can only be C_Mα̇);

with S = s0 c (triangle, body included), A = 4 s0/c, rates non-dimensional with c/U, moments with S c.

From the matrices (Q = q∞ (A ξ + A_dot ξ' + A_ddot ξ''), modes [plunge ψ = 1, pitch ψ = x − x_c];
lift = −Q_h, nose-up moment = +Q_θ):
C_Lα = −A[h,θ]/S = −A_dot[h,h]/S; C_Lα̇ = −A_ddot[h,h]/S; C_Mα̇ = A_ddot[θ,h]/S.
The pitch rate θ̇ of the pitch mode changes the incidence too (α = θ + ḣ), so a q at constant α
is θ̇ = q with ḧ = −q: C_Lq = −(A_dot[h,θ] − A_ddot[h,h])/S and C_Mq = (A_dot[θ,θ] − A_ddot[θ,h])/S.
The pure pitching sums (wind tunnel, α̇ = q) are −A_dot[h,θ]/S = (π/3) A Θ and A_dot[θ,θ]/S = −(π/18) A Θ.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from flutter_ros.model.aero import generalized_matrices, pitch_mode, plunge_mode, theta
from flutter_ros.model.geometry import conical_geometry

SIGMAS = (0.0, 0.2, 0.4, 1 / math.sqrt(2), 0.8, 0.9, 1.0)
S0 = 0.1


def _derivatives(sigma: float) -> dict[str, float]:
    mats = generalized_matrices(conical_geometry(sigma, S0), [plunge_mode(), pitch_mode(2.0 / 3.0)], order=64)
    a, ad, add = mats.stiffness, mats.damping, mats.mass
    h, th = 0, 1
    area = S0 * 1.0
    return {
        "C_L_alpha": -a[h, th] / area,
        "C_L_alpha_from_plunge_rate": -ad[h, h] / area,
        "C_L_q": -(ad[h, th] - add[h, h]) / area,
        "C_L_alphadot": -add[h, h] / area,
        "C_M_alphadot": add[th, h] / area,
        "C_M_q": (ad[th, th] - add[th, h]) / area,
        "C_M_alpha": a[th, th] / area,
        "C_M_alpha_from_plunge_rate": ad[th, h] / area,
        "C_L_pitching": -ad[h, th] / area,
        "C_M_pitching": ad[th, th] / area,
    }


CONSTANTS = {  # eq. (24), A = 4 s0 / c
    "C_L_alpha": math.pi / 2,
    "C_L_alpha_from_plunge_rate": math.pi / 2,
    "C_L_q": math.pi / 6,
    "C_L_alphadot": math.pi / 6,
    "C_M_alphadot": -math.pi / 72,
    "C_M_q": -math.pi / 24,
    "C_L_pitching": math.pi / 3,
    "C_M_pitching": -math.pi / 18,
}


@pytest.mark.parametrize("sigma", SIGMAS)
def test_all_five_derivatives_scale_with_theta(sigma: float) -> None:
    d = _derivatives(sigma)
    aspect = 4 * S0
    expected_theta = 1 - sigma**2 + sigma**4
    for name, const in CONSTANTS.items():
        assert d[name] / (const * aspect) == pytest.approx(expected_theta, rel=1e-10), name
    # about the centroid a cone/delta has no static pitching moment, from α or from plunge rate
    assert abs(d["C_M_alpha"]) < 1e-14
    assert abs(d["C_M_alpha_from_plunge_rate"]) < 1e-14


def test_theta_function_values() -> None:
    sig = np.array([0.0, 0.2, 0.4, 0.6, 1 / math.sqrt(2), 0.8, 0.9, 1.0])
    np.testing.assert_allclose(theta(sig), 1 - sig**2 + sig**4, rtol=1e-14)
    # the notes' table (4 decimals) and the minimum 3/4 at σ = 1/√2 (Fig. 3)
    np.testing.assert_allclose(theta(sig), [1, 0.9616, 0.8656, 0.7696, 0.75, 0.7696, 0.8461, 1], atol=5e-5)
    grid = np.linspace(0, 1, 2001)
    assert grid[np.argmin(theta(grid))] == pytest.approx(1 / math.sqrt(2), abs=1e-3)
    assert float(theta(1 / math.sqrt(2))) == pytest.approx(0.75, rel=1e-14)
    with pytest.raises(ValueError):
        theta(1.2)


def test_centroid_is_the_only_point_without_static_moment() -> None:
    """About another point the moment is C_Mα = −(lever) C_Lα: checks the pitch-axis convention."""
    sigma, x_ref = 0.5, 0.5
    mats = generalized_matrices(conical_geometry(sigma, S0), [plunge_mode(), pitch_mode(x_ref)])
    c_m_alpha = mats.stiffness[1, 1] / S0
    c_l_alpha = -mats.stiffness[0, 1] / S0
    # lift acts at the centroid 2/3, aft of x_ref: a nose-down (negative) moment
    assert c_m_alpha == pytest.approx(-(2.0 / 3.0 - x_ref) * c_l_alpha, rel=1e-12)
