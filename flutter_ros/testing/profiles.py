"""Speed and offset profiles (step, ramp up and down, hold) and disturbances for closed-loop runs."""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

__all__ = ["BetaKick", "Disturbance", "PitchImpulse", "Profile", "RateJump", "initial_kick", "rate_jumps"]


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
        """``low`` → ramp up to ``high`` → hold ``dwell`` [s] → ramp back down to ``low``.

        The first ramp begins at ``start`` [s] (``low`` before it); each ramp takes ``ramp`` [s].
        """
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


def _check_time(what: str, at: float) -> None:
    if not (math.isfinite(at) and at >= 0.0):
        raise ValueError(f"{what}: at must be a finite sim time >= 0 s, got {at!r}")


@dataclass(frozen=True)
class BetaKick:
    """A kick of the fin: the initial deflection β(0) = ``beta`` [rad] and/or a jump of dβ/dt by
    ``beta_rate`` [rad/s] at sim time ``at`` [s] (the paper's Table 1 case is β(0) = 0.1° = δ).

    A deflection can only be an initial condition (``at = 0``): a finite moment changes the rate, not the
    angle, at an instant, so a kick later in the run is a rate jump (what an impulsive hinge moment leaves).
    ``beta = None`` keeps the configured β(0).
    """

    beta: float | None = None
    beta_rate: float = 0.0
    at: float = 0.0

    def __post_init__(self) -> None:
        _check_time("BetaKick", self.at)
        if self.at > 0.0 and self.beta is not None:
            raise ValueError(f"BetaKick at {self.at} s: a deflection is an initial condition (at = 0); "
                             "mid-run, kick the rate (beta_rate)")


@dataclass(frozen=True)
class PitchImpulse:
    """A gust-like pitch impulse: dα/dt jumps by ``alpha_rate`` [rad/s] at sim time ``at`` [s].

    The state a short gust leaves behind: the angles are unchanged and the pitch rate has jumped.
    """

    at: float
    alpha_rate: float

    def __post_init__(self) -> None:
        _check_time("PitchImpulse", self.at)


Disturbance = BetaKick | PitchImpulse


class RateJump(NamedTuple):
    """Δα̇, Δβ̇ [rad/s] at sim time ``at`` [s]: what the sim's disturbance input takes."""

    at: float
    alpha_rate: float
    beta_rate: float


def initial_kick(disturbances: Sequence[Disturbance]) -> tuple[float | None, float, float]:
    """What the kicks at t = 0 do to the initial conditions: (β(0) [rad] or None, Δα̇(0), Δβ̇(0) [rad/s])."""
    beta0, alpha_rate, beta_rate = None, 0.0, 0.0
    for d in disturbances:
        if d.at == 0.0:
            if isinstance(d, BetaKick):
                beta0 = d.beta if d.beta is not None else beta0
                beta_rate += d.beta_rate
            else:
                alpha_rate += d.alpha_rate
    return beta0, alpha_rate, beta_rate


def rate_jumps(disturbances: Sequence[Disturbance]) -> list[RateJump]:
    """The kicks after t = 0 as rate jumps, in time order (simultaneous ones summed)."""
    jumps: dict[float, tuple[float, float]] = {}
    for d in disturbances:
        if d.at > 0.0:
            da, db = jumps.get(d.at, (0.0, 0.0))
            if isinstance(d, BetaKick):
                db += d.beta_rate
            else:
                da += d.alpha_rate
            jumps[d.at] = (da, db)
    return [RateJump(at, da, db) for at, (da, db) in sorted(jumps.items())]
