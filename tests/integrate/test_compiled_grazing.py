"""The compiled kernels' skip of the interior-minimum search (compiled_segment.stays_clear) near a band edge.

A trajectory inside the band that approaches an edge and turns back between two grid points makes the
crossing search look for the interior minimum of the edge distance; the kernels skip that search when a
bound proves the minimum positive. Here the peaks are put at known distances from the edge — computed
with scipy's matrix exponential of the inside region, independently of the kernels — from far off to
round-off, on both sides: the bound must never clear a dip, must clear a comfortable clearance, and the
compiled batch must switch exactly where ExactStepper does.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.optimize import minimize_scalar

from flutter_ros.integrate.compiled import CompiledBatchStepper
from flutter_ros.integrate.compiled_segment import first_exit, stays_clear
from flutter_ros.integrate.exact import ExactStepper
from flutter_ros.model.config import FinConfig
from flutter_ros.model.freeplay import INSIDE
from flutter_ros.model.system import AeroelasticSystem

SPEED = 10.0   # inside the band: a slowly decaying oscillation (and a real unstable mode)
DT = 0.01
#: peak-to-edge clearances, as fractions of the freeplay coordinate's excursion (negative: the peak crosses)
CLEARANCES = [1e-1, 1e-2, 1e-3, 1e-5, 1e-8, 1e-11, -1e-11, -1e-8, -1e-5, -1e-3]


def inside_peak(system: AeroelasticSystem, x0: np.ndarray) -> tuple[float, float]:
    """(time, value) of the first maximum of the freeplay coordinate from x0 in the inside region (expm)."""
    a, _ = system.state_space(SPEED, INSIDE, system.spring())
    i = system.nonlinear_dof

    def coordinate(t: float) -> float:
        return float((expm(a * t) @ x0)[i])

    ts = np.linspace(0.0, 2.0, 4001)
    q = np.array([coordinate(t) for t in ts])
    k = int(np.flatnonzero((q[1:-1] >= q[:-2]) & (q[1:-1] >= q[2:]))[0]) + 1
    best = minimize_scalar(lambda t: -coordinate(t), bounds=(ts[k - 1], ts[k + 1]), method="bounded",
                           options={"xatol": 1e-12})
    return float(best.x), -float(best.fun)


def modal_rows(system: AeroelasticSystem, x0: np.ndarray) -> tuple[np.ndarray, int]:
    """The kernels' ``modes`` table of the freeplay coordinate from x0 inside (one mode per conjugate pair)."""
    a, _ = system.state_space(SPEED, INSIDE, system.spring())
    lam, w = np.linalg.eig(a)
    z = np.linalg.solve(w, x0)
    keep = [k for k in range(lam.size) if lam[k].imag >= 0]
    modes = np.zeros((8, lam.size))
    for col, k in enumerate(keep):
        amplitude = (2.0 if lam[k].imag > 0 else 1.0) * w[system.nonlinear_dof, k] * z[k]
        for row, value in enumerate((lam[k], amplitude, lam[k] * amplitude, lam[k] ** 2 * amplitude)):
            modes[2 * row, col], modes[2 * row + 1, col] = value.real, value.imag
    return modes, len(keep)


@pytest.fixture(scope="module")
def grazing() -> tuple[AeroelasticSystem, np.ndarray, float, float, float]:
    cfg = FinConfig()
    system = AeroelasticSystem(cfg)
    i, n = system.nonlinear_dof, system.n_dof
    # a state in the plane of the oscillatory pair (Re of its eigenvector): the coordinate swings, peaks, returns
    lam, w = np.linalg.eig(system.state_space(SPEED, INSIDE, system.spring())[0])
    pair = w[:, int(np.argmax(lam.imag))]
    x0 = (pair * np.conj(pair[n + i]) / abs(pair[n + i])).real
    x0 *= 5e-4 / x0[n + i]
    t_peak, q_peak = inside_peak(system, x0)
    return system, x0, t_peak, q_peak, q_peak - x0[i]


def test_bound_never_clears_a_dip_and_clears_a_comfortable_margin(grazing) -> None:
    system, x0, t_peak, q_peak, excursion = grazing
    i, n = system.nonlinear_dof, system.n_dof
    modes, count = modal_rows(system, x0)
    a, _ = system.state_space(SPEED, INSIDE, system.spring())
    width = 0.3 * np.pi / (4.0 * np.max(np.abs(np.linalg.eigvals(a))))
    cleared = []
    for offset in np.linspace(-0.9, -0.1, 9):   # the peak at different places inside the piece
        low = t_peak + offset * width
        high = low + width
        ends = [expm(a * t) @ x0 for t in (low, high)]
        for clearance in CLEARANCES:
            edge = q_peak + clearance * excursion
            dist_low, dist_high = edge - ends[0][i], edge - ends[1][i]
            rate_low, rate_high = -ends[0][n + i], -ends[1][n + i]
            assert rate_low < 0 < rate_high
            clear = stays_clear(modes, count, x0[i], edge, high, dist_low, dist_high, rate_low, rate_high, width)
            if clearance < 0:
                assert not clear, (offset, clearance)
            cleared.append(clear)
            assert clear or clearance < 1e-1, (offset, clearance)
    assert sum(cleared) >= 9


def test_first_exit_still_finds_a_dip_between_grid_points(grazing) -> None:
    system, x0, t_peak, q_peak, excursion = grazing
    i, n = system.nonlinear_dof, system.n_dof
    modes, count = modal_rows(system, x0)
    horizon = 2.0 * t_peak          # one piece: both ends well below the peak
    grid_q, grid_qd = np.zeros(3), np.zeros(3)
    end = expm(system.state_space(SPEED, INSIDE, system.spring())[0] * horizon) @ x0
    grid_q[:2], grid_qd[:2] = (x0[i], end[i]), (x0[n + i], end[n + i])
    for clearance in CLEARANCES:
        edge = q_peak + clearance * excursion
        found, tau, _, _ = first_exit(modes, count, x0[i], x0[n + i], np.array([[-1.0, 0.0]]),
                                      np.array([[edge, 0.0]]), 0, 1, horizon, 1, grid_q, grid_qd, np.zeros(count),
                                      np.zeros(count))
        assert found == (clearance < 0), clearance
        if found:
            assert abs(tau - t_peak) < 0.1 * t_peak


def test_compiled_batch_switches_where_exact_stepper_does_near_the_edge(grazing) -> None:
    """Peaks placed from far off to round-off from the upper edge (the band shifted by its offset)."""
    system, x0, t_peak, q_peak, excursion = grazing
    cfg = system.config
    half_width = cfg.freeplay.half_width
    offsets = [q_peak + c * excursion - half_width for c in CLEARANCES]
    n_steps = int(np.ceil((t_peak + 0.3) / DT))   # past the first peak, before the unstable mode takes over
    batch = CompiledBatchStepper(cfg, [SPEED] * len(offsets), offsets=offsets, initial_states=x0,
                                 systems=[system] * len(offsets))
    run = batch.run(n_steps, DT)
    for j, offset in enumerate(offsets):
        ref = ExactStepper(cfg, SPEED, system=system)
        ref.set_conditions(offset=offset)
        ref.set_state(x0)
        xs = [ref.state]
        for _ in range(n_steps):
            ref.step(DT)
            xs.append(ref.state)
        assert run.switch_count[j] == ref.switch_count, CLEARANCES[j]
        assert (ref.switch_count > 0) == (CLEARANCES[j] < 0)
        np.testing.assert_allclose(run.states[:, j], np.array(xs), rtol=0, atol=1e-10)
