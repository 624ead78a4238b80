"""The conditions of a run as functions of time: piecewise-constant quantities (flight speed, actuator
offset, freeplay half width, any live parameter) that change at known instants.

A :class:`StepFunction` holds each value from its change time (inclusive) to the next one; before the
first change it holds the first value (the value in force at the start of the record). A
:class:`ConditionHistory` maps names to step functions and answers ``conditions.at(t)`` with every value in
force at time ``t``.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = ["ConditionHistory", "StepFunction"]


@dataclass(frozen=True, eq=False)
class StepFunction:
    """One piecewise-constant quantity.

    Parameters
    ----------
    times : array_like, shape (m,)
        Change times, non-decreasing [time units of the record; ``-inf`` for "from the start"].
    values : array_like, shape (m,)
        The value from each change time on (numbers, or any objects, e.g. strings of a parameter).
    """

    times: np.ndarray
    values: np.ndarray

    def __post_init__(self) -> None:
        times = np.asarray(self.times, dtype=float)
        values = np.asarray(self.values)
        if times.ndim != 1 or times.size == 0:
            raise ValueError(f"times must be a non-empty 1-D array, got shape {times.shape}")
        if values.shape != times.shape:
            raise ValueError(f"times and values differ in shape: {times.shape} vs {values.shape}")
        if np.any(np.diff(times) < 0):
            raise ValueError("change times must be non-decreasing")
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "values", values)

    @classmethod
    def from_samples(cls, times: npt.ArrayLike, values: npt.ArrayLike) -> StepFunction:
        """From a sampled quantity (e.g. one value per state): only the samples where the value changes kept.

        Parameters
        ----------
        times : array_like, shape (m,), m >= 1
            Sample times, non-decreasing.
        values : array_like, shape (m,)
            The quantity at each sample.
        """
        times, values = np.asarray(times, dtype=float), np.asarray(values)
        if values.size == 0:
            raise ValueError("a step function needs at least one sample")
        keep = np.ones(values.size, dtype=bool)
        keep[1:] = values[1:] != values[:-1]
        return cls(times[keep], values[keep])

    def at(self, t: npt.ArrayLike) -> Any:
        """The value in force at ``t`` (a change at exactly ``t`` counts): a scalar for a scalar ``t``, else an
        array shaped like ``t``."""
        index = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, self.values.size - 1)
        held = self.values[index]
        return held.item() if np.ndim(held) == 0 else held

    def restricted(self, start: float, end: float) -> StepFunction:
        """The part over ``start <= t <= end``: the value in force at ``start`` (from ``start`` on), then the
        changes after ``start`` up to and including ``end``.

        Parameters
        ----------
        start, end : float
            The span [time units of the record].

        Returns
        -------
        StepFunction
            Equal to this one at every ``t`` in the span.
        """
        at_start = int(np.clip(np.searchsorted(self.times, start, side="right") - 1, 0, self.values.size - 1))
        inside = np.flatnonzero((self.times > start) & (self.times <= end))
        index = np.concatenate([[at_start], inside])
        return StepFunction(np.concatenate([[start], self.times[inside]]), self.values[index])

    @property
    def initial(self) -> Any:
        """The value in force at the start."""
        return self.values[0].item()

    @property
    def changes(self) -> list[tuple[float, Any]]:
        """``(time, value)`` of every change after the start value."""
        return [(float(t), v.item()) for t, v in zip(self.times[1:], self.values[1:])]


class ConditionHistory(Mapping[str, StepFunction]):
    """Named conditions of a run, each a :class:`StepFunction` of time.

    Parameters
    ----------
    functions : mapping of str to StepFunction, optional
        E.g. ``{"airspeed_mps": ..., "offset_rad": ..., "freeplay.half_width": ...}``.
    """

    def __init__(self, functions: Mapping[str, StepFunction] | None = None) -> None:
        self._functions = dict(functions or {})

    def __getitem__(self, name: str) -> StepFunction:
        try:
            return self._functions[name]
        except KeyError:
            raise KeyError(f"no condition {name!r} (have {sorted(self._functions)})") from None

    def __iter__(self) -> Iterator[str]:
        return iter(self._functions)

    def __len__(self) -> int:
        return len(self._functions)

    def at(self, t: float) -> dict[str, Any]:
        """Every condition's value in force at time ``t``."""
        return {name: function.at(t) for name, function in self._functions.items()}

    def __repr__(self) -> str:
        return f"ConditionHistory({sorted(self._functions)})"
