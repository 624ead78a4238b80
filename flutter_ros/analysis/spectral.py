"""Power spectral density (Welch or periodogram), its dominant frequency, and the record of its characteristic
frequencies (found by :func:`flutter_ros.analysis.peaks.characteristic_frequencies`).

Frequencies are in cycles per unit of the time axis (Hz for seconds; cycles per unit t̂ = ω0·t
for the non-dimensional model); multiply by 2π for angular frequencies.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import numpy.typing as npt
import scipy.fft
from scipy import signal

from flutter_ros.analysis._util import as_1d, get_axes, json_number, readonly

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = [
    "SpectrumMethod",
    "PowerSpectrum",
    "CharacteristicFrequencies",
    "power_spectral_density",
    "dominant_frequency",
]

SpectrumMethod = Literal["welch", "periodogram"]

#: levels more than this far below the maximum are clipped before taking logarithms [dB]
_FLOOR_DB = 300.0


@dataclass(frozen=True, eq=False)
class PowerSpectrum:
    """One-sided power spectral density estimate of a uniformly sampled real signal.

    Attributes
    ----------
    frequency : ndarray, shape (m,)
        Bin frequencies ``k * bin_width``, from 0 to the Nyquist frequency [cycles per time unit].
    psd : ndarray, shape (m,)
        Power spectral density [x-units² per (cycle per time unit)], one-sided: the integral over
        ``frequency`` equals the variance of the (detrended) signal.
    dt : float
        Sample spacing of the signal [time units].
    method : {"welch", "periodogram"}
        Estimator used.
    window : str
        Taper applied to each segment (scipy.signal.get_window name, periodic form).
    segment_length : int
        Samples per segment (the whole record for the periodogram).
    overlap : int
        Samples shared by consecutive segments.
    n_fft : int
        FFT length per segment (``>= segment_length``; zero padding refines the grid, not the resolution).
    n_segments : int
        Number of averaged segments.
    resolution : float
        Frequency resolution ``1 / (segment_length * dt)`` [cycles per time unit].
    enbw : float
        Equivalent noise bandwidth of the window ``fs * sum(w**2) / sum(w)**2`` (1.5 resolution
        cells for Hann) [cycles per time unit].
    """

    frequency: np.ndarray
    psd: np.ndarray
    dt: float
    method: SpectrumMethod
    window: str
    segment_length: int
    overlap: int
    n_fft: int
    n_segments: int
    resolution: float
    enbw: float

    @property
    def fs(self) -> float:
        """Sampling frequency [samples per time unit]."""
        return 1.0 / self.dt

    @property
    def nyquist(self) -> float:
        """Nyquist frequency [cycles per time unit]."""
        return 0.5 / self.dt

    @property
    def bin_width(self) -> float:
        """Spacing of :attr:`frequency` [cycles per time unit]."""
        return 1.0 / (self.n_fft * self.dt)

    @property
    def angular_frequency(self) -> np.ndarray:
        """``2π * frequency`` [rad per time unit], shape (m,)."""
        return 2.0 * np.pi * self.frequency

    def db(self) -> np.ndarray:
        """``10 log10(psd / max(psd))`` [dB re the largest bin], floored 300 dB down; shape (m,)."""
        top = float(np.max(self.psd))
        if not top > 0.0:
            return np.full(self.psd.shape, -_FLOOR_DB)
        return 10.0 * np.log10(np.maximum(self.psd / top, 10.0 ** (-_FLOOR_DB / 10.0)))

    def plot(
        self,
        ax: Axes | None = None,
        *,
        peaks: CharacteristicFrequencies | None = None,
        f_max: float | None = None,
        frequency_label: str = "f",
        annotate: bool = True,
        color: str = "C0",
    ) -> Axes:
        """Plot the PSD in dB re its maximum, marking and listing ``peaks`` if given.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Default: the current pyplot axes.
        peaks : CharacteristicFrequencies, optional
            Marked with triangles and listed in the axes title.
        f_max : float, optional
            Upper frequency limit [cycles per time unit]; default 1.5x the highest peak (without
            peaks, 1.5x the highest frequency within 60 dB of the maximum), never beyond Nyquist.
        frequency_label : str
            x-axis label, e.g. ``"f [Hz]"``.
        annotate : bool
            Write each peak's frequency (and harmonic number n of nf₀) above its marker; with more
            than six peaks only the harmonic numbers.
        color : str
            Line colour.

        Returns
        -------
        matplotlib Axes
        """
        ax = get_axes(ax)
        level = self.db()
        ax.plot(self.frequency, level, color=color, lw=1.0)
        if f_max is not None:
            top = float(f_max)
        elif peaks is not None and peaks.frequency.size:
            top = 1.5 * float(peaks.frequency.max()) + 5.0 * self.resolution
        else:
            top = 1.5 * float(self.frequency[np.flatnonzero(level >= -60.0)[-1]]) + 5.0 * self.resolution
        top = min(top, self.nyquist)
        if peaks is not None and peaks.frequency.size:
            at = np.interp(peaks.frequency, self.frequency, level)
            ax.plot(peaks.frequency, at + 3.0, "v", color="C3", ms=6)
            if annotate:
                few = peaks.n_peaks <= 6
                for f, y, n in zip(peaks.frequency, at, peaks.harmonic_number):
                    if few:
                        text = f"{f:.4g}" + (f" ({n}f₀)" if n > 0 else "")
                        ax.annotate(text, (f, y + 5.0), fontsize=8, rotation=90, ha="center", va="bottom")
                    elif n > 0:
                        ax.annotate(str(n), (f, y + 5.0), fontsize=7, ha="center", va="bottom")
            ax.set_title(peaks.legend_text(), fontsize=9)
        in_view = level[self.frequency <= top]
        bottom = max(float(in_view.min()) if in_view.size else -100.0, -100.0)
        ax.set_xlim(0.0, top)
        ax.set_ylim(bottom - 5.0, 25.0 if annotate and peaks is not None else 5.0)
        ax.set_xlabel(frequency_label)
        ax.set_ylabel("PSD [dB re max]")
        ax.grid(True, alpha=0.3)
        return ax


@dataclass(frozen=True, eq=False)
class CharacteristicFrequencies:
    """Spectral peaks of a :class:`PowerSpectrum`, sorted by frequency, with harmonic numbers.

    Attributes
    ----------
    frequency : ndarray, shape (k,)
        Peak frequencies refined by parabolic interpolation of the dB spectrum over the three
        bins around each local maximum, ascending [cycles per time unit].
    level_db : ndarray, shape (k,)
        Peak levels in dB re the strongest peak (0 for the strongest, negative otherwise).
    prominence_db : ndarray, shape (k,)
        Topographic prominence of each peak in the dB spectrum [dB].
    harmonic_number : ndarray of int, shape (k,)
        n such that the peak is the n-th multiple of :attr:`fundamental`; 0 if it is not one.
    fundamental : float
        Fundamental frequency, least-squares fitted to its harmonics (NaN if fewer than two peaks
        are integer multiples of one peak) [cycles per time unit].
    dominant_frequency : float
        Frequency of the strongest peak (of the strongest bin above ``f_min`` if no peak passes)
        [cycles per time unit].
    resolution : float
        Resolution of the spectrum the peaks come from [cycles per time unit].
    prominence_threshold_db, dynamic_range_db, prominence_halfwidth, harmonic_tolerance : float
        Criteria used (see :func:`characteristic_frequencies`).
    """

    frequency: np.ndarray
    level_db: np.ndarray
    prominence_db: np.ndarray
    harmonic_number: np.ndarray
    fundamental: float
    dominant_frequency: float
    resolution: float
    prominence_threshold_db: float
    dynamic_range_db: float
    prominence_halfwidth: float
    harmonic_tolerance: float

    @property
    def n_peaks(self) -> int:
        """Number of characteristic frequencies."""
        return int(self.frequency.size)

    @property
    def is_harmonic(self) -> np.ndarray:
        """Boolean mask, shape (k,): peak is a multiple of the fundamental."""
        return self.harmonic_number > 0

    @property
    def slowest_period(self) -> float:
        """1 / lowest characteristic frequency (1 / dominant frequency if none; NaN if neither) [time units]."""
        f = float(self.frequency.min()) if self.n_peaks else self.dominant_frequency
        return 1.0 / f if np.isfinite(f) and f > 0.0 else float("nan")

    def legend_text(self, digits: int = 4, per_line: int = 6, max_values: int = 18) -> str:
        """``"characteristic frequencies:\n0.727, 1.453, ..."``: ``digits`` significant digits,
        ``per_line`` values per line, at most ``max_values`` values."""
        if not self.n_peaks:
            return "no characteristic frequencies"
        values = [f"{f:.{digits}g}" for f in self.frequency[:max_values]]
        lines = [", ".join(values[i : i + per_line]) for i in range(0, len(values), per_line)]
        more = f" (+{self.n_peaks - max_values} more)" if self.n_peaks > max_values else ""
        return "characteristic frequencies:\n" + ",\n".join(lines) + more

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready summary (NaN as None)."""
        return {
            "frequencies": [json_number(f) for f in self.frequency],
            "level_db": [json_number(v) for v in self.level_db],
            "harmonic_numbers": [int(n) for n in self.harmonic_number],
            "fundamental": json_number(self.fundamental),
            "dominant_frequency": json_number(self.dominant_frequency),
            "resolution": json_number(self.resolution),
        }


def power_spectral_density(
    x: npt.ArrayLike,
    dt: float,
    *,
    method: SpectrumMethod = "welch",
    window: str = "hann",
    segment_length: int | None = None,
    overlap: float = 0.5,
    n_fft: int | None = None,
    detrend: Literal["constant", "linear"] | None = "constant",
) -> PowerSpectrum:
    """One-sided PSD of a uniformly sampled real signal (Welch 1967, or a tapered periodogram).

    Parameters
    ----------
    x : array_like, shape (n,)
        Finite signal samples, uniformly spaced by ``dt``.
    dt : float
        Sample spacing [time units]; frequencies come out in cycles per time unit.
    method : {"welch", "periodogram"}
        ``"welch"`` (default): average of overlapping tapered segments; ``"periodogram"``: one
        tapered segment spanning the whole record (finest resolution, highest variance).
    window : str
        Taper, any :func:`scipy.signal.get_window` name; default ``"hann"``.
    segment_length : int, optional
        Welch segment length [samples]; default ``n // 4`` (seven half-overlapping segments,
        resolution 4 / T for a record of duration T), at least 8 samples and at most n.
    overlap : float
        Welch segment overlap as a fraction of ``segment_length``, in [0, 1); default 0.5.
    n_fft : int, optional
        FFT length (zero padding), ``>= segment_length``; default ``segment_length``.
    detrend : {"constant", "linear", None}
        Per-segment detrending; default removes the mean.

    Returns
    -------
    PowerSpectrum
    """
    xx = as_1d("x", x, min_size=8)
    if not (np.isfinite(dt) and dt > 0.0):
        raise ValueError(f"dt must be positive and finite, got {dt!r}")
    n = xx.size
    fs = 1.0 / dt
    if method == "periodogram":
        nperseg = n
        noverlap = 0
    elif method == "welch":
        nperseg = min(n, max(8, n // 4)) if segment_length is None else int(segment_length)
        if not 8 <= nperseg <= n:
            raise ValueError(f"segment_length must be in [8, {n}], got {segment_length!r}")
        if not 0.0 <= overlap < 1.0:
            raise ValueError(f"overlap must be in [0, 1), got {overlap!r}")
        noverlap = int(round(overlap * nperseg))
        noverlap = min(noverlap, nperseg - 1)
    else:
        raise ValueError(f"method must be 'welch' or 'periodogram', got {method!r}")
    nfft = nperseg if n_fft is None else int(n_fft)
    if nfft < nperseg:
        raise ValueError(f"n_fft = {nfft} must be >= segment_length = {nperseg}")
    detrend_arg: Any = False if detrend is None else detrend
    w = _window(window, nperseg)
    if method == "welch" and detrend in ("constant", None):
        f, p = _welch(xx, fs, w, noverlap, nfft, detrend == "constant")
        n_segments = 1 + (n - nperseg) // (nperseg - noverlap)
    elif method == "welch":
        f, p = signal.welch(
            xx, fs=fs, window=window, nperseg=nperseg, noverlap=noverlap, nfft=nfft,
            detrend=detrend_arg, scaling="density",
        )
        n_segments = 1 + (n - nperseg) // (nperseg - noverlap)
    else:
        f, p = signal.periodogram(xx, fs=fs, window=window, nfft=nfft, detrend=detrend_arg, scaling="density")
        n_segments = 1
    enbw = fs * float(np.sum(w**2) / np.sum(w) ** 2)
    return PowerSpectrum(
        frequency=readonly(f),
        psd=readonly(p),
        dt=float(dt),
        method=method,
        window=window,
        segment_length=int(nperseg),
        overlap=int(noverlap),
        n_fft=int(nfft),
        n_segments=int(n_segments),
        resolution=fs / nperseg,
        enbw=enbw,
    )


@lru_cache(maxsize=32)
def _window(window: str, n: int) -> np.ndarray:
    """:func:`scipy.signal.get_window` (periodic form), read-only and cached: records of one sweep share it."""
    return readonly(signal.get_window(window, n))


def _welch(x: np.ndarray, fs: float, w: np.ndarray, noverlap: int, nfft: int, remove_mean: bool
           ) -> tuple[np.ndarray, np.ndarray]:
    """Welch's density estimate as :func:`scipy.signal.welch` computes it (mean of the one-sided periodograms
    of the complete segments, each detrended by its mean or not, tapered by ``w``), without its
    general-purpose set-up; the figures agree with scipy's to round-off."""
    nperseg = w.size
    step = nperseg - noverlap
    count = 1 + (x.size - nperseg) // step
    seg = np.lib.stride_tricks.as_strided(x, shape=(count, nperseg), strides=(step * x.strides[0], x.strides[0]))
    if remove_mean:
        seg = seg - seg.mean(axis=1, keepdims=True)
    spec = scipy.fft.rfft(seg * w, n=nfft, axis=1)
    p = (spec.real**2 + spec.imag**2).mean(axis=0) / (fs * float(np.sum(w * w)))
    p[1 : nfft // 2 + 1 if nfft % 2 else nfft // 2] *= 2.0
    return np.fft.rfftfreq(nfft, 1.0 / fs), p


def refine_peak(frequency: np.ndarray, level: np.ndarray, k: int) -> tuple[float, float]:
    """Vertex of the parabola through the three dB levels around bin ``k``: (frequency, level)."""
    if k <= 0 or k >= level.size - 1:
        return float(frequency[k]), float(level[k])
    a, b, c = level[k - 1], level[k], level[k + 1]
    denom = a - 2.0 * b + c
    if not denom < 0.0:
        return float(frequency[k]), float(b)
    delta = 0.5 * (a - c) / denom
    step = frequency[1] - frequency[0]
    return float(frequency[k] + delta * step), float(b - 0.25 * (a - c) * delta)


def search_band(spectrum: PowerSpectrum, f_min: float | None, f_max: float | None) -> tuple[float, float]:
    """The band searched for peaks [cycles per time unit]: from two resolution cells (clear of the main
    lobe of the removed mean) to Nyquist unless given."""
    lo = 2.0 * spectrum.resolution if f_min is None else float(f_min)
    hi = spectrum.nyquist if f_max is None else float(f_max)
    return lo, hi


def dominant_frequency(
    spectrum: PowerSpectrum, *, f_min: float | None = None, f_max: float | None = None
) -> float:
    """Frequency of the largest PSD bin in ``[f_min, f_max]``, refined by parabolic interpolation.

    Parameters
    ----------
    spectrum : PowerSpectrum
    f_min, f_max : float, optional
        Band searched [cycles per time unit]; default from two resolution cells (clear of the
        main lobe of the removed mean) to Nyquist.

    Returns
    -------
    float
        [cycles per time unit]; NaN if the band holds no bin or the signal is identically zero.
    """
    lo, hi = search_band(spectrum, f_min, f_max)
    idx = np.flatnonzero((spectrum.frequency >= lo) & (spectrum.frequency <= hi))
    if idx.size == 0 or not np.max(spectrum.psd[idx]) > 0.0:
        return float("nan")
    k = int(idx[np.argmax(spectrum.psd[idx])])
    return refine_peak(spectrum.frequency, spectrum.db(), k)[0]

