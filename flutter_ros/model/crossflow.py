"""The cross-flow section: a circle of radius a with two flat panels out to |y| = s.

Closed-form slender-body interference factors (Pitts, Nielsen & Kaattari, NACA Rep. 1307) and the
2×2 sectional apparent-mass matrix for body motion (B) and panel motion relative to the body (W),
plus an independent numerical conformal-map (Fourier) solution of the same potential problem.
Apparent masses are per unit fluid density, in units of L².
"""

from __future__ import annotations

import numpy as np
from scipy.fft import dct

__all__ = [
    "interference_factors",
    "sectional_apparent_mass",
    "total_apparent_mass",
    "apparent_mass_fourier",
]

#: above this a/s the closed forms lose digits to cancellation ((1 − τ)² denominators); use their series
_TAU_ONE = 1.0 - 4e-3


def interference_factors(a_over_s: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Slender-body interference factors K_W, K_B, k_W, k_B for radius/semi-span ratio τ = a/s.

    K_W (K_B): panel (body) lift with wing and body at incidence, k_W (k_B): panel (body) lift with the
    panels deflected, body at zero; all divided by the exposed-panels-alone lift π(s − a)². They satisfy
    K_W + K_B = (1 + τ)² and k_W + k_B = K_W. Limits: τ → 0 gives (1, 0, 1, 0), τ → 1 gives (2, 2, 1, 1).
    """
    tau = np.atleast_1d(np.asarray(a_over_s, dtype=float))
    if np.any((tau < 0) | (tau > 1)) or not np.all(np.isfinite(tau)):
        raise ValueError(f"a/s must be in [0, 1], got {a_over_s!r}")
    kw_big = np.ones_like(tau)
    kw_small = np.ones_like(tau)
    inner = (tau > 0) & (tau < _TAU_ONE)
    t = tau[inner]
    kw_big[inner] = (2 / np.pi) * (
        (1 + t**4) * (0.5 * np.arctan(0.5 * (1 / t - t)) + np.pi / 4) - t**2 * ((1 / t - t) + 2 * np.arctan(t))
    ) / (1 - t) ** 2
    lam = 1 / t
    big_a = np.arcsin((lam**2 - 1) / (lam**2 + 1))
    c = (lam**2 + 1) ** 2 / (lam**2 * (lam - 1) ** 2)
    d = (lam + 1) / (lam * (lam - 1))
    kw_small[inner] = (1 / np.pi**2) * (
        (np.pi**2 / 4) * (lam + 1) ** 2 / lam**2 + np.pi * c * big_a - 2 * np.pi * d + c * big_a**2
        - 4 * d * big_a + 8 / (lam - 1) ** 2 * np.log((lam**2 + 1) / (2 * lam))
    )
    near = tau >= _TAU_ONE
    e = 1.0 - tau[near]
    kw_big[near] = 2 + (8 / (3 * np.pi) - 2) * e + (3 * np.pi - 8) / (6 * np.pi) * e**2 + 2 / (15 * np.pi) * e**3
    kw_small[near] = (1 + (8 / (3 * np.pi) - 1) * e + (0.25 + 2 / np.pi**2 - 4 / (3 * np.pi)) * e**2
                      + 2 / (15 * np.pi) * e**3)
    k_body = (1 + tau) ** 2 - kw_big
    kb_small = kw_big - kw_small
    shape = np.shape(a_over_s)
    return tuple(v.reshape(shape) for v in (kw_big, k_body, kw_small, kb_small))  # type: ignore[return-value]


def sectional_apparent_mass(a: np.ndarray | float, s: np.ndarray | float) -> np.ndarray:
    """2×2 apparent-mass matrix M = [[M_BB, M_BW], [M_WB, M_WW]] per unit density, shape ``(..., 2, 2)``.

    Cross-flow impulse of surface k: P_k = ρ Σ_l M_kl V_l. On a station without panels (s ≤ a) it is
    diag(π a², 0). Built from the interference factors: M_WW = π(s−a)² k_W, M_BW = π(s−a)²(K_W − k_W),
    M_BB = π a² + π(s−a)²[(1+τ)² − 2K_W + k_W]; the sum of all four is π(s² − a² + a⁴/s²).
    """
    a = np.asarray(a, dtype=float)
    s = np.maximum(np.asarray(s, dtype=float), a)
    a, s = np.broadcast_arrays(a, s)
    out = np.zeros(a.shape + (2, 2))
    out[..., 0, 0] = np.pi * a**2
    wing = s > a
    if np.any(wing):
        aw, sw = a[wing], s[wing]
        tau = aw / sw
        kw_big, _, kw_small, _ = interference_factors(tau)
        e = np.pi * (sw - aw) ** 2
        out[wing, 0, 0] = np.pi * aw**2 + e * ((1 + tau) ** 2 - 2 * kw_big + kw_small)
        out[wing, 0, 1] = out[wing, 1, 0] = e * (kw_big - kw_small)
        out[wing, 1, 1] = e * kw_small
    return out


def total_apparent_mass(a: np.ndarray | float, s: np.ndarray | float) -> np.ndarray:
    """Apparent mass of the whole section translating as one, π(s² − a² + a⁴/s²) (Spreiter).

    ``a`` is the body radius and ``s`` the semi-span (any length unit; broadcast together, s < a is
    taken as s = a, the body alone, π a²); the result is per unit fluid density [length²], 0 where s = 0.
    """
    a = np.asarray(a, dtype=float)
    s = np.maximum(np.asarray(s, dtype=float), a)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(s > 0, np.pi * (s**2 - a**2 + np.where(s > 0, a**4 / np.where(s > 0, s, 1) ** 2, 0)), 0.0)


def apparent_mass_fourier(a: float, s: float, n: int = 2**16) -> np.ndarray:
    """The 2×2 sectional apparent mass by a numerical conformal map, independent of the closed forms.

    σ = ζ + a²/ζ maps the section onto the slit |σ| ≤ b = s + a²/s; σ = b cos θ maps that onto the unit
    circle. The stream function prescribed on the surface for unit body (B) or panel (W) normal
    velocity is expanded as Σ B_n cos nθ; then M_kl = π Σ n B_n^(k) B_n^(l). Converges as O(1/n)
    because of the square-root corner at the wing-body junction.
    """
    if not 0 <= a <= s:
        raise ValueError("need 0 <= a <= s")
    b = s + (a * a / s if s > 0 else 0.0)
    theta = (np.arange(n) + 0.5) * np.pi / n
    sig = b * np.cos(theta)
    on_plate = np.abs(sig) > 2 * a
    y = np.where(on_plate, 0.5 * (sig + np.sign(sig) * np.sqrt(np.maximum(sig * sig - 4 * a * a, 0.0))), sig / 2)
    psi_b = np.where(on_plate, -a * np.sign(y), -y)
    psi_w = np.where(on_plate, -(y - a * np.sign(y)), 0.0)
    coeffs = []
    for psi in (psi_b, psi_w):
        c = dct(psi, type=2) / n  # c_k = 2/n Σ ψ cos(k θ_j) / 2
        coeffs.append(c)
    k = np.arange(n)
    m = np.empty((2, 2))
    for i in range(2):
        for j in range(2):
            m[i, j] = np.pi * np.sum(k * coeffs[i] * coeffs[j])
    return m
