"""Slender wing/body geometry: body radius a(x), local wing semi-span s(x), its smooth stretches along x.

Non-dimensional with the body length L (nose at x = 0, base at x = 1). On stations without wing
the semi-span equals the body radius.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from flutter_ros.model.config import FinConfig

__all__ = ["Geometry", "SmoothStretch", "geometry_from_config", "conical_geometry"]

ArrayFn = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class SmoothStretch:
    """A stretch [x1, x2] [L] of the configuration on which the cross-section varies smoothly;
    ``has_wing``: the panels lie on all of it (the section is the wing/body, else the body alone)."""

    x1: float
    x2: float
    has_wing: bool
    #: behind the trailing edge: the panels are replaced by their vortex wake (no load, see docs/model.md)
    wake: bool = False


@dataclass(frozen=True)
class Geometry:
    """Body radius ``radius(x)`` and local total semi-span ``semi_span(x)`` on the wing.

    Both map stations x [L] to lengths [L]; ``semi_span`` is used between ``x_leading`` and
    ``x_trailing`` (the wing's root stations), the body radius elsewhere. ``breakpoints`` are further
    stations where a(x) or s(x) has a kink (the ogive's shoulder); ``length`` is the body length
    (1 in units of L: nose at 0, base at 1).
    """

    radius: ArrayFn
    semi_span: ArrayFn
    x_leading: float
    x_trailing: float
    breakpoints: tuple[float, ...]
    length: float = 1.0

    def smooth_stretches(self) -> list[SmoothStretch]:
        """The smooth stretches between 0, the wing edges, the breakpoints and ``length``, nose to base."""
        pts = sorted({0.0, self.length, self.x_leading, self.x_trailing, *self.breakpoints})
        pts = [p for p in pts if 0.0 <= p <= self.length]
        out = []
        for x1, x2 in zip(pts[:-1], pts[1:]):
            if x2 - x1 <= 0:
                continue
            wing = self.x_leading <= x1 and x2 <= self.x_trailing
            out.append(SmoothStretch(x1, x2, wing, wake=x1 >= self.x_trailing))
        return out

    def span(self, x: np.ndarray) -> np.ndarray:
        """Local semi-span s(x) (= a(x) off the wing)."""
        x = np.asarray(x, dtype=float)
        on = (x >= self.x_leading) & (x <= self.x_trailing)
        return np.where(on, self.semi_span(x), self.radius(x))


def _paper_ogive(tau: float) -> ArrayFn:
    def r(x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        return np.where(x <= 0.5, 2.0 * tau * x * (1.0 - x), tau / 2.0)
    return r


def geometry_from_config(cfg: FinConfig) -> Geometry:
    """The configuration's geometry; Table 1: ogive nose to x = 0.5, cylinder, delta fin x0..xf."""
    tau = cfg.body.tau
    if cfg.body.radius_law == "paper_ogive":
        radius = _paper_ogive(tau)
        breaks: tuple[float, ...] = (0.5,)
    elif cfg.body.radius_law == "cylinder":
        def radius(x: np.ndarray) -> np.ndarray:
            return np.full_like(np.asarray(x, dtype=float), tau / 2.0)
        breaks = ()
    else:
        def radius(x: np.ndarray) -> np.ndarray:
            return (tau / 2.0) * np.asarray(x, dtype=float)
        breaks = ()
    x0, slope = cfg.wing.x_leading, cfg.wing.span_slope
    a0 = float(radius(np.array([x0]))[0])

    def semi_span(x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        # the panel root runs along the body surface; the leading edge leaves it at (x0, a(x0))
        return np.maximum(radius(x), a0 + slope * (x - x0))

    return Geometry(radius, semi_span, x0, cfg.wing.x_trailing, breaks)


def conical_geometry(sigma: float, semi_span_base: float = 0.1) -> Geometry:
    """Cone of base radius σ·s0 and a delta wing of semi-span s0, both from the apex (Sacks' Θ case).

    ``sigma`` = a0/s0 in [0, 1] is the base radius over the base semi-span, ``semi_span_base`` s0 [L];
    both grow linearly from the apex at x = 0 to the base at x = 1 (wing over the whole length).
    """
    s0 = semi_span_base
    a0 = sigma * s0

    def radius(x: np.ndarray) -> np.ndarray:
        return a0 * np.asarray(x, dtype=float)

    def semi_span(x: np.ndarray) -> np.ndarray:
        return s0 * np.asarray(x, dtype=float)

    return Geometry(radius, semi_span, 0.0, 1.0, ())
