"""The dense output of the compiled batch stepper: its last step replayed in closed form up to any time in it.

The state of a trajectory at τ after the step's start is the kernels' own switch-by-switch closed form
(:func:`flutter_ros.integrate.compiled_step.exact_step`) from the step's start over τ: the region's
modal solution, the same crossing search and landing on the edges, with the tables of that step. No
record is kept in the step loop (its throughput stays); a dense output costs one such replay per call
and trajectory.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from flutter_ros.integrate.base import StepperError
from flutter_ros.integrate.compiled_step import Band, Bands, Workspace, exact_step
from flutter_ros.integrate.jit_cache import CACHE
from flutter_ros.integrate.region_tables import RegionTables

__all__ = ["ClosedFormReplay", "replay"]


@njit(cache=CACHE)
def replay(which, tau, starts, slots, bands, tables, out):
    """States ``out[m]`` of trajectories ``which[m]`` at ``tau`` after the step's start (``starts``, ``slots``)
    by :func:`~flutter_ros.integrate.compiled_step.exact_step`; returns the index m of a trajectory that
    slid on an edge (more switches than the kernels allow), or −1. ``bands`` and ``tables`` come as plain
    tuples of the records' fields (as to :func:`~flutter_ros.integrate.compiled_kernels.advance_serial`)."""
    bands, tables = Bands(*bands), RegionTables(*tables)
    size = starts.shape[1]
    max_piece = tables.max_piece
    cap = 2
    for k in range(max_piece.size):
        if math.isfinite(max_piece[k]) and max_piece[k] > 0:
            cap = max(cap, 2 + int(math.ceil(tau / max_piece[k])))
    x = np.zeros(size)
    work = Workspace(x, np.zeros(size), np.zeros(size), np.zeros(size), np.zeros(1), np.zeros(cap), np.zeros(cap),
                     np.zeros((4, size)), np.zeros((8, size)), np.zeros((1, 1)),
                     np.zeros((size, size), dtype=np.complex128), np.zeros((size, size), dtype=np.complex128))
    for m in range(which.size):
        j = which[m]
        for r in range(size):
            x[r] = starts[j, r]
        band = Band(3 * j, bands.dof, bands.enabled[j], bands.upper[j], bands.lower[j], bands.half_width[j],
                    bands.offset[j])
        _, switches = exact_step(tau, slots[j], band, tables, False, work)
        if switches < 0:
            return m
        for r in range(size):
            out[m, r] = x[r]
    return -1


class ClosedFormReplay:
    """The evaluator of a compiled batch's last step (a :class:`~flutter_ros.integrate.batch_dense.LastStep`'s
    ``evaluate``): the step replayed from its start over τ by the kernels' closed form.

    It holds the tables and bands the step ran with (the stepper replaces them, never overwrites them, when
    its conditions change).

    Parameters
    ----------
    stepper : CompiledBatchStepper
        The stepper right after (or before) the step: its tables and bands are taken (the stepper replaces
        them, never writes them in place).
    starts : ndarray, shape (B, 2n)
        The states at the step's start.
    slots : ndarray of int, shape (B,)
        The region slots at the step's start.
    """

    def __init__(self, stepper: Any, starts: np.ndarray, slots: np.ndarray) -> None:
        self._starts = starts
        self._slots = slots
        # the arrays only: the edges are summed at the first call (a step records one of these, read or not)
        self._band = (stepper.enabled, stepper.offsets, stepper.half_widths, int(stepper.dof),
                      float(stepper.divergence_bound))
        self._bands: Bands | None = None
        self._tables = stepper.tables

    def __call__(self, tau: float, which: np.ndarray) -> np.ndarray:
        """States (len(which), 2n) of trajectories ``which`` at ``tau`` after the step's start.

        Parameters
        ----------
        tau : float
            Time after the step's start (t̂), within the step.
        which : ndarray of int, shape (m,)
            Trajectory indices (modal, not delegated).
        """
        if self._bands is None:
            enabled, offsets, half_widths, dof, bound = self._band
            self._bands = Bands(enabled, offsets + half_widths, offsets - half_widths, half_widths, offsets, dof, bound)
        which = np.ascontiguousarray(which, dtype=np.int64)
        out = np.empty((which.size, self._starts.shape[1]))
        stuck = replay(which, float(tau), self._starts, self._slots, tuple(self._bands), tuple(self._tables), out)
        if stuck >= 0:
            raise StepperError(f"trajectory {int(which[stuck])} slides on a band edge in the replayed step")
        return out
