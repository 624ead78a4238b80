"""The switch search of the exact stepper: the first time a trajectory leaves its region, to round-off.

Every horizon is cut into pieces shorter than an eighth of the fastest period; a sign change of the
edge distance, or an interior minimum below the edge, brackets the crossing, and a safeguarded Newton
iteration on the analytic solution finds it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flutter_ros.integrate.hermite import hermite_root
from flutter_ros.integrate.propagator import Segment
from flutter_ros.model.freeplay import Guard

__all__ = ["Crossing", "first_exit"]


@dataclass(frozen=True)
class Crossing:
    """Where a trajectory leaves its region.

    Attributes
    ----------
    tau : float
        Time of the crossing, t̂ after the segment's start.
    guard : Guard
        The band edge crossed.
    """

    tau: float
    guard: Guard


def first_exit(seg: Segment, guards: tuple[Guard, ...], horizon: float) -> Crossing | None:
    """Earliest τ in (0, horizon] at which some guard's h = sign·(x_i − edge) becomes negative.

    Parameters
    ----------
    seg : Segment
        The trajectory in the current region.
    guards : tuple of Guard
        The region's band edges.
    horizon : float
        Time searched (t̂ after the segment's start).

    Returns
    -------
    Crossing or None
        The first crossing, or None when the trajectory stays in the region.
    """
    pieces = max(1, math.ceil(horizon / seg.prop.max_piece))
    taus = np.arange(pieces + 1) * (horizon / pieces)
    taus[-1] = horizon
    grid = [seg.evaluate1(t) for t in taus.tolist()]
    coordinate = [v[0] for v in grid]
    rate = [v[1] for v in grid]
    best: Crossing | None = None
    for guard in guards:
        dist = [guard.sign * (v - guard.edge) for v in coordinate]
        dist_rate = [guard.sign * v for v in rate]
        for k in range(pieces):
            low, high = taus[k], taus[k + 1]
            if best is not None and low >= best.tau:
                break
            if dist[k + 1] < 0:
                start = None
                if dist[k] > 1e-9 * (abs(dist[k + 1]) + abs(dist_rate[k]) * (high - low)):
                    # off an edge: Newton from the root of the cubic Hermite interpolant (two to three
                    # iterations to round-off instead of four to six from the bracket end)
                    start = low + (high - low) * hermite_root(dist[k], dist[k + 1], dist_rate[k] * (high - low),
                                                               dist_rate[k + 1] * (high - low))
                tau = _root(seg, guard, low, high, derivative=False, start=start)
            elif dist_rate[k] < 0 < dist_rate[k + 1]:
                t_min = _root(seg, guard, low, high, derivative=True)
                if guard.sign * (seg.evaluate1(t_min)[0] - guard.edge) >= 0:
                    continue
                tau = _root(seg, guard, low, t_min, derivative=False)
            else:
                continue
            if best is None or tau < best.tau:
                best = Crossing(tau, guard)
            break
    return best


def _root(seg: Segment, guard: Guard, low: float, high: float, derivative: bool, start: float | None = None) -> float:
    """Safeguarded Newton on h (or h') in [low, high], h(low) ≥ 0 > h(high) (h'(low) < 0 < h'(high)).

    Started at ``start`` when given and strictly inside the bracket, else at ``high``. Returns the
    last Newton/bisection iterate, never a stale bracket end.
    """
    sign, edge = guard.sign, guard.edge

    def residual(t: float) -> tuple[float, float]:
        value, rate, accel = seg.evaluate1(t)
        if derivative:
            return sign * rate, sign * accel
        return sign * (value - edge), sign * rate

    # h: the bracket's low end is where h > 0 (inside); h': where h' < 0 (still approaching the edge)
    low_side = -1.0 if derivative else 1.0
    t = start if start is not None and low < start < high else high
    res, slope = residual(t)
    for _ in range(100):
        if res == 0.0:
            return t
        if low_side * res > 0:
            low = t
        else:
            high = t
        t_new = t - res / slope if slope != 0.0 else 0.5 * (low + high)
        if not (low < t_new < high):
            t_new = 0.5 * (low + high)
        if abs(t_new - t) <= 4e-16 * max(1.0, abs(t)) or high - low <= 4e-16 * max(1.0, high):
            return t_new
        t = t_new
        res, slope = residual(t)
    return t
