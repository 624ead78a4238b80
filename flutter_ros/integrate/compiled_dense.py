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
from flutter_ros.integrate.compiled_step import exact_step
from flutter_ros.integrate.jit_cache import CACHE

__all__ = ["ClosedFormReplay", "replay"]


@njit(cache=CACHE)
def replay(which, tau, starts, slots, dof, enabled, upper, lower, half_width, offset, lam, w, winv, particular, a,
           affine, max_piece, guard_sign, guard_edge, n_guards, mode_weight, out):
    """States ``out[m]`` of trajectories ``which[m]`` at ``tau`` after the step's start (``starts``, ``slots``)
    by :func:`~flutter_ros.integrate.compiled_step.exact_step`; returns the index m of a trajectory that
    slid on an edge (more switches than the kernels allow), or −1."""
    size = starts.shape[1]
    cap = 2
    for k in range(max_piece.size):
        if math.isfinite(max_piece[k]) and max_piece[k] > 0:
            cap = max(cap, 2 + int(math.ceil(tau / max_piece[k])))
    modes = np.zeros((8, size))
    coef = np.zeros((size, size), dtype=np.complex128)
    coef_v = np.zeros((size, size), dtype=np.complex128)
    increments = np.zeros((4, size))
    grid_q = np.zeros(cap)
    grid_qd = np.zeros(cap)
    v = np.zeros(size)
    for m in range(which.size):
        j = which[m]
        x = out[m]
        for r in range(size):
            x[r] = starts[j, r]
        _, switches = exact_step(tau, x, slots[j], 3 * j, dof, enabled[j], upper[j], lower[j], half_width[j],
                                 offset[j], lam, w, winv, particular, a, affine, max_piece, guard_sign, guard_edge,
                                 n_guards, mode_weight, False, v, modes, coef, coef_v, increments, grid_q, grid_qd)
        if switches < 0:
            return m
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
        self._dof = int(stepper.dof)
        self._band = (stepper.enabled, stepper.offsets, stepper.half_widths)
        self._tables = tuple(stepper.tables)[:11]

    def __call__(self, tau: float, which: np.ndarray) -> np.ndarray:
        """States (len(which), 2n) of trajectories ``which`` at ``tau`` after the step's start.

        Parameters
        ----------
        tau : float
            Time after the step's start (t̂), within the step.
        which : ndarray of int, shape (m,)
            Trajectory indices (modal, not delegated).
        """
        which = np.ascontiguousarray(which, dtype=np.int64)
        out = np.empty((which.size, self._starts.shape[1]))
        enabled, offsets, half_widths = self._band
        stuck = replay(which, float(tau), self._starts, self._slots, self._dof, enabled, offsets + half_widths,
                       offsets - half_widths, half_widths, offsets, *self._tables, out)
        if stuck >= 0:
            raise StepperError(f"trajectory {int(which[stuck])} slides on a band edge in the replayed step")
        return out
