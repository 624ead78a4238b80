"""Structural inertia Ĵ (units m0 L³) and support stiffness K̂ (units m0 L³ ω0²), eq. (3)–(8).

The paper gives frequency ratios and μ but no mass distribution; see docs/model.md for why the
defaults read ω_i/ω0 as stiffness parameters K̂_ii = (ω_i/ω0)² and pin Ĵ on the paper's in-vacuo
frequencies 0.42 and 13.25 (cycles per unit ω0 t).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import eigh

from flutter_ros.model.config import ConfigError, FinConfig

__all__ = ["inertia_matrix", "support_stiffness", "in_vacuo_frequencies", "solve_inertia_from_frequencies"]


def solve_inertia_from_frequencies(k_alpha: float, k_beta: float, f_alpha: float, f_beta: float,
                                   lever: float, static_unbalance: float) -> np.ndarray:
    """2×2 Ĵ whose in-vacuo frequencies with K̂ = diag(k_α, k_β) are f_α < f_β [cycles per unit t̂].

    The coupling is J_αβ = J_ββ + lever·S_β (lever = x_β − x_α, S_β the fin static moment about the
    hinge), because ψ1 = ψ2 + (x_β − x_α) on the wing. With λ1,2 = (2π f)², det(K − λJ) = 0 gives
    D = J_αα J_ββ − J_αβ² = k_α k_β/(λ1 λ2) and k_α J_ββ + k_β J_αα = (λ1 + λ2) D, a quadratic in J_ββ;
    the root with the lighter fin (pitch-dominated lower mode) is taken.
    """
    l1, l2 = (2 * math.pi * f_alpha) ** 2, (2 * math.pi * f_beta) ** 2
    if not l1 < l2:
        raise ConfigError(f"mass.pitch_frequency = {f_alpha} must be below mass.fin_frequency = {f_beta}")
    d = k_alpha * k_beta / (l1 * l2)
    ssum = (l1 + l2) * d
    e = lever * static_unbalance
    # J_aa = (ssum - k_a J_bb)/k_b ;  J_aa J_bb - (J_bb + e)^2 = d
    qa = -k_alpha / k_beta - 1.0
    qb = ssum / k_beta - 2 * e
    qc = -(e * e) - d
    disc = qb * qb - 4 * qa * qc
    if disc < 0:
        raise ConfigError("no positive-definite inertia gives these in-vacuo frequencies with this "
                          f"mass.fin_static_unbalance = {static_unbalance}")
    roots = sorted((-qb + sg * math.sqrt(disc)) / (2 * qa) for sg in (1.0, -1.0))
    for j_bb in roots:
        j_aa = (ssum - k_alpha * j_bb) / k_beta
        j_ab = j_bb + e
        if j_bb > 0 and j_aa > 0 and j_aa * j_bb - j_ab**2 > 0:
            return np.array([[j_aa, j_ab], [j_ab, j_bb]])
    raise ConfigError("no positive-definite inertia gives these in-vacuo frequencies "
                      f"(mass.fin_static_unbalance = {static_unbalance})")


def _support_diagonal(cfg: FinConfig) -> list[float]:
    s = cfg.structure
    ratios = ([s.omega_h_ratio] if s.plunge else []) + [s.omega_alpha_ratio, s.omega_beta_ratio]
    return [r * r for r in ratios]


def inertia_matrix(cfg: FinConfig) -> np.ndarray:
    """Ĵ for the configuration's modes ([h,] α, β)."""
    k = _support_diagonal(cfg)
    k_a, k_b = k[-2], k[-1]
    m = cfg.mass
    if m.model == "in_vacuo_frequencies":
        if cfg.structure.stiffness_convention != "stiffness_parameter":
            raise ConfigError("mass.model = in_vacuo_frequencies needs structure.stiffness_convention = "
                              "stiffness_parameter (with K = J omega^2 the frequencies are the ratios themselves)")
        j2 = solve_inertia_from_frequencies(k_a, k_b, m.pitch_frequency, m.fin_frequency,
                                            cfg.wing.hinge - cfg.body.pitch_axis, m.fin_static_unbalance)
    else:
        j2 = np.array([[m.j_alpha, m.j_alpha_beta], [m.j_alpha_beta, m.j_beta]])
        if np.linalg.eigvalsh(j2)[0] <= 0:
            raise ConfigError("mass.j_alpha, mass.j_alpha_beta, mass.j_beta must form a positive-definite matrix "
                              "(j_alpha_beta^2 < j_alpha j_beta)")
    if not cfg.structure.plunge:
        return j2
    j = np.zeros((3, 3))
    j[1:, 1:] = j2
    j[0, 0] = m.j_plunge
    j[0, 1] = j[1, 0] = m.plunge_alpha_coupling
    # fin static moment about the hinge couples plunge and fin rotation
    j[0, 2] = j[2, 0] = m.fin_static_unbalance
    if np.linalg.eigvalsh(j)[0] <= 0:
        raise ConfigError("the plunge mass terms make the inertia matrix indefinite")
    return j


def support_stiffness(cfg: FinConfig) -> np.ndarray:
    """K̂ of the support springs ([K_h,] K_α, K_β) without any freeplay (the linear system)."""
    k = np.diag(_support_diagonal(cfg))
    if cfg.structure.stiffness_convention == "inertia_times_frequency":
        j = inertia_matrix(cfg)
        k = np.diag(np.diag(j) * np.diag(k))
    return k


def in_vacuo_frequencies(cfg: FinConfig) -> np.ndarray:
    """Natural frequencies of Ĵ ξ'' + K̂ ξ = 0 in cycles per unit ω0 t, ascending."""
    lam = eigh(support_stiffness(cfg), inertia_matrix(cfg), eigvals_only=True)
    return np.sqrt(np.maximum(lam, 0.0)) / (2 * math.pi)
