"""The last step of a batch stepper and its dense output (the batch form of ``OdeSolver.dense_output``).

A batch stepper's :meth:`~flutter_ros.integrate.batch_base.BatchStepper.step` leaves a :class:`LastStep`:
the time interval [``t_old``, ``t``], each trajectory's state at ``t_old``, which
trajectories stayed constant over it (held divergent, or a zero step), the dense outputs of the
trajectories delegated to an :class:`~flutter_ros.integrate.exact.ExactStepper`, and the evaluator of
the others' closed form. The evaluator holds the region tables of that step (the steppers replace their
tables, never overwrite them, when the conditions change), so a dense output stays the solution of the
step it came from whatever changes after it, as the exact stepper's does.

:class:`BatchDenseOutput` evaluates it: ``dense(t)`` is every trajectory's state at t̂ = ``t``;
``dense.trajectory(j)`` is trajectory j alone, a :class:`~flutter_ros.integrate.base.DenseOutput`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from flutter_ros.integrate.base import DenseOutput

__all__ = ["BatchDenseOutput", "Evaluator", "LastStep", "TrajectoryDenseOutput"]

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
    constant : ndarray of bool, shape (B,)
        Trajectories whose state did not move over the step (held divergent, or a zero step).
    delegated : mapping of int to DenseOutput
        The dense outputs of the trajectories that come from elsewhere (a delegated ExactStepper, a single
        stepper of a :class:`~flutter_ros.integrate.stepper_batch.StepperBatch`).
    evaluate : callable or None
        ``evaluate(tau, which)``: states of the other trajectories ``which`` at τ = ``tau`` after
        ``t_old`` (shape (len(which), 2n)); None when every trajectory is constant or delegated.
    """

    t_old: float
    t: float
    starts: np.ndarray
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
        return cls(t, t, states.copy(), np.ones(size, dtype=bool), {}, None)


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
        if t == self.t_min:
            return out  # the stored states the step started from
        moving = ~step.constant[which]
        for m in np.flatnonzero(moving).tolist():
            dense = step.delegated.get(int(which[m]))
            if dense is not None:
                out[m] = dense(t)
                moving[m] = False
        rows = np.flatnonzero(moving)
        if rows.size and step.evaluate is not None:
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
            A :class:`~flutter_ros.integrate.base.DenseOutput` on [``t_min``, ``t_max``].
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
