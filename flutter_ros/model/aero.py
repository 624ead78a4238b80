"""Unsteady slender-body generalized aerodynamic forces (paper eq. 9–14).

In each cross-flow plane the flow is 2-D incompressible and the surfaces move with the normal
velocity V_k = (∂t + U∂x) w_k, k ∈ {B (body), W (panels)}. The cross-flow impulse is
P_k = ρ Σ_l M_kl V_l and the sectional force (positive down, like w) f_k = −(∂t + U∂x) P_k. With the
virtual work of the mode shapes ψ_i^k this gives Q = q∞ L³ (A ξ + A_dot ξ_dot + A_ddot ξ_ddot), the
derivatives taken with respect to t U/L, integrated stretch by stretch so that M is never
differentiated across the trailing edge (behind it the panels are replaced by their force-free
vortex wake and the body carries its isolated load).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from flutter_ros.model.config import FinConfig
from flutter_ros.model.crossflow import sectional_apparent_mass, total_apparent_mass
from flutter_ros.model.geometry import Geometry, SmoothStretch, geometry_from_config

__all__ = [
    "Mode",
    "plunge_mode",
    "pitch_mode",
    "fin_rotation_mode",
    "AeroMatrices",
    "generalized_matrices",
    "paper_modes",
    "config_modes",
    "aero_matrices_for_config",
    "theta",
    "interference_factors",
    "section_matrix",
]

from flutter_ros.model.crossflow import interference_factors  # noqa: E402  (re-exported public API)

ShapeFn = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class Mode:
    """A mode shape w = ψ(x) ξ acting on the body (``body``) and on the panels (``wing``) separately.

    Each of ``body``, ``wing``, ``body_slope``, ``wing_slope`` maps x [L] to ψ or dψ/dx; a mode that
    does not move a component has zero there (fin rotation: ψ^B = 0). ``name`` labels the generalized
    coordinate ("plunge", "alpha", "beta") in :attr:`AeroMatrices.mode_names` and the state names.
    """

    name: str
    body: ShapeFn
    body_slope: ShapeFn
    wing: ShapeFn
    wing_slope: ShapeFn


def _zero(x: np.ndarray) -> np.ndarray:
    return np.zeros_like(np.asarray(x, dtype=float))


def _one(x: np.ndarray) -> np.ndarray:
    return np.ones_like(np.asarray(x, dtype=float))


def plunge_mode() -> Mode:
    """Rigid plunge of the whole configuration, ψ = 1 (w positive down)."""
    return Mode("plunge", _one, _zero, _one, _zero)


def pitch_mode(x_alpha: float) -> Mode:
    """Rigid pitch α (nose up positive) about x_α: ψ1 = x − x_α on body and wing."""
    def shape(x: np.ndarray) -> np.ndarray:
        return np.asarray(x, dtype=float) - x_alpha
    return Mode("alpha", shape, _one, shape, _one)


def fin_rotation_mode(x_beta: float) -> Mode:
    """All-movable fin rotation β (leading edge up positive) about the hinge: ψ2 = x − x_β on the wing only."""
    def shape(x: np.ndarray) -> np.ndarray:
        return np.asarray(x, dtype=float) - x_beta
    return Mode("beta", _zero, _zero, shape, _one)


def paper_modes(cfg: FinConfig) -> list[Mode]:
    """The paper's two modes of section 6 (α, β)."""
    return [pitch_mode(cfg.body.pitch_axis), fin_rotation_mode(cfg.wing.hinge)]


def config_modes(cfg: FinConfig) -> list[Mode]:
    """The modes the configuration asks for: [plunge,] α, β."""
    modes = paper_modes(cfg)
    return ([plunge_mode()] if cfg.structure.plunge else []) + modes


@dataclass(frozen=True)
class AeroMatrices:
    """Non-dimensional generalized aerodynamic matrices of eq. (14): Q = q∞ L³ (A ξ + A_dot ξ' + A_ddot ξ'').

    Derivatives are with respect to t U∞/L. ``stiffness`` = A_ξξ, ``damping`` = A_ξξ̇, ``mass`` = A_ξξ̈,
    each (n, n) with n modes in the order of ``mode_names`` (the :attr:`Mode.name` of each).
    """

    stiffness: np.ndarray
    damping: np.ndarray
    mass: np.ndarray
    mode_names: tuple[str, ...]


def section_matrix(geometry: Geometry, stretch: SmoothStretch, x: np.ndarray) -> np.ndarray:
    """Apparent-mass matrix (…, 2, 2) of the stations x [L] inside ``stretch`` (the wake: isolated body).

    The radius a(x) and semi-span s(x) are those of ``geometry``; on a stretch without wing the section
    is the body alone (s = a), see :func:`~flutter_ros.model.crossflow.sectional_apparent_mass` [L²].
    """
    a = geometry.radius(x)
    if stretch.has_wing:
        return sectional_apparent_mass(a, geometry.semi_span(x))
    return sectional_apparent_mass(a, a)


def _shapes(modes: Sequence[Mode], x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """ψ and ψ' arrays of shape (n_modes, 2, len(x)), component axis (B, W)."""
    psi = np.array([[m.body(x), m.wing(x)] for m in modes])
    dpsi = np.array([[m.body_slope(x), m.wing_slope(x)] for m in modes])
    return psi, dpsi


def _weighted(p: np.ndarray, m: np.ndarray, q: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Σ_q w_q p_i^k(x_q) M_kl(x_q) q_j^l(x_q)."""
    return np.einsum("ikq,qkl,jlq,q->ij", p, m, q, w)


def generalized_matrices(geometry: Geometry, modes: Sequence[Mode], order: int = 64) -> AeroMatrices:
    """Integrate the sectional loads into A_ξξ, A_ξξ̇, A_ξξ̈ (per smooth stretch r = [x1, x2], M smooth inside):

    A_ddot_ij = −2 Σ_r ∫ ψ_i M ψ_j dx
    A_dot_ij  = −2 Σ_r { ∫ ψ_i M ψ_j' dx + [ψ_i M ψ_j] − ∫ ψ_i' M ψ_j dx }
    A_ij      = −2 Σ_r { [ψ_i M ψ_j'] − ∫ ψ_i' M ψ_j' dx }

    (the integrated-by-parts forms of −2 ∫ ψ_i (M ψ_j')' etc.; ρ = 2 q∞ with U = 1).

    Parameters
    ----------
    geometry : Geometry
        Radius, semi-span and smooth stretches of the configuration (lengths in L).
    modes : sequence of Mode
        The generalized coordinates ξ, in the order of the matrices' rows and columns.
    order : int
        Gauss-Legendre points per stretch (exact for polynomial integrands of degree 2·order − 1;
        ``aero.quadrature_order`` of the configuration, default 64).

    Returns
    -------
    AeroMatrices
        A_ξξ, A_ξξ̇, A_ξξ̈, each (n_modes, n_modes), with the modes' names.
    """
    n = len(modes)
    a_ddot = np.zeros((n, n))
    a_dot = np.zeros((n, n))
    a_stiff = np.zeros((n, n))
    nodes, weights = np.polynomial.legendre.leggauss(order)
    for stretch in geometry.smooth_stretches():
        half = 0.5 * (stretch.x2 - stretch.x1)
        x = stretch.x1 + half * (nodes + 1.0)
        w = weights * half
        m = section_matrix(geometry, stretch, x)  # (q, 2, 2)
        psi, dpsi = _shapes(modes, x)

        a_ddot += _weighted(psi, m, psi, w)
        a_dot += _weighted(psi, m, dpsi, w) - _weighted(dpsi, m, psi, w)
        a_stiff += -_weighted(dpsi, m, dpsi, w)
        ends = np.array([stretch.x1, stretch.x2])
        m_end = section_matrix(geometry, stretch, ends)
        psi_e, dpsi_e = _shapes(modes, ends)
        bracket_psi = np.einsum("ike,ekl,jle->ije", psi_e, m_end, psi_e)
        bracket_dpsi = np.einsum("ike,ekl,jle->ije", psi_e, m_end, dpsi_e)
        a_dot += bracket_psi[..., 1] - bracket_psi[..., 0]
        a_stiff += bracket_dpsi[..., 1] - bracket_dpsi[..., 0]
    return AeroMatrices(-2 * a_stiff, -2 * a_dot, -2 * a_ddot, tuple(m.name for m in modes))


def aero_matrices_for_config(cfg: FinConfig) -> AeroMatrices:
    """A_ξξ, A_ξξ̇, A_ξξ̈ of the configuration's geometry and modes."""
    return generalized_matrices(geometry_from_config(cfg), config_modes(cfg), cfg.aero.quadrature_order)


def theta(sigma: np.ndarray | float) -> np.ndarray:
    """Θ(a0/s0) of eq. (24): the conical wing/body's apparent mass at the base over the wing-alone π s0².

    Evaluated from the cross-flow solution, (s² − a² + a⁴/s²)/s² = 1 − σ² + σ⁴ (Sacks, NACA TN 3283).
    """
    sigma = np.asarray(sigma, dtype=float)
    if np.any((sigma < 0) | (sigma > 1)):
        raise ValueError("sigma = a0/s0 must be in [0, 1]")
    return total_apparent_mass(sigma, np.ones_like(sigma)) / np.pi
