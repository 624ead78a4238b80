"""The exact stepper's fast path: one precomputed transition matrix per region for steps without a switch."""

from __future__ import annotations

import math

import numpy as np

from flutter_ros.integrate.propagator import RegionPropagator
from flutter_ros.model.freeplay import Guard

__all__ = ["StepTable"]


class StepTable:
    """A step of about ``dt`` in one region, for the steps without a switch (most of them).

    The real matrix E with [x(τ); 1] = E(τ) [x0; 1] on the grid of
    :func:`~flutter_ros.integrate.switching.first_exit` for the table's own ``dt`` (pieces of at most an
    eighth of the fastest period): all of x(dt), and the freeplay coordinate and its rate at the interior
    grid points. E(τ) = [e^{Aτ}, Γ(τ) b] with Γ(τ) = ∫₀^τ e^{As} ds
    (:meth:`~flutter_ros.integrate.propagator.RegionPropagator.affine_flow`); e^{Aτ} and Γ(τ)
    do not depend on the forcing b, so a moved band (offset, half width: a new b, the same A) re-uses them
    through :meth:`rebind`, which only forms Γ(τ) b. :meth:`advance` returns the state after a step of
    length ``step`` when no guard can be crossed — no edge distance below zero at a grid point and no
    approach-then-recede of the edge distance between two (the tests that make ``first_exit`` look for a
    root) — and None otherwise, when the step is left to the exact switch-by-switch path.

    A step that differs from ``dt`` by at most one piece (a real-time tick's jitter) goes on from
    x(dt) by the closed form over step − dt: backwards if shorter (the grid then covers more than the
    step: conservative), forwards if longer, with the same two tests on that extra piece.

    Parameters
    ----------
    prop : RegionPropagator
        The region's closed form.
    guards : tuple of Guard
        The region's band edges (empty for the linear system).
    index : int
        State index of the freeplay coordinate.
    dt : float
        The table's step length (t̂).
    """

    __slots__ = ("prop", "dt", "max_residual", "transition", "integral", "matrix", "augmented_state", "n_state",
                 "index", "rows", "guards")

    def __init__(self, prop: RegionPropagator, guards: tuple[Guard, ...], index: int, dt: float) -> None:
        n_state = prop.a.shape[0]
        n_dof = n_state // 2
        pieces = max(1, math.ceil(dt / prop.max_piece))
        # [[e^{Aτ}, Γ(τ)], [0, I]] at the grid points τ_k = k dt/pieces: one exponential and its powers; all
        # rows at dt, the freeplay coordinate's and its rate's at the interior points
        piece = prop.affine_flow(dt / pieces) if pieces > 1 else prop.affine_flow(dt)
        flow = piece
        interior = []
        for _ in range(pieces - 1):
            interior.append(flow[[index, n_dof + index], :2 * n_state])
            flow = piece @ flow
        stacked = np.vstack([flow[:n_state], *interior])
        self.dt = dt
        self.max_residual = min(prop.max_piece, dt)
        #: e^{Aτ} and Γ(τ) rows, stacked as the output of :meth:`advance` (independent of b)
        self.transition = np.ascontiguousarray(stacked[:, :n_state])
        self.integral = np.ascontiguousarray(stacked[:, n_state:])
        self.n_state = n_state
        self.index = index
        # (q, q') row pairs of each grid point k = 1..pieces in the output of matrix @ [x; 1]
        self.rows = ([(n_state + 2 * (k - 1), n_state + 2 * (k - 1) + 1) for k in range(1, pieces)]
                     + [(index, n_dof + index)])
        self._bind(prop, guards)

    def _bind(self, prop: RegionPropagator, guards: tuple[Guard, ...]) -> None:
        self.prop = prop
        self.matrix = np.empty((self.transition.shape[0], self.n_state + 1))
        self.matrix[:, :self.n_state] = self.transition
        self.matrix[:, self.n_state] = self.integral @ prop.b
        self.augmented_state = np.ones(self.n_state + 1)
        self.guards = [(g.sign, g.edge) for g in guards]

    def rebind(self, prop: RegionPropagator, guards: tuple[Guard, ...]) -> StepTable:
        """The same table for the region with another forcing b (a moved band): ``prop`` must have this
        table's A (checked); only Γ(τ) b is formed.

        Parameters
        ----------
        prop : RegionPropagator
            The region's closed form with the new b.
        guards : tuple of Guard
            The region's band edges at the new band.

        Raises
        ------
        ValueError
            If ``prop`` has another state matrix A.
        """
        if prop.a is not self.prop.a and not np.array_equal(prop.a, self.prop.a):
            raise ValueError("a step table is re-bound only to the same state matrix A")
        other = object.__new__(StepTable)
        for name in ("dt", "max_residual", "transition", "integral", "n_state", "index", "rows"):
            setattr(other, name, getattr(self, name))
        other._bind(prop, guards)
        return other

    def covers(self, step: float) -> bool:
        """Whether a step of this length can go through this table (|step − dt| at most one piece)."""
        return abs(step - self.dt) <= self.max_residual

    def advance(self, x: np.ndarray, step: float) -> np.ndarray | None:
        """The state ``step`` after ``x`` if no guard can be crossed on the way, else None."""
        augmented = self.augmented_state
        augmented[: self.n_state] = x
        out = self.matrix @ augmented
        values = out.tolist() if self.guards else None
        if values is not None:
            rate0 = float(x[self.rows[-1][1]])
            for sign, edge in self.guards:
                approach_prev = sign * rate0
                for row_q, row_rate in self.rows:
                    approach = sign * values[row_rate]
                    if sign * (values[row_q] - edge) < 0 or (approach_prev < 0 < approach):
                        return None
                    approach_prev = approach
        x_end = out[: self.n_state]
        extra = step - self.dt
        if extra == 0.0:
            return x_end
        x_end = self.prop.propagate(x_end, extra)
        if extra > 0.0 and values is not None:
            index, n_dof = self.index, self.n_state // 2
            coordinate, rate = float(x_end[index]), float(x_end[n_dof + index])
            for sign, edge in self.guards:
                if sign * (coordinate - edge) < 0 or (sign * values[n_dof + index] < 0 < sign * rate):
                    return None
        return x_end
