"""The compiled batch's tables: per (trajectory, region) the closed form of x' = A x + b, and per step length
the transition matrix on the crossing search's piece grid — records of plain arrays the kernels read.

A trajectory j has three *slots* 3j + 0, 1, 2 (below, inside, above the band; the linear system in all
three when its freeplay is disabled). :class:`RegionTables` holds, per slot, the region matrices (A, b),
their eigen-decomposition λ, W, W⁻¹, the particular solution x_p = −A⁻¹ b, the longest piece of the
crossing search (an eighth of the fastest period), the guards (band edges) and the conjugate-pair weights
of the modal form. :class:`TransitionTables` holds Φ(dt) as an affine map and the freeplay coordinate's
rows on the piece grid of a step of the table's dt. Tables are rebuilt as new arrays, never written in
place, so that a dense output keeps those of its step.

Trajectories with the same system, speed, offset, band half width and freeplay switch (a map over an
initial condition, a sweep repeated from other initial states) share one decomposition: it is
computed once and copied.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from flutter_ros.model.freeplay import ABOVE, BELOW, INSIDE
from flutter_ros.model.system import LINEAR, AeroelasticSystem

__all__ = ["N_SLOTS", "RegionTables", "SLOT_REGIONS", "TransitionTables", "build_region_tables",
           "build_transition_tables", "conjugate_pair_weights", "modal_trajectories"]

#: region of each table slot of a trajectory (slot = 3·j + region + 1)
SLOT_REGIONS = (BELOW, INSIDE, ABOVE)
N_SLOTS = 3
# the same acceptance as RegionPropagator: a well-conditioned eigenbasis and a regular A
MAX_COND_W = 1e7
MAX_COND_A = 1e12


class RegionTables(NamedTuple):
    """Per-slot closed forms of a batch (S = 3·B slots, n2 = 2n state entries); the kernels' record."""

    lam: np.ndarray  #: (S, n2) complex eigenvalues λ of A
    w: np.ndarray  #: (S, n2, n2) complex eigenvectors W
    winv: np.ndarray  #: (S, n2, n2) complex W⁻¹
    particular: np.ndarray  #: (S, n2) the region's equilibrium x_p = −A⁻¹ b
    a: np.ndarray  #: (S, n2, n2) state matrix A
    affine: np.ndarray  #: (S, n2) forcing b
    max_piece: np.ndarray  #: (S,) longest piece of the crossing search [t̂] (inf without oscillation)
    guard_sign: np.ndarray  #: (S, 2) h = sign·(q − edge) ≥ 0 holds the region
    guard_edge: np.ndarray  #: (S, 2) band edges [rad]
    n_guards: np.ndarray  #: (S,) int64, guards in use (0 with the freeplay disabled)
    mode_weight: np.ndarray  #: (S, n2) 2 on one mode of a conjugate pair, 0 on its partner, 1 on real modes
    slot_modal: np.ndarray  #: (S,) bool, the eigenbasis is well conditioned and A regular


class TransitionTables(NamedTuple):
    """Per-slot step of length ``dt`` as an affine map out = M x + m0 (x(dt), then q, q' at the interior
    points of the slot's piece grid); the kernels' record."""

    matrix: np.ndarray  #: (S, rows, n2) M
    offset: np.ndarray  #: (S, rows) m0 = x_p rows − M x_p
    pieces: np.ndarray  #: (S,) int64, pieces of the slot's grid
    dt: float  #: the step length [t̂]


def _empty(size: int, n2: int) -> RegionTables:
    slots = size * N_SLOTS
    return RegionTables(np.zeros((slots, n2), dtype=complex), np.zeros((slots, n2, n2), dtype=complex),
                        np.zeros((slots, n2, n2), dtype=complex), np.zeros((slots, n2)),
                        np.zeros((slots, n2, n2)), np.zeros((slots, n2)), np.full(slots, math.inf),
                        np.zeros((slots, 2)), np.zeros((slots, 2)), np.zeros(slots, dtype=np.int64),
                        np.ones((slots, n2)), np.ones(slots, dtype=bool))


def build_region_tables(previous: RegionTables | None, systems: Sequence[AeroelasticSystem], speeds: np.ndarray,
                        offsets: np.ndarray, half_widths: np.ndarray, enabled: np.ndarray,
                        traj: np.ndarray) -> RegionTables:
    """The tables with the slots of trajectories ``traj`` (re)built (copies of ``previous``; all new when None).

    Parameters
    ----------
    previous : RegionTables or None
        The tables so far (not modified).
    systems : sequence of AeroelasticSystem
        The system of each trajectory.
    speeds, offsets, half_widths : ndarray, shape (B,)
        Each trajectory's live conditions (V; band centre and half width [rad]).
    enabled : ndarray of bool, shape (B,)
        Whether each trajectory's freeplay is on.
    traj : ndarray of int
        The trajectories to build.

    Returns
    -------
    RegionTables
    """
    size, n2 = speeds.size, 2 * systems[0].n_dof
    tables = _empty(size, n2) if previous is None else RegionTables(*(np.array(a, copy=True) for a in previous))
    traj = np.asarray(traj, dtype=np.int64)
    keys = [(id(systems[j]), float(speeds[j]), float(offsets[j]), float(half_widths[j]), bool(enabled[j]))
            for j in traj.tolist()]
    first: dict[tuple[int, float, float, float, bool], int] = {}
    source = np.array([first.setdefault(key, j) for key, j in zip(keys, traj.tolist())], dtype=np.int64)
    unique = np.array(sorted(first.values()), dtype=np.int64)
    for j in unique.tolist():
        system = systems[j]
        spring = system.spring(float(offsets[j]), float(half_widths[j]))
        for s, region in enumerate(SLOT_REGIONS):
            k = j * N_SLOTS + s
            if enabled[j]:
                tables.a[k], tables.affine[k] = system.state_space(float(speeds[j]), region, spring)
            else:
                tables.a[k], tables.affine[k] = system.state_space(float(speeds[j]), LINEAR)
    slots = (unique[:, None] * N_SLOTS + np.arange(N_SLOTS)).ravel()
    a = tables.a[slots]
    lam, w = np.linalg.eig(a)
    rate = np.max(np.abs(lam), axis=1)
    modal = (np.linalg.cond(w) < MAX_COND_W) & (np.linalg.cond(a) < MAX_COND_A)
    tables.lam[slots], tables.w[slots], tables.slot_modal[slots] = lam, w, modal
    tables.max_piece[slots] = np.where(rate > 0, math.pi / (4.0 * np.where(rate > 0, rate, 1.0)), math.inf)
    ok = slots[modal]
    if ok.size:
        tables.winv[ok] = np.linalg.inv(w[modal])
        tables.particular[ok] = -np.linalg.solve(a[modal], tables.affine[ok][..., None])[..., 0]
    for k in slots[tables.slot_modal[slots]].tolist():
        tables.mode_weight[k] = conjugate_pair_weights(tables.lam[k], tables.w[k])
    copies = traj[source != traj]
    if copies.size:
        dst = (copies[:, None] * N_SLOTS + np.arange(N_SLOTS)).ravel()
        src = (source[source != traj][:, None] * N_SLOTS + np.arange(N_SLOTS)).ravel()
        for name in ("a", "affine", "lam", "w", "winv", "particular", "max_piece", "slot_modal", "mode_weight"):
            getattr(tables, name)[dst] = getattr(tables, name)[src]
    # ExactStepper's guards (freeplay.PiecewiseLinearSpring.guards), in its order
    for j in traj.tolist():
        base = j * N_SLOTS
        if enabled[j]:
            upper = float(offsets[j] + half_widths[j])
            lower = float(offsets[j] - half_widths[j])
            tables.guard_sign[base: base + 3] = ((-1.0, 0.0), (-1.0, 1.0), (1.0, 0.0))
            tables.guard_edge[base: base + 3] = ((lower, 0.0), (upper, lower), (upper, 0.0))
            tables.n_guards[base: base + 3] = (1, 2, 1)
        else:
            tables.n_guards[base: base + 3] = 0
    return tables


def modal_trajectories(tables: RegionTables, enabled: np.ndarray) -> np.ndarray:
    """(B,) trajectories whose slots in use all have a well-conditioned eigenbasis (linear ones use the middle
    slot only); the others are delegated to an ExactStepper.

    Parameters
    ----------
    tables : RegionTables
        The batch's tables.
    enabled : ndarray of bool, shape (B,)
        Whether each trajectory's freeplay is on.
    """
    slot_ok = tables.slot_modal.reshape(enabled.size, N_SLOTS)
    modal: np.ndarray = np.where(enabled, slot_ok.all(axis=1), slot_ok[:, 1])
    return modal


def build_transition_tables(tables: RegionTables, dof: int, dt: float) -> TransitionTables:
    """Φ(dt) and the freeplay coordinate's rows (q, q') at the interior points of each slot's piece grid.

    Parameters
    ----------
    tables : RegionTables
        The batch's region tables.
    dof : int
        Index of the freeplay coordinate in ξ.
    dt : float
        Step length [t̂].

    Returns
    -------
    TransitionTables
    """
    n2 = tables.a.shape[1]
    n, i = n2 // 2, dof
    pieces = np.where(np.isfinite(tables.max_piece), np.ceil(dt / tables.max_piece), 1.0)
    pieces = np.maximum(pieces, 1).astype(np.int64)
    rows = n2 + 2 * (int(pieces.max()) - 1)
    matrix = np.zeros((tables.a.shape[0], rows, n2))
    for k in np.flatnonzero(tables.slot_modal):
        p = int(pieces[k])
        taus = np.append(np.arange(1, p) * (dt / p), dt)
        e = np.exp(tables.lam[k][None, :] * taus[:, None])                       # (P, 2n)
        phi = np.einsum("am,tm,mc->tac", tables.w[k], e, tables.winv[k]).real       # (P, 2n, 2n)
        matrix[k, :n2] = phi[-1]
        grid = phi[:-1][:, [i, n + i], :].reshape(2 * (p - 1), n2)
        matrix[k, n2: n2 + grid.shape[0]] = grid
    xp = tables.particular
    # affine form out = M x + m0 with m0 = x_p rows − M x_p (no subtraction in the kernel)
    shift = np.concatenate([xp, np.tile(xp[:, [i, n + i]], (1, (rows - n2) // 2))], axis=1)
    return TransitionTables(matrix, shift - np.einsum("src,sc->sr", matrix, xp), pieces, float(dt))


def conjugate_pair_weights(lam: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Weight 2 on one mode of each complex-conjugate pair (eigenvalue and eigenvector both conjugate),
    0 on its partner, 1 on real modes; all 1 when the pairing is not exact.

    Parameters
    ----------
    lam : ndarray, shape (n2,)
        Eigenvalues of one slot.
    w : ndarray, shape (n2, n2)
        Its eigenvectors (columns).
    """
    weights = np.ones(lam.size)
    used = np.zeros(lam.size, dtype=bool)
    for k in np.flatnonzero(lam.imag > 0):
        partner = [m for m in np.flatnonzero((lam.imag < 0) & ~used)
                   if lam[m] == np.conj(lam[k]) and np.array_equal(w[:, m], np.conj(w[:, k]))]
        if not partner:
            return np.ones(lam.size)
        used[partner[0]] = True
        weights[k], weights[partner[0]] = 2.0, 0.0
    if np.any((lam.imag < 0) & ~used):
        return np.ones(lam.size)
    return weights
