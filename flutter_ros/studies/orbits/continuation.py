"""Pseudo-arclength continuation of F(y, p) = 0 with step control (after pacopy: the loop knows only
the problem's residual, Jacobian and parameter derivative, in scaled unknowns).

Predictor along the tangent τ (the null vector of [F_y F_p], oriented as before), corrector Newton on
F = 0 with τᵀ(z − z_pred) = 0; the step grows after an easy corrector and shrinks after a hard one or a
failure.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

__all__ = ["ContinuationProblem", "ContinuationSettings", "Point", "Continuation", "CorrectorFailed",
           "tangent_of", "null_directions"]


class ContinuationProblem(Protocol):
    """What the continuation needs: the size of y and the linearization of F at (y, p)."""

    size: int

    def linearize(self, y: np.ndarray, value: float, *, parameter: bool = True,
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """F(y, p), ∂F/∂y and (with ``parameter``) ∂F/∂p.

        Parameters
        ----------
        y : ndarray, shape (size,)
            The unknowns.
        value : float
            The parameter p.
        parameter : bool
            Also return ∂F/∂p (else None).
        """
        ...


class CorrectorFailed(RuntimeError):
    """The corrector did not converge (the step is then shortened by the caller)."""


@dataclass(frozen=True)
class ContinuationSettings:
    """Step control of the pseudo-arclength continuation (scaled units: states in band half widths,
    times in 1/ω_ref, the parameter in its own scale).

    Attributes
    ----------
    initial_step, min_step, max_step : float
        First, smallest and largest pseudo-arclength step.
    grow, shrink : float
        Factors applied after an easy (≤ ``easy`` iterations) and a hard (≥ ``hard``) or failed corrector.
    easy, hard : int
        Corrector iteration counts that grow or shrink the step.
    max_corrector : int
        Corrector iterations before a step counts as failed.
    tolerance : float
        Corrector convergence: scaled step and residual below it.
    residual_tolerance : float
        Corrector convergence on the residual alone (the orbit equations in band half widths): near a
        branch point, where Newton converges only linearly along the null direction.
    final_step, final_residual : float
        A Newton step below ``final_step`` taken from a residual below ``final_residual`` ends the
        corrector without evaluating again (quadratic convergence: the error left is of order step²).
    max_angle : float
        Largest angle [rad] between consecutive tangents before the step is retaken shorter.
    max_jump : float
        Farthest the corrector may move from the predictor, in steps.
    """

    initial_step: float = 0.05
    min_step: float = 1e-7
    max_step: float = 2.0
    grow: float = 1.6
    shrink: float = 0.5
    easy: int = 3
    hard: int = 6
    max_corrector: int = 10
    tolerance: float = 1e-10
    max_angle: float = 0.3
    max_jump: float = 0.5
    residual_tolerance: float = 1e-12
    final_step: float = 1e-7
    final_residual: float = 1e-6


@dataclass(frozen=True, eq=False)
class Point:
    """A converged point of the continuation.

    Attributes
    ----------
    z : ndarray, shape (size + 1,)
        Scaled unknowns and parameter z = (y / scales, p / parameter_scale).
    tangent : ndarray, shape (size + 1,)
        Unit tangent of the branch there, in the same units.
    iterations : int
        Corrector iterations it took.
    """

    z: np.ndarray
    tangent: np.ndarray
    iterations: int


class Continuation:
    """Pseudo-arclength continuation of one problem in scaled unknowns.

    Parameters
    ----------
    problem : ContinuationProblem
        The equations F(y, p).
    scales : ndarray, shape (size,)
        y = scales ∘ u.
    parameter_scale : float
        p = parameter_scale · q.
    settings : ContinuationSettings
        Step control.
    """

    def __init__(self, problem: ContinuationProblem, scales: np.ndarray, parameter_scale: float,
                 settings: ContinuationSettings | None = None) -> None:
        self.problem = problem
        self.scales = np.asarray(scales, dtype=float)
        self.parameter_scale = float(parameter_scale)
        self.settings = settings or ContinuationSettings()

    @property
    def scale_vector(self) -> np.ndarray:
        """(scales, parameter_scale): z times it is (y, p)."""
        return np.append(self.scales, self.parameter_scale)

    # ---- scaled unknowns ----
    def to_z(self, y: np.ndarray, value: float) -> np.ndarray:
        """z = (y / scales, p / parameter_scale) of the unknowns ``y`` at the parameter ``value``."""
        return np.append(y / self.scales, value / self.parameter_scale)

    def from_z(self, z: np.ndarray) -> tuple[np.ndarray, float]:
        """(y, p) of the scaled point ``z``."""
        return z[:-1] * self.scales, float(z[-1] * self.parameter_scale)

    def augmented_jacobian(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(G, [G_u G_q]) at the scaled point ``z``.

        Raises
        ------
        CorrectorFailed
            The problem refuses the parameter value (e.g. a negative speed) or overflows.
        """
        y, value = self.from_z(z)
        try:
            with np.errstate(over="ignore", invalid="ignore"):
                f, jac, fp = self.problem.linearize(y, value)
        except ValueError as exc:  # OrbitError: a parameter value the model refuses
            raise CorrectorFailed(str(exc)) from None
        assert fp is not None
        return f, np.hstack([jac * self.scales[None, :], (fp * self.parameter_scale)[:, None]])

    def tangent(self, z: np.ndarray, previous: np.ndarray | None = None, jac: np.ndarray | None = None,
                ) -> np.ndarray:
        """The unit tangent at a point.

        Parameters
        ----------
        z : ndarray
            The scaled point.
        previous : ndarray, optional
            A direction to orient it along (default: increasing parameter).
        jac : ndarray, optional
            [G_u G_q] at z, when already evaluated.
        """
        if jac is None:
            _, jac = self.augmented_jacobian(z)
        return tangent_of(jac, previous)

    # ---- one step ----
    def correct(self, z_pred: np.ndarray, direction: np.ndarray, z_start: np.ndarray,
                ) -> tuple[np.ndarray, np.ndarray, int]:
        """Newton on F = 0, directionᵀ(z − z_pred) = 0 from z_pred: (z, [G_u G_q] at z, iterations).

        Parameters
        ----------
        z_pred : ndarray
            The predicted point (scaled).
        direction : ndarray
            Normal of the corrector's hyperplane (the tangent the prediction went along).
        z_start : ndarray
            Where the step began: the corrector must stay within ``max_jump`` steps of the predictor,
            further away it has found another branch.

        Raises
        ------
        CorrectorFailed
            No convergence within ``max_corrector`` iterations, a singular system or non-finite values.
        """
        s = self.settings
        z = z_pred.copy()
        f, jac = self.augmented_jacobian(z)
        for it in range(1, s.max_corrector + 1):
            if not np.all(np.isfinite(f)) or not np.all(np.isfinite(jac)):
                raise CorrectorFailed("non-finite residual")
            g = np.append(f, direction @ (z - z_pred))
            try:
                dz = np.linalg.solve(np.vstack([jac, direction]), -g)
            except np.linalg.LinAlgError:
                raise CorrectorFailed("singular corrector system") from None
            z = z + dz
            reach = s.max_jump * max(float(np.linalg.norm(z_pred - z_start)), s.min_step)
            if float(np.linalg.norm(z - z_pred)) > reach:
                raise CorrectorFailed("the corrector left the neighbourhood of the predictor")
            step = float(np.max(np.abs(dz)))
            if step <= s.final_step and float(np.max(np.abs(f))) <= s.final_residual:
                # Newton converges quadratically here: the error after this step is of order step², far
                # below the tolerance; the Jacobian of the last evaluation serves the tangent
                return z, jac, it
            f, jac = self.augmented_jacobian(z)
            residual = float(np.max(np.abs(f)))
            if residual <= s.residual_tolerance or (
                    step <= s.tolerance * max(1.0, float(np.max(np.abs(z)))) and residual <= 1e3 * s.tolerance):
                return z, jac, it
        raise CorrectorFailed(f"no convergence in {s.max_corrector} corrector iterations")

    def step(self, point: Point, ds: float) -> tuple[Point, float]:
        """The next point: (point, the step taken); a failed corrector or a tangent turning by more than
        ``max_angle`` halves the step.

        Parameters
        ----------
        point : Point
            The current point.
        ds : float
            The step to try (scaled pseudo-arclength; its sign is along the point's tangent).

        Raises
        ------
        CorrectorFailed
            The step fell below ``min_step``.
        """
        s = self.settings
        while True:
            try:
                z, jac, it = self.correct(point.z + ds * point.tangent, point.tangent, point.z)
                tau = tangent_of(jac, point.tangent)
                if math.acos(min(1.0, float(tau @ point.tangent))) <= s.max_angle or abs(ds) <= 4 * s.min_step:
                    return Point(z, tau, it), ds
            except CorrectorFailed:
                pass
            ds *= s.shrink
            if abs(ds) < s.min_step:
                raise CorrectorFailed(f"step below {s.min_step}")

    def next_step(self, ds: float, iterations: int) -> float:
        """The step after one of ``ds`` whose corrector took ``iterations`` iterations (step control).

        Parameters
        ----------
        ds : float
            The step just taken.
        iterations : int
            Its corrector iterations.
        """
        s = self.settings
        if iterations <= s.easy:
            ds *= s.grow
        elif iterations >= s.hard:
            ds *= s.shrink
        return math.copysign(min(abs(ds), s.max_step), ds)

    def point_at(self, start: Point, ds: float) -> Point:
        """The point a step ``ds`` (scaled pseudo-arclength) from ``start`` along its tangent: a refinement
        inside a step.

        Raises
        ------
        CorrectorFailed
            The corrector does not converge there.
        """
        z, jac, it = self.correct(start.z + ds * start.tangent, start.tangent, start.z)
        return Point(z, tangent_of(jac, start.tangent), it)


def tangent_of(jac: np.ndarray, previous: np.ndarray | None = None) -> np.ndarray:
    """The unit null vector of a linearization.

    Parameters
    ----------
    jac : ndarray, shape (N, N + 1)
        [F_y F_p] (scaled).
    previous : ndarray, optional
        The direction to orient it along (default: the last component, the parameter, increasing).
    """
    ref = previous if previous is not None else np.eye(jac.shape[1])[-1]
    big = np.vstack([jac, ref])
    rhs = np.zeros(jac.shape[1])
    rhs[-1] = 1.0
    try:
        tau = np.linalg.solve(big, rhs)
    except np.linalg.LinAlgError:
        tau = null_directions(jac, 1)[:, 0]
    tau = tau / np.linalg.norm(tau)
    return tau if tau @ ref >= 0 else -tau


def null_directions(jac: np.ndarray, count: int) -> np.ndarray:
    """The ``count`` right singular vectors of the matrix ``jac`` with the smallest singular values, as
    columns (the kernel, and at a branch point the near-kernel)."""
    _, _, vt = np.linalg.svd(jac)
    return vt[-count:][::-1].T
