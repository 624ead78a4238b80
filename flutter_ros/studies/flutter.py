"""Linear flutter: state-matrix eigenvalues against speed (the p method) and the V-g method.

The slender-body forces are exactly second order in time, so the eigenvalues of the state matrix
give the true damping at every speed; flutter is where the largest real part crosses zero. V-g adds
an artificial structural damping g at fixed reduced frequency k = ω/V; at g = 0 its harmonic
solution is exact, so both methods give the same flutter point. V-g needs an invertible K̂ and
fails inside the freeplay band (K_β = 0), where the eigenvalues still work.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from flutter_ros.model.freeplay import Region
from flutter_ros.model.stability import (
    InstabilityNotFound,
    critical_frequency,
    lowest_instability_speed,
    max_growth_rate,
)
from flutter_ros.model.system import LINEAR, AeroelasticSystem

__all__ = [
    "EigenSweep",
    "FlutterPoint",
    "VgSweep",
    "state_matrix",
    "eigen_sweep",
    "flutter_point",
    "vg_sweep",
    "vg_flutter_point",
    "FlutterError",
]


class FlutterError(RuntimeError):
    """No flutter point in the searched range, or a method that cannot apply (V-g with singular K̂)."""


@dataclass(frozen=True)
class FlutterPoint:
    """Flutter speed V_F = U∞/(ω0 L) and frequency [cycles per unit ω0 t]; ``method`` 'eigenvalue' or 'V-g'."""

    speed: float
    frequency: float
    method: str


@dataclass(frozen=True)
class EigenSweep:
    """Eigenvalues λ (per unit ω0 t) of the state matrix at each of ``speeds`` V = U∞/(ω0 L), tracked branch by branch.

    ``eigenvalues`` has shape (n_speeds, n_branches) with only Im λ ≥ 0 members of each pair kept
    (real roots included), ordered to follow each branch continuously.
    """

    speeds: np.ndarray
    eigenvalues: np.ndarray

    @property
    def frequency(self) -> np.ndarray:
        """|Im λ|/(2π) [cycles per unit ω0 t]."""
        return np.abs(self.eigenvalues.imag) / (2 * math.pi)

    @property
    def damping_ratio(self) -> np.ndarray:
        """ζ = −Re λ/|λ| (negative: growing)."""
        return -self.eigenvalues.real / np.maximum(np.abs(self.eigenvalues), 1e-300)

    @property
    def growth_rate(self) -> np.ndarray:
        """Re λ [per unit ω0 t]."""
        return self.eigenvalues.real


@dataclass(frozen=True)
class VgSweep:
    """V-g results per reduced frequency k = ω/V: speed V, frequency [cycles per unit ω0 t] and g per branch.

    ``reduced_frequency`` has shape (n_k,) (ω in rad per unit ω0 t over V: k = ω L/U∞); ``speed``,
    ``frequency`` and the artificial structural damping ``g`` (> 0: flutter) have shape (n_k, n_branches);
    speed and frequency are NaN where a branch has no positive ω² at that k.
    """

    reduced_frequency: np.ndarray
    speed: np.ndarray
    frequency: np.ndarray
    g: np.ndarray


def state_matrix(system: AeroelasticSystem, speed: float, region: Region = LINEAR) -> np.ndarray:
    """A of x' = A x + b (the affine part does not change stability).

    ``system`` at non-dimensional ``speed`` V = U∞/(ω0 L) in ``region`` (a
    :class:`~flutter_ros.model.freeplay.Region`; default LINEAR, the system without freeplay).
    """
    return system.state_space(speed, region)[0]


def _upper_eigs(a: np.ndarray, n: int) -> np.ndarray:
    lam = np.linalg.eigvals(a)
    lam = lam[np.argsort(-lam.imag)]
    # complex pairs give one member with Im > 0; real roots are kept in pairs of two
    upper = [z for z in lam if z.imag > 1e-12]
    reals = sorted([z for z in lam if abs(z.imag) <= 1e-12], key=lambda z: -z.real)
    out = upper + reals
    # n branches: each complex pair is one branch, two real roots are one (over-damped) branch
    merged = upper + [reals[k] for k in range(0, len(reals), 2)]
    return np.array(merged[:n] if len(merged) >= n else out[:n], dtype=complex)


def eigen_sweep(system: AeroelasticSystem, speeds: np.ndarray, region: Region = LINEAR) -> EigenSweep:
    """Eigenvalues against speed with nearest-neighbour branch tracking.

    Parameters
    ----------
    system : AeroelasticSystem
        The model.
    speeds : array_like
        Non-dimensional speeds V = U∞/(ω0 L), in the order the branches are tracked (ascending or
        descending; steps small enough that no two branches swap between neighbours).
    region : Region
        The affine region whose state matrix is used (default LINEAR; INSIDE: the fin inside the
        freeplay band).
    """
    speeds = np.asarray(speeds, dtype=float)
    n = system.n_dof
    rows = []
    prev: np.ndarray | None = None
    for v in speeds:
        lam = _upper_eigs(state_matrix(system, v, region), n)
        if prev is not None and lam.size == prev.size:
            order = []
            free = list(range(lam.size))
            for p in prev:
                j = min(free, key=lambda k: abs(lam[k] - p))
                order.append(j)
                free.remove(j)
            lam = lam[order]
        rows.append(lam)
        prev = lam
    return EigenSweep(speeds, np.array(rows))


def _max_growth(system: AeroelasticSystem, v: float, region: Region) -> float:
    return max_growth_rate(state_matrix(system, v, region))


def flutter_point(system: AeroelasticSystem, v_max: float = 1000.0, n_grid: int = 2000,
                  region: Region = LINEAR) -> FlutterPoint:
    """Lowest speed where max Re λ crosses zero, bracketed on a grid and refined by Brent's method.

    Parameters
    ----------
    system : AeroelasticSystem
        The model.
    v_max : float
        Highest speed V searched.
    n_grid : int
        Grid points on (0, v_max] (step v_max/n_grid, 0.5 by default: a narrower instability window
        can be missed).
    region : Region
        Region of the state matrix (default LINEAR).

    Raises
    ------
    FlutterError
        If no eigenvalue crosses into Re λ > 0 up to ``v_max``, or one is unstable already at the
        first grid speed.
    """
    try:
        v = lowest_instability_speed(lambda s: _max_growth(system, s, region), v_max, n_grid)
    except InstabilityNotFound as exc:
        raise FlutterError(str(exc)) from None
    return FlutterPoint(v, critical_frequency(state_matrix(system, v, region)), "eigenvalue")


def _vg_eigs(system: AeroelasticSystem, k: float, kinv: np.ndarray) -> np.ndarray:
    tpm = system.two_pi_mu
    b = system.mass_eff + (1j / k) * system.aero.damping / tpm + system.aero.stiffness / (tpm * k * k)
    return np.linalg.eigvals(kinv @ b)


def _vg_stiffness(system: AeroelasticSystem, region: Region) -> np.ndarray:
    k = system.second_order(0.0, region).stiffness
    if np.linalg.cond(k) > 1e12:
        raise FlutterError("V-g needs an invertible structural stiffness: inside the freeplay band K_beta = 0 "
                           "makes it singular; use the eigenvalue method (flutter_point) there")
    return np.linalg.inv(k)


def vg_sweep(system: AeroelasticSystem, reduced_frequencies: np.ndarray, region: Region = LINEAR) -> VgSweep:
    """V, f, g per branch at each k (branches tracked by nearest Z = (1 + i g)/ω²).

    Parameters
    ----------
    system : AeroelasticSystem
        The model.
    reduced_frequencies : array_like
        k = ω/V values (> 0), in tracking order (small steps; descending k is ascending speed).
    region : Region
        Region whose structural stiffness is used (default LINEAR).

    Raises
    ------
    FlutterError
        If the region's structural stiffness is singular (inside the freeplay band).
    """
    kinv = _vg_stiffness(system, region)
    ks = np.asarray(reduced_frequencies, dtype=float)
    zs = []
    prev: np.ndarray | None = None
    for k in ks:
        z = _vg_eigs(system, k, kinv)
        if prev is None:
            z = z[np.argsort(-z.real)]
        else:
            order, free = [], list(range(z.size))
            for p in prev:
                j = min(free, key=lambda m: abs(z[m] - p) / max(abs(p), 1e-300))
                order.append(j)
                free.remove(j)
            z = z[order]
        zs.append(z)
        prev = z
    z = np.array(zs)
    with np.errstate(invalid="ignore", divide="ignore"):
        omega = np.where(z.real > 0, 1.0 / np.sqrt(np.abs(z.real)), np.nan)
        g = z.imag / z.real
    return VgSweep(ks, omega / ks[:, None], omega / (2 * math.pi), g)


def vg_flutter_point(system: AeroelasticSystem, k_min: float = 1e-3, k_max: float = 50.0, n_grid: int = 4000,
                     region: Region = LINEAR) -> FlutterPoint:
    """Lowest speed at which a V-g branch's g crosses from negative to positive (refined by Brent).

    Parameters
    ----------
    system : AeroelasticSystem
        The model.
    k_min, k_max : float
        Range of reduced frequency k = ω/V searched, 0 < k_min < k_max (k_min bounds the speeds reached).
    n_grid : int
        Geometrically spaced k values on which the crossings are bracketed.
    region : Region
        Region whose structural stiffness is used (default LINEAR; not INSIDE, where it is singular).

    Raises
    ------
    FlutterError
        If no branch's g crosses zero on the grid, or the stiffness is singular.
    """
    ks = np.geomspace(k_max, k_min, n_grid)  # speed increases along the sweep
    sweep = vg_sweep(system, ks, region)
    kinv = _vg_stiffness(system, region)
    best: FlutterPoint | None = None
    for j in range(sweep.g.shape[1]):
        g = sweep.g[:, j]
        for i in range(len(ks) - 1):
            if np.isfinite(g[i]) and np.isfinite(g[i + 1]) and g[i] < 0 <= g[i + 1]:
                z_ref = 1.0 / (sweep.frequency[i, j] * 2 * math.pi) ** 2

                def g_of(k: float, z_ref: float = z_ref) -> float:
                    z = _vg_eigs(system, k, kinv)
                    zz = z[np.argmin(np.abs(z.real - z_ref))]
                    return float(zz.imag / zz.real)

                k_f = brentq(g_of, ks[i + 1], ks[i], xtol=1e-14, rtol=1e-14)
                z = _vg_eigs(system, k_f, kinv)
                zz = z[np.argmin(np.abs(z.real - z_ref))]
                omega = 1.0 / math.sqrt(zz.real)
                cand = FlutterPoint(omega / k_f, omega / (2 * math.pi), "V-g")
                if best is None or cand.speed < best.speed:
                    best = cand
                break
    if best is None:
        raise FlutterError(f"no V-g damping crossing for k in [{k_min}, {k_max}]")
    return best
