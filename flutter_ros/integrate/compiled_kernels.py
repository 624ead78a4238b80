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

The kernels take records (:class:`RunPlan`, :class:`Trajectories`,
:class:`~flutter_ros.integrate.compiled_step.Bands`, the
:class:`~flutter_ros.integrate.region_tables.RegionTables` and
:class:`~flutter_ros.integrate.region_tables.TransitionTables`), and the per-trajectory loop is cut into its
steps: :func:`block_views` (the trajectory's working arrays), one step — :func:`table_taken` after a table step,
else the switch-by-switch path and :func:`switching_done` (the sliding and divergence holds) —, and
:func:`record_sample` (an output sample, the tangent's renormalisation and the Lyapunov fit), around
:func:`advance_trajectory`.

Inside the per-trajectory loop every array is a borrowed view (:func:`borrowed`): the helpers are
inlined, and numba's reference counting of the arrays bound to their arguments would otherwise be
tens of atomic operations per step on the shared tables' counters, contended between the threads.
The trajectory's own working arrays (state, tangent, table output, grid, modes, fit row) live in one
block of its own (a cache-line-aligned row kept by the stepper between calls), copied in and out.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit, prange
from numba.core import cgutils
from numba.extending import intrinsic

from flutter_ros.integrate import batch_base
from flutter_ros.integrate.batch_base import DIVERGED, FIT_COLUMNS, FIT_TOTAL, RUNNING, STUCK
from flutter_ros.integrate.compiled_segment import segment_modes
from flutter_ros.integrate.compiled_step import (
    Band,
    Bands,
    Workspace,
    classify,
    exact_step,
    out_of_bounds,
    table_first_segment,
    table_step,
)
from flutter_ros.integrate.jit_cache import CACHE
from flutter_ros.integrate.region_tables import RegionTables, TransitionTables

#: LLVM's floating-point licences for the per-trajectory loop (its helpers are inlined into it)
FASTMATH = {"contract", "reassoc", "arcp"}


class RunPlan(NamedTuple):
    """What a run asks of every trajectory."""

    dts: np.ndarray  #: (N,) step lengths [t̂]
    every: int  #: record the states every this many steps
    record: bool  #: record at all (False for a single step())
    states: np.ndarray  #: (B, N_out + 1, 2n) the recorded states, trajectory-major ((1, 1, 2n) when not recording)
    tangent: bool  #: carry the tangent vectors
    transient: float  #: fit the Lyapunov exponent from this sample time on (−inf: from the start)
    sample_times: np.ndarray  #: (N_out + 1,) the output samples' times [t̂ after the run's start]


class Trajectories(NamedTuple):
    """The per-trajectory state the kernels read and write, and each trajectory's working block."""

    x: np.ndarray  #: (B, 2n) states
    slot: np.ndarray  #: (B,) int64 region slots
    switch_count: np.ndarray  #: (B,) int64 switches so far
    status: np.ndarray  #: (B,) int64 RUNNING, DIVERGED, STUCK
    v: np.ndarray  #: (B, 2n) tangent vectors
    fit: np.ndarray  #: (B, FIT_COLUMNS) Lyapunov accumulators
    blocks: np.ndarray  #: (B, L) working blocks (:func:`block_length`)
    grid_cap: int  #: piece-grid points a block holds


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


@njit(cache=CACHE, inline="always")
def borrowed_tables(tables):
    """The region tables as borrowed views (:func:`borrowed`)."""
    return RegionTables(borrowed(tables.lam), borrowed(tables.w), borrowed(tables.winv), borrowed(tables.particular),
                        borrowed(tables.a), borrowed(tables.affine), borrowed(tables.max_piece),
                        borrowed(tables.guard_sign), borrowed(tables.guard_edge), borrowed(tables.n_guards),
                        borrowed(tables.mode_weight), borrowed(tables.slot_modal))


@njit(cache=CACHE, inline="always")
def block_views(blocks, j, size, rows, grid_cap):
    """Trajectory j's working arrays as borrowed views of its block (inlined: they live in the caller's frame).

    The block holds x, v, the step start, the tangent scratch, the table output, the piece grid q/q',
    Re/Im(e^{λτ} − 1) at a segment's end and at a crossing, the modes, the Lyapunov fit row, then C and
    C_v (complex)."""
    n_real = real_length(size, rows, grid_cap)
    scratch = borrowed(blocks[j])
    o = 0
    x = borrowed(scratch[o:o + size])
    o += size
    v = borrowed(scratch[o:o + size])
    o += size
    x_start = borrowed(scratch[o:o + size])
    o += size
    v_work = borrowed(scratch[o:o + size])
    o += size
    out = borrowed(scratch[o:o + rows])
    o += rows
    grid_q = borrowed(scratch[o:o + grid_cap])
    o += grid_cap
    grid_qd = borrowed(scratch[o:o + grid_cap])
    o += grid_cap
    increments = borrowed(scratch[o:o + 4 * size].reshape((4, size)))
    o += 4 * size
    modes = borrowed(scratch[o:o + 8 * size].reshape((8, size)))
    o += 8 * size
    fit_row = borrowed(scratch[o:o + FIT_COLUMNS].reshape((1, FIT_COLUMNS)))
    cplx = scratch[n_real:].view(np.complex128)
    coef = borrowed(cplx[:size * size].reshape((size, size)))
    coef_v = borrowed(cplx[size * size:2 * size * size].reshape((size, size)))
    return Workspace(x, v, x_start, v_work, out, grid_q, grid_qd, increments, modes, fit_row, coef, coef_v)


@njit(cache=CACHE, inline="always")
def table_taken(slot, band, tables, work, bound):
    """After a table step that crossed no guard (``work.out`` holds x(dt)): x ← x(dt), or past the bound the
    step's start is held (x untouched). Returns (slot, status)."""
    x, out = work.x, work.out
    size = x.size
    if out_of_bounds(out, size, bound):
        return band.base + classify(x, band, tables.a, tables.affine), DIVERGED
    for r in range(size):
        x[r] = out[r]
    return slot, RUNNING


@njit(cache=CACHE, inline="always")
def switching_done(slot, switches, band, tables, work, bound):
    """After the switch-by-switch path (``switches`` −1: it slid on an edge): the step's start restored when it
    slid (STUCK) or ended past the bound (DIVERGED, region re-classified). Returns (slot, status, switches)."""
    x, x_start = work.x, work.x_start
    size = x.size
    if switches < 0:
        for r in range(size):
            x[r] = x_start[r]
        return slot, STUCK, 0
    if out_of_bounds(x, size, bound):
        for r in range(size):
            x[r] = x_start[r]
        return band.base + classify(x, band, tables.a, tables.affine), DIVERGED, switches
    return slot, RUNNING, switches


@njit(cache=CACHE, inline="always")
def record_sample(states, k_out, work, renormalize, sample_time, transient):
    """Output sample ``k_out``: the state into ``states``; with ``renormalize`` (a running trajectory carrying
    its tangent) the tangent vector back to unit length and L(t) into the Lyapunov fit."""
    x, v, fit_row = work.x, work.v, work.fit_row
    size = x.size
    for r in range(size):
        states[k_out, r] = x[r]
    if renormalize:
        norm = 0.0
        for r in range(size):
            norm += v[r] * v[r]
        norm = math.sqrt(norm)
        if norm > 0:
            for r in range(size):
                v[r] /= norm
            fit_row[0, FIT_TOTAL] += math.log(norm)
        lyapunov_sample(fit_row, 0, sample_time, fit_row[0, FIT_TOTAL], transient)


@njit(cache=CACHE, fastmath=FASTMATH)
def advance_trajectory(j, plan, trajectories, bands, tables, steps):
    """Trajectory j over the steps ``plan.dts``: ExactStepper.step for each, recorded every ``plan.every``."""
    # every array of the loop as a borrowed view (see :func:`borrowed`): no atomic reference counting per step
    tables = borrowed_tables(tables)
    steps = TransitionTables(borrowed(steps.matrix), borrowed(steps.offset), borrowed(steps.pieces), steps.dt)
    dts, sample_times = borrowed(plan.dts), borrowed(plan.sample_times)
    slot_all, switch_count = borrowed(trajectories.slot), borrowed(trajectories.switch_count)
    status, fit = borrowed(trajectories.status), borrowed(trajectories.fit)
    x_home, v_home = borrowed(trajectories.x[j]), borrowed(trajectories.v[j])
    size = x_home.size
    work = block_views(trajectories.blocks, j, size, steps.matrix.shape[1], trajectories.grid_cap)
    x, v, fit_row = work.x, work.v, work.fit_row
    for r in range(size):
        x[r] = x_home[r]
        v[r] = v_home[r]
    for c in range(FIT_COLUMNS):
        fit_row[0, c] = fit[j, c]
    band = Band(3 * j, bands.dof, bands.enabled[j], bands.upper[j], bands.lower[j], bands.half_width[j],
                bands.offset[j])
    slot = slot_all[j]
    total_switches = 0
    k_out = 0
    since_sample = 0
    traj_out = borrowed(plan.states[j if plan.record else 0])
    running = status[j] == RUNNING
    # one step is ExactStepper.step: the transition table when the step has its length and no guard can be
    # crossed on its grid; else the table grid's first segment and the switch-by-switch closed form; past the
    # bound the step's start is held. The switching path is written here, not in a helper of its own: numba's
    # inliner processes the inlined code again at every level of inlining (a helper around exact_step cost
    # ~40 s more of cold compilation, measured)
    for k in range(dts.size):
        step = dts[k]
        if running and step > 0:
            switches = 0
            if step == steps.dt and table_step(steps, tables.guard_sign, tables.guard_edge, tables.n_guards[slot],
                                                slot, band.dof, x, work.out, plan.tangent, v, work.v_work):
                slot, code = table_taken(slot, band, tables, work, bands.bound)
            else:
                for r in range(size):
                    work.x_start[r] = x[r]
                remaining = step
                finished = False
                if step == steps.dt and band.enabled:
                    # the table's grid flagged a possible crossing: its first segment is searched on that grid
                    count = segment_modes(tables.lam, tables.w, tables.winv, tables.particular, tables.mode_weight,
                                          slot, x, band.dof, work.modes, work.coef, plan.tangent, v, work.coef_v)
                    slot, remaining, finished = table_first_segment(step, slot, band, tables, steps, plan.tangent,
                                                                    count, work)
                    switches = 0 if finished else 1
                if not finished:
                    slot, more = exact_step(remaining, slot, band, tables, plan.tangent, work)
                    switches = -1 if more < 0 else switches + more
                slot, code, switches = switching_done(slot, switches, band, tables, work, bands.bound)
            if code != RUNNING:
                running = False
                status[j] = code
            total_switches += switches
        since_sample += 1
        if plan.record and since_sample == plan.every:
            since_sample = 0
            k_out += 1
            record_sample(traj_out, k_out, work, plan.tangent and running, sample_times[k_out], plan.transient)
    slot_all[j] = slot
    switch_count[j] += total_switches
    for r in range(size):
        x_home[r] = x[r]
        v_home[r] = v[r]
    for c in range(FIT_COLUMNS):
        fit[j, c] = fit_row[0, c]


@njit(cache=CACHE, parallel=True)
def advance_parallel(active, plan, trajectories, bands, tables, steps):
    """:func:`advance_trajectory` for every trajectory in ``active``, one per thread (the records come as plain
    tuples of their fields: see :func:`advance_serial`)."""
    plan, trajectories, bands = RunPlan(*plan), Trajectories(*trajectories), Bands(*bands)
    tables, steps = RegionTables(*tables), TransitionTables(*steps)
    for m in prange(active.size):
        advance_trajectory(active[m], plan, trajectories, bands, tables, steps)


@njit(cache=CACHE)
def advance_serial(active, plan, trajectories, bands, tables, steps):
    """:func:`advance_trajectory` for every trajectory in ``active``, in this thread.

    The records (:class:`RunPlan`, :class:`Trajectories`, ``Bands``, ``RegionTables``, ``TransitionTables``)
    come as plain tuples of their fields and are rebuilt here: numba's dispatcher types a plain tuple faster
    than a named one (about 0.2 µs per array field, measured: 6 µs a call for these, which a step() per tick
    pays)."""
    plan, trajectories, bands = RunPlan(*plan), Trajectories(*trajectories), Bands(*bands)
    tables, steps = RegionTables(*tables), TransitionTables(*steps)
    for m in range(active.size):
        advance_trajectory(active[m], plan, trajectories, bands, tables, steps)
