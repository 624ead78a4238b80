"""The stepper contract shared by the exact, Hénon RK4 and batch steppers (after scipy's ``OdeSolver``).

A stepper is a small stateful object a timer can drive:

* ``t`` — its time t̂ = ω0 t (non-dimensional), ``state`` — [ξ..., ξ'...] at ``t`` (a copy),
  ``status`` — a :class:`StepperStatus`;
* ``step(dt)`` — advance by ``dt`` (t̂ units, ≥ 0), returns the number of freeplay switches taken;
* ``dense_output()`` — the solution within the last step, a :class:`DenseOutput` on [``t_old``, ``t``];
* ``conditions`` — the live :class:`Conditions` (speed, actuator offset, band half width), the only
  copy anywhere: change them through ``set_conditions(...)`` alone, from the next step on;
* ``reset()`` and ``set_state(x, t)``.

A batch stepper follows the same contract with one row of ``state`` per trajectory and per-trajectory
arrays in its conditions.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Protocol, runtime_checkable

import numpy as np

from flutter_ros.model.freeplay import Region

__all__ = ["Conditions", "DenseOutput", "PiecewiseDenseOutput", "SingleTrajectoryState", "Stepper", "StepperStatus"]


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
