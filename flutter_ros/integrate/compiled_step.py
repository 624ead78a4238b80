"""numba kernels of one step of one trajectory: the table step, ExactStepper's switch-by-switch closed form,
the first segment of a flagged table step on the table's grid, the region rule on an edge and the saltation.

The per-trajectory loop that calls them over a run is :mod:`flutter_ros.integrate.compiled_kernels`; the
closed form of one segment (modes, piece grid, first exit) is :mod:`flutter_ros.integrate.compiled_segment`.
Slots: a trajectory's three region rows of the tables (below, inside, above the band).
"""

from __future__ import annotations

import math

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


@njit(cache=CACHE, inline="always")
def classify(x, dof, enabled, upper, lower, half_width, offset, a, affine, base):
    """Region slot of x (0 below, 1 inside, 2 above; 1 when the freeplay is disabled), with
    ExactStepper's rule on an edge: where the velocity points, else the outer region's acceleration."""
    if not enabled:
        return INSIDE_SLOT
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
        return ABOVE_SLOT if q >= offset else BELOW_SLOT
    inward = INSIDE_SLOT if half_width > 0 else 2 - edge
    if coord_rate != 0.0:
        return edge if outward * coord_rate > 0 else inward
    slot = base + edge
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
def table_step(step_matrix, step_offset, step_pieces, guard_sign, guard_edge, n_guards, slot, dof, x, out, tangent,
               v, v_work):
    """A step through the slot's table, out = M x + m0 (x(dt), then q, q' at the interior grid points):
    True (with ``tangent``, v advanced by Φ(dt); the caller copies ``out`` into x), or False if a guard may
    be crossed (``out`` then holds the grid :func:`table_first_segment` searches; v untouched)."""
    size = x.size
    n = size // 2
    pieces = step_pieces[slot]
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
def exact_step(step, x, slot, base, dof, enabled, upper, lower, half_width, offset, lam, w, winv, particular, a,
               affine, max_piece, guard_sign, guard_edge, n_guards, mode_weight, tangent, v, modes, coef, coef_v,
               increments, grid_q, grid_qd):
    """ExactStepper's switch-by-switch path over one step from x in ``slot``; returns (slot, switches)
    with x (and v) updated in place, switches = −1 past MAX_SWITCHES_PER_STEP (sliding).

    The piece grid of each segment is evaluated in closed form (as ExactStepper does: not the step
    table's values, which differ in the last bits), its end point kept for the propagation.

    The tables and the workspace come as separate arrays, not tuples: unpacking a tuple of arrays costs
    reference counting at every call (a third of a switch-free call's time)."""
    n = x.size // 2
    inc_re, inc_im, root_re, root_im = increments[0], increments[1], increments[2], increments[3]
    remaining = step
    switches = 0
    while remaining > 0:
        count = segment_modes(lam, w, winv, particular, mode_weight, slot, x, dof, modes, coef, tangent, v, coef_v)
        found = False
        landed = False
        tau = 0.0
        guard = 0
        end_known = False
        if enabled:
            pieces = segment_grid(modes, count, x[dof], x[n + dof], remaining, max_piece[slot], grid_q, grid_qd,
                                  inc_re, inc_im)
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
        new_slot = base + classify(x, dof, enabled, upper, lower, half_width, offset, a, affine, base)
        if tangent:
            apply_increments(coef_v, count, root_re, root_im, v)
            saltation(a, affine, slot, new_slot, x, dof, v)
        slot = new_slot
        switches += 1
        if switches > MAX_SWITCHES_PER_STEP:
            return slot, -1
    return slot, switches


@njit(cache=CACHE, inline="always")
def table_first_segment(step, x, slot, base, dof, upper, lower, half_width, offset, a, affine, guard_sign,
                        guard_edge, n_guards, tangent, v, count, modes, coef, coef_v, grid_q, grid_qd, root_re,
                        root_im, out, step_matrix, step_pieces, v_work):
    """The first segment of a table step whose guards may be crossed (the freeplay enabled), searched on the
    table's own grid, from the modal form of x (``count`` kept modes, :func:`segment_modes`).

    ``out`` holds the table step from x (x(dt), then q, q' at the interior grid points): the same grid
    :func:`exact_step` would evaluate in closed form, to the last bits. Without a crossing on it (a dip
    proven clear) the table's step is the step: x ← x(dt), v ← Φ(dt) v; returns (slot, 0.0, True).
    Otherwise x (and v) are landed on the edge of the first crossing and the new slot is returned with the
    time left of the step: (slot, remaining, False), for :func:`exact_step` to finish."""
    size = x.size
    n = size // 2
    pieces = step_pieces[slot]
    grid_q[0] = x[dof]
    grid_qd[0] = x[n + dof]
    for k in range(1, pieces):
        grid_q[k] = out[size + 2 * (k - 1)]
        grid_qd[k] = out[size + 2 * (k - 1) + 1]
    grid_q[pieces] = out[dof]
    grid_qd[pieces] = out[n + dof]
    found, tau, guard, landed = first_exit(modes, count, x[dof], x[n + dof], guard_sign, guard_edge, slot,
                                           n_guards[slot], step, pieces, grid_q, grid_qd, root_re, root_im)
    if not found:
        for r in range(size):
            x[r] = out[r]
        if tangent:
            table_tangent(step_matrix, slot, v, v_work)
        return slot, 0.0, True
    if not landed:
        mode_increments(modes, count, tau, root_re, root_im)
    apply_increments(coef, count, root_re, root_im, x)
    x[dof] = guard_edge[slot, guard]
    new_slot = base + classify(x, dof, True, upper, lower, half_width, offset, a, affine, base)
    if tangent:
        apply_increments(coef_v, count, root_re, root_im, v)
        saltation(a, affine, slot, new_slot, x, dof, v)
    return new_slot, step - tau, False
