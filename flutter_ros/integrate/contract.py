"""The stepper contract shared by the exact, Hénon RK4 and batch steppers (after scipy's ``OdeSolver``).

A stepper is a small stateful object a timer can drive:

* ``t`` — its time t̂ = ω0 t (non-dimensional), ``state`` — [ξ..., ξ'...] at ``t`` (a copy),
  ``status`` — a :class:`StepperStatus`;
* ``step(dt)`` — advance by ``dt`` (t̂ units, ≥ 0), returns the number of freeplay switches taken;
* ``dense_output()`` — the solution within the last step, a :class:`DenseOutput` on [``t_old``, ``t``];
* ``conditions`` — the live :class:`Conditions` (speed, actuator offset, band half width), the only
  copy anywhere: change them through ``set_conditions(...)`` alone, from the next step on;
* ``reset()`` and ``set_state(x, t)``.

A batch stepper (:class:`~flutter_ros.integrate.batch.BatchStepper`,
:class:`~flutter_ros.integrate.compiled.CompiledBatchStepper`) holds B trajectories on one time grid and
follows the same contract in its :class:`BatchContract` shape: ``states`` (one row per trajectory),
``status`` per trajectory, ``dense_output()`` for every trajectory
(:class:`~flutter_ros.integrate.batch_dense.BatchDenseOutput`), ``conditions`` as per-trajectory arrays
(:class:`BatchConditions`) set through ``set_conditions(...)``, the band's offset and half width too:
each trajectory then behaves as an exact stepper given the same change. :class:`BatchAdapter` is a batch
stepper seen through that contract alone.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any, Protocol, runtime_checkable

import numpy as np

from flutter_ros.model.freeplay import Region

__all__ = [
    "BatchAdapter",
    "BatchConditions",
    "BatchContract",
    "Conditions",
    "DenseOutput",
    "PiecewiseDenseOutput",
    "SingleTrajectoryState",
    "Stepper",
    "StepperStatus",
]


class StepperStatus(str, enum.Enum):
    """What the stepper is doing (scipy's ``OdeSolver.status``, with our divergence hold)."""

    RUNNING = "running"
    #: |ξ| passed the divergence bound: the last state inside it is held until reset or a lower speed
    DIVERGED = "diverged"


@dataclass(frozen=True)
class Conditions:
    """Live conditions of a stepper, in the core's units.

    Attributes
    ----------
    speed_nd : float
        Non-dimensional flight speed V = U∞/(ω0 L) (not an airspeed in m/s).
    offset : float
        Actuator offset, the centre of the freeplay band [rad].
    half_width : float
        Freeplay half width δ [rad].
    """

    speed_nd: float
    offset: float
    half_width: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.speed_nd) and self.speed_nd >= 0):
            raise ValueError(f"speed_nd must be finite and >= 0, got {self.speed_nd!r}")
        if not math.isfinite(self.offset):
            raise ValueError(f"offset must be finite, got {self.offset!r}")
        if not (math.isfinite(self.half_width) and self.half_width >= 0):
            raise ValueError(f"half_width must be finite and >= 0, got {self.half_width!r}")

    def updated(self, *, speed_nd: float | None = None, offset: float | None = None,
                half_width: float | None = None) -> Conditions:
        """A copy with the given fields changed (validated); None keeps a field.

        Parameters
        ----------
        speed_nd : float, optional
            Non-dimensional speed V = U∞/(ω0 L), ≥ 0.
        offset : float, optional
            Actuator offset, the centre of the band [rad].
        half_width : float, optional
            Freeplay half width δ [rad], ≥ 0.
        """
        changes = {name: float(value) for name, value in
                   (("speed_nd", speed_nd), ("offset", offset), ("half_width", half_width)) if value is not None}
        return replace(self, **changes)


@runtime_checkable
class DenseOutput(Protocol):
    """The solution within one step: ``dense(t)`` is the state at t̂ = ``t`` in [``t_min``, ``t_max``]."""

    t_min: float
    t_max: float

    def __call__(self, t: float) -> np.ndarray: ...


class PiecewiseDenseOutput:
    """A step's solution made of pieces: piece k covers [``breaks[k]``, ``breaks[k + 1]``] and maps an
    absolute time t̂ to the state (for the exact stepper, the closed form of the piece's region).

    Parameters
    ----------
    breaks : sequence of float
        Increasing piece boundaries, ``len(pieces) + 1`` of them (t̂).
    pieces : sequence of callables
        ``piece(t) -> state`` for t in its interval.
    """

    def __init__(self, breaks: Sequence[float], pieces: Sequence[Callable[[float], np.ndarray]]) -> None:
        if len(breaks) != len(pieces) + 1 or not pieces:
            raise ValueError("need one more break than pieces, and at least one piece")
        self.breaks = np.asarray(breaks, dtype=float)
        self.pieces = list(pieces)
        self.t_min = float(self.breaks[0])
        self.t_max = float(self.breaks[-1])

    def __call__(self, t: float) -> np.ndarray:
        if not (self.t_min <= t <= self.t_max):
            raise ValueError(f"t = {t!r} is outside the last step [{self.t_min}, {self.t_max}]")
        k = int(np.searchsorted(self.breaks, t, side="right")) - 1
        return self.pieces[min(max(k, 0), len(self.pieces) - 1)](t)


@runtime_checkable
class Stepper(Protocol):
    """The contract of :class:`~flutter_ros.integrate.exact.ExactStepper` and
    :class:`~flutter_ros.integrate.henon.HenonRK4Stepper` (see the module docstring)."""

    t: float
    t_old: float

    @property
    def state(self) -> np.ndarray: ...

    @property
    def status(self) -> StepperStatus: ...

    @property
    def conditions(self) -> Conditions: ...

    def set_conditions(self, *, speed_nd: float | None = None, offset: float | None = None,
                       half_width: float | None = None) -> Conditions:
        """The live conditions from the next step (None keeps one); returns them.

        Parameters
        ----------
        speed_nd : float, optional
            Non-dimensional speed V = U∞/(ω0 L), ≥ 0.
        offset : float, optional
            Actuator offset, the centre of the band [rad].
        half_width : float, optional
            Freeplay half width δ [rad], ≥ 0.
        """
        ...

    def step(self, dt: float) -> int: ...

    def dense_output(self) -> DenseOutput: ...

    def reset(self) -> None: ...

    def set_state(self, x: np.ndarray, t: float | None = None) -> None:
        """Replace the state (and the time, if given).

        Parameters
        ----------
        x : ndarray, shape (2·n_dof,)
            Finite state [ξ..., ξ'...] (rad, rad per unit t̂).
        t : float, optional
            New time t̂; default: keep the current one.
        """
        ...


class SingleTrajectoryState:
    """The state handling that the single-trajectory steppers (exact, Hénon RK4) share: the state as a
    copy, and :meth:`set_state`, which drops the last step's dense output and re-classifies the region."""

    _x: np.ndarray
    t: float
    t_old: float
    region: Region

    def _classify(self, x: np.ndarray) -> Region:
        raise NotImplementedError

    def _forget_last_step(self) -> None:
        """Drop what :meth:`dense_output` would read of the last step."""
        raise NotImplementedError

    @property
    def state(self) -> np.ndarray:
        """[ξ..., ξ'...]: for the paper's modes [α, β, α', β'] (rad, rad per unit ω0 t). A copy."""
        return self._x.copy()

    def set_state(self, x: np.ndarray, t: float | None = None) -> None:
        """Replace the state (and the time, if given); the last step's dense output is dropped.

        Parameters
        ----------
        x : ndarray, shape (2·n_dof,)
            Finite state [ξ..., ξ'...] (rad, rad per unit t̂).
        t : float, optional
            New time t̂; default: keep the current one.
        """
        x = np.asarray(x, dtype=float)
        if x.shape != self._x.shape or not np.all(np.isfinite(x)):
            raise ValueError(f"state must be {self._x.shape} finite, got {x!r}")
        self._x = x.copy()
        if t is not None:
            self.t = float(t)
        self.t_old = self.t
        self._forget_last_step()
        self.region = self._classify(self._x)


@dataclass(frozen=True, eq=False)
class BatchConditions:
    """Live conditions of a batch, one entry per trajectory (copies), in the core's units.

    Attributes
    ----------
    speed_nd : ndarray, shape (B,)
        Non-dimensional flight speed V = U∞/(ω0 L) of each trajectory.
    offset : ndarray, shape (B,)
        Actuator offset, the centre of each trajectory's freeplay band [rad].
    half_width : ndarray, shape (B,)
        Freeplay half width δ of each trajectory [rad].
    """

    speed_nd: np.ndarray
    offset: np.ndarray
    half_width: np.ndarray

    def at(self, j: int) -> Conditions:
        """Trajectory ``j``'s conditions as a single stepper holds them.

        Parameters
        ----------
        j : int
            Trajectory index, 0 <= j < B.
        """
        return Conditions(float(self.speed_nd[j]), float(self.offset[j]), float(self.half_width[j]))


@runtime_checkable
class BatchContract(Protocol):
    """The stepper contract for B trajectories on one time grid (see the module docstring)."""

    @property
    def t(self) -> float: ...

    @property
    def t_old(self) -> float: ...

    @property
    def states(self) -> np.ndarray: ...

    @property
    def status(self) -> np.ndarray: ...

    @property
    def conditions(self) -> BatchConditions: ...

    def set_conditions(self, *, speed_nd: Any = None, offset: Any = None, half_width: Any = None) -> BatchConditions:
        """The live conditions from the next step, per trajectory or one value for all (None keeps one).

        Parameters
        ----------
        speed_nd : float or array_like, shape (B,), optional
            Non-dimensional speeds V, ≥ 0.
        offset : float or array_like, shape (B,), optional
            Actuator offsets [rad].
        half_width : float or array_like, shape (B,), optional
            Freeplay half widths δ [rad].
        """
        ...

    def step(self, dt: float) -> np.ndarray: ...

    def dense_output(self) -> DenseOutput: ...

    def reset(self) -> None: ...

    def set_states(self, x: np.ndarray, which: np.ndarray | None = None) -> None:
        """Replace the states of trajectories ``which`` (default all).

        Parameters
        ----------
        x : ndarray, shape (len(which), 2·n_dof) or (2·n_dof,)
            Finite states [ξ..., ξ'...].
        which : ndarray of int, optional
            Trajectory indices; default all.
        """
        ...


class BatchAdapter:
    """A :class:`~flutter_ros.integrate.batch.BatchStepper` or
    :class:`~flutter_ros.integrate.compiled.CompiledBatchStepper` seen through :class:`BatchContract` alone.

    Every member is the wrapped stepper's own (it holds its conditions and its last step); the adapter holds
    no copy of anything.

    Parameters
    ----------
    batch : BatchStepper or CompiledBatchStepper
        The stepper to drive (its own methods stay usable; :attr:`batch`).
    """

    def __init__(self, batch: Any) -> None:
        self.batch = batch

    @property
    def t(self) -> float:
        """Time t̂ of every trajectory."""
        return float(self.batch.t)

    @property
    def t_old(self) -> float:
        """Time t̂ before the last step."""
        return float(self.batch.t_old)

    @property
    def states(self) -> np.ndarray:
        """(B, 2·n_dof) states [ξ..., ξ'...] at :attr:`t` (a copy)."""
        states: np.ndarray = self.batch.states
        return states

    @property
    def status(self) -> np.ndarray:
        """(B,) :class:`StepperStatus` per trajectory."""
        status: np.ndarray = self.batch.status
        return status

    @property
    def conditions(self) -> BatchConditions:
        """Each trajectory's live conditions (copies of the stepper's own arrays)."""
        conditions: BatchConditions = self.batch.conditions
        return conditions

    def set_conditions(self, *, speed_nd: Any = None, offset: Any = None, half_width: Any = None) -> BatchConditions:
        """New conditions from the next step (the stepper's ``set_conditions``); returns them.

        Parameters
        ----------
        speed_nd : float or array_like, shape (B,), optional
            Non-dimensional speeds V, ≥ 0 (a speed below the one a trajectory diverged at clears it).
        offset : float or array_like, shape (B,), optional
            Actuator offsets, the centres of the bands [rad].
        half_width : float or array_like, shape (B,), optional
            Freeplay half widths δ [rad], ≥ 0.
        """
        conditions: BatchConditions = self.batch.set_conditions(speed_nd=speed_nd, offset=offset,
                                                                half_width=half_width)
        return conditions

    def step(self, dt: float) -> np.ndarray:
        """Advance every trajectory by ``dt`` (t̂ units, ≥ 0); returns the switches per trajectory (B,).

        Parameters
        ----------
        dt : float
            Step length in t̂ = ω0 t, finite and ≥ 0.
        """
        switches: np.ndarray = self.batch.step(dt)
        return switches

    def dense_output(self) -> DenseOutput:
        """Every trajectory's solution within the last step (the stepper's ``dense_output()``).

        Returns
        -------
        BatchDenseOutput
            ``dense(t)`` is the (B, 2·n_dof) states at t̂ = ``t`` in [:attr:`t_old`, :attr:`t`].
        """
        dense: DenseOutput = self.batch.dense_output()
        return dense

    def reset(self) -> None:
        """Back to t̂ = 0 with the configuration's initial states."""
        self.batch.reset()

    def set_states(self, x: np.ndarray, which: np.ndarray | None = None) -> None:
        """Replace the states of trajectories ``which`` (default all); regions are re-classified.

        Parameters
        ----------
        x : ndarray, shape (len(which), 2·n_dof) or (2·n_dof,)
            Finite states [ξ..., ξ'...].
        which : ndarray of int, optional
            Trajectory indices; default all.
        """
        self.batch.set_states(x, which)
