"""numba kernels of the compiled batch stepper: ExactStepper's event loop, one trajectory per thread.

Every function works on plain arrays laid out by :mod:`flutter_ros.integrate.compiled` (one table
row per trajectory and region, a *slot*). The algorithm is :class:`~flutter_ros.integrate.exact.ExactStepper`'s,
step for step: a step of the table's length goes through the real transition matrix Φ(dt) and
the freeplay coordinate on its piece grid (pieces of at most an eighth of the fastest period);
when an edge distance falls below zero at a grid point, or approaches and recedes between two,
the step is redone in closed form: the freeplay coordinate of the modal solution
x_i(τ) = x_i(0) + Σ_k c_k (e^{λ_k τ} − 1) is written with real expm1/cos/sin around the exact
initial values, the crossing is bracketed on the same grid, found by safeguarded Newton (started
at the root of the cubic Hermite interpolant), and the state is landed on the edge, any number
of times per step. After a step |ξ| beyond the divergence bound holds the step's start state.

The tangent vector (Lyapunov exponents) is carried by the same maps: Φ in a region, the
saltation matrix S = I + (f⁺ − f⁻) e_iᵀ / f⁻_i at a switch; at each output sample it is
renormalised and the log growth is accumulated into a streaming least-squares fit.
"""

from __future__ import annotations

import math

from numba import njit, prange

from flutter_ros.integrate.jit_cache import CACHE

BELOW_SLOT, INSIDE_SLOT, ABOVE_SLOT = 0, 1, 2
MAX_SWITCHES_PER_STEP = 100_000
NEWTON_ITERATIONS = 100
#: columns of the per-trajectory Lyapunov accumulator (see :func:`lyapunov_sample`)
FIT_COUNT, FIT_T, FIT_T2, FIT_L, FIT_TL, FIT_T_FIRST, FIT_L_FIRST, FIT_T_LAST, FIT_L_LAST, FIT_TOTAL = range(10)
FIT_COLUMNS = 10
#: status codes per trajectory
RUNNING, DIVERGED, STUCK = 0, 1, 2


@njit(cache=CACHE)
def segment_modes(lam, w, winv, particular, mode_weight, slot, x, dof, modes, coef, z, tangent, v, coef_v):
    """Modal form of the trajectory from ``x`` in ``slot``: x(τ) = x + Σ_k Re(C_rk (e^{λ_k τ} − 1)) with
    C_rk = w_k W_rk z_k, z = W⁻¹(x − x_p), into ``coef`` (2n, 2n) and, for the freeplay row i, per kept
    mode (Re λ, Im λ, Re C_ik, Im C_ik, Re λC_ik, Im λC_ik, Re λ²C_ik, Im λ²C_ik) into ``modes`` (8, 2n);
    with ``tangent`` the same for the tangent vector v (no particular solution) into ``coef_v``.

    Of a complex-conjugate pair only one mode is kept, with weight w_k = 2 (the pair's contributions to
    the real solution are conjugate); returns the number of kept modes."""
    size = x.size
    for k in range(size):
        acc = 0j
        for col in range(size):
            acc += winv[slot, k, col] * (x[col] - particular[slot, col])
        z[k] = acc
    count = 0
    for k in range(size):
        weight = mode_weight[slot, k]
        if weight == 0.0:
            continue
        for r in range(size):
            coef[r, count] = weight * w[slot, r, k] * z[k]
        rate = lam[slot, k]
        c = coef[dof, count]
        rate_coef = rate * c
        curvature_coef = rate * rate_coef
        modes[0, count] = rate.real
        modes[1, count] = rate.imag
        modes[2, count] = c.real
        modes[3, count] = c.imag
        modes[4, count] = rate_coef.real
        modes[5, count] = rate_coef.imag
        modes[6, count] = curvature_coef.real
        modes[7, count] = curvature_coef.imag
        count += 1
    if tangent:
        for k in range(size):
            acc = 0j
            for col in range(size):
                acc += winv[slot, k, col] * v[col]
            z[k] = acc
        kept = 0
        for k in range(size):
            weight = mode_weight[slot, k]
            if weight == 0.0:
                continue
            for r in range(size):
                coef_v[r, kept] = weight * w[slot, r, k] * z[k]
            kept += 1
    return count


@njit(cache=CACHE)
def mode_increments(modes, count, tau, inc_re, inc_im):
    """e^{λ_k τ} − 1 per kept mode = expm1(στ)·cos ωτ + (cos ωτ − 1) + i e^{στ} sin ωτ, with
    cos ωτ − 1 = −2 sin²(ωτ/2) (accurate for small τ)."""
    for k in range(count):
        growth_m1 = math.expm1(modes[0, k] * tau)
        half = 0.5 * modes[1, k] * tau
        half_sin = math.sin(half)
        cos_m1 = -2.0 * half_sin * half_sin
        inc_re[k] = growth_m1 * (1.0 + cos_m1) + cos_m1
        inc_im[k] = (growth_m1 + 1.0) * 2.0 * half_sin * math.cos(half)


@njit(cache=CACHE)
def apply_increments(coef, count, inc_re, inc_im, x):
    """x_r += Σ_k Re(C_rk (e^{λ_k τ} − 1)) in place (x holds the segment's start)."""
    for r in range(x.size):
        acc = 0.0
        for k in range(count):
            acc += coef[r, k].real * inc_re[k] - coef[r, k].imag * inc_im[k]
        x[r] += acc


@njit(cache=CACHE)
def segment_component(modes, count, coord0, rate0, tau):
    """x_i, x_i', x_i'' at τ: e^{λτ} − 1 = expm1(στ)·cos ωτ + (cos ωτ − 1) + i e^{στ} sin ωτ."""
    value = 0.0
    rate = 0.0
    curvature = 0.0
    for k in range(count):
        growth_m1 = math.expm1(modes[0, k] * tau)
        half = 0.5 * modes[1, k] * tau
        half_sin = math.sin(half)
        cos_m1 = -2.0 * half_sin * half_sin
        sine = 2.0 * half_sin * math.cos(half)
        real_part = growth_m1 * (1.0 + cos_m1) + cos_m1
        imag_part = (growth_m1 + 1.0) * sine
        value += modes[2, k] * real_part - modes[3, k] * imag_part
        rate += modes[4, k] * real_part - modes[5, k] * imag_part
        curvature += modes[6, k] * (real_part + 1.0) - modes[7, k] * imag_part
    return coord0 + value, rate0 + rate, curvature


@njit(cache=CACHE)
def hermite_start(dist0, dist1, slope0, slope1):
    """Root u in (0, 1) of the cubic Hermite interpolant with p(0) = h0 > 0 > p(1) = h1, slopes d0, d1."""
    a = 2.0 * dist0 + slope0 - 2.0 * dist1 + slope1
    b = -3.0 * dist0 - 2.0 * slope0 + 3.0 * dist1 - slope1
    u = dist0 / (dist0 - dist1)
    for _ in range(4):
        slope = (3.0 * a * u + 2.0 * b) * u + slope0
        if slope == 0.0:
            break
        u = min(1.0, max(0.0, u - (((a * u + b) * u + slope0) * u + dist0) / slope))
    return u if math.isfinite(u) else 1.0


@njit(cache=CACHE)
def guard_value(modes, count, coord0, rate0, sign, edge, t, derivative):
    value, rate, curvature = segment_component(modes, count, coord0, rate0, t)
    if derivative:
        return sign * rate, sign * curvature
    return sign * (value - edge), sign * rate


@njit(cache=CACHE)
def safeguarded_root(modes, count, coord0, rate0, sign, edge, low, high, derivative, start):
    """Safeguarded Newton on h = sign·(x_i − edge) (or on h') in [lo, hi], from ``start`` if inside."""
    low_side = -1.0 if derivative else 1.0
    t = start if low < start < high else high
    value_t, slope_t = guard_value(modes, count, coord0, rate0, sign, edge, t, derivative)
    for _ in range(NEWTON_ITERATIONS):
        if value_t == 0.0:
            return t
        if low_side * value_t > 0:
            low = t
        else:
            high = t
        t_new = t - value_t / slope_t if slope_t != 0.0 else 0.5 * (low + high)
        if not (low < t_new < high):
            t_new = 0.5 * (low + high)
        if abs(t_new - t) <= 4e-16 * max(1.0, abs(t)) or high - low <= 4e-16 * max(1.0, high):
            return t_new
        t = t_new
        value_t, slope_t = guard_value(modes, count, coord0, rate0, sign, edge, t, derivative)
    return t


@njit(cache=CACHE)
def first_exit(modes, count, coord0, rate0, guard_sign, guard_edge, slot, n_guards, horizon, max_piece, grid_q,
               grid_qd):
    """Earliest τ in (0, horizon] at which a guard's h = sign·(x_i − edge) < 0: (found, τ, guard)."""
    pieces = 1
    if math.isfinite(max_piece):
        pieces = max(1, int(math.ceil(horizon / max_piece)))
    piece = horizon / pieces
    for k in range(pieces + 1):
        grid_t = horizon if k == pieces else k * piece
        grid_q[k], grid_qd[k], _ = segment_component(modes, count, coord0, rate0, grid_t)
    found = False
    best = math.inf
    best_guard = 0
    for g in range(n_guards):
        sign = guard_sign[slot, g]
        edge = guard_edge[slot, g]
        for k in range(pieces):
            low = k * piece
            high = horizon if k + 1 == pieces else (k + 1) * piece
            if found and low >= best:
                break
            dist_low = sign * (grid_q[k] - edge)
            dist_high = sign * (grid_q[k + 1] - edge)
            dist_rate_low = sign * grid_qd[k]
            dist_rate_high = sign * grid_qd[k + 1]
            if dist_high < 0:
                start = -1.0
                if dist_low > 1e-9 * (abs(dist_high) + abs(dist_rate_low) * (high - low)):
                    width = high - low
                    start = low + width * hermite_start(dist_low, dist_high, dist_rate_low * width,
                                                        dist_rate_high * width)
                tau = safeguarded_root(modes, count, coord0, rate0, sign, edge, low, high, False, start)
            elif dist_rate_low < 0 < dist_rate_high:
                t_min = safeguarded_root(modes, count, coord0, rate0, sign, edge, low, high, True, -1.0)
                value, _, _ = segment_component(modes, count, coord0, rate0, t_min)
                if sign * (value - edge) >= 0:
                    continue
                tau = safeguarded_root(modes, count, coord0, rate0, sign, edge, low, t_min, False, -1.0)
            else:
                continue
            if not found or tau < best:
                found = True
                best = tau
                best_guard = g
            break
    return found, best, best_guard


@njit(cache=CACHE)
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


@njit(cache=CACHE)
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


@njit(cache=CACHE)
def table_step(step_matrix, step_offset, step_pieces, guard_sign, guard_edge, n_guards, slot, dof, x, out, tangent,
               v, v_work):
    """A step through the slot's table, out = M x + m0 (x(dt), then q, q' at the interior grid points):
    True, or False (``out`` then meaningless) if a guard may be crossed."""
    size = x.size
    n = size // 2
    pieces = step_pieces[slot]
    rows = size + 2 * (pieces - 1)
    matrix = step_matrix[slot]
    offset = step_offset[slot]
    for r in range(rows):
        acc = offset[r]
        for col in range(size):
            acc += matrix[r, col] * x[col]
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
                acc += matrix[r, col] * v[col]
            v_work[r] = acc
        for r in range(size):
            v[r] = v_work[r]
    return True


@njit(cache=CACHE)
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


@njit(cache=CACHE)
def exact_step(step, x, slot, base, dof, enabled, upper, lower, half_width, offset, tables, tangent, v, work):
    """ExactStepper's switch-by-switch path over one step from x in ``slot``; returns (slot, switches)
    with x (and v) updated in place, switches = −1 past MAX_SWITCHES_PER_STEP (sliding)."""
    lam, w, winv, particular, a, affine, max_piece, guard_sign, guard_edge, n_guards, mode_weight = tables
    modes, coef, coef_v, z, inc_re, inc_im, grid_q, grid_qd = work
    n = x.size // 2
    remaining = step
    switches = 0
    while remaining > 0:
        count = segment_modes(lam, w, winv, particular, mode_weight, slot, x, dof, modes, coef, z, tangent, v, coef_v)
        found = False
        tau = 0.0
        guard = 0
        if enabled:
            found, tau, guard = first_exit(modes, count, x[dof], x[n + dof], guard_sign, guard_edge, slot,
                                           n_guards[slot], remaining, max_piece[slot], grid_q, grid_qd)
        if not found:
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


@njit(cache=CACHE)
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
    lam, w, winv, particular, a, affine, max_piece, guard_sign, guard_edge, n_guards, mode_weight = tables
    size = x_all.shape[1]
    modes_ws, coef_ws, coef_v_ws, z_ws, inc_re_ws, inc_im_ws, grid_q_ws, grid_qd_ws, v_real_ws, out_ws, x_start_ws = \
        workspace
    work = (modes_ws[j], coef_ws[j], coef_v_ws[j], z_ws[j], inc_re_ws[j], inc_im_ws[j], grid_q_ws[j], grid_qd_ws[j])
    v_real = v_real_ws[j]
    out = out_ws[j]
    x_start = x_start_ws[j]
    x = x_all[j]
    v = v_all[j]
    slot = slot_all[j]
    base = 3 * j
    enabled = enabled_all[j]
    upper, lower, half_width, offset = upper_all[j], lower_all[j], half_width_all[j], offset_all[j]
    total_switches = 0
    k_out = 0
    traj_out = states_out[j if record else 0]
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
                                            tables, tangent, v, work)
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
        if record and (k + 1) % every == 0:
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
