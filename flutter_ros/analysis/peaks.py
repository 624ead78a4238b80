"""Characteristic frequencies of a power spectrum: its peaks, with harmonic recognition (the record,
:class:`~flutter_ros.analysis.spectral.CharacteristicFrequencies`, lives beside the spectrum's).

Frequencies are in cycles per unit of the time axis (see :mod:`flutter_ros.analysis.spectral`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt
from scipy import signal

from flutter_ros.analysis._util import readonly
from flutter_ros.analysis.spectral import (
    CharacteristicFrequencies,
    PowerSpectrum,
    dominant_frequency,
    power_spectral_density,
    refine_peak,
    search_band,
)

__all__ = ["characteristic_frequencies", "slowest_period"]


def _harmonics(freq: np.ndarray, tolerance: float, max_harmonic: int) -> tuple[float, np.ndarray]:
    """Fundamental and harmonic numbers: the peak of which most peaks are integer multiples.

    Every peak is a candidate fundamental, refitted twice by least squares over the peaks it makes
    harmonics (all candidates at once, one row each); the first candidate with the largest count (at
    least two) wins."""
    if freq.size < 2:  # a fundamental needs two peaks
        return float("nan"), np.zeros(freq.size, dtype=int)

    def harmonic(f0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = np.rint(freq[None, :] / f0[:, None]).astype(int)
        ok = (n >= 1) & (n <= max_harmonic) & (np.abs(freq[None, :] - n * f0[:, None]) <= tolerance * f0[:, None])
        return n, ok

    f0 = freq.astype(float)
    for _ in range(2):
        n, ok = harmonic(f0)
        found = ok.any(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            fit = np.sum(np.where(ok, n * freq[None, :], 0.0), axis=1) / np.sum(np.where(ok, n**2, 0), axis=1)
        f0 = np.where(found, fit, f0)
    n, ok = harmonic(f0)
    counts = ok.sum(axis=1)
    best = int(np.argmax(counts))
    if counts[best] <= 1:
        return float("nan"), np.zeros(freq.size, dtype=int)
    return float(f0[best]), np.where(ok[best], n[best], 0)


def characteristic_frequencies(
    spectrum: PowerSpectrum,
    *,
    prominence_db: float = 10.0,
    dynamic_range_db: float = 40.0,
    prominence_halfwidth: float = 10.0,
    f_min: float | None = None,
    f_max: float | None = None,
    harmonic_tolerance: float = 0.03,
    max_harmonic: int = 20,
    max_peaks: int | None = None,
) -> CharacteristicFrequencies:
    """Peaks of the PSD that stand out, with the fundamental and harmonic number of each.

    A bin is a characteristic frequency if it is a local maximum of the dB spectrum with
    topographic prominence at least ``prominence_db`` (:func:`scipy.signal.find_peaks`, evaluated
    within ``prominence_halfwidth`` resolution cells either side, so that a broad-band hump does
    not count as a peak however high it is), lies in
    ``[f_min, f_max]``, and is within ``dynamic_range_db`` of the largest PSD value in that band. Peak
    ``f_k`` is the n-th harmonic of ``f0`` if ``|f_k - n f0| <= harmonic_tolerance * f0`` with
    ``1 <= n <= max_harmonic``; the fundamental is the peak that makes the most peaks (at least
    two, itself included) harmonics, lowest first on ties, then refitted by least squares
    ``f0 = sum(n f) / sum(n**2)`` over its harmonics.

    Parameters
    ----------
    spectrum : PowerSpectrum
    prominence_db : float
        Minimum prominence [dB]; default 10 dB (a tenfold power ratio to the surrounding valleys).
    dynamic_range_db : float
        Peaks more than this below the largest PSD value in the band are ignored [dB]; default 40 dB.
    prominence_halfwidth : float
        Half-width of the prominence window in resolution cells; default 10.
    f_min, f_max : float, optional
        Band searched [cycles per time unit]; default from two resolution cells (clear of the
        main lobe around 0 left by mean removal) to Nyquist.
    harmonic_tolerance : float
        Harmonic matching tolerance as a fraction of the fundamental; default 0.03.
    max_harmonic : int
        Highest harmonic number considered; default 20.
    max_peaks : int, optional
        Keep only the strongest ``max_peaks`` peaks.

    Returns
    -------
    CharacteristicFrequencies
    """
    level = spectrum.db()
    lo, hi = search_band(spectrum, f_min, f_max)
    wlen = 2 * int(np.ceil(prominence_halfwidth * spectrum.resolution / spectrum.bin_width)) + 1
    idx, props = signal.find_peaks(level, prominence=prominence_db, wlen=max(wlen, 3))
    prom = props["prominences"]
    inband = (spectrum.frequency[idx] >= lo) & (spectrum.frequency[idx] <= hi)
    idx, prom = idx[inband], prom[inband]
    band = (spectrum.frequency >= lo) & (spectrum.frequency <= hi)
    if idx.size:
        keep = level[idx] >= float(level[band].max()) - dynamic_range_db
        idx, prom = idx[keep], prom[keep]
    if max_peaks is not None and idx.size > max_peaks:
        top = np.argsort(level[idx])[::-1][:max_peaks]
        idx, prom = idx[top], prom[top]
    refined = np.array([refine_peak(spectrum.frequency, level, int(k)) for k in idx]).reshape(-1, 2)
    order = np.argsort(refined[:, 0])
    freq, lev, prom = refined[order, 0], refined[order, 1], prom[order]
    if freq.size:
        dominant = float(freq[np.argmax(lev)])
        lev = lev - lev.max()
    else:
        dominant = dominant_frequency(spectrum, f_min=lo, f_max=hi)
    f0, numbers = _harmonics(freq, harmonic_tolerance, max_harmonic)
    numbers.setflags(write=False)
    return CharacteristicFrequencies(
        frequency=readonly(freq),
        level_db=readonly(lev),
        prominence_db=readonly(prom),
        harmonic_number=numbers,
        fundamental=f0,
        dominant_frequency=dominant,
        resolution=spectrum.resolution,
        prominence_threshold_db=float(prominence_db),
        dynamic_range_db=float(dynamic_range_db),
        prominence_halfwidth=float(prominence_halfwidth),
        harmonic_tolerance=float(harmonic_tolerance),
    )


def slowest_period(x: npt.ArrayLike, dt: float, **psd_options: Any) -> float:
    """Period of the lowest characteristic frequency of ``x`` (of the dominant one if none).

    Used by :class:`flutter_ros.analysis.resample.TransientRule`.

    Parameters
    ----------
    x : array_like, shape (n,)
        Uniformly sampled signal.
    dt : float
        Sample spacing [time units].
    **psd_options
        Keyword options of :func:`power_spectral_density`.

    Returns
    -------
    float
        [time units]; NaN if the signal has no spectral content above two resolution cells.
    """
    return characteristic_frequencies(power_spectral_density(x, dt, **psd_options)).slowest_period

