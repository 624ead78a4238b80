"""The classification's fast kernels against independent reference implementations.

:func:`flutter_ros.analysis.classify_response` runs on every point of a sweep, so its steps avoid the
general-purpose routes: Welch's estimate without :func:`scipy.signal.welch`'s set-up, the extrema and
level crossings of the cubic Hermite interpolant interval by interval instead of a
:class:`scipy.interpolate.CubicHermiteSpline` scanned by its root finder, the harmonic search over all
candidates at once, and the 0-1 test's mean-square displacement from one inverse real FFT. Each is checked
here against the route it replaces (scipy's, or the definition written out), and the whole classification
of a reduced Fig. 4 sweep (the paper's speed range and record, fewer speeds) is checked against the same
pipeline run on the reference routes (the 0-1 test, too slow by its definition on records this long, is
checked on shorter series): identical regimes, labels, period multiples, maxima clusters and reasons,
numbers equal to round-off.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal
from scipy.interpolate import CubicHermiteSpline

import flutter_ros.analysis.peaks as peaks_module
import flutter_ros.analysis.sections as sections_module
import flutter_ros.analysis.spectral as spectral_module
from flutter_ros.analysis import classify_response, power_spectral_density, zero_one_test
from flutter_ros.analysis._hermite import hermite_extrema, hermite_level_crossings, unique_sorted
from flutter_ros.analysis.peaks import _harmonics
from flutter_ros.integrate.compiled import CompiledBatchStepper
from flutter_ros.model.config import FinConfig
from flutter_ros.model.system import AeroelasticSystem
from flutter_ros.studies.lyapunov import run_with_lyapunov
from flutter_ros.studies.sweep import SweepSettings, _criteria

#: round-off: the fast and the reference routes sum and factor in different orders
RTOL = 1e-9


# ---- the reference routes ----
def reference_welch(x, fs, w, noverlap, nfft, remove_mean):
    return signal.welch(x, fs=fs, window=w, nperseg=w.size, noverlap=noverlap, nfft=nfft,
                        detrend="constant" if remove_mean else False, scaling="density")


def reference_extrema(t, x, xd):
    pp = CubicHermiteSpline(t, x, xd)
    roots = unique_sorted(pp.derivative().roots(discontinuity=False, extrapolate=False), t[-1] - t[0])
    roots = roots[(roots >= t[0]) & (roots <= t[-1])]
    return roots, pp(roots), pp.derivative(2)(roots)


def reference_level_crossings(t, x, xd, y):
    """Every root of the global interpolant minus y (scipy's root finder) in an interval whose samples straddle y."""
    pp = CubicHermiteSpline(t, x, xd)
    roots = unique_sorted(pp.solve(y, discontinuity=False, extrapolate=False), t[-1] - t[0])
    roots = roots[(roots >= t[0]) & (roots <= t[-1])]
    a, b = x[:-1] - y, x[1:] - y
    straddles = ((a < 0.0) & (b >= 0.0)) | ((a > 0.0) & (b <= 0.0))
    interval = np.clip(np.searchsorted(t, roots, side="left") - 1, 0, t.size - 2)  # a root at t_k: interval k-1
    keep = straddles[interval]
    return roots[keep], pp.derivative()(roots[keep])


def reference_harmonics(freq, tolerance, max_harmonic):
    best_count, best_f0, best_n = 1, float("nan"), np.zeros(freq.size, dtype=int)
    for cand in freq:
        f0 = float(cand)
        for _ in range(2):
            n = np.rint(freq / f0).astype(int)
            ok = (n >= 1) & (n <= max_harmonic) & (np.abs(freq - n * f0) <= tolerance * f0)
            if not ok.any():
                break
            f0 = float(np.sum(n[ok] * freq[ok]) / np.sum(n[ok] ** 2))
        n = np.rint(freq / f0).astype(int)
        ok = (n >= 1) & (n <= max_harmonic) & (np.abs(freq - n * f0) <= tolerance * f0)
        if int(ok.sum()) > best_count:
            best_count, best_f0, best_n = int(ok.sum()), f0, np.where(ok, n, 0)
    return best_f0, best_n


def reference_k_c(phi, c, n_cut):
    """K_c from the definitions of Gottwald & Melbourne (2009), lag by lag."""
    j = np.arange(1, phi.size + 1)
    n = np.arange(1, n_cut + 1)
    out = []
    for cc in c:
        z = np.cumsum(phi * np.exp(1j * j * cc))
        m = np.array([np.mean(np.abs(z[k:] - z[:-k]) ** 2) for k in n])
        d = m - phi.mean() ** 2 * (1.0 - np.cos(n * cc)) / (1.0 - np.cos(cc))
        out.append(np.corrcoef(n, d)[0, 1])
    return np.array(out)


# ---- the kernels one by one ----
@pytest.mark.parametrize("options", [{}, {"segment_length": 33}, {"segment_length": 40, "n_fft": 101},
                                     {"detrend": None}, {"window": "blackman", "overlap": 0.3}])
def test_welch_matches_scipy(options):
    rng = np.random.default_rng(1)
    for n in (64, 1001, 16001):
        x = np.sin(0.37 * np.arange(n)) + rng.standard_normal(n) + 3.0
        ps = power_spectral_density(x, 0.025, **options)
        f, p = signal.welch(x, fs=40.0, window=ps.window, nperseg=ps.segment_length, noverlap=ps.overlap,
                            nfft=ps.n_fft, detrend=options.get("detrend", "constant") or False, scaling="density")
        np.testing.assert_array_equal(ps.frequency, f)
        np.testing.assert_allclose(ps.psd, p, rtol=RTOL, atol=0.0)


def _records():
    """Smooth records with a recorded derivative: a two-tone signal, a beating one, a decaying one."""
    t = np.arange(4001) * 0.025
    yield t, np.sin(2.1 * t) + 0.3 * np.sin(6.4 * t + 0.5), 2.1 * np.cos(2.1 * t) + 1.92 * np.cos(6.4 * t + 0.5)
    beat = np.sin(5.0 * t) * np.sin(0.2 * t)
    yield t, beat, 5.0 * np.cos(5.0 * t) * np.sin(0.2 * t) + 0.2 * np.sin(5.0 * t) * np.cos(0.2 * t)
    e = np.exp(-0.3 * t)
    yield t, e * np.cos(3.0 * t), -e * (0.3 * np.cos(3.0 * t) + 3.0 * np.sin(3.0 * t))


def test_hermite_extrema_match_the_spline_root_finder():
    for t, x, xd in _records():
        tc, xc, curvature = hermite_extrema(t, x, xd)
        rt, rx, rc = reference_extrema(t, x, xd)
        assert tc.size == rt.size > 10
        np.testing.assert_allclose(tc, rt, rtol=0.0, atol=RTOL * t[-1])
        np.testing.assert_allclose(xc, rx, rtol=0.0, atol=RTOL * np.max(np.abs(x)))
        np.testing.assert_array_equal(np.sign(curvature), np.sign(rc))


def test_hermite_level_crossings_match_the_spline_root_finder():
    for t, x, xd in _records():
        y = float(np.mean(x))
        tc, vc = hermite_level_crossings(t, x, xd, y)
        rt, rv = reference_level_crossings(t, x, xd, y)
        assert tc.size == rt.size > 10
        np.testing.assert_allclose(tc, rt, rtol=0.0, atol=RTOL * t[-1])
        np.testing.assert_allclose(vc, rv, rtol=0.0, atol=RTOL * np.max(np.abs(xd)))


def test_harmonic_search_matches_the_candidate_loop():
    rng = np.random.default_rng(2)
    for _ in range(500):
        m = int(rng.integers(0, 30))
        f0 = rng.uniform(0.1, 2.0)
        harmonics = f0 * rng.integers(1, 25, m // 2) * (1.0 + 0.02 * rng.standard_normal(m // 2))
        freq = np.unique(np.concatenate([harmonics, rng.uniform(0.05, 20.0, m - m // 2)]))
        f, n = _harmonics(freq, 0.03, 20)
        rf, rn = reference_harmonics(freq, 0.03, 20)
        np.testing.assert_array_equal(n, rn)
        assert (math.isnan(f) and math.isnan(rf)) or f == pytest.approx(rf, rel=RTOL)


@pytest.mark.parametrize("series", ["logistic", "sine", "random_walk"])
def test_zero_one_test_matches_its_definition(series):
    rng = np.random.default_rng(3)
    if series == "logistic":
        x = [0.4]
        for _ in range(1499):
            x.append(3.9 * x[-1] * (1.0 - x[-1]))
        phi = np.array(x)
    elif series == "sine":
        phi = np.sin(0.3 * np.arange(1500)) + 0.5
    else:
        phi = np.cumsum(rng.standard_normal(1500))
    result = zero_one_test(phi, n_c=8, seed=4)
    np.testing.assert_allclose(result.k_c, reference_k_c(phi, result.c, result.n_cut), rtol=0.0, atol=1e-9)


# ---- the whole classification of a reduced Fig. 4 sweep ----
@pytest.fixture(scope="module")
def fig4_records():
    """β and β̇ [deg] of a reduced Fig. 4 sweep: the paper's range 1-120 on a coarse grid, plus speeds in its
    two chaotic bands, 400 units of ω0·t from Table 1's initial conditions."""
    settings = SweepSettings()
    speeds = np.sort(np.concatenate([np.linspace(1.0, 120.0, 24), [14.5, 49.5]]))
    cfg = FinConfig()
    system = AeroelasticSystem(cfg)
    stepper = CompiledBatchStepper(cfg, speeds, systems=[system] * speeds.size, tangent=True,
                                   divergence_bound=math.radians(settings.divergence_bound_deg))
    run, _ = run_with_lyapunov(stepper, settings.n_steps, settings.dt, transient_time=settings.transient)
    ib = system.mode_names.index("beta")
    keep = ~run.diverged
    deg = np.degrees(run.states[:, keep])
    return run.t, deg[:, :, ib], deg[:, :, stepper.n_dof + ib], _criteria(settings)


def _summary(res):
    amp = res.amplitude
    return {
        "exact": (res.regime, res.label, res.period_multiple, res.maxima_clusters, res.reason),
        "numbers": [res.dominant_frequency, res.transient_time, res.envelope.growth_rate,
                    amp.maximum, amp.minimum, amp.mean, amp.rms],
        "k_01": res.k_01,
        "frequencies": res.characteristic.frequency,
        "maxima": np.array([]) if res.maxima is None else res.maxima.x,
        "crossings": np.array([]) if res.poincare is None else res.poincare.xdot,
    }


@pytest.mark.slow
def test_fig4_classification_matches_the_reference_routes(fig4_records, monkeypatch):
    t, beta, beta_dot, criteria = fig4_records
    fast = [_summary(classify_response(t, beta[:, j], beta_dot[:, j], criteria=criteria)) for j in range(beta.shape[1])]
    monkeypatch.setattr(spectral_module, "_welch", reference_welch)
    monkeypatch.setattr(sections_module, "hermite_extrema", reference_extrema)
    monkeypatch.setattr(sections_module, "hermite_level_crossings", reference_level_crossings)
    monkeypatch.setattr(peaks_module, "_harmonics", reference_harmonics)
    ref = [_summary(classify_response(t, beta[:, j], beta_dot[:, j], criteria=criteria)) for j in range(beta.shape[1])]
    regimes = {f["exact"][0] for f in fast}
    assert {"damped", "limit_cycle", "chaotic"} <= regimes  # the sweep crosses Fig. 4's regimes
    assert any(f["exact"][0] == "chaotic" and not math.isnan(f["k_01"]) for f in fast)
    for j, (f, r) in enumerate(zip(fast, ref)):
        assert f["exact"] == r["exact"], j
        np.testing.assert_allclose(f["numbers"], r["numbers"], rtol=RTOL, atol=0.0, err_msg=str(j))
        assert (math.isnan(f["k_01"]) and math.isnan(r["k_01"])) or f["k_01"] == pytest.approx(r["k_01"], abs=1e-12)
        for key in ("frequencies", "maxima", "crossings"):
            assert f[key].size == r[key].size, (j, key)
            np.testing.assert_allclose(f[key], r[key], rtol=RTOL, atol=0.0, err_msg=f"{j} {key}")
