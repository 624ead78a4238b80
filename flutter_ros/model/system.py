"""Lagrange's equations (eq. 25–26, corrected) as piecewise-affine first-order systems, one per region.

Non-dimensional (t̂ = ω0 t, V = U∞/(ω0 L)):
    (Ĵ − A_ddot/(2πμ)) ξ'' − V A_dot/(2πμ) ξ' + (K̂ − V² A/(2πμ)) ξ = −c_r e_k
where the freeplay DOF k carries the region's spring k_r ξ_k + c_r in place of its support spring.
State x = [ξ, ξ'].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flutter_ros.model.aero import AeroMatrices, aero_matrices_for_config
from flutter_ros.model.config import FinConfig
from flutter_ros.model.freeplay import ABOVE, BELOW, INSIDE, PiecewiseLinearSpring, Region
from flutter_ros.model.stability import aeroelastic_damping_stiffness, state_matrix_of
from flutter_ros.model.structure import inertia_matrix, support_stiffness

__all__ = ["LINEAR", "AeroelasticSystem", "SecondOrderMatrices", "initial_state"]

#: region key of the linear system (freeplay disabled)
LINEAR = Region.LINEAR


@dataclass(frozen=True)
class SecondOrderMatrices:
    """M ξ'' + C ξ' + K ξ = f of one region at one speed (non-dimensional, per eq. 25-26).

    Attributes
    ----------
    mass, damping, stiffness : ndarray, shape (n_dof, n_dof)
        M, C and K.
    force : ndarray, shape (n_dof,)
        f, the band's constant spring moment on the freeplay DOF.
    """

    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray
    force: np.ndarray


def initial_state(config: FinConfig, n_dof: int) -> np.ndarray:
    """[ξ..., ξ'...] of ``config.initial``: [[h,] α, β, [h',] α', β'] (plunge first when n_dof = 3)."""
    ic = config.initial
    plunge = n_dof == 3
    q = ([ic.plunge] if plunge else []) + [ic.alpha, ic.beta]
    qd = ([ic.plunge_dot] if plunge else []) + [ic.alpha_dot, ic.beta_dot]
    return np.array(q + qd, dtype=float)


class AeroelasticSystem:
    """The model's matrices; cheap to query per speed, offset and region once built.

    Parameters
    ----------
    cfg : FinConfig
        The model configuration.
    aero : AeroMatrices, optional
        Precomputed aerodynamic matrices (default: from ``cfg``).
    """

    def __init__(self, cfg: FinConfig, aero: AeroMatrices | None = None) -> None:
        self.config = cfg
        self.aero = aero if aero is not None else aero_matrices_for_config(cfg)
        self.inertia = inertia_matrix(cfg)
        self.support = support_stiffness(cfg)
        self.mode_names = self.aero.mode_names
        self.n_dof = len(self.mode_names)
        self.nonlinear_dof = self.mode_names.index(cfg.freeplay.dof)
        self.two_pi_mu = 2.0 * math.pi * cfg.structure.mu
        self.mass_eff = self.inertia - self.aero.mass / self.two_pi_mu

    def spring(self, offset: float | None = None, half_width: float | None = None) -> PiecewiseLinearSpring:
        """The freeplay spring with the configuration's stiffnesses, at ``offset`` and ``half_width`` [rad]
        (default: the configuration's)."""
        fp = self.config.freeplay
        k = self.support[self.nonlinear_dof, self.nonlinear_dof]
        return PiecewiseLinearSpring(
            dof=self.nonlinear_dof,
            half_width=fp.half_width if half_width is None else half_width,
            offset=fp.offset if offset is None else offset,
            inner_stiffness=fp.inner_stiffness_ratio * k,
            outer_stiffness=fp.outer_stiffness_ratio * k,
            preload=fp.preload,
        )

    def second_order(self, speed_nd: float, region: Region, spring: PiecewiseLinearSpring | None = None,
                     ) -> SecondOrderMatrices:
        """M, C, K, f of ``region`` at non-dimensional speed V.

        Parameters
        ----------
        speed_nd : float
            Non-dimensional speed V = U∞/(ω0 L).
        region : Region
            A :class:`~flutter_ros.model.freeplay.Region` (BELOW, INSIDE, ABOVE or LINEAR).
        spring : PiecewiseLinearSpring, optional
            The freeplay spring (default :meth:`spring`).
        """
        c, k = aeroelastic_damping_stiffness(self.aero.damping, self.aero.stiffness, self.support,
                                             self.two_pi_mu, speed_nd)
        f = np.zeros(self.n_dof)
        if region != LINEAR:
            spring = spring or self.spring()
            i = self.nonlinear_dof
            ks, cs = spring.affine(region)
            k = k.copy()
            k[i, i] += ks - self.support[i, i]
            f[i] = -cs
        return SecondOrderMatrices(self.mass_eff, c, k, f)

    def state_space(self, speed_nd: float, region: Region, spring: PiecewiseLinearSpring | None = None,
                    ) -> tuple[np.ndarray, np.ndarray]:
        """(A, b) of x' = A x + b for the region.

        Parameters
        ----------
        speed_nd : float
            Non-dimensional speed V = U∞/(ω0 L).
        region : Region
            A :class:`~flutter_ros.model.freeplay.Region` (BELOW, INSIDE, ABOVE or LINEAR).
        spring : PiecewiseLinearSpring, optional
            The freeplay spring (default :meth:`spring`).
        """
        m = self.second_order(speed_nd, region, spring)
        return state_matrix_of(m.mass, m.damping, m.stiffness), self._forcing_of(m.mass, m.force)

    def forcing(self, region: Region, spring: PiecewiseLinearSpring | None = None) -> np.ndarray:
        """b of x' = A x + b for the region: [0; M⁻¹ f] with f the band's constant moment (the offset, half
        width and preload enter here only; A depends on the speed and the region's stiffness alone).

        The same b as :meth:`state_space`'s, bit for bit, without forming A.

        Parameters
        ----------
        region : Region
            A :class:`~flutter_ros.model.freeplay.Region` (BELOW, INSIDE, ABOVE or LINEAR).
        spring : PiecewiseLinearSpring, optional
            The freeplay spring (default :meth:`spring`).
        """
        f = np.zeros(self.n_dof)
        if region != LINEAR:
            f[self.nonlinear_dof] = -(spring or self.spring()).affine(region)[1]
        return self._forcing_of(self.mass_eff, f)

    def _forcing_of(self, mass: np.ndarray, force: np.ndarray) -> np.ndarray:
        return np.concatenate([np.zeros(self.n_dof), np.linalg.solve(mass, force)])

    def initial_state(self) -> np.ndarray:
        """[ξ..., ξ'...] of the configuration's ``initial`` section (see :func:`initial_state`)."""
        return initial_state(self.config, self.n_dof)

    def regions(self) -> tuple[Region, ...]:
        return (BELOW, INSIDE, ABOVE) if self.config.freeplay.enabled else (LINEAR,)

    def aero_generalized_force(self, speed_nd: float, x: np.ndarray, xddot: np.ndarray) -> np.ndarray:
        """Q/(m0 L³ ω0²) = (V² A ξ + V A_dot ξ' + A_ddot ξ'')/(2πμ) (derivatives in t̂).

        Parameters
        ----------
        speed_nd : float
            Non-dimensional speed V.
        x : ndarray, shape (2·n_dof,)
            State [ξ, ξ'].
        xddot : ndarray, shape (n_dof,)
            Acceleration ξ''.
        """
        n = self.n_dof
        q, qd = x[:n], x[n:]
        return (speed_nd * speed_nd * self.aero.stiffness @ q + speed_nd * self.aero.damping @ qd
                + self.aero.mass @ xddot) / self.two_pi_mu
