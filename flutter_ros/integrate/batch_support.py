"""Shared pieces of the numpy batch stepper: constants, the result record, row-wise helpers and the
cubic Hermite start of the root search (see :mod:`flutter_ros.integrate.batch`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_MAX_PASSES_PER_STEP = 100_000
_NEWTON_ITERATIONS = 100
#: relative depth (in units of the state scale) below which an interior minimum is round-off
_DIP_TOLERANCE = 64 * np.finfo(float).eps
_EPS4 = 4 * np.finfo(float).eps
#: plain Newton iterations tried before the safeguarded iteration (secant start: ~4 reach round-off)
_PLAIN_NEWTON_ITERATIONS = 6
_GUARDS = np.array([0, 1])
#: pieces per window of the event-driven run(); each at most an eighth of the fastest period
_WINDOW_PIECES = 8
#: longest piece where a region has no oscillation (rate 0) [ω0·t]
_MAX_PIECE_CAP = 1.0

@dataclass(frozen=True)
class BatchRun:
    """Uniformly sampled states of a batch: ``states[k, j]`` is trajectory j at time ``t[k]``.

    ``t`` is non-dimensional time ω0·t (shape (N+1,)); ``states`` has shape (N+1, B, 2n) in the order
    [ξ..., ξ'...] (for the paper's modes [α, β, α', β'], rad and rad per unit ω0·t); ``switch_count``
    and ``diverged`` are per trajectory at the end. ``lyapunov`` / ``lyapunov_endpoint`` (B,) are
    the largest Lyapunov exponent estimates when requested (see :meth:`BatchStepper.run`).
    """

    t: np.ndarray
    states: np.ndarray
    switch_count: np.ndarray
    diverged: np.ndarray
    lyapunov: np.ndarray | None = None
    lyapunov_endpoint: np.ndarray | None = None


def _matvec(a: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Row-wise a[k] @ v[k] for stacks (n, r, c) and (n, c): einsum is up to 2x faster than a stacked matmul."""
    return np.einsum("nij,nj->ni", a, v)


def _clip01(u: np.ndarray) -> np.ndarray:
    """np.clip(u, 0, 1) (NaN kept) without np.clip's per-call overhead (tens of µs: it is called per pass)."""
    return np.minimum(np.maximum(u, 0.0), 1.0)


def _row_norm2(v: np.ndarray) -> np.ndarray:
    """Squared Euclidean norm of each row (np.linalg.norm's per-call overhead is ~30 µs)."""
    return np.einsum("ij,ij->i", v, v)


def _hermite_root(h0: np.ndarray, h1: np.ndarray, d0: np.ndarray, d1: np.ndarray) -> np.ndarray:
    """First root u in (0, 1] of the cubic Hermite interpolant p with p(0) = h0 ≥ 0 > p(1) = h1 and
    slopes d0, d1 (per unit u): Newton on p from the secant point; for a bracket that starts on an
    edge (h0 at round-off) the smaller root in (0, 1] of p(u)/u, so that the start is not returned."""
    a = 2.0 * h0 + d0 - 2.0 * h1 + d1
    b = -3.0 * h0 - 2.0 * d0 + 3.0 * h1 - d1
    u = _clip01(h0 / (h0 - h1))
    for _ in range(3):
        u = _clip01(u - (((a * u + b) * u + d0) * u + h0) / ((3.0 * a * u + 2.0 * b) * u + d0))
    edge = np.abs(h0) <= 1e-9 * (np.abs(h1) + np.abs(d0) + np.abs(d1))
    if edge.any():
        sq = np.sqrt(np.maximum(b * b - 4.0 * a * d0, 0.0))
        r1, r2 = (-b - sq) / (2.0 * a), (-b + sq) / (2.0 * a)
        ok1, ok2 = (r1 > 1e-9) & (r1 <= 1.0), (r2 > 1e-9) & (r2 <= 1.0)
        r = np.where(ok1 & (~ok2 | (r1 < r2)), r1, np.where(ok2, r2, 1.0))
        u = np.where(edge, r, u)
    return np.where(np.isfinite(u) & (u > 0.0), u, 1.0)
