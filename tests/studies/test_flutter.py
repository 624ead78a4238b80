"""Linear flutter: the eigenvalue (p) method and V-g agree, the flutter point is a neutral harmonic
motion, time integration confirms it, and the dead-band system is handled by eigenvalues only.

Reference facts (docs/model.md, notes §e): with exactly second-order aerodynamics, g = 0 in V-g is an
exact harmonic solution, so both methods must give the same (V_F, f_F); at V_F the state matrix has a
purely imaginary pair; a linear system decays below V_F and grows above it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from flutter_ros.integrate.exact import ExactStepper
from flutter_ros.model.config import FinConfig
from flutter_ros.model.freeplay import INSIDE
from flutter_ros.model.system import AeroelasticSystem
from flutter_ros.studies.flutter import (
    FlutterError,
    eigen_sweep,
    flutter_point,
    state_matrix,
    vg_flutter_point,
    vg_sweep,
)


@pytest.fixture(scope="module")
def system() -> AeroelasticSystem:
    return AeroelasticSystem(FinConfig())


def test_eigenvalue_and_vg_flutter_points_agree(system: AeroelasticSystem) -> None:
    p = flutter_point(system)
    g = vg_flutter_point(system)
    assert g.speed == pytest.approx(p.speed, rel=1e-9)
    assert g.frequency == pytest.approx(p.frequency, rel=1e-9)


def test_flutter_point_is_a_neutral_harmonic_motion(system: AeroelasticSystem) -> None:
    p = flutter_point(system)
    lam = np.linalg.eigvals(state_matrix(system, p.speed))
    crit = lam[np.argmax(lam.real)]
    assert abs(crit.real) < 1e-9 * abs(crit.imag)
    assert abs(crit.imag) / (2 * math.pi) == pytest.approx(p.frequency, rel=1e-12)
    # just below: every branch damped; just above: one growing
    assert np.max(np.linalg.eigvals(state_matrix(system, 0.99 * p.speed)).real) < 0
    assert np.max(np.linalg.eigvals(state_matrix(system, 1.01 * p.speed)).real) > 0


def test_time_integration_of_the_linear_system_confirms_the_flutter_speed(system: AeroelasticSystem) -> None:
    """The paper validates V-g by time integration: without freeplay the response decays below V_F, grows above."""
    vf = flutter_point(system).speed
    cfg = FinConfig().replace_dotted(**{"freeplay.enabled": False})
    peaks = {}
    for factor in (0.95, 1.05):
        st = ExactStepper(cfg, factor * vf, divergence_bound=math.inf)
        early, late = 0.0, 0.0
        for k in range(1200):
            st.step(0.005)
            b = abs(st.state[1])
            if k < 200:
                early = max(early, b)
            elif k >= 1000:
                late = max(late, b)
        peaks[factor] = late / early
    assert peaks[0.95] < 1.0 < peaks[1.05]


def test_vg_at_g_zero_is_the_harmonic_solution(system: AeroelasticSystem) -> None:
    """On a V-g branch, Z = (1 + i g)/ω² is an eigenvalue of K̂⁻¹B(k): re-inserting (V, ω) with the
    structural damping g must satisfy the harmonic equation det(...) = 0 to round-off."""
    ks = np.array([5.0, 2.0, 1.0, 0.7])
    sw = vg_sweep(system, ks)
    tpm = system.two_pi_mu
    assert np.isfinite(sw.frequency).sum() >= 6
    for i, k in enumerate(ks):
        for j in range(sw.g.shape[1]):
            if not np.isfinite(sw.frequency[i, j]):
                continue  # a branch with Re Z <= 0 has no real frequency at this k
            omega = 2 * math.pi * sw.frequency[i, j]
            v = sw.speed[i, j]
            g = sw.g[i, j]
            d = (-omega**2 * system.mass_eff - 1j * omega * v * system.aero.damping / tpm
                 + system.support * (1 + 1j * g) - v * v * system.aero.stiffness / tpm)
            s = np.linalg.svd(d, compute_uv=False)
            assert s[-1] < 1e-10 * s[0]
            assert v == pytest.approx(omega / k, rel=1e-12)


def test_eigen_sweep_tracks_branches_continuously(system: AeroelasticSystem) -> None:
    speeds = np.linspace(0.0, 80.0, 161)
    sw = eigen_sweep(system, speeds)
    f = sw.frequency
    # two oscillatory branches; at V = 0 they are the still-air natural frequencies, bracketing the
    # in-vacuo 0.42 and 13.25 from below (added mass)
    assert f[0].min() == pytest.approx(0.4194, abs=5e-4) and f[0].max() == pytest.approx(13.236, abs=5e-3)
    assert np.max(np.abs(np.diff(f, axis=0))) < 0.5  # no branch swaps on a 0.5-speed grid
    # At V = 0 there is no aerodynamic damping: Re λ = 0 exactly, and a backward-stable eigensolver
    # returns it to within a few ε·‖A‖ (‖A‖ ≈ |λ_max|² here, ~7e3, so a bound of 1e-10 is ~100 ε‖A‖).
    # Every speed above 0 and below flutter is strictly damped.
    assert np.max(np.abs(sw.growth_rate[0])) < 1e-10
    assert np.all(sw.growth_rate[1:] < 0)


def test_dead_band_system_eigenvalues_work_where_vg_fails(system: AeroelasticSystem) -> None:
    """Inside the band K_β = 0: K̂ is singular, V-g refuses; the eigenvalues show the static divergence
    of the slack fin (a real positive root, hinge aft of the panel's centre of pressure)."""
    with pytest.raises(FlutterError, match="singular"):
        vg_flutter_point(system, region=INSIDE)
    lam = np.linalg.eigvals(state_matrix(system, 13.0, INSIDE))
    real_pos = lam[(np.abs(lam.imag) < 1e-9) & (lam.real > 0)]
    assert real_pos.size == 1
    # the same root from the characteristic quartic det(λ² M + λ C + K) = 0 of the 2×2 second-order
    # system, expanded by hand (an independent route: no state matrix, no eigensolver)
    m = system.second_order(13.0, INSIDE)
    entry = [[np.poly1d([m.mass[i, j], m.damping[i, j], m.stiffness[i, j]]) for j in range(2)] for i in range(2)]
    quartic = entry[0][0] * entry[1][1] - entry[0][1] * entry[1][0]
    roots = quartic.roots
    positive = roots[(np.abs(roots.imag) < 1e-9) & (roots.real > 0)].real
    assert positive.size == 1
    assert real_pos[0].real == pytest.approx(positive[0], rel=1e-9)
