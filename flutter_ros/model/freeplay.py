"""Piecewise-linear restoring moment on one degree of freedom: dead band, bilinear stiffness, preload.

With e = q − offset and half width δ:
    |e| ≤ δ : M = k_in e
    e > δ   : M = k_in δ + p + k_out (e − δ)
    e < −δ  : M = −k_in δ − p + k_out (e + δ)
The paper's β freeplay is k_in = 0, k_out = K_β, p = 0. Regions (:class:`Region`): −1 below, 0 inside,
+1 above, and 2 for the linear system without freeplay.
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass

__all__ = ["PiecewiseLinearSpring", "Guard", "Region", "BELOW", "INSIDE", "ABOVE"]


class Region(enum.IntEnum):
    """Which affine piece of the spring (and of the system) holds: the integer is stored in arrays,
    recordings and CSV files (−1, 0, +1; 2 for the linear system)."""

    BELOW = -1
    INSIDE = 0
    ABOVE = 1
    #: the linear system (freeplay disabled)
    LINEAR = 2


BELOW, INSIDE, ABOVE = Region.BELOW, Region.INSIDE, Region.ABOVE


@dataclass(frozen=True)
class Guard:
    """One boundary of a region: the region holds while h = sign·(q − edge) ≥ 0; leaving it goes to ``target``."""

    sign: float
    edge: float
    target: Region


@dataclass(frozen=True)
class PiecewiseLinearSpring:
    """Restoring moment of DOF ``dof`` (index into ξ); stiffness values already in units of K̂.

    ``half_width`` δ ≥ 0 and ``offset`` (the band centre) are in the coordinate's units [rad];
    ``inner_stiffness`` k_in and ``outer_stiffness`` k_out are the slopes inside and outside the band
    [m0 L³ ω0² per rad], ``preload`` p the moment step at the band edges [m0 L³ ω0²] (module docstring).
    """

    dof: int
    half_width: float
    offset: float
    inner_stiffness: float
    outer_stiffness: float
    preload: float = 0.0

    @property
    def upper_edge(self) -> float:
        """offset + δ [rad]."""
        return self.offset + self.half_width

    @property
    def lower_edge(self) -> float:
        """offset − δ [rad]."""
        return self.offset - self.half_width

    def affine(self, region: Region) -> tuple[float, float]:
        """(k, c) with M = k q + c in ``region``."""
        d, c0, ki, ko, p = self.half_width, self.offset, self.inner_stiffness, self.outer_stiffness, self.preload
        if region == INSIDE:
            return ki, -ki * c0
        if region == ABOVE:
            return ko, ki * d + p - ko * (c0 + d)
        return ko, -ki * d - p - ko * (c0 - d)

    def moment(self, q: float, region: Region | None = None) -> float:
        """Restoring moment at q (in ``region`` if given, which matters only on an edge with preload)."""
        k, c = self.affine(self.region_of(q) if region is None else region)
        return k * q + c

    def region_of(self, q: float) -> Region:
        """Strict region of q; a point exactly on an edge counts as inside (see :meth:`edge_region`)."""
        if q > self.upper_edge:
            return ABOVE
        if q < self.lower_edge:
            return BELOW
        return INSIDE if self.half_width > 0 else (ABOVE if q >= self.offset else BELOW)

    def guards(self, region: Region) -> tuple[Guard, ...]:
        """The edges that end ``region`` (two for INSIDE, one for ABOVE/BELOW) and where each leads."""
        if region == INSIDE:
            return (Guard(-1.0, self.upper_edge, ABOVE), Guard(1.0, self.lower_edge, BELOW))
        if region == ABOVE:
            return (Guard(1.0, self.upper_edge, INSIDE if self.half_width > 0 else BELOW),)
        return (Guard(-1.0, self.lower_edge, INSIDE if self.half_width > 0 else ABOVE),)

    def on_edge(self, q: float) -> Region | None:
        """+1 / −1 if q is exactly on the upper / lower edge, else None."""
        if q == self.upper_edge:
            return ABOVE
        if q == self.lower_edge:
            return BELOW
        return None

    def start_region(self, q: float, qdot: float, outer_acceleration: Callable[[Region], float]) -> Region:
        """Region of a state at coordinate q with rate q' (``qdot``); the one rule for a state on an edge.

        Off the edges: :meth:`region_of`. On an edge: the region the velocity points into; at q' = 0, the
        outer region if the acceleration there (``outer_acceleration(region)`` gives q'' in that region)
        points outward, else inside (a tie counts as inside). With a zero-width band the two edges
        coincide and "inside" is the other outer region.
        """
        edge = self.on_edge(q)
        if edge is None:
            return self.region_of(q)
        outward = 1.0 if edge > 0 else -1.0
        inward = INSIDE if self.half_width > 0 else Region(-edge)
        if qdot != 0.0:
            return edge if outward * qdot > 0 else inward
        return edge if outward * outer_acceleration(edge) > 0 else inward
