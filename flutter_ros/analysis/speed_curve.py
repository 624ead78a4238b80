"""The dominant frequency of a recorded response against flight speed in sliding windows, for speed ramps
(the paper's Fig. 4): :func:`frequency_vs_speed` and its :class:`FrequencySpeedCurve`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from flutter_ros.analysis._util import as_1d, get_axes, json_number, readonly, same_length, uniform_step
from flutter_ros.analysis.regime import RegimeCriteria, classify_response
from flutter_ros.analysis.resample import TransientRule
from flutter_ros.analysis.spectral import dominant_frequency, power_spectral_density

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = ["FrequencySpeedCurve", "frequency_vs_speed"]

_REGIME_COLORS = {"damped": "C0", "limit_cycle": "C2", "chaotic": "C3", "divergent": "C1"}


@dataclass(frozen=True, eq=False)
class FrequencySpeedCurve:
    """Dominant frequency of a response in sliding windows, against the mean speed of each window.

    Attributes
    ----------
    t : ndarray, shape (w,)
        Window centres [s].
    speed : ndarray, shape (w,)
        Mean flight speed over each window [m/s].
    frequency : ndarray, shape (w,)
        Dominant frequency in each window [Hz]: Hann periodogram of the linearly detrended window,
        zero padded to 4x the next power of two, peak refined by parabolic interpolation,
        searched above 2 / window.
    regime : tuple of str, length w
        :func:`~flutter_ros.analysis.regime.classify_response` of each window (whole window
        analysed, no transient dropped).
    window_duration : float
        Window length [s].
    resolution : float
        Frequency resolution 1 / window_duration [Hz].
    """

    t: np.ndarray
    speed: np.ndarray
    frequency: np.ndarray
    regime: tuple[str, ...]
    window_duration: float
    resolution: float

    def bands(self) -> list[dict[str, Any]]:
        """Runs of consecutive windows with one regime: ``{"regime", "speed_from", "speed_to"}`` [m/s]."""
        out: list[dict[str, Any]] = []
        for k, regime in enumerate(self.regime):
            if out and out[-1]["regime"] == regime:
                out[-1]["speed_to"] = json_number(self.speed[k])
            else:
                out.append({"regime": regime, "speed_from": json_number(self.speed[k]),
                            "speed_to": json_number(self.speed[k])})
        return out

    def plot(
        self, ax: Axes | None = None, *, speed_label: str = "U∞ [m/s]", frequency_label: str = "f [Hz]"
    ) -> Axes:
        """Dominant frequency against speed (the paper's Fig. 4), markers coloured by regime,
        error bars of half the resolution.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Default: the current pyplot axes.
        speed_label, frequency_label : str
            Axis labels with units.

        Returns
        -------
        matplotlib Axes
        """
        ax = get_axes(ax)
        ax.plot(self.speed, self.frequency, "-", color="0.6", lw=0.8, zorder=1)
        kinds = np.array(self.regime)
        for regime, color in _REGIME_COLORS.items():
            sel = kinds == regime
            if sel.any():
                ax.errorbar(
                    self.speed[sel], self.frequency[sel], yerr=0.5 * self.resolution, fmt="o", ms=4,
                    capsize=2, color=color, label=regime.replace("_", " "), zorder=2,
                )
        ax.set_xlabel(speed_label)
        ax.set_ylabel(frequency_label)
        ax.set_title(f"dominant frequency in {self.window_duration:.3g} s windows", fontsize=10)
        ax.legend(loc="best", fontsize=8)
        ax.grid(True, alpha=0.3)
        return ax


def frequency_vs_speed(
    t: npt.ArrayLike,
    x: npt.ArrayLike,
    speed_t: npt.ArrayLike,
    speed: npt.ArrayLike,
    *,
    window_duration: float | None = None,
    overlap: float = 0.5,
    criteria: RegimeCriteria | None = None,
) -> FrequencySpeedCurve:
    """Dominant frequency of ``x`` in sliding windows against the window-mean speed.

    Parameters
    ----------
    t : array_like, shape (n,)
        Uniform sample times [s].
    x : array_like, shape (n,)
        Response (any unit).
    speed_t, speed : array_like, shape (m,)
        Speed samples [s], [m/s]; linearly interpolated onto ``t`` (held constant beyond its ends).
    window_duration : float, optional
        Window length [s]; default 1/20 of the record (39 half-overlapping windows).
    overlap : float
        Fraction of a window shared with the next, in [0, 1); default 0.5.
    criteria : RegimeCriteria, optional
        Thresholds of the per-window classification (windows of fewer than 64 samples get
        ``"unknown"``).

    Returns
    -------
    FrequencySpeedCurve
    """
    tt = as_1d("t", t, min_size=32)
    xx = as_1d("x", x)
    same_length(t=tt, x=xx)
    dt = uniform_step(tt)
    st, sv = as_1d("speed_t", speed_t, min_size=1), as_1d("speed", speed)
    same_length(speed_t=st, speed=sv)
    order = np.argsort(st, kind="stable")
    v = np.interp(tt, st[order], sv[order])
    width = (tt[-1] - tt[0]) / 20.0 if window_duration is None else float(window_duration)
    n_win = int(round(width / dt))
    if not 16 <= n_win <= tt.size:
        raise ValueError(f"window of {width:g} s holds {n_win} samples; it needs 16 to {tt.size}")
    if not 0.0 <= overlap < 1.0:
        raise ValueError(f"overlap must be in [0, 1), got {overlap!r}")
    hop = max(1, int(round(n_win * (1.0 - overlap))))
    n_fft = 4 * (1 << int(np.ceil(np.log2(n_win))))
    starts = np.arange(0, tt.size - n_win + 1, hop)
    centre, mean_speed, freq = (np.empty(starts.size) for _ in range(3))
    regimes: list[str] = []
    whole_window = TransientRule(0.0, 0.0, 0.0)
    for k, i in enumerate(starts):
        seg = slice(i, i + n_win)
        spectrum = power_spectral_density(xx[seg], dt, method="periodogram", n_fft=n_fft, detrend="linear")
        freq[k] = dominant_frequency(spectrum)
        centre[k] = 0.5 * (tt[i] + tt[i + n_win - 1])
        mean_speed[k] = float(np.mean(v[seg]))
        if n_win >= 64:
            regimes.append(classify_response(tt[seg], xx[seg], criteria=criteria, transient=whole_window).regime)
        else:
            regimes.append("unknown")
    return FrequencySpeedCurve(
        t=readonly(centre),
        speed=readonly(mean_speed),
        frequency=readonly(freq),
        regime=tuple(regimes),
        window_duration=n_win * dt,
        resolution=1.0 / (n_win * dt),
    )
