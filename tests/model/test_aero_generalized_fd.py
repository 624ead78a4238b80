"""Generalized aerodynamic matrices vs a direct finite-difference evaluation of the sectional forces.

For the Table 1 geometry and the paper's modes (ψ1 = x − x_α on body and wing, ψ2 = x − x_β on the
wing only) a motion ξ(t) is prescribed; on a fine x-grid of each smooth stretch the cross-flow
impulses P_k = ρ Σ_l M_kl V_l (M from the closed-form 2×2 section matrix, V_k = (∂t + ∂x) w_k) are
formed, f_k = −(∂t + ∂x) P_k is taken by central differences (4th order in t, 2nd order in x, never
across a stretch boundary), and Q_i = Σ_k ∫ ψ_i^k f_k dx by Simpson's rule stretch by stretch. With
U = 1, ρ = 1 (q∞ = ½) this must equal ½ (A ξ + A_dot ξ' + A_ddot ξ'').

Trailing edge: behind xf the panels are replaced by their force-free vortex wake, whose potential
jump is convected, (∂t + ∂x) Δφ = 0; the total cross-flow potential is continuous across xf (same
circle condition, same jump), so there is no concentrated force there and the afterbody carries
f_B = −(∂t + ∂x)(ρ π a² V_B). The test integrates exactly that (no delta at xf) and also checks that
a spurious delta — what differentiating the panel/body impulses across xf would give — is far
larger than the agreement, so the comparison does see the trailing-edge treatment.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import simpson

from flutter_ros.model.aero import aero_matrices_for_config, paper_modes
from flutter_ros.model.config import FinConfig
from flutter_ros.model.crossflow import sectional_apparent_mass
from flutter_ros.model.geometry import geometry_from_config

AMP = np.array([0.03, -0.05])
OMEGA = np.array([1.7, 3.1])
PHASE = np.array([0.4, -1.1])
BIAS = np.array([0.01, 0.02])


def _xi(t: float, k: int = 0) -> np.ndarray:
    """k-th time derivative of ξ(t) = bias + amp sin(ω t + φ)."""
    val = AMP * OMEGA**k * np.sin(OMEGA * t + PHASE + k * np.pi / 2)
    return val + (BIAS if k == 0 else 0.0)


def _stations(x1: float, x2: float, n: int = 8001) -> np.ndarray:
    return np.linspace(x1, x2, n)


def _section_mass(geom, x: np.ndarray, with_panels: bool) -> np.ndarray:
    a = geom.radius(x)
    s = geom.semi_span(x) if with_panels else a
    return sectional_apparent_mass(a, s)


def _shapes(modes, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    psi = np.array([[m.body(x), m.wing(x)] for m in modes])        # (mode, component, x)
    dpsi = np.array([[m.body_slope(x), m.wing_slope(x)] for m in modes])
    return psi, dpsi


def _impulse(m: np.ndarray, psi: np.ndarray, dpsi: np.ndarray, t: float) -> np.ndarray:
    """P_k(x, t), shape (component, x), ρ = 1, U = 1."""
    v = np.einsum("jkx,j->kx", psi, _xi(t, 1)) + np.einsum("jkx,j->kx", dpsi, _xi(t, 0))
    return np.einsum("xkl,lx->kx", m, v)


def test_generalized_matrices_match_finite_difference_sectional_forces() -> None:
    cfg = FinConfig()
    geom = geometry_from_config(cfg)
    modes = paper_modes(cfg)
    t0, dt = 0.37, 1e-3
    x0, xf = geom.x_leading, geom.x_trailing
    stretches = [(0.0, 0.5, False), (0.5, x0, False), (x0, xf, True), (xf, 1.0, False)]

    q_fd = np.zeros(2)
    edge_impulse = {}
    for x1, x2, with_panels in stretches:
        x = _stations(x1, x2)
        m = _section_mass(geom, x, with_panels)
        psi, dpsi = _shapes(modes, x)
        p = {k: _impulse(m, psi, dpsi, t0 + k * dt) for k in (-2, -1, 0, 1, 2)}
        dp_dt = (-p[2] + 8 * p[1] - 8 * p[-1] + p[-2]) / (12 * dt)
        dp_dx = np.gradient(p[0], x, axis=1, edge_order=2)
        f = -(dp_dt + dp_dx)
        q_fd += simpson(np.einsum("ikx,kx->ix", psi, f), x=x, axis=1)
        edge_impulse[(x1, x2)] = (p[0][:, 0], p[0][:, -1], psi[:, :, 0])

    mats = aero_matrices_for_config(cfg)
    q_mat = 0.5 * (mats.stiffness @ _xi(t0) + mats.damping @ _xi(t0, 1) + mats.mass @ _xi(t0, 2))
    scale = np.max(np.abs(q_mat))
    assert np.max(np.abs(q_fd - q_mat)) < 1e-7 * scale, (q_fd, q_mat)

    # a concentrated trailing-edge force −Σ_k ψ_i^k (P_k(xf+) − P_k(xf−)) would be of order Q itself
    p_before = edge_impulse[(x0, xf)][1]
    p_after, psi_te = edge_impulse[(xf, 1.0)][0], edge_impulse[(xf, 1.0)][2]
    spurious = -np.einsum("ik,k->i", psi_te, p_after - p_before)
    assert np.max(np.abs(spurious)) > 1e-2 * scale
    # at the leading edge the section matrix is continuous (s = a): no concentrated load there either
    jump_le = edge_impulse[(x0, xf)][0] - edge_impulse[(0.5, x0)][1]
    assert np.max(np.abs(jump_le)) < 1e-12


def test_mass_matrix_is_symmetric_and_negative_definite() -> None:
    """A_ddot = −2 ∫ ψᵀ M ψ dx with M positive definite (kinetic energy of the cross flow)."""
    mats = aero_matrices_for_config(FinConfig())
    np.testing.assert_allclose(mats.mass, mats.mass.T, rtol=0, atol=1e-18)
    assert np.all(np.linalg.eigvalsh(mats.mass) < 0)


def test_quadrature_order_is_converged() -> None:
    lo = aero_matrices_for_config(FinConfig().replace_dotted(**{"aero.quadrature_order": 32}))
    hi = aero_matrices_for_config(FinConfig().replace_dotted(**{"aero.quadrature_order": 256}))
    for name in ("stiffness", "damping", "mass"):
        a, b = getattr(lo, name), getattr(hi, name)
        assert np.max(np.abs(a - b)) < 1e-12 * np.max(np.abs(b)), name
