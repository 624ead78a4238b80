"""Speed and offset profiles (step, ramp up and down, hold) and disturbances for closed-loop runs."""

from __future__ import annotations

import bisect
from collections.abc import Sequence
from dataclasses import dataclass

__all__ = ["Profile", "BetaKick", "PitchImpulse", "Disturbance"]


@dataclass(frozen=True)
class Profile:
    """A piecewise-linear function of sim time [s], held constant before the first and after the last point.

    Two points at the same time make a step. Build with :meth:`hold`, :meth:`step`, :meth:`ramp`,
    :meth:`ramp_up_down`, and chain with :meth:`then`.
    """

    points: tuple[tuple[float, float], ...]

    def __post_init__(self) -> None:
        if not self.points:
            raise ValueError("a profile needs at least one (time, value) point")
        times = [p[0] for p in self.points]
        if any(b < a for a, b in zip(times, times[1:])):
            raise ValueError(f"profile times must be non-decreasing, got {times}")

    @classmethod
    def hold(cls, value: float) -> Profile:
        """``value`` for ever."""
        return cls(((0.0, float(value)),))

    @classmethod
    def step(cls, before: float, after: float, at: float) -> Profile:
        """``before`` until ``at`` [s], then ``after``."""
        return cls(((at, float(before)), (at, float(after))))

    @classmethod
    def ramp(cls, start_value: float, end_value: float, start: float, duration: float) -> Profile:
        """Hold ``start_value``, ramp linearly to ``end_value`` over ``duration`` [s] from ``start`` [s], hold."""
        return cls(((start, float(start_value)), (start + duration, float(end_value))))

    @classmethod
    def ramp_up_down(cls, low: float, high: float, start: float, ramp: float, dwell: float) -> Profile:
        """``low`` → ramp up to ``high`` → hold ``dwell`` [s] → ramp back down to ``low``."""
        t1 = start + ramp
        t2 = t1 + dwell
        return cls(((start, low), (t1, high), (t2, high), (t2 + ramp, low)))

    def then(self, other: Profile) -> Profile:
        """This profile up to the first point of ``other``, then ``other`` (its times are absolute)."""
        t0 = other.points[0][0]
        head = tuple(p for p in self.points if p[0] < t0)
        return Profile(head + ((t0, self(t0)),) + other.points)

    def __call__(self, t: float) -> float:
        pts = self.points
        times = [p[0] for p in pts]
        k = bisect.bisect_right(times, t)
        if k == 0:
            return pts[0][1]
        if k == len(pts):
            return pts[-1][1]
        (ta, va), (tb, vb) = pts[k - 1], pts[k]
        return va + (vb - va) * (t - ta) / (tb - ta)

    @property
    def breakpoints(self) -> Sequence[float]:
        """Times [s] where the profile changes slope or steps."""
        return sorted({p[0] for p in self.points})


@dataclass(frozen=True)
class BetaKick:
    """An initial fin deflection β(0) [rad] (the paper's Table 1 case is 0.1° = δ)."""

    beta: float


@dataclass(frozen=True)
class PitchImpulse:
    """A gust-like pitch impulse: dα/dt jumps by ``alpha_rate`` [rad/s] at sim time ``at`` [s].

    An impulsive pitch moment ∫M dt = J_α Δα̇ changes the pitch rate and nothing else.
    """

    at: float
    alpha_rate: float


Disturbance = BetaKick | PitchImpulse
