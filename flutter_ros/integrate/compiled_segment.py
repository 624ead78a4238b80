"""numba kernels of one closed-form segment: the modal solution of a region and the search of its first exit.

In a region x' = A x + b the trajectory from x is x(τ) = x + Σ_k Re(C_k (e^{λ_k τ} − 1)) (modal form,
one mode of each complex-conjugate pair kept with weight 2). e^{λτ} − 1 is written with real
expm1/cos/sin, accurate for small τ. The first exit of the region over a horizon is bracketed on a grid
of pieces of at most an eighth of the fastest period (an edge distance below zero at a grid point,
or an approach-then-recede between two) and found by safeguarded Newton started at the root of the
cubic Hermite interpolant: :func:`flutter_ros.integrate.switching.first_exit`'s algorithm over plain
arrays. The search for the interior minimum of an approach-then-recede is skipped where a bound proves
that minimum positive (:func:`stays_clear`): it could only conclude "no crossing", so the result is the same.
"""

from __future__ import annotations

import math

from numba import njit

from flutter_ros.integrate import hermite
from flutter_ros.integrate.jit_cache import CACHE

NEWTON_ITERATIONS = 100


@njit(cache=CACHE, inline="always")
def segment_modes(lam, w, winv, particular, mode_weight, slot, x, dof, modes, coef, tangent, v, coef_v):
    """Modal form of the trajectory from ``x`` in ``slot``: x(τ) = x + Σ_k Re(C_rk (e^{λ_k τ} − 1)) with
    C_rk = w_k W_rk z_k, z = W⁻¹(x − x_p), into ``coef`` (2n, 2n) and, for the freeplay row i, per kept
    mode (Re λ, Im λ, Re C_ik, Im C_ik, Re λC_ik, Im λC_ik, Re λ²C_ik, Im λ²C_ik) into ``modes`` (8, 2n);
    with ``tangent`` the same for the tangent vector v (no particular solution) into ``coef_v``.

    Of a complex-conjugate pair only one mode is kept, with weight w_k = 2 (the pair's contributions to
    the real solution are conjugate); returns the number of kept modes."""
    size = x.size
    count = 0
    for k in range(size):
        weight = mode_weight[slot, k]
        if weight == 0.0:
            continue
        acc = 0j
        for col in range(size):
            acc += winv[slot, k, col] * (x[col] - particular[slot, col])
        for row in range(size):
            coef[row, count] = weight * w[slot, row, k] * acc
        rate = lam[slot, k]
        amplitude = coef[dof, count]
        rate_coef = rate * amplitude
        curvature_coef = rate * rate_coef
        modes[0, count] = rate.real
        modes[1, count] = rate.imag
        modes[2, count] = amplitude.real
        modes[3, count] = amplitude.imag
        modes[4, count] = rate_coef.real
        modes[5, count] = rate_coef.imag
        modes[6, count] = curvature_coef.real
        modes[7, count] = curvature_coef.imag
        if tangent:
            acc = 0j
            for col in range(size):
                acc += winv[slot, k, col] * v[col]
            for row in range(size):
                coef_v[row, count] = weight * w[slot, row, k] * acc
        count += 1
    return count


@njit(cache=CACHE, inline="always")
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


@njit(cache=CACHE, inline="always")
def apply_increments(coef, count, inc_re, inc_im, x):
    """x_r += Σ_k Re(C_rk (e^{λ_k τ} − 1)) in place (x holds the segment's start)."""
    for row in range(x.size):
        acc = 0.0
        for k in range(count):
            acc += coef[row, k].real * inc_re[k] - coef[row, k].imag * inc_im[k]
        x[row] += acc


@njit(cache=CACHE, inline="always")
def segment_component(modes, count, coord0, rate0, tau, inc_re, inc_im):
    """x_i, x_i', x_i'' at τ: e^{λτ} − 1 = expm1(στ)·cos ωτ + (cos ωτ − 1) + i e^{στ} sin ωτ, left in
    ``inc_re``, ``inc_im`` (:func:`mode_increments`' arithmetic: the landing at a root found by Newton
    reuses the root's last evaluation)."""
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
        inc_re[k] = real_part
        inc_im[k] = imag_part
        value += modes[2, k] * real_part - modes[3, k] * imag_part
        rate += modes[4, k] * real_part - modes[5, k] * imag_part
        curvature += modes[6, k] * (real_part + 1.0) - modes[7, k] * imag_part
    return coord0 + value, rate0 + rate, curvature


#: the root of the cubic Hermite interpolant on a bracket (the exact stepper's function, compiled)
hermite_start = njit(cache=CACHE, inline="always")(hermite.hermite_root)


@njit(cache=CACHE, inline="always")
def guard_value(modes, count, coord0, rate0, sign, edge, t, derivative, inc_re, inc_im):
    """h, h' and h'' of h = sign·(x_i − edge) at t (with ``derivative``: h', h'' and 0); e^{λt} − 1 left
    in ``inc_re``, ``inc_im``."""
    value, rate, curvature = segment_component(modes, count, coord0, rate0, t, inc_re, inc_im)
    if derivative:
        return sign * rate, sign * curvature, 0.0
    return sign * (value - edge), sign * rate, sign * curvature


@njit(cache=CACHE, inline="always")
def safeguarded_root(modes, count, coord0, rate0, sign, edge, low, high, derivative, start, inc_re, inc_im):
    """Safeguarded Newton on h = sign·(x_i − edge) (or on h') in [lo, hi], from ``start`` if inside:
    (τ, evaluated), with ``evaluated`` when ``inc_re``, ``inc_im`` hold e^{λτ} − 1 (the last evaluation).

    On h itself the Newton step is given Halley's correction (the curvature comes with the closed form
    at no cost): cubic convergence, one closed-form evaluation fewer from the Hermite start. The
    correction is used only while it changes the Newton step by less than half; otherwise, and outside
    the bracket, the step is Newton's or the bisection's. Converged (the step below 4e-16 of max(1, τ)),
    the root returned is the last point evaluated, not the step's end: within that tolerance of it, and
    the landing there reuses its e^{λτ} − 1."""
    low_side = -1.0 if derivative else 1.0
    t = start if low < start < high else high
    value_t, slope_t, curvature_t = guard_value(modes, count, coord0, rate0, sign, edge, t, derivative, inc_re,
                                                inc_im)
    for _ in range(NEWTON_ITERATIONS):
        if value_t == 0.0:
            return t, True
        if low_side * value_t > 0:
            low = t
        else:
            high = t
        if slope_t != 0.0:
            newton = value_t / slope_t
            correction = 1.0 - 0.5 * newton * curvature_t / slope_t
            t_new = t - (newton / correction if 0.5 < correction < 1.5 else newton)
        else:
            t_new = 0.5 * (low + high)
        if not (low < t_new < high):
            t_new = 0.5 * (low + high)
        if abs(t_new - t) <= 4e-16 * max(1.0, abs(t)):
            return t, True
        if high - low <= 4e-16 * max(1.0, high):
            return t_new, False
        t = t_new
        value_t, slope_t, curvature_t = guard_value(modes, count, coord0, rate0, sign, edge, t, derivative, inc_re,
                                                    inc_im)
    return t, True


@njit(cache=CACHE, inline="always")
def stays_clear(modes, count, coord0, edge, high, dist_low, dist_high, dist_rate_low, dist_rate_high, width):
    """Whether the edge distance h = sign·(x_i − edge) provably stays > 0 on a grid piece [high − width, high]
    where it approaches and recedes (h'(low) < 0 < h'(high), h ≥ 0 at both ends): the interior-minimum
    search of :func:`first_exit` would then find no crossing, and is skipped.

    The bound: h − p = h⁗(ξ) (t − low)² (t − high)² / 24 for the cubic Hermite interpolant p of h on the
    piece (the ends' values and slopes), so min h ≥ min p − M₄ width⁴ / 384 with
    M₄ = Σ_k |λ_k|⁴ |C_ik| max(1, e^{σ_k·high}) ≥ |x_i⁗| on the piece (the modal form, τ ≤ high).
    min p is p at the one root u* of p' in (0, 1) (p'(0) < 0 < p'(1)). Clear when min p − M₄ width⁴/384
    exceeds a margin of 1e-12 of the state's scale (|x_i(0)| + |edge| + Σ_k |C_ik| max(1, e^{σ_k·high}))
    plus 1e-9 of the piece's values and slopes — a thousand times the round-off of the closed-form
    values the skipped search would compare with zero. False (search) when in doubt."""
    fourth = 0.0
    scale = abs(coord0) + abs(edge)
    for k in range(count):
        sigma = modes[0, k]
        omega = modes[1, k]
        magnitude = math.hypot(modes[2, k], modes[3, k])
        if sigma > 0:
            magnitude *= math.exp(sigma * high)
        rate2 = sigma * sigma + omega * omega
        fourth += rate2 * rate2 * magnitude
        scale += magnitude
    slope0 = dist_rate_low * width
    slope1 = dist_rate_high * width
    cubic = 2.0 * dist_low + slope0 - 2.0 * dist_high + slope1
    quadratic = -3.0 * dist_low - 2.0 * slope0 + 3.0 * dist_high - slope1
    # p'(u) = slope0 + 2 quadratic u + 3 cubic u²: its root in (0, 1) in the cancellation-free form
    disc = quadratic * quadratic - 3.0 * cubic * slope0
    if not disc >= 0.0:
        return False
    den = quadratic + math.sqrt(disc)
    if not den > 0.0:
        return False
    u = min(1.0, max(0.0, -slope0 / den))
    lowest = min(((cubic * u + quadratic) * u + slope0) * u + dist_low, dist_low, dist_high)
    width2 = width * width
    margin = 1e-12 * scale + 1e-9 * (abs(dist_low) + abs(dist_high) + abs(slope0) + abs(slope1))
    return lowest - fourth * width2 * width2 / 384.0 > margin


@njit(cache=CACHE, inline="always")
def segment_grid(modes, count, coord0, rate0, horizon, max_piece, grid_q, grid_qd, inc_re, inc_im):
    """x_i, x_i' on the piece grid k·horizon/pieces (k = 0..pieces) into ``grid_q``, ``grid_qd``; returns
    the number of pieces, with ``inc_re``, ``inc_im`` left holding e^{λ·horizon} − 1 (the end point).

    One evaluation of expm1, sin and cos per mode (:func:`mode_increments`' arithmetic, for one piece
    h): u = e^{λh} − 1; the grid points follow from E_k = e^{λkh} − 1 = E_{k−1} + u + u·E_{k−1}, free of
    cancellation (k ulps at most, against 1e-10 asked of the stepper)."""
    pieces = 1
    if math.isfinite(max_piece):
        pieces = max(1, int(math.ceil(horizon / max_piece)))
    piece = horizon / pieces
    for point in range(pieces + 1):
        grid_q[point] = coord0
        grid_qd[point] = rate0
    for k in range(count):
        growth_m1 = math.expm1(modes[0, k] * piece)
        half = 0.5 * modes[1, k] * piece
        half_sin = math.sin(half)
        cos_m1 = -2.0 * half_sin * half_sin
        step_re = growth_m1 * (1.0 + cos_m1) + cos_m1
        step_im = (growth_m1 + 1.0) * (2.0 * half_sin * math.cos(half))
        real_part = step_re
        imag_part = step_im
        for point in range(1, pieces + 1):
            if point > 1:
                real_part, imag_part = (real_part + step_re + (step_re * real_part - step_im * imag_part),
                                        imag_part + step_im + (step_re * imag_part + step_im * real_part))
            grid_q[point] += modes[2, k] * real_part - modes[3, k] * imag_part
            grid_qd[point] += modes[4, k] * real_part - modes[5, k] * imag_part
        inc_re[k] = real_part
        inc_im[k] = imag_part
    return pieces


@njit(cache=CACHE, inline="always")
def first_exit(modes, count, coord0, rate0, guard_sign, guard_edge, slot, n_guards, horizon, pieces, grid_q,
               grid_qd, root_re, root_im):
    """Earliest τ in (0, horizon] at which a guard's h = sign·(x_i − edge) < 0, on the grid of ``pieces``
    pieces held in ``grid_q``, ``grid_qd`` (:func:`segment_grid`): (found, τ, guard, landed), with
    ``landed`` when ``root_re``, ``root_im`` hold e^{λτ} − 1 (Newton's last evaluation, no other since)."""
    piece = horizon / pieces
    found = False
    best = math.inf
    best_guard = 0
    landed = False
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
                tau, evaluated = safeguarded_root(modes, count, coord0, rate0, sign, edge, low, high, False, start,
                                                  root_re, root_im)
            elif dist_rate_low < 0 < dist_rate_high:
                if stays_clear(modes, count, coord0, edge, high, dist_low, dist_high, dist_rate_low,
                               dist_rate_high, high - low):
                    continue
                # the searches below overwrite root_re, root_im
                landed = False
                t_min, _ = safeguarded_root(modes, count, coord0, rate0, sign, edge, low, high, True, -1.0, root_re,
                                            root_im)
                value, _, _ = segment_component(modes, count, coord0, rate0, t_min, root_re, root_im)
                if sign * (value - edge) >= 0:
                    continue
                tau, evaluated = safeguarded_root(modes, count, coord0, rate0, sign, edge, low, t_min, False, -1.0,
                                                  root_re, root_im)
            else:
                continue
            if not found or tau < best:
                found = True
                best = tau
                best_guard = g
                landed = evaluated
            else:
                landed = False
            break
    return found, best, best_guard, landed
