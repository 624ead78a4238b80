"""PSD and characteristic frequencies against closed-form spectra (tones, harmonics, Parseval)."""

import numpy as np
import pytest
from scipy import signal

from flutter_ros.analysis.peaks import characteristic_frequencies, slowest_period
from flutter_ros.analysis.spectral import dominant_frequency, power_spectral_density

DT = 0.01
T = np.arange(0.0, 200.0, DT)


def test_resolution_and_hann_enbw():
    spec = power_spectral_density(np.sin(2 * np.pi * 3.0 * T), DT, segment_length=2000)
    assert spec.resolution == pytest.approx(1.0 / (2000 * DT))
    assert spec.enbw == pytest.approx(1.5 * spec.resolution)  # periodic Hann: N sum(w^2)/sum(w)^2 = 3/2
    assert spec.n_segments == 1 + (T.size - 2000) // 1000
    assert spec.frequency[-1] == pytest.approx(0.5 / DT)
    default = power_spectral_density(np.sin(T), DT)
    assert default.segment_length == T.size // 4


@pytest.mark.parametrize("method", ["welch", "periodogram"])
def test_parseval_variance_of_a_sinusoid(method):
    a = 2.5
    x = a * np.sin(2 * np.pi * 3.0 * T) + 4.0  # the mean is removed (detrend="constant")
    spec = power_spectral_density(x, DT, method=method)
    variance = np.sum(spec.psd) * spec.bin_width
    assert variance == pytest.approx(a**2 / 2.0, rel=1e-2)


def test_harmonic_series_found_within_resolution():
    f0 = 1.3
    th = 2 * np.pi * f0 * T
    x = np.cos(th) + 0.2 * np.cos(2 * th + 0.4) + 0.1 * np.cos(3 * th + 1.0)
    peaks = characteristic_frequencies(power_spectral_density(x, DT))
    np.testing.assert_allclose(peaks.frequency, [f0, 2 * f0, 3 * f0], rtol=0, atol=peaks.resolution / 2)
    np.testing.assert_array_equal(peaks.harmonic_number, [1, 2, 3])
    assert peaks.fundamental == pytest.approx(f0, abs=peaks.resolution / 2)
    assert peaks.dominant_frequency == pytest.approx(f0, abs=peaks.resolution / 2)
    # levels of the harmonics re the fundamental: 20 log10(amplitude ratio)
    np.testing.assert_allclose(peaks.level_db, 20 * np.log10([1.0, 0.2, 0.1]), atol=1.5)


def test_missing_fundamental_below_a_subharmonic_series():
    """Odd harmonics 1, 3, 5 of f0 (a symmetric LCO like the paper's Fig. 8) plus an unrelated tone."""
    f0, f_other = 0.8, 2.9
    th = 2 * np.pi * f0 * T
    x = np.sin(th) + 0.3 * np.sin(3 * th) + 0.1 * np.sin(5 * th) + 0.2 * np.sin(2 * np.pi * f_other * T)
    peaks = characteristic_frequencies(power_spectral_density(x, DT))
    np.testing.assert_allclose(peaks.frequency, [f0, 3 * f0, f_other, 5 * f0], atol=peaks.resolution / 2)
    np.testing.assert_array_equal(peaks.harmonic_number, [1, 3, 0, 5])


def test_unrelated_tones_have_no_fundamental():
    x = np.sin(2 * np.pi * 1.0 * T) + 0.5 * np.sin(2 * np.pi * 2.5 * T)
    peaks = characteristic_frequencies(power_spectral_density(x, DT))
    np.testing.assert_allclose(peaks.frequency, [1.0, 2.5], atol=peaks.resolution / 2)
    assert np.isnan(peaks.fundamental)
    np.testing.assert_array_equal(peaks.harmonic_number, [0, 0])


def test_dynamic_range_and_prominence_thresholds():
    x = np.sin(2 * np.pi * 1.0 * T) + 10 ** (-50 / 20) * np.sin(2 * np.pi * 4.0 * T)  # second tone 50 dB down
    spec = power_spectral_density(x, DT)
    assert characteristic_frequencies(spec).n_peaks == 1
    both = characteristic_frequencies(spec, dynamic_range_db=60.0)
    np.testing.assert_allclose(both.frequency, [1.0, 4.0], atol=spec.resolution / 2)


def test_broadband_chirp_has_no_characteristic_frequency():
    x = signal.chirp(T, f0=2.0, t1=T[-1], f1=8.0)
    peaks = characteristic_frequencies(power_spectral_density(x, DT))
    assert peaks.n_peaks == 0
    assert 2.0 <= peaks.dominant_frequency <= 8.0


def test_dominant_and_slowest_period():
    x = np.sin(2 * np.pi * 0.5 * T) + 3.0 * np.sin(2 * np.pi * 2.0 * T)
    spec = power_spectral_density(x, DT)
    assert dominant_frequency(spec) == pytest.approx(2.0, abs=spec.resolution / 2)
    assert slowest_period(x, DT) == pytest.approx(1 / 0.5, rel=spec.resolution / 0.5)
    assert np.isnan(dominant_frequency(power_spectral_density(np.zeros(T.size), DT)))


def test_rejects_bad_options():
    with pytest.raises(ValueError):
        power_spectral_density(np.ones(100), 0.0)
    with pytest.raises(ValueError):
        power_spectral_density(np.ones(100), DT, segment_length=200)
    with pytest.raises(ValueError):
        power_spectral_density(np.ones(100), DT, method="multitaper")
