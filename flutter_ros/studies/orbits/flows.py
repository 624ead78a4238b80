"""The exact flow of one freeplay region, x' = A x + b, from the eigen-decomposition of its augmented matrix.

x(t) = x_p + W e^{Λt} W⁻¹ (x0 − x_p) with x_p = −A⁻¹ b; its Jacobians in x0 and t, and its derivative
in a parameter of (A, b) by the Fréchet derivative of the matrix exponential (divided differences of
e^{μt} on the eigenvalues); the freeplay coordinate and its rate on a grid for the segment checks.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm, expm_frechet

__all__ = ["RegionFlow"]

#: eigenbases worse conditioned than this take the scipy expm path (defective or singular A)
_CONDITION_LIMIT = 1e8


class RegionFlow:
    """Closed-form flow of one region at one parameter value.

    Parameters
    ----------
    a : ndarray, shape (n, n)
        State matrix A of the region [per unit ω0·t].
    b : ndarray, shape (n,)
        Constant forcing b (the band's spring moment) [rad per (unit ω0·t)²].
    da, db : ndarray, optional
        ∂A/∂p and ∂b/∂p for a parameter p (zero when not given): the derivative of the flow in p.
    """

    def __init__(self, a: np.ndarray, b: np.ndarray, da: np.ndarray | None = None,
                 db: np.ndarray | None = None) -> None:
        self.a = np.asarray(a, dtype=float)
        self.b = np.asarray(b, dtype=float)
        n = self.a.shape[0]
        self.n = n
        lam, w = np.linalg.eig(self.a)
        self.eigenvalues = lam
        #: the fastest rate max |λ| [per unit ω0·t]: sets the grid of the segment checks
        self.rate = float(np.max(np.abs(lam)))
        self.augmented = np.zeros((n + 1, n + 1))
        self.augmented[:n, :n] = self.a
        self.augmented[:n, n] = self.b
        self.modal = False
        if float(np.min(np.abs(lam))) > 1e-12 * max(self.rate, 1e-300):
            try:
                w_inv = np.linalg.inv(w)
            except np.linalg.LinAlgError:
                w_inv = None
            # the 1-norm condition number of the eigenbasis (cheaper than an SVD)
            if w_inv is not None and np.abs(w).sum(0).max() * np.abs(w_inv).sum(0).max() < _CONDITION_LIMIT:
                self.modal = True
                self.w = w
                self.w_inv = w_inv
                self.equilibrium = -np.linalg.solve(self.a, self.b)
        if not self.modal:
            self.w = self.w_inv = np.zeros((n, n), dtype=complex)
            self.equilibrium = np.full(n, math.nan)
        self._set_derivative(da, db)

    def with_forcing(self, b: np.ndarray, db: np.ndarray | None = None) -> RegionFlow:
        """The same A (and dA) with another forcing: the eigen-decomposition is reused.

        Parameters
        ----------
        b : ndarray, shape (n,)
            The forcing.
        db : ndarray, optional
            Its parameter derivative.
        """
        other = object.__new__(RegionFlow)
        other.__dict__.update(self.__dict__)
        n = self.n
        other.b = np.asarray(b, dtype=float)
        other.augmented = self.augmented.copy()
        other.augmented[:n, n] = other.b
        if self.modal:
            other.equilibrium = -np.linalg.solve(self.a, other.b)
        other._set_derivative(self.d_augmented[:n, :n], db)
        return other

    def _set_derivative(self, da: np.ndarray | None, db: np.ndarray | None) -> None:
        n = self.n
        self.d_augmented = np.zeros((n + 1, n + 1))
        if da is not None:
            self.d_augmented[:n, :n] = da
        if db is not None:
            self.d_augmented[:n, n] = db
        #: the eigenbasis of the augmented matrix and W̃⁻¹ dÃ W̃, built at the first parameter derivative
        self._modal_derivative: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None

    def _derivative_data(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(μ, W̃, W̃⁻¹, W̃⁻¹ dÃ W̃) of the augmented matrix (its extra eigenvalue 0 has the eigenvector
        [x_p, 1])."""
        if self._modal_derivative is None:
            n = self.n
            mu = np.append(self.eigenvalues, 0.0)
            wt = np.zeros((n + 1, n + 1), dtype=complex)
            wt[:n, :n] = self.w
            wt[:n, n] = self.equilibrium
            wt[n, n] = 1.0
            wt_inv = np.zeros((n + 1, n + 1), dtype=complex)
            wt_inv[:n, :n] = self.w_inv
            wt_inv[:n, n] = -self.w_inv @ self.equilibrium
            wt_inv[n, n] = 1.0
            self._modal_derivative = (mu, wt, wt_inv, wt_inv @ self.d_augmented @ wt)
        return self._modal_derivative

    def field(self, x: np.ndarray) -> np.ndarray:
        """The vector field A x + b at ``x``."""
        return self.a @ x + self.b

    def flow(self, x0: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(x(t), e^{At}): the state a time ``t`` [ω0·t] after ``x0`` and the transition matrix ∂x(t)/∂x0.

        Parameters
        ----------
        x0 : ndarray, shape (n,)
            The start [rad, rad per unit ω0·t].
        t : float
            The flight time (any sign: the closed form holds backwards too).
        """
        if self.modal:
            e = np.exp(self.eigenvalues * t)
            phi = ((self.w * e) @ self.w_inv).real
            xp = self.equilibrium
            return xp + phi @ (x0 - xp), phi
        big = expm(self.augmented * t)
        n = self.n
        return big[:n, :n] @ x0 + big[:n, n], big[:n, :n]

    def flow_derivative(self, x0: np.ndarray, t: float) -> np.ndarray:
        """∂x(t)/∂p for (A, b) moving by the (dA, db) given at construction, the start ``x0`` and the time
        ``t`` held.

        d exp(Ã t) = W̃ (G ∘ (W̃⁻¹ dÃ W̃)) W̃⁻¹ with G_ij the divided difference of e^{μt} over the
        eigenvalues μ of the augmented matrix Ã = [[A, b], [0, 0]] (its extra eigenvalue 0 has the
        eigenvector [x_p, 1]).
        """
        n = self.n
        z = np.append(x0, 1.0)
        if not self.modal:
            _, frechet = expm_frechet(self.augmented * t, self.d_augmented * t)
            return (frechet @ z)[:n]
        mu, wt, wt_inv, d_modal = self._derivative_data()
        g = _divided_exponentials(mu, t)
        return (wt @ ((g * d_modal) @ (wt_inv @ z))).real[:n]

    def flows(self, x0s: np.ndarray, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`flow` for K segments at once: (ends (K, n), transition matrices (K, n, n)).

        Parameters
        ----------
        x0s : ndarray, shape (K, n)
            The starts.
        ts : ndarray, shape (K,)
            The flight times [ω0·t].
        """
        if not self.modal:
            pairs = [self.flow(x, float(t)) for x, t in zip(x0s, ts)]
            return np.array([p[0] for p in pairs]).reshape(-1, self.n), \
                np.array([p[1] for p in pairs]).reshape(-1, self.n, self.n)
        e = np.exp(np.multiply.outer(ts, self.eigenvalues))
        phi = ((self.w[None, :, :] * e[:, None, :]) @ self.w_inv).real
        xp = self.equilibrium
        return xp + np.einsum("kij,kj->ki", phi, x0s - xp), phi

    def flow_derivatives(self, x0s: np.ndarray, ts: np.ndarray) -> np.ndarray:
        """:meth:`flow_derivative` for K segments at once, (K, n).

        Parameters
        ----------
        x0s : ndarray, shape (K, n)
            The starts.
        ts : ndarray, shape (K,)
            The flight times [ω0·t].
        """
        if not self.modal:
            return np.array([self.flow_derivative(x, float(t)) for x, t in zip(x0s, ts)]).reshape(-1, self.n)
        n = self.n
        mu, wt, wt_inv, d_modal = self._derivative_data()
        z = np.hstack([x0s, np.ones((x0s.shape[0], 1))])
        q = z @ wt_inv.T
        g = _divided_exponentials(mu, ts)
        inner = np.einsum("kij,kj->ki", g * d_modal[None], q)
        return (inner @ wt.T).real[:, :n]

    def coordinate(self, x0: np.ndarray, index: int, taus: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """x_i(τ) and x_i'(τ).

        Parameters
        ----------
        x0 : ndarray, shape (n,)
            The start.
        index : int
            The component i.
        taus : ndarray
            Times after the start [ω0·t].
        """
        taus = np.asarray(taus, dtype=float)
        if self.modal:
            c = self.w[index] * (self.w_inv @ (x0 - self.equilibrium))
            e = np.exp(np.outer(taus, self.eigenvalues))
            value = self.equilibrium[index] + (e @ c).real
            rate = (e @ (c * self.eigenvalues)).real
            return value, rate
        states = np.array([self.flow(x0, float(t))[0] for t in taus])
        rates = states @ self.a.T + self.b
        return states[:, index], rates[:, index]


def _divided_exponentials(mu: np.ndarray, t: float | np.ndarray) -> np.ndarray:
    """G_ij = (e^{μ_i t} − e^{μ_j t})/(μ_i − μ_j), t e^{μ_i t} on (near-)coincident eigenvalues; for an
    array of times, one matrix per time (K, n, n)."""
    ts = np.asarray(t, dtype=float)
    tt = ts[..., None, None]
    diff = (mu[:, None] - mu[None, :]) * tt
    ej = np.exp(mu[None, :] * tt)
    close = np.abs(diff) < 1e-8
    safe = np.where(close, 1.0, diff)
    ratio = np.where(close, 1.0 + 0.5 * diff, np.expm1(diff) / safe)
    return tt * ej * ratio
