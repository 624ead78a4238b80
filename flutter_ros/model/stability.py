"""Linear stability of the aeroelastic equations (eq. 26, corrected): the state matrix at one speed and
the lowest speed at which it has an eigenvalue with a positive real part (the eigenvalue flutter speed).

Shared by the mass identification (:mod:`flutter_ros.model.mass_models`) and the flutter studies
(:mod:`flutter_ros.studies.flutter`). numpy/scipy only.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy.optimize import brentq

__all__ = ["InstabilityNotFound", "aeroelastic_damping_stiffness", "critical_frequency", "lowest_instability_speed",
           "max_growth_rate", "state_matrix_of"]


class InstabilityNotFound(RuntimeError):
    """No eigenvalue with Re λ > 0 up to the searched speed, or one already at the lowest speed searched."""


def aeroelastic_damping_stiffness(aero_damping: np.ndarray, aero_stiffness: np.ndarray, support: np.ndarray,
                                  two_pi_mu: float, speed: float) -> tuple[np.ndarray, np.ndarray]:
    """(C, K) of M ξ'' + C ξ' + K ξ = 0 at non-dimensional speed V: C = −V A_ξξ̇/(2πμ), K = K̂ − V² A_ξξ/(2πμ).

    Parameters
    ----------
    aero_damping, aero_stiffness : numpy.ndarray
        A_ξξ̇ and A_ξξ of :class:`~flutter_ros.model.aero.AeroMatrices`, (n, n).
    support : numpy.ndarray
        K̂, the structural support stiffness [m0 L³ ω0²], (n, n).
    two_pi_mu : float
        2πμ, μ = m0/(π ρ L²) the mass parameter.
    speed : float
        V = U∞/(ω0 L).
    """
    damping = -speed * aero_damping / two_pi_mu
    stiffness = support - speed * speed * aero_stiffness / two_pi_mu
    return damping, stiffness


def state_matrix_of(mass: np.ndarray, damping: np.ndarray, stiffness: np.ndarray) -> np.ndarray:
    """A of x' = A x for x = [ξ, ξ'] and M ξ'' + C ξ' + K ξ = 0.

    ``mass`` M (invertible), ``damping`` C and ``stiffness`` K are (n, n), in time ω0 t; A is (2n, 2n):
    [[0, I], [−M⁻¹K, −M⁻¹C]]. A singular M raises :class:`numpy.linalg.LinAlgError`.
    """
    n = mass.shape[0]
    minv = np.linalg.inv(mass)
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :n] = -minv @ stiffness
    a[n:, n:] = -minv @ damping
    return a


def max_growth_rate(a: np.ndarray) -> float:
    """max Re λ(A) [per unit ω0 t]."""
    return float(np.max(np.linalg.eigvals(a).real))


def lowest_instability_speed(growth_rate: Callable[[float], float], v_max: float, n_grid: int) -> float:
    """Lowest V in (0, v_max] where ``growth_rate(V)`` (max Re λ) crosses zero upwards.

    Bracketed on a uniform grid of ``n_grid`` points (a crossing narrower than one grid step can be
    missed; the callers use steps of ≤ 0.5) and refined by Brent's method to 1e-12.
    """
    grid = np.linspace(0.0, v_max, n_grid + 1)[1:]
    for k, v in enumerate(grid):
        if growth_rate(float(v)) > 0:
            if k == 0:
                raise InstabilityNotFound(f"unstable already at V = {grid[0]}")
            return float(brentq(growth_rate, grid[k - 1], v, xtol=1e-12, rtol=1e-14))
    raise InstabilityNotFound(f"no instability up to V = {v_max}")


def critical_frequency(a: np.ndarray) -> float:
    """|Im λ|/(2π) of the eigenvalue with the largest real part [cycles per unit ω0 t]."""
    lam = np.linalg.eigvals(a)
    return abs(lam[np.argmax(lam.real)].imag) / (2 * math.pi)
