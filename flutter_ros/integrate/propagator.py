"""Closed-form solution of one region's linear system x' = A x + b, and its trajectories from a state.

x(τ) = x_p + W e^{Λτ} W⁻¹ (x0 − x_p) exactly (eigenvector form; the augmented matrix exponential where
A is defective or singular, e.g. inside the band at V = 0).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm

__all__ = ["RegionPropagator", "Segment"]


class RegionPropagator:
    """Closed-form solution of x' = A x + b for one region.

    Parameters
    ----------
    a : ndarray, shape (2n, 2n)
        State matrix A of the region.
    b : ndarray, shape (2n,)
        Constant forcing b of the region (the band's spring offset).
    """

    def __init__(self, a: np.ndarray, b: np.ndarray) -> None:
        self.a = a
        self.b = b
        self._rows: dict[int, np.ndarray] = {}
        eigenvalues, eigenvectors = np.linalg.eig(a)
        #: the largest |λ| of A: the fastest rate of the region [1/t̂]
        self.rate = float(np.max(np.abs(eigenvalues))) if eigenvalues.size else 0.0
        self.modal = False
        n_state = a.shape[0]
        self.eigenvalues = eigenvalues
        self.eigenvectors = eigenvectors
        self.eigenvectors_inv = np.zeros((n_state, n_state), dtype=complex)
        #: the region's equilibrium x_p = −A⁻¹ b (modal form only)
        self.equilibrium = np.zeros(n_state)
        self.augmented = np.zeros((n_state + 1, n_state + 1))
        self.augmented[:n_state, :n_state] = a
        self.augmented[:n_state, n_state] = b
        if _condition_number(eigenvectors) < 1e7 and _condition_number(a) < 1e12:
            self.eigenvectors_inv = np.linalg.inv(eigenvectors)
            self.equilibrium = -np.linalg.solve(a, b)
            self.modal = True
        #: piece length: an eighth of the fastest period (or of the fastest time constant)
        self.max_piece = math.pi / (4.0 * self.rate) if self.rate > 0 else math.inf

    def with_b(self, b: np.ndarray) -> RegionPropagator:
        """The same A with another forcing b (a moved band): the eigendecomposition is reused."""
        other = object.__new__(RegionPropagator)
        other.__dict__.update(self.__dict__)
        other.b = b
        other.augmented = self.augmented.copy()
        other.augmented[:b.size, b.size] = b
        if self.modal:
            other.equilibrium = -np.linalg.solve(self.a, b)
        return other

    def propagate(self, x0: np.ndarray, tau: float) -> np.ndarray:
        """The state a time ``tau`` (t̂) after ``x0``, by the closed form."""
        if self.modal:
            modal = self.eigenvectors_inv @ (x0 - self.equilibrium)
            return self.equilibrium + (self.eigenvectors @ (modal * np.exp(self.eigenvalues * tau))).real
        n_state = x0.size
        return (expm(self.augmented * tau) @ np.append(x0, 1.0))[:n_state]

    def transition(self, tau: float) -> np.ndarray:
        """The state-transition matrix e^{Aτ} over ``tau`` (t̂): W e^{Λτ} W⁻¹ in modal form, else the matrix
        exponential. The tangent map of the region's flow (b drops out).

        Parameters
        ----------
        tau : float
            Time (t̂).

        Returns
        -------
        ndarray, shape (2n, 2n)
        """
        if self.modal:
            return (self.eigenvectors @ (np.exp(self.eigenvalues * tau)[:, None] * self.eigenvectors_inv)).real
        return expm(self.a * tau)

    def affine_flow(self, tau: float) -> np.ndarray:
        """[[e^{Aτ}, Γ(τ)], [0, I]], Γ(τ) = ∫₀^τ e^{As} ds, over ``tau`` (t̂): x(τ) = e^{Aτ} x0 + Γ(τ) b for any
        forcing b, and flow(τ1 + τ2) = flow(τ1) flow(τ2).

        The matrix exponential of [[A, I], [0, 0]] τ (more accurate than the modal form, whose round-off grows
        with the condition number of the eigenvectors: a step table used for thousands of steps takes the
        exponential's).

        Parameters
        ----------
        tau : float
            Time (t̂).

        Returns
        -------
        ndarray, shape (4n, 4n)
        """
        n_state = self.a.shape[0]
        generator = np.zeros((2 * n_state, 2 * n_state))
        generator[:n_state, :n_state] = self.a
        generator[:n_state, n_state:] = np.eye(n_state)
        return expm(generator * tau)

    def component(self, x0: np.ndarray, index: int, taus: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """x_i(τ), x_i'(τ), x_i''(τ) of one component.

        Parameters
        ----------
        x0 : ndarray, shape (2n,)
            Start state.
        index : int
            State index i of the component.
        taus : ndarray, shape (m,)
            Times after the start (t̂).
        """
        return self.segment(x0, index).evaluate(taus)

    def segment(self, x0: np.ndarray, index: int) -> Segment:
        """The trajectory from x0 in this region, with component ``index`` ready for fast evaluation."""
        if self.modal:
            return _ModalSegment(self, x0, index)
        return _ExpmSegment(self, x0, index)

    def component_rows(self, index: int) -> np.ndarray:
        """Real (6·2n, 2n) matrix R with R (x0 − x_p) = [Re c, Im c, Re c', Im c', Re c'', Im c''] per
        mode, where c_k = W_ik (W⁻¹ (x0 − x_p))_k, c' = λ c, c'' = λ² c (cached per component)."""
        rows = self._rows.get(index)
        if rows is None:
            coef = self.eigenvectors[index][:, None] * self.eigenvectors_inv
            coef_rate = self.eigenvalues[:, None] * coef
            coef_accel = self.eigenvalues[:, None] * coef_rate
            rows = self._rows[index] = np.vstack([coef.real, coef.imag, coef_rate.real, coef_rate.imag,
                                                  coef_accel.real, coef_accel.imag])
        return rows


def _condition_number(matrix: np.ndarray) -> float:
    """The 2-norm condition number σ_max/σ_min (``numpy.linalg.cond``'s, without its checks: inf if singular)."""
    singular = np.linalg.svd(matrix, compute_uv=False)
    return float(singular[0] / singular[-1]) if singular[-1] > 0 else math.inf


class Segment:
    """A trajectory in one region from a given state, with one component (the freeplay coordinate)
    evaluated fast together with its first two derivatives."""

    prop: RegionPropagator

    def evaluate(self, taus: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The component, its rate and its acceleration at the times ``taus`` (t̂ after the start)."""
        raise NotImplementedError

    def evaluate1(self, tau: float) -> tuple[float, float, float]:
        """:meth:`evaluate` at one time, as floats."""
        value, rate, accel = self.evaluate(np.array([tau]))
        return float(value[0]), float(rate[0]), float(accel[0])

    def state(self, tau: float) -> np.ndarray:
        """The full state a time ``tau`` after the start."""
        raise NotImplementedError


class _ModalSegment(Segment):
    """x(τ) = x_p + Re(W (z ∘ e^{λτ})); component i as x_i(0) + Σ c_k (e^{λ_k τ} − 1).

    Written with expm1 around the exact initial values, so that x_i and x_i' are exact at τ = 0 and
    accurate near it: a trajectory that starts on a band edge, tangent to it, must not see a
    round-off excursion beyond the edge as a crossing. Component i is evaluated in scalar
    arithmetic (a handful of modes: cheaper than numpy calls on arrays of four).
    """

    __slots__ = ("prop", "offset_state", "value0", "rate0", "modes")

    def __init__(self, prop: RegionPropagator, x0: np.ndarray, index: int) -> None:
        self.prop = prop
        self.offset_state = x0 - prop.equilibrium
        n_dof = x0.size // 2
        self.value0 = float(x0[index])
        self.rate0 = float(x0[n_dof + index])
        coef = (prop.component_rows(index) @ self.offset_state).reshape(6, -1)
        eigenvalues = prop.eigenvalues
        #: per mode (Re λ, Im λ, Re c, Im c, Re c', Im c', Re c'', Im c'')
        self.modes = list(zip(eigenvalues.real.tolist(), eigenvalues.imag.tolist(), *coef.tolist()))

    def evaluate(self, taus: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        out = np.array([self.evaluate1(float(t)) for t in np.atleast_1d(taus)]).reshape(-1, 3)
        return out[:, 0], out[:, 1], out[:, 2]

    def evaluate1(self, tau: float) -> tuple[float, float, float]:
        """x_i, x_i', x_i'' at one time: e^{λτ} − 1 = expm1(στ)·cos ωτ + (cos ωτ − 1) + i e^{στ} sin ωτ,
        with cos ωτ − 1 = −2 sin²(ωτ/2)."""
        value = rate = accel = 0.0
        for decay, freq, c_re, c_im, rate_re, rate_im, accel_re, accel_im in self.modes:
            growth_m1 = math.expm1(decay * tau)
            half = 0.5 * freq * tau
            sin_half = math.sin(half)
            cos_m1 = -2.0 * sin_half * sin_half
            sin_full = 2.0 * sin_half * math.cos(half)
            real = growth_m1 * (1.0 + cos_m1) + cos_m1
            imag = (growth_m1 + 1.0) * sin_full
            value += c_re * real - c_im * imag
            rate += rate_re * real - rate_im * imag
            accel += accel_re * (real + 1.0) - accel_im * imag
        return self.value0 + value, self.rate0 + rate, accel

    def state(self, tau: float) -> np.ndarray:
        prop = self.prop
        modal = prop.eigenvectors_inv @ self.offset_state
        return prop.equilibrium + (prop.eigenvectors @ (modal * np.exp(prop.eigenvalues * tau))).real


class _ExpmSegment(Segment):
    """Augmented matrix exponential, for defective or singular A (e.g. V = 0 inside the band)."""

    __slots__ = ("prop", "x0", "index")

    def __init__(self, prop: RegionPropagator, x0: np.ndarray, index: int) -> None:
        self.prop = prop
        self.x0 = x0
        self.index = index

    def evaluate(self, taus: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        states = np.array([self.state(float(t)) for t in taus])
        rates = states @ self.prop.a.T + self.prop.b
        accels = rates @ self.prop.a.T
        return states[:, self.index], rates[:, self.index], accels[:, self.index]

    def state(self, tau: float) -> np.ndarray:
        return self.prop.propagate(self.x0, tau)
