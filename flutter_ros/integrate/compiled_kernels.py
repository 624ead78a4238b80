"""numba kernels of the compiled batch stepper: ExactStepper's event loop, one trajectory per thread.

Every function works on plain arrays laid out by :mod:`flutter_ros.integrate.compiled` (one table
row per trajectory and region, a *slot*). The algorithm is :class:`~flutter_ros.integrate.exact.ExactStepper`'s,
step for step: a step of the table's length goes through the real transition matrix Φ(dt) and
the freeplay coordinate on its piece grid (pieces of at most an eighth of the fastest period);
when an edge distance falls below zero at a grid point, or approaches and recedes between two,
the first crossing is searched on that same grid (:func:`table_first_segment`: the table step is
kept when the search finds none, a dip proven clear), found by safeguarded Newton on the modal
solution (:mod:`flutter_ros.integrate.compiled_segment`), and the state is landed on the edge; the
rest of the step is ExactStepper's closed form, switch by switch, any number of times per step.
After a step |ξ| beyond the divergence bound holds the step's start state.

The per-trajectory loop is compiled with LLVM's licences to contract a multiply and an add into one
fused operation, to reassociate sums and to multiply by a reciprocal (:data:`FASTMATH`; ~8 % of a
response map's time, measured A/B): each changes a result by round-off only. Not granted: assuming no
NaN or infinity (the divergence and sliding checks test for them) nor flushing subnormals.

The tangent vector (Lyapunov exponents) is carried by the same maps: Φ in a region, the
saltation matrix S = I + (f⁺ − f⁻) e_iᵀ / f⁻_i at a switch; at each output sample it is
renormalised and the log growth is accumulated into a streaming least-squares fit.

Inside the per-trajectory loop every array is a borrowed view (:func:`borrowed`): the helpers are
inlined, and numba's reference counting of the arrays bound to their arguments would otherwise be
tens of atomic operations per step on the shared tables' counters, contended between the threads.
The trajectory's own working arrays (state, tangent, table output, grid, modes, fit row) live in one
block of its own (a cache-line-aligned row kept by the stepper between calls), copied in and out.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange
from numba.core import cgutils
from numba.extending import intrinsic

from flutter_ros.integrate import batch_base
from flutter_ros.integrate.batch_base import DIVERGED, FIT_COLUMNS, FIT_TOTAL, RUNNING, STUCK
from flutter_ros.integrate.compiled_segment import segment_modes
from flutter_ros.integrate.compiled_step import (
    classify,
    exact_step,
    out_of_bounds,
    table_first_segment,
    table_step,
)
from flutter_ros.integrate.jit_cache import CACHE

#: LLVM's floating-point licences for the per-trajectory loop (its helpers are inlined into it)
FASTMATH = {"contract", "reassoc", "arcp"}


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


@njit(cache=CACHE)
def real_length(size, rows, grid_cap):
    """Real entries at the head of a trajectory's block (an even count: the complex part follows)."""
    n_real = 4 * size + rows + 2 * grid_cap + 4 * size + 8 * size + FIT_COLUMNS
    return n_real + n_real % 2


@njit(cache=CACHE)
def block_length(size, rows, grid_cap):
    """Length (float64 entries) of a trajectory's working block for a state of ``size`` entries, a table of
    ``rows`` rows and a piece grid of ``grid_cap`` points, rounded up to whole 64-byte cache lines: the
    blocks of trajectories j and j + 1, which the two threads write at the same time (interleaved order),
    never share a line."""
    length = real_length(size, rows, grid_cap) + 4 * size * size
    return length + (-length) % 8


#: L(t) of trajectory j into its streaming least-squares fit (the batch base's function, compiled)
lyapunov_sample = njit(cache=CACHE, inline="always")(batch_base.lyapunov_sample)


@njit(cache=CACHE, fastmath=FASTMATH)
def advance_trajectory(j, dts, table_dt, every, record, states_out, x_all, slot_all, switch_count, status,
                       enabled_all, upper_all, lower_all, half_width_all, offset_all, dof, bound, tables,
                       step_matrix, step_offset, step_pieces, tangent, v_all, fit, transient, sample_times, scratch_all,
                       grid_cap):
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
    # the trajectory's working state in its own block (a row of ``scratch_all``, :func:`block_length`),
    # copied in and out: x, v, the step start, the tangent scratch, the table output, the piece grid q/q',
    # Re/Im(e^{λτ} − 1) at a segment's end and at a crossing, the modes, the Lyapunov fit row, then C and C_v (complex)
    rows = step_matrix.shape[1]
    n_real = real_length(size, rows, grid_cap)
    scratch = borrowed(scratch_all[j])
    o = 0
    x = borrowed(scratch[o:o + size])
    o += size
    v = borrowed(scratch[o:o + size])
    o += size
    x_start = borrowed(scratch[o:o + size])
    o += size
    v_real = borrowed(scratch[o:o + size])
    o += size
    out = borrowed(scratch[o:o + rows])
    o += rows
    grid_q = borrowed(scratch[o:o + grid_cap])
    o += grid_cap
    grid_qd = borrowed(scratch[o:o + grid_cap])
    o += grid_cap
    increments = borrowed(scratch[o:o + 4 * size].reshape((4, size)))
    root_re = borrowed(increments[2])
    root_im = borrowed(increments[3])
    o += 4 * size
    modes = borrowed(scratch[o:o + 8 * size].reshape((8, size)))
    o += 8 * size
    fit_row = borrowed(scratch[o:o + FIT_COLUMNS].reshape((1, FIT_COLUMNS)))
    cplx = scratch[n_real:].view(np.complex128)
    coef = borrowed(cplx[:size * size].reshape((size, size)))
    coef_v = borrowed(cplx[size * size:2 * size * size].reshape((size, size)))
    x_home = borrowed(x_all[j])
    v_home = borrowed(v_all[j])
    for r in range(size):
        x[r] = x_home[r]
        v[r] = v_home[r]
    for c in range(FIT_COLUMNS):
        fit_row[0, c] = fit[j, c]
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
                remaining = step
                switches = 0
                finished = False
                if step == table_dt and enabled:
                    # the table's grid flagged a possible crossing: its first segment is searched on that grid
                    count = segment_modes(lam, w, winv, particular, mode_weight, slot, x, dof, modes, coef, tangent,
                                          v, coef_v)
                    slot, remaining, finished = table_first_segment(
                        step, x, slot, base, dof, upper, lower, half_width, offset, a, affine, guard_sign, guard_edge,
                        n_guards, tangent, v, count, modes, coef, coef_v, grid_q, grid_qd, root_re, root_im, out,
                        step_matrix, step_pieces, v_real)
                    switches = 0 if finished else 1
                if not finished:
                    slot, more = exact_step(remaining, x, slot, base, dof, enabled, upper, lower, half_width, offset,
                                            lam, w, winv, particular, a, affine, max_piece, guard_sign, guard_edge,
                                            n_guards, mode_weight, tangent, v, modes, coef, coef_v, increments,
                                            grid_q, grid_qd)
                    switches = -1 if more < 0 else switches + more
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
                    fit_row[0, FIT_TOTAL] += math.log(norm)
                lyapunov_sample(fit_row, 0, sample_times[k_out], fit_row[0, FIT_TOTAL], transient)
    slot_all[j] = slot
    switch_count[j] += total_switches
    for r in range(size):
        x_home[r] = x[r]
        v_home[r] = v[r]
    for c in range(FIT_COLUMNS):
        fit[j, c] = fit_row[0, c]


@njit(cache=CACHE, parallel=True)
def advance_parallel(active, dts, table_dt, every, record, states_out, x_all, slot_all, switch_count, status,
                     enabled_all, upper_all, lower_all, half_width_all, offset_all, dof, bound, tables,
                     step_matrix, step_offset, step_pieces, tangent, v_all, fit, transient, sample_times, scratch_all,
                     grid_cap):
    """:func:`advance_trajectory` for every trajectory in ``active``, one per thread."""
    for m in prange(active.size):
        advance_trajectory(active[m], dts, table_dt, every, record, states_out, x_all, slot_all, switch_count,
                           status, enabled_all, upper_all, lower_all, half_width_all, offset_all, dof, bound,
                           tables, step_matrix, step_offset, step_pieces, tangent, v_all, fit, transient, sample_times,
                           scratch_all, grid_cap)


@njit(cache=CACHE)
def advance_serial(active, dts, table_dt, every, record, states_out, x_all, slot_all, switch_count, status,
                   enabled_all, upper_all, lower_all, half_width_all, offset_all, dof, bound, tables,
                   step_matrix, step_offset, step_pieces, tangent, v_all, fit, transient, sample_times, scratch_all,
                   grid_cap):
    """:func:`advance_trajectory` for every trajectory in ``active``, in this thread."""
    for m in range(active.size):
        advance_trajectory(active[m], dts, table_dt, every, record, states_out, x_all, slot_all, switch_count,
                           status, enabled_all, upper_all, lower_all, half_width_all, offset_all, dof, bound,
                           tables, step_matrix, step_offset, step_pieces, tangent, v_all, fit, transient, sample_times,
                           scratch_all, grid_cap)
