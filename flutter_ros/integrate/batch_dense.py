"""The last step of a batch stepper and its dense output (the batch form of ``OdeSolver.dense_output``).

A batch stepper's :meth:`~flutter_ros.integrate.batch_setup.BatchSetup.step` leaves a :class:`LastStep`:
the time interval [``t_old``, ``t``], each trajectory's state and region slot at ``t_old``, which
trajectories stayed constant over it (held divergent, or a zero step), the dense outputs of the
trajectories delegated to an :class:`~flutter_ros.integrate.exact.ExactStepper`, and the evaluator of
the others' closed form. The evaluator holds the region tables of that step (the steppers replace their
tables, never overwrite them, when the conditions change), so a dense output stays the solution of the
step it came from whatever changes after it, as the exact stepper's does.

:class:`BatchDenseOutput` evaluates it: ``dense(t)`` is every trajectory's state at t̂ = ``t``;
``dense.trajectory(j)`` is trajectory j alone, a :class:`~flutter_ros.integrate.contract.DenseOutput`.
:class:`ModalPieces` is the evaluator of the numpy batch: the closed form x_p + W e^{Λτ} W⁻¹ (x0 − x_p) of
each region a trajectory crossed, from the step's start and the landings on the edges it recorded.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from flutter_ros.integrate.contract import DenseOutput

__all__ = ["BatchDenseOutput", "LastStep", "ModalPieces", "TrajectoryDenseOutput"]

#: ``evaluate(tau, which)``: states (len(which), 2n) of trajectories ``which`` at τ = tau after t_old
Evaluator = Callable[[float, np.ndarray], np.ndarray]


@dataclass(frozen=True, eq=False)
class LastStep:
    """What a batch stepper keeps of its last step, for :class:`BatchDenseOutput`.

    Attributes
    ----------
    t_old, t : float
        The step's start and end (t̂).
    starts : ndarray, shape (B, 2n)
        Each trajectory's state at ``t_old`` (a copy).
    slots : ndarray of int, shape (B,)
        Each trajectory's region slot at ``t_old`` (a copy; slot = 3·j + region + 1).
    constant : ndarray of bool, shape (B,)
        Trajectories whose state did not move over the step (held divergent, or a zero step).
    delegated : mapping of int to DenseOutput
        The dense outputs of the trajectories delegated to an ExactStepper.
    evaluate : callable or None
        ``evaluate(tau, which)``: states of the other trajectories ``which`` at τ = ``tau`` after
        ``t_old`` (shape (len(which), 2n)); None when every trajectory is constant or delegated.
    """

    t_old: float
    t: float
    starts: np.ndarray
    slots: np.ndarray
    constant: np.ndarray
    delegated: Mapping[int, DenseOutput]
    evaluate: Evaluator | None

    @classmethod
    def held(cls, t: float, states: np.ndarray) -> LastStep:
        """No step to speak of (after a reset, a new state or a run): every state constant on [t, t].

        Parameters
        ----------
        t : float
            The current time t̂ (both ends of the interval).
        states : ndarray, shape (B, 2n)
            The current states (copied).
        """
        size = states.shape[0]
        return cls(t, t, states.copy(), np.zeros(size, dtype=np.int64), np.ones(size, dtype=bool), {}, None)


class BatchDenseOutput:
    """The solution of every trajectory of a batch within its last step [``t_min``, ``t_max``].

    Parameters
    ----------
    step : LastStep
        The step to evaluate (``t_min`` = its ``t_old``, ``t_max`` = its ``t``).
    """

    def __init__(self, step: LastStep) -> None:
        self._step = step
        self.t_min = float(step.t_old)
        self.t_max = float(step.t)
        self.size = int(step.starts.shape[0])

    def __call__(self, t: float) -> np.ndarray:
        """States (B, 2n) [ξ..., ξ'...] of all trajectories at t̂ = ``t``.

        Parameters
        ----------
        t : float
            Time t̂ in [``t_min``, ``t_max``].
        """
        return self.states(t, np.arange(self.size))

    def states(self, t: float, which: Sequence[int] | np.ndarray) -> np.ndarray:
        """States (len(which), 2n) of trajectories ``which`` at t̂ = ``t``.

        Parameters
        ----------
        t : float
            Time t̂ in [``t_min``, ``t_max``].
        which : array_like of int
            Trajectory indices, 0 <= j < B.

        Returns
        -------
        ndarray, shape (len(which), 2n)
            From the closed form of each region the trajectory crossed in the step (the constant held
            state for a held trajectory; the ExactStepper's dense output for a delegated one).
        """
        if not (self.t_min <= t <= self.t_max):
            raise ValueError(f"t = {t!r} is outside the last step [{self.t_min}, {self.t_max}]")
        which = np.atleast_1d(np.asarray(which, dtype=np.int64))
        if np.any((which < 0) | (which >= self.size)):
            raise ValueError(f"trajectory indices must be in [0, {self.size}), got {which.tolist()}")
        step = self._step
        out = step.starts[which].copy()
        moving = ~step.constant[which]
        for m in np.flatnonzero(moving).tolist():
            dense = step.delegated.get(int(which[m]))
            if dense is not None:
                out[m] = dense(t)
                moving[m] = False
        rows = np.flatnonzero(moving)
        if rows.size and step.evaluate is not None and t > self.t_min:
            out[rows] = step.evaluate(t - self.t_min, which[rows])
        return out

    def trajectory(self, j: int) -> TrajectoryDenseOutput:
        """Trajectory ``j``'s dense output alone (the single-trajectory contract's).

        Parameters
        ----------
        j : int
            Trajectory index, 0 <= j < B.

        Returns
        -------
        TrajectoryDenseOutput
            A :class:`~flutter_ros.integrate.contract.DenseOutput` on [``t_min``, ``t_max``].
        """
        if not 0 <= j < self.size:
            raise ValueError(f"trajectory index must be in [0, {self.size}), got {j!r}")
        return TrajectoryDenseOutput(self, int(j))


class TrajectoryDenseOutput:
    """One trajectory of a :class:`BatchDenseOutput`: ``dense(t)`` is its state (2n,) at t̂ = ``t``.

    Parameters
    ----------
    batch : BatchDenseOutput
        The batch's dense output.
    j : int
        The trajectory's index.
    """

    def __init__(self, batch: BatchDenseOutput, j: int) -> None:
        self._batch = batch
        self.j = j
        self.t_min = batch.t_min
        self.t_max = batch.t_max

    def __call__(self, t: float) -> np.ndarray:
        """State (2n,) at t̂ = ``t`` in [``t_min``, ``t_max``].

        Parameters
        ----------
        t : float
            Time t̂.
        """
        return self._batch.states(t, [self.j])[0]


class ModalPieces:
    """The closed form of the regions each trajectory crossed in a step, in modal form.

    Piece k of trajectory j starts at τ_k (τ = 0: the step's start; then each landing on a band edge)
    from x_k in slot s_k and is x(τ) = x_p + Re(W e^{Λ(τ − τ_k)} W⁻¹ (x_k − x_p)) with the slot's
    eigen-decomposition. Callable as a :data:`LastStep` evaluator.

    Parameters
    ----------
    tables : tuple of ndarray
        The region tables of the step, (λ, W, W⁻¹, x_p) indexed by slot.
    starts : ndarray, shape (B, 2n)
        States at the step's start.
    slots : ndarray of int, shape (B,)
        Region slots at the step's start.
    landings : sequence of tuples
        One ``(traj, tau, slot, x)`` per pass of landings: the trajectories that landed on an edge, the
        time after the step's start, the slot they continue in and the landed states.
    """

    def __init__(self, tables: tuple[np.ndarray, ...], starts: np.ndarray, slots: np.ndarray,
                 landings: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]) -> None:
        self._tables = tables
        self._starts = starts
        self._slots = slots
        self._landings = landings
        self._pieces: tuple[np.ndarray, ...] | None = None

    def _build(self) -> tuple[np.ndarray, ...]:
        lam, w, winv, xp = self._tables
        size = self._starts.shape[0]
        traj = np.concatenate([np.arange(size)] + [np.asarray(p[0]) for p in self._landings]).astype(np.int64)
        tau = np.concatenate([np.zeros(size)] + [np.asarray(p[1], dtype=float) for p in self._landings])
        slot = np.concatenate([self._slots] + [np.asarray(p[2]) for p in self._landings]).astype(np.int64)
        x0 = np.concatenate([self._starts] + [np.asarray(p[3], dtype=float) for p in self._landings])
        order = np.lexsort((tau, traj))
        traj, tau, slot, x0 = traj[order], tau[order], slot[order], x0[order]
        first = np.searchsorted(traj, np.arange(size))
        z = np.einsum("kmc,kc->km", winv[slot], x0 - xp[slot])
        return traj, tau, first, lam[slot], w[slot], xp[slot], z

    def __call__(self, tau: float, which: np.ndarray) -> np.ndarray:
        """States (len(which), 2n) of trajectories ``which`` at τ = ``tau`` after the step's start.

        Parameters
        ----------
        tau : float
            Time after the step's start, within the step.
        which : ndarray of int, shape (m,)
            Trajectory indices.
        """
        if self._pieces is None:
            self._pieces = self._build()
        traj, starts, first, lam, w, xp, z = self._pieces
        # each trajectory's latest piece that starts at or before τ (its pieces are sorted by start)
        chosen = first.copy()
        started = np.flatnonzero(starts <= tau)
        np.maximum.at(chosen, traj[started], started)
        k = chosen[which]
        e = np.exp(lam[k] * (tau - starts[k])[:, None])
        return xp[k] + np.einsum("kmc,kc->km", w[k], z[k] * e).real
