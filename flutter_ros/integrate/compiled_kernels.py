"""numba kernels of the compiled batch stepper: ExactStepper's event loop, one trajectory per thread.

Every function works on plain arrays laid out by :mod:`flutter_ros.integrate.compiled` (one table
row per trajectory and region, a *slot*). The algorithm is :class:`~flutter_ros.integrate.exact.ExactStepper`'s,
step for step: a step of the table's length goes through the real transition matrix Φ(dt) and
the freeplay coordinate on its piece grid (pieces of at most an eighth of the fastest period);
when an edge distance falls below zero at a grid point, or approaches and recedes between two,
the step is redone in closed form (:mod:`flutter_ros.integrate.compiled_segment`): the crossing is
bracketed on the same grid, found by safeguarded Newton on the modal solution, and the state is
landed on the edge, any number of times per step. After a step
|ξ| beyond the divergence bound holds the step's start state.

The tangent vector (Lyapunov exponents) is carried by the same maps: Φ in a region, the
saltation matrix S = I + (f⁺ − f⁻) e_iᵀ / f⁻_i at a switch; at each output sample it is
renormalised and the log growth is accumulated into a streaming least-squares fit.

Inside the per-trajectory loop every array is a borrowed view (:func:`borrowed`): the helpers are
inlined, and numba's reference counting of the arrays bound to their arguments would otherwise be
tens of atomic operations per step on the shared tables' counters, contended between the threads.
"""

from __future__ import annotations

import math

from numba import njit, prange
from numba.core import cgutils
from numba.extending import intrinsic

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
#: columns of the per-trajectory Lyapunov accumulator (see :func:`lyapunov_sample`)
FIT_COUNT, FIT_T, FIT_T2, FIT_L, FIT_TL, FIT_T_FIRST, FIT_L_FIRST, FIT_T_LAST, FIT_L_LAST, FIT_TOTAL = range(10)
FIT_COLUMNS = 10
#: status codes per trajectory
RUNNING, DIVERGED, STUCK = 0, 1, 2


@intrinsic
def borrowed(typingctx, arr):
    """The array ``arr`` as a view without its reference count (a null meminfo), for the caller's lifetime.

    The kernels' arrays are shared by all threads (the tables) or views of shared blocks (the
    per-trajectory rows); every use numba binds to a new variable (the inlined helpers' arguments)
    increfs and decrefs their meminfo, an atomic operation on a cache line both threads write: tens per
    step. A borrowed view's reference counting is a test of a null pointer. The arrays it views are
    the kernel's arguments, alive until the kernel returns; a borrowed view must never be returned or stored."""
    def codegen(context, builder, signature, args):
        view = context.make_array(signature.args[0])(context, builder, value=args[0])
        view.meminfo = cgutils.get_null_value(view.meminfo.type)
        return view._getvalue()
    return arr(arr), codegen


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
    True, or False (``out`` then meaningless) if a guard may be crossed."""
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
        for r in range(size):
            acc = 0.0
            for col in range(size):
                acc += step_matrix[slot, r, col] * v[col]
            v_work[r] = acc
        for r in range(size):
            v[r] = v_work[r]
    return True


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
               inc_re, inc_im, grid_q, grid_qd):
    """ExactStepper's switch-by-switch path over one step from x in ``slot``; returns (slot, switches)
    with x (and v) updated in place, switches = −1 past MAX_SWITCHES_PER_STEP (sliding).

    The piece grid of each segment is evaluated in closed form (as ExactStepper does: not the step
    table's values, which differ in the last bits), its end point kept for the propagation.

    The tables and the workspace come as separate arrays, not tuples: unpacking a tuple of arrays costs
    reference counting at every call (a third of a switch-free call's time)."""
    n = x.size // 2
    remaining = step
    switches = 0
    while remaining > 0:
        count = segment_modes(lam, w, winv, particular, mode_weight, slot, x, dof, modes, coef, tangent, v, coef_v)
        found = False
        tau = 0.0
        guard = 0
        end_known = False
        if enabled:
            pieces = segment_grid(modes, count, x[dof], x[n + dof], remaining, max_piece[slot], grid_q, grid_qd,
                                  inc_re, inc_im)
            end_known = True
            found, tau, guard = first_exit(modes, count, x[dof], x[n + dof], guard_sign, guard_edge, slot,
                                           n_guards[slot], remaining, pieces, grid_q, grid_qd)
        if not found:
            if not end_known:
                mode_increments(modes, count, remaining, inc_re, inc_im)
            apply_increments(coef, count, inc_re, inc_im, x)
            if tangent:
                apply_increments(coef_v, count, inc_re, inc_im, v)
            break
        mode_increments(modes, count, tau, inc_re, inc_im)
        apply_increments(coef, count, inc_re, inc_im, x)
        x[dof] = guard_edge[slot, guard]
        remaining -= tau
        new_slot = base + classify(x, dof, enabled, upper, lower, half_width, offset, a, affine, base)
        if tangent:
            apply_increments(coef_v, count, inc_re, inc_im, v)
            saltation(a, affine, slot, new_slot, x, dof, v)
        slot = new_slot
        switches += 1
        if switches > MAX_SWITCHES_PER_STEP:
            return slot, -1
    return slot, switches


@njit(cache=CACHE, inline="always")
def lyapunov_sample(fit, j, t, log_growth, transient):
    """Add L(t) of trajectory j to its streaming least-squares fit (from ``transient`` on)."""
    if t < transient:
        return
    if fit[j, FIT_COUNT] == 0:
        fit[j, FIT_T_FIRST] = t
        fit[j, FIT_L_FIRST] = log_growth
    fit[j, FIT_COUNT] += 1
    fit[j, FIT_T] += t
    fit[j, FIT_T2] += t * t
    fit[j, FIT_L] += log_growth
    fit[j, FIT_TL] += t * log_growth
    fit[j, FIT_T_LAST] = t
    fit[j, FIT_L_LAST] = log_growth


@njit(cache=CACHE)
def advance_trajectory(j, dts, table_dt, every, record, states_out, x_all, slot_all, switch_count, status,
                       enabled_all, upper_all, lower_all, half_width_all, offset_all, dof, bound, tables,
                       step_matrix, step_offset, step_pieces, tangent, v_all, fit, transient, sample_times, workspace):
    """Trajectory j over the steps ``dts``: ExactStepper.step for each, recorded every ``every``."""
    # every array of the loop as a borrowed view (see :func:`borrowed`): no atomic reference counting per step
    lam, w, winv, particular, a, affine, max_piece, guard_sign, guard_edge, n_guards, mode_weight = tables
    lam, w, winv, particular, a = borrowed(lam), borrowed(w), borrowed(winv), borrowed(particular), borrowed(a)
    affine, max_piece, guard_sign, guard_edge = borrowed(affine), borrowed(max_piece), borrowed(guard_sign), \
        borrowed(guard_edge)
    n_guards, mode_weight = borrowed(n_guards), borrowed(mode_weight)
    step_matrix, step_offset, step_pieces = borrowed(step_matrix), borrowed(step_offset), borrowed(step_pieces)
    dts, fit, sample_times = borrowed(dts), borrowed(fit), borrowed(sample_times)
    slot_all, switch_count, status = borrowed(slot_all), borrowed(switch_count), borrowed(status)
    size = x_all.shape[1]
    modes_ws, coef_ws, coef_v_ws, inc_re_ws, inc_im_ws, grid_q_ws, grid_qd_ws, v_real_ws, out_ws, x_start_ws = \
        workspace
    modes, coef, coef_v = borrowed(modes_ws[j]), borrowed(coef_ws[j]), borrowed(coef_v_ws[j])
    inc_re, inc_im = borrowed(inc_re_ws[j]), borrowed(inc_im_ws[j])
    grid_q = borrowed(grid_q_ws[j])
    grid_qd = borrowed(grid_qd_ws[j])
    v_real = borrowed(v_real_ws[j])
    out = borrowed(out_ws[j])
    x_start = borrowed(x_start_ws[j])
    x = borrowed(x_all[j])
    v = borrowed(v_all[j])
    slot = slot_all[j]
    base = 3 * j
    enabled = enabled_all[j]
    upper, lower, half_width, offset = upper_all[j], lower_all[j], half_width_all[j], offset_all[j]
    total_switches = 0
    k_out = 0
    since_sample = 0
    traj_out = borrowed(states_out[j if record else 0])
    guards_here = n_guards[slot] if enabled else 0
    running = status[j] == RUNNING
    for k in range(dts.size):
        step = dts[k]
        if running and step > 0:
            done = False
            if step == table_dt:
                done = table_step(step_matrix, step_offset, step_pieces, guard_sign, guard_edge, guards_here, slot,
                                  dof, x, out, tangent, v, v_real)
                if done:
                    if out_of_bounds(out, size, bound):
                        # held at the step's start (x is untouched)
                        running = False
                        status[j] = DIVERGED
                        slot = base + classify(x, dof, enabled, upper, lower, half_width, offset, a, affine, base)
                        guards_here = n_guards[slot] if enabled else 0
                    else:
                        for r in range(size):
                            x[r] = out[r]
            if not done:
                for r in range(size):
                    x_start[r] = x[r]
                slot, switches = exact_step(step, x, slot, base, dof, enabled, upper, lower, half_width, offset,
                                            lam, w, winv, particular, a, affine, max_piece, guard_sign, guard_edge,
                                            n_guards, mode_weight, tangent, v, modes, coef, coef_v, inc_re, inc_im,
                                            grid_q, grid_qd)
                if switches < 0:
                    running = False
                    status[j] = STUCK
                    switches = 0
                    for r in range(size):
                        x[r] = x_start[r]
                elif out_of_bounds(x, size, bound):
                    running = False
                    status[j] = DIVERGED
                    for r in range(size):
                        x[r] = x_start[r]
                    slot = base + classify(x, dof, enabled, upper, lower, half_width, offset, a, affine, base)
                total_switches += switches
                guards_here = n_guards[slot] if enabled else 0
        since_sample += 1
        if record and since_sample == every:
            since_sample = 0
            k_out += 1
            for r in range(size):
                traj_out[k_out, r] = x[r]
            if tangent and running:
                norm = 0.0
                for r in range(size):
                    norm += v[r] * v[r]
                norm = math.sqrt(norm)
                if norm > 0:
                    for r in range(size):
                        v[r] /= norm
                    fit[j, FIT_TOTAL] += math.log(norm)
                lyapunov_sample(fit, j, sample_times[k_out], fit[j, FIT_TOTAL], transient)
    slot_all[j] = slot
    switch_count[j] += total_switches


@njit(cache=CACHE, parallel=True)
def advance_parallel(active, dts, table_dt, every, record, states_out, x_all, slot_all, switch_count, status,
                     enabled_all, upper_all, lower_all, half_width_all, offset_all, dof, bound, tables,
                     step_matrix, step_offset, step_pieces, tangent, v_all, fit, transient, sample_times, workspace):
    """:func:`advance_trajectory` for every trajectory in ``active``, one per thread."""
    for m in prange(active.size):
        advance_trajectory(active[m], dts, table_dt, every, record, states_out, x_all, slot_all, switch_count,
                           status, enabled_all, upper_all, lower_all, half_width_all, offset_all, dof, bound,
                           tables, step_matrix, step_offset, step_pieces, tangent, v_all, fit, transient, sample_times,
                           workspace)


@njit(cache=CACHE)
def advance_serial(active, dts, table_dt, every, record, states_out, x_all, slot_all, switch_count, status,
                   enabled_all, upper_all, lower_all, half_width_all, offset_all, dof, bound, tables,
                   step_matrix, step_offset, step_pieces, tangent, v_all, fit, transient, sample_times, workspace):
    """:func:`advance_trajectory` for every trajectory in ``active``, in this thread."""
    for m in range(active.size):
        advance_trajectory(active[m], dts, table_dt, every, record, states_out, x_all, slot_all, switch_count,
                           status, enabled_all, upper_all, lower_all, half_width_all, offset_all, dof, bound,
                           tables, step_matrix, step_offset, step_pieces, tangent, v_all, fit, transient, sample_times,
                           workspace)
