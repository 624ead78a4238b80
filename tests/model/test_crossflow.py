"""Cross-flow section (circle + two plates): closed-form apparent mass vs an independent conformal map.

The reference is ``apparent_mass_fourier``: σ = ζ + a²/ζ, σ = b cos θ, the surface stream function
of unit body (B) or panel (W) normal velocity expanded in cos nθ, M_kl = π Σ n B_n^k B_n^l. Its error
is O(1/N) from the square-root corner at the wing–body junction; it oscillates in sign with N (the
corner's position on the θ grid), so Richardson extrapolation does not tighten it reliably and the
tests use the bound |error| ≤ C s²/N over a range of N instead (observed C ≲ 1.2).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from flutter_ros.model.crossflow import (
    apparent_mass_fourier,
    interference_factors,
    sectional_apparent_mass,
    total_apparent_mass,
)

TAUS = (0.1, 0.3, 0.5, 0.7, 0.9)


@pytest.mark.parametrize("tau", TAUS)
def test_closed_form_matrix_converges_to_fourier_solution_as_one_over_n(tau: float) -> None:
    s = 1.0
    closed = sectional_apparent_mass(tau * s, s)
    for n in (2**12, 2**15, 2**18):
        fourier = apparent_mass_fourier(tau * s, s, n)
        assert np.max(np.abs(fourier - closed)) <= 4.0 * s * s / n, (tau, n, fourier - closed)
    # the closed form is symmetric (reciprocity M_BW = M_WB), like the Fourier energy form
    assert closed[0, 1] == closed[1, 0]


def test_fourier_at_high_resolution_agrees_to_about_a_millionth() -> None:
    for tau in (0.25, 0.6):
        err = apparent_mass_fourier(tau, 1.0, 2**20) - sectional_apparent_mass(tau, 1.0)
        assert np.max(np.abs(err)) < 2e-6


@pytest.mark.parametrize("tau", TAUS)
def test_interference_factors_are_the_fourier_impulse_ratios(tau: float) -> None:
    """K_W = (M_WB + M_WW)/E, K_B = (M_BB + M_BW − πa²)/E, k_W = M_WW/E, k_B = M_BW/E, E = π(s − a)²."""
    a, s, n = tau, 1.0, 2**18
    m = apparent_mass_fourier(a, s, n)
    e = math.pi * (s - a) ** 2
    expected = ((m[1, 0] + m[1, 1]) / e, (m[0, 0] + m[0, 1] - math.pi * a * a) / e, m[1, 1] / e, m[0, 1] / e)
    got = [float(v) for v in interference_factors(tau)]
    np.testing.assert_allclose(got, expected, rtol=0, atol=4.0 / n / e)


def test_identities_of_the_interference_factors() -> None:
    tau = np.linspace(0.0, 1.0, 101)
    kw, kb, kw_d, kb_d = interference_factors(tau)
    np.testing.assert_allclose(kw + kb, (1 + tau) ** 2, rtol=0, atol=1e-14)
    np.testing.assert_allclose(kw_d + kb_d, kw, rtol=0, atol=1e-14)
    # physical ordering: the panels carry more lift in presence of the body; all factors positive
    assert np.all(np.diff(kw) > 0) and np.all(kb >= 0) and np.all(kb_d >= 0)


def test_limits_of_the_interference_factors() -> None:
    np.testing.assert_array_equal([float(v) for v in interference_factors(0.0)], [1, 0, 1, 0])
    np.testing.assert_array_equal([float(v) for v in interference_factors(1.0)], [2, 2, 1, 1])
    np.testing.assert_allclose([float(v) for v in interference_factors(1e-7)], [1, 0, 1, 0], atol=1e-6)
    np.testing.assert_allclose([float(v) for v in interference_factors(1 - 1e-7)], [2, 2, 1, 1], atol=1e-6)


# K_W and k_W from the closed forms evaluated with mpmath at 60 digits (independent of float64 cancellation)
HIGH_PRECISION = {
    0.99: (1.9884958649678471, 0.99849112931828872),
    0.999: (1.9988489019924377, 0.9998488546348163),
    0.9999: (1.9998848833922263, 0.99998488291864998),
    1 - 1e-6: (1.9999988488264387, 0.99999984882639138),
    1 - 1e-8: (1.9999999884882636, 0.99999999848826363),
    0.5: (1.4502751208182121, 0.93967459097945781),
    1e-3: (1.0007272137321018, 0.99945869121249756),
}


@pytest.mark.parametrize("tau", sorted(HIGH_PRECISION))
def test_interference_factors_accurate_near_the_limits(tau: float) -> None:
    """Near τ = 1 the closed forms cancel like 1/(1 − τ)²: float64 must not return garbage there."""
    kw, _, kw_d, _ = interference_factors(tau)
    np.testing.assert_allclose([float(kw), float(kw_d)], HIGH_PRECISION[tau], rtol=0, atol=1e-11)


@pytest.mark.parametrize("tau", (0.0, 0.2, 0.5, 0.8, 1.0))
def test_total_apparent_mass_is_spreiters(tau: float) -> None:
    a, s = 0.3 * tau, 0.3
    expected = math.pi * (s * s - a * a + a**4 / (s * s))
    assert float(total_apparent_mass(a, s)) == pytest.approx(expected, rel=1e-14)
    assert float(sectional_apparent_mass(a, s).sum()) == pytest.approx(expected, rel=1e-13)
    n = 2**16
    assert float(apparent_mass_fourier(a, s, n).sum()) == pytest.approx(expected, abs=8 * s * s / n)


def test_section_limits_are_flat_plate_and_circle() -> None:
    s = 0.7
    np.testing.assert_allclose(sectional_apparent_mass(0.0, s), [[0, 0], [0, math.pi * s * s]], atol=1e-15)
    np.testing.assert_allclose(sectional_apparent_mass(s, s), [[math.pi * s * s, 0], [0, 0]], atol=1e-15)
    # a station without panels (s < a is read as s = a) is the isolated circle
    np.testing.assert_allclose(sectional_apparent_mass(0.2, 0.1), [[math.pi * 0.04, 0], [0, 0]], atol=1e-15)


def test_refuses_impossible_sections() -> None:
    with pytest.raises(ValueError):
        interference_factors(1.5)
    with pytest.raises(ValueError):
        interference_factors(float("nan"))
    with pytest.raises(ValueError):
        apparent_mass_fourier(0.5, 0.2)
