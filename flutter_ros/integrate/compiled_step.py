"""numba kernels of one step of one trajectory: the table step, ExactStepper's switch-by-switch closed form,
the first segment of a flagged table step on the table's grid, the region rule on an edge and the saltation.

The per-trajectory loop that calls them over a run is :mod:`flutter_ros.integrate.compiled_kernels`; the
closed form of one segment (modes, piece grid, first exit) is :mod:`flutter_ros.integrate.compiled_segment`.
Slots: a trajectory's three region rows of the tables (below, inside, above the band).

The kernels take records, not long argument lists: the trajectory's band (:class:`Band`, scalars), the
region tables (:class:`~flutter_ros.integrate.region_tables.RegionTables`), the step's transition table
(:class:`~flutter_ros.integrate.region_tables.TransitionTables`) and the trajectory's working arrays
(:class:`Workspace`). Inside the per-trajectory loop their arrays are borrowed views (no reference counting;
:func:`flutter_ros.integrate.compiled_kernels.borrowed`), and each helper unpacks what it uses once.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from flutter_ros.integrate.compiled_segment import (
    apply_increments,
    first_exit,
    mode_increments,
    segment_grid,
    segment_modes,
)
from flutter_ros.integrate.jit_cache import CACHE

BELOW_SLOT, INSIDE_SLOT, ABOVE_SLOT = 0, 1, 2
MAX_SWITCHES_PER_STEP = 100_000


class Band(NamedTuple):
    """One trajectory's freeplay band and where its slots start."""

    base: int  #: its first slot, 3·j
    dof: int  #: index of the freeplay coordinate in ξ
    enabled: bool  #: the freeplay is on
    upper: float  #: upper edge offset + δ [rad]
    lower: float  #: lower edge offset − δ [rad]
    half_width: float  #: δ [rad]
    offset: float  #: the band centre [rad]


class Bands(NamedTuple):
    """Every trajectory's freeplay band, the freeplay coordinate and the divergence bound."""

    enabled: np.ndarray  #: (B,) bool, the freeplay is on
    upper: np.ndarray  #: (B,) upper edges [rad]
    lower: np.ndarray  #: (B,) lower edges [rad]
    half_width: np.ndarray  #: (B,) δ [rad]
    offset: np.ndarray  #: (B,) band centres [rad]
    dof: int  #: index of the freeplay coordinate in ξ
    bound: float  #: |ξ| [rad] past which a step is divergent


class Workspace(NamedTuple):
    """One trajectory's working arrays: views of its block
    (:func:`~flutter_ros.integrate.compiled_kernels.block_views`)."""

    x: np.ndarray  #: (2n,) the state
    v: np.ndarray  #: (2n,) the tangent vector
    x_start: np.ndarray  #: (2n,) the step's start
    v_work: np.ndarray  #: (2n,) scratch of the tangent's table step
    out: np.ndarray  #: (rows,) the table step's output: x(dt), then q, q' at the interior grid points
    grid_q: np.ndarray  #: (grid_cap,) q on a segment's piece grid
    grid_qd: np.ndarray  #: (grid_cap,) q' there
    increments: np.ndarray  #: (4, 2n) Re/Im(e^{λτ} − 1) at a segment's end and at a crossing
    modes: np.ndarray  #: (8, 2n) the freeplay row's modal coefficients (compiled_segment.segment_modes)
    fit_row: np.ndarray  #: (1, FIT_COLUMNS) the Lyapunov accumulator's row
    coef: np.ndarray  #: (2n, 2n) complex modal coefficients of x
    coef_v: np.ndarray  #: (2n, 2n) complex modal coefficients of v


@njit(cache=CACHE, inline="always")
def classify(x, band, a, affine):
    """Region slot of x (0 below, 1 inside, 2 above; 1 when the freeplay is disabled), with
    ExactStepper's rule on an edge: where the velocity points, else the outer region's acceleration."""
    if not band.enabled:
        return INSIDE_SLOT
    dof, upper, lower, half_width = band.dof, band.upper, band.lower, band.half_width
    n = x.size // 2
    q = x[dof]
    coord_rate = x[n + dof]
    if q == upper:
        edge = ABOVE_SLOT
        outward = 1.0
    elif q == lower:
        edge = BELOW_SLOT
        outward = -1.0
    else:
        if q > upper:
            return ABOVE_SLOT
        if q < lower:
            return BELOW_SLOT
        if half_width > 0:
            return INSIDE_SLOT
        return ABOVE_SLOT if q >= band.offset else BELOW_SLOT
    inward = INSIDE_SLOT if half_width > 0 else 2 - edge
    if coord_rate != 0.0:
        return edge if outward * coord_rate > 0 else inward
    slot = band.base + edge
    acc = affine[slot, n + dof]
    for col in range(x.size):
        acc += a[slot, n + dof, col] * x[col]
    return edge if outward * acc > 0 else inward


@njit(cache=CACHE, inline="always")
def out_of_bounds(x, size, bound):
    """|ξ| beyond the bound or a non-finite rate among the first n2 entries of x [ξ, ξ']."""
    n = size // 2
    for k in range(n):
        if not abs(x[k]) <= bound:
            return True
    for k in range(n, size):
        if not math.isfinite(x[k]):
            return True
    return False


@njit(cache=CACHE, inline="always")
def table_step(steps, guard_sign, guard_edge, n_guards, slot, dof, x, out, tangent, v, v_work):
    """A step through the slot's transition table (``steps``), out = M x + m0 (x(dt), then q, q' at the
    interior grid points): True (with ``tangent``, v advanced by Φ(dt); the caller copies ``out`` into x), or
    False if a guard may be crossed (``out`` then holds the grid :func:`table_first_segment` searches; v
    untouched)."""
    step_matrix, step_offset = steps.matrix, steps.offset
    size = x.size
    n = size // 2
    pieces = steps.pieces[slot]
    rows = size + 2 * (pieces - 1)
    # indexed in place (a view of the slot's rows per step would cost reference counting)
    for r in range(rows):
        acc = step_offset[slot, r]
        for col in range(size):
            acc += step_matrix[slot, r, col] * x[col]
        out[r] = acc
    for g in range(n_guards):
        sign = guard_sign[slot, g]
        edge = guard_edge[slot, g]
        hd_prev = sign * x[n + dof]
        for k in range(1, pieces + 1):
            if k < pieces:
                q = out[size + 2 * (k - 1)]
                coord_rate = out[size + 2 * (k - 1) + 1]
            else:
                q = out[dof]
                coord_rate = out[n + dof]
            dist_rate = sign * coord_rate
            if sign * (q - edge) < 0 or (hd_prev < 0 < dist_rate):
                return False
            hd_prev = dist_rate
    if tangent:
        table_tangent(step_matrix, slot, v, v_work)
    return True


@njit(cache=CACHE, inline="always")
def table_tangent(step_matrix, slot, v, v_work):
    """v ← Φ(dt) v through the slot's table (its first 2n rows)."""
    size = v.size
    for r in range(size):
        acc = 0.0
        for col in range(size):
            acc += step_matrix[slot, r, col] * v[col]
        v_work[r] = acc
    for r in range(size):
        v[r] = v_work[r]


@njit(cache=CACHE, inline="always")
def saltation(a, affine, old, new, x, dof, v):
    """v ← S v with S = I + (f⁺ − f⁻) e_iᵀ / f⁻_i at the landed state x."""
    size = x.size
    rate = affine[old, dof]
    for col in range(size):
        rate += a[old, dof, col] * x[col]
    if rate == 0.0:
        return
    scale = v[dof] / rate
    for r in range(size):
        f_minus = affine[old, r]
        f_plus = affine[new, r]
        for col in range(size):
            f_minus += a[old, r, col] * x[col]
            f_plus += a[new, r, col] * x[col]
        v[r] += (f_plus - f_minus) * scale


@njit(cache=CACHE, inline="always")
def exact_step(step, slot, band, tables, tangent, work):
    """ExactStepper's switch-by-switch path over one step from ``work.x`` in ``slot``; returns (slot, switches)
    with x (and v) updated in place, switches = −1 past MAX_SWITCHES_PER_STEP (sliding).

    The piece grid of each segment is evaluated in closed form (as ExactStepper does: not the step
    table's values, which differ in the last bits), its end point kept for the propagation."""
    x, v, modes, coef, coef_v = work.x, work.v, work.modes, work.coef, work.coef_v
    grid_q, grid_qd, increments = work.grid_q, work.grid_qd, work.increments
    a, affine, guard_sign, guard_edge, n_guards = tables.a, tables.affine, tables.guard_sign, tables.guard_edge, \
        tables.n_guards
    dof, enabled = band.dof, band.enabled
    n = x.size // 2
    inc_re, inc_im, root_re, root_im = increments[0], increments[1], increments[2], increments[3]
    remaining = step
    switches = 0
    while remaining > 0:
        count = segment_modes(tables.lam, tables.w, tables.winv, tables.particular, tables.mode_weight, slot, x, dof,
                              modes, coef, tangent, v, coef_v)
        found = False
        landed = False
        tau = 0.0
        guard = 0
        end_known = False
        if enabled:
            pieces = segment_grid(modes, count, x[dof], x[n + dof], remaining, tables.max_piece[slot], grid_q,
                                  grid_qd, inc_re, inc_im)
            end_known = True
            found, tau, guard, landed = first_exit(modes, count, x[dof], x[n + dof], guard_sign, guard_edge, slot,
                                                   n_guards[slot], remaining, pieces, grid_q, grid_qd, root_re,
                                                   root_im)
        if not found:
            if not end_known:
                mode_increments(modes, count, remaining, inc_re, inc_im)
            apply_increments(coef, count, inc_re, inc_im, x)
            if tangent:
                apply_increments(coef_v, count, inc_re, inc_im, v)
            break
        if not landed:
            mode_increments(modes, count, tau, root_re, root_im)
        apply_increments(coef, count, root_re, root_im, x)
        x[dof] = guard_edge[slot, guard]
        remaining -= tau
        new_slot = band.base + classify(x, band, a, affine)
        if tangent:
            apply_increments(coef_v, count, root_re, root_im, v)
            saltation(a, affine, slot, new_slot, x, dof, v)
        slot = new_slot
        switches += 1
        if switches > MAX_SWITCHES_PER_STEP:
            return slot, -1
    return slot, switches


@njit(cache=CACHE, inline="always")
def table_first_segment(step, slot, band, tables, steps, tangent, count, work):
    """The first segment of a table step whose guards may be crossed (the freeplay enabled), searched on the
    table's own grid, from the modal form of x (``count`` kept modes in ``work``, :func:`segment_modes`).

    ``work.out`` holds the table step from x (x(dt), then q, q' at the interior grid points): the same grid
    :func:`exact_step` would evaluate in closed form, to the last bits. Without a crossing on it (a dip
    proven clear) the table's step is the step: x ← x(dt), v ← Φ(dt) v; returns (slot, 0.0, True).
    Otherwise x (and v) are landed on the edge of the first crossing and the new slot is returned with the
    time left of the step: (slot, remaining, False), for :func:`exact_step` to finish."""
    x, v, out, grid_q, grid_qd = work.x, work.v, work.out, work.grid_q, work.grid_qd
    modes, coef, coef_v, increments = work.modes, work.coef, work.coef_v, work.increments
    root_re, root_im = increments[2], increments[3]
    a, affine, guard_sign, guard_edge = tables.a, tables.affine, tables.guard_sign, tables.guard_edge
    dof = band.dof
    size = x.size
    n = size // 2
    pieces = steps.pieces[slot]
    grid_q[0] = x[dof]
    grid_qd[0] = x[n + dof]
    for k in range(1, pieces):
        grid_q[k] = out[size + 2 * (k - 1)]
        grid_qd[k] = out[size + 2 * (k - 1) + 1]
    grid_q[pieces] = out[dof]
    grid_qd[pieces] = out[n + dof]
    found, tau, guard, landed = first_exit(modes, count, x[dof], x[n + dof], guard_sign, guard_edge, slot,
                                           tables.n_guards[slot], step, pieces, grid_q, grid_qd, root_re, root_im)
    if not found:
        for r in range(size):
            x[r] = out[r]
        if tangent:
            table_tangent(steps.matrix, slot, v, work.v_work)
        return slot, 0.0, True
    if not landed:
        mode_increments(modes, count, tau, root_re, root_im)
    apply_increments(coef, count, root_re, root_im, x)
    x[dof] = guard_edge[slot, guard]
    new_slot = band.base + classify(x, band, a, affine)
    if tangent:
        apply_increments(coef_v, count, root_re, root_im, v)
        saltation(a, affine, slot, new_slot, x, dof, v)
    return new_slot, step - tau, False
