"""Support stiffness K̂ (units m0 L³ ω0²) and the in-vacuo natural frequencies, eq. (3)–(8).

The paper gives frequency ratios and μ but no mass distribution; see docs/model.md for why the
defaults read ω_i/ω0 as stiffness parameters K̂_ii = (ω_i/ω0)². The inertia Ĵ comes from one of the
mass models in :mod:`flutter_ros.model.mass_models` (re-exported here).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import eigh

from flutter_ros.model.config import FinConfig
from flutter_ros.model.mass_models import inertia_matrix, solve_inertia_from_frequencies, support_ratios_squared

__all__ = ["inertia_matrix", "support_stiffness", "in_vacuo_frequencies", "solve_inertia_from_frequencies"]


def support_stiffness(cfg: FinConfig) -> np.ndarray:
    """K̂ of the support springs ([K_h,] K_α, K_β) without any freeplay (the linear system)."""
    k = np.diag(support_ratios_squared(cfg))
    if cfg.structure.stiffness_convention == "inertia_times_frequency":
        j = inertia_matrix(cfg)
        k = np.diag(np.diag(j) * np.diag(k))
    return k


def in_vacuo_frequencies(cfg: FinConfig) -> np.ndarray:
    """Natural frequencies of Ĵ ξ'' + K̂ ξ = 0 in cycles per unit ω0 t, ascending."""
    lam = eigh(support_stiffness(cfg), inertia_matrix(cfg), eigvals_only=True)
    return np.sqrt(np.maximum(lam, 0.0)) / (2 * math.pi)
