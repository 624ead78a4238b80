"""The 0-1 test for chaos (Gottwald & Melbourne 2004, 2009) and a Lyapunov-exponent line fit."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
import scipy.fft

from flutter_ros.analysis._util import as_1d, get_axes, readonly, same_length

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = [
    "ZeroOneResult",
    "LogSeparationFit",
    "zero_one_test",
    "zero_one_stride",
    "lyapunov_from_separation",
]

#: frequencies c are processed this many at a time (bounds the memory of the FFT work arrays)
_C_CHUNK = 16


@dataclass(frozen=True, eq=False)
class ZeroOneResult:
    """Outcome of the 0-1 test: K near 0 for regular dynamics, near 1 for chaos.

    Attributes
    ----------
    k : float
        Median of :attr:`k_c` over the random frequencies.
    k_c : ndarray, shape (n_c,)
        Correlation coefficient between n and the modified mean-square displacement D_c(n).
    c : ndarray, shape (n_c,)
        Frequencies c used [rad per sample].
    n_samples : int
        Length N of the series tested.
    n_cut : int
        Largest displacement n used.
    seed : int
        Seed of the random frequencies.
    """

    k: float
    k_c: np.ndarray
    c: np.ndarray
    n_samples: int
    n_cut: int
    seed: int

    def plot(self, ax: Axes | None = None) -> Axes:
        """Scatter K_c against c, with the median K as a horizontal line."""
        ax = get_axes(ax)
        ax.plot(self.c, self.k_c, ".", ms=4)
        ax.axhline(self.k, color="C3", lw=1.0, label=f"K = {self.k:.3f}")
        ax.set_xlabel("c [rad]")
        ax.set_ylabel("K_c")
        ax.set_ylim(-0.1, 1.1)
        ax.legend(loc="best", fontsize=8)
        ax.grid(True, alpha=0.3)
        return ax


def _translation_sums(x: np.ndarray, c: np.ndarray, width: int, block: int = 128) -> np.ndarray:
    """z_c[j] = sum_{k<=j} x[k] exp(i (k+1) c) per row c, in the first N columns of a zero-padded
    (n_c, >= width) buffer (the padding of :func:`_mean_square_displacement`'s transform).

    The phasors exp(i j c), j = a·block + b + 1, are the products exp(i (a·block + 1) c)·exp(i b c) of two small
    tables of exponentials (round-off ~1e-16: an exponential per entry costs more than the FFTs of the
    test), written straight into the buffer."""
    n_total = x.size
    rows = n_total // block + 1
    buf = np.empty((c.size, max(width, rows * block)), dtype=complex)
    table = buf[:, : rows * block]
    table.shape = (c.size, rows, block)  # a view (raises rather than copy)
    coarse = np.exp(1j * np.outer(c, block * np.arange(rows) + 1))  # (n_c, rows)
    fine = np.exp(1j * np.outer(c, np.arange(block)))  # (n_c, block)
    np.multiply(coarse[:, :, None], fine[:, None, :], out=table)
    z = buf[:, :n_total]
    z *= x
    np.cumsum(z, axis=1, out=z)
    buf[:, n_total:] = 0.0
    return buf


def _mean_square_displacement(padded: np.ndarray, n_total: int, n_cut: int) -> np.ndarray:
    """M(n) = mean_j |z[j+n] - z[j]|**2 over j = 0..N-n-1 for n = 1..n_cut, per row of z (n_c, N), given as
    the first N columns of ``padded`` (zeros after them; ``padded`` is overwritten).

    M(n) (N - n) = sum_{j<N-n} |z_j|**2 + sum_{j>=n} |z_j|**2 - 2 Re sum_j z[j+n] conj z[j]. The lag sums
    (lag 0: the total of |z_j|**2) are the real part of the inverse transform of |Z|**2, i.e. the inverse
    real transform of its even part (|Z_k|**2 + |Z_-k|**2) / 2, from one complex FFT per row of the
    zero-padded z (any length >= N + n_cut avoids the circular wrap for lags up to n_cut; a 5-smooth length
    is the cheapest); the two partial sums are the total less the n last (first) terms."""
    nfft = padded.shape[1]
    first = padded[:, :n_cut]
    last = padded[:, n_total - 1 : n_total - n_cut - 1 : -1]  # n_cut < N
    first_power = np.cumsum(np.square(first.real) + np.square(first.imag), axis=1)
    last_power = np.cumsum(np.square(last.real) + np.square(last.imag), axis=1)
    spec = scipy.fft.fft(padded, axis=1, overwrite_x=True)
    power = np.square(spec.real)
    power += np.square(spec.imag)
    half = nfft // 2 + 1
    even = power[:, :half]
    even[:, 1:] += power[:, : nfft - half : -1]
    even[:, 1:] *= 0.5
    lags = scipy.fft.irfft(even, nfft, axis=1, overwrite_x=True)[:, : n_cut + 1]  # Re z[j+n] conj z[j]
    total = lags[:, :1]
    tail = total - first_power  # sum_{j >= n} |z_j|**2
    head = total - last_power  # sum_{j < N-n} |z_j|**2
    n = np.arange(1, n_cut + 1)
    return (head + tail - 2.0 * lags[:, 1:]) / (n_total - n)


def zero_one_test(
    phi: npt.ArrayLike,
    *,
    n_c: int = 100,
    seed: int = 0,
    n_cut: int | None = None,
    c_range: tuple[float, float] = (np.pi / 5.0, 4.0 * np.pi / 5.0),
) -> ZeroOneResult:
    """Gottwald-Melbourne 0-1 test for chaos, correlation method with the oscillatory term removed.

    For each of ``n_c`` frequencies c drawn uniformly from ``c_range`` with
    ``numpy.random.default_rng(seed)``, the translation variables
    ``p_c(n) + i q_c(n) = sum_{j=1..n} phi(j) exp(i j c)`` give the mean-square displacement
    ``M_c(n) = mean_j |z(j+n) - z(j)|**2`` (mean over the N - n available j), the modified
    ``D_c(n) = M_c(n) - (E phi)**2 (1 - cos nc) / (1 - cos c)`` and
    ``K_c = corr(n, D_c(n))`` for n = 1..n_cut; the result is the median of K_c
    (Gottwald & Melbourne 2009, SIAM J. Appl. Dyn. Syst. 8, 129-145).

    Parameters
    ----------
    phi : array_like, shape (N,)
        Observable sampled at equal intervals, N >= 100. Data from a flow must not be oversampled
        (see :func:`zero_one_stride`); map iterates are used as they are.
    n_c : int
        Number of random frequencies; default 100.
    seed : int
        Seed of the frequency generator (results are deterministic); default 0.
    n_cut : int, optional
        Largest displacement; default N // 10.
    c_range : (float, float)
        Interval of c [rad]; default (π/5, 4π/5), which avoids the resonances at 0 and π.

    Returns
    -------
    ZeroOneResult
    """
    x = as_1d("phi", phi, min_size=100)
    n_total = x.size
    cut = n_total // 10 if n_cut is None else int(n_cut)
    if not 3 <= cut < n_total:
        raise ValueError(f"n_cut must be in [3, N), got {cut}")
    rng = np.random.default_rng(seed)
    c = rng.uniform(c_range[0], c_range[1], size=int(n_c))
    scale = float(np.max(np.abs(x)))
    if scale == 0.0 or np.ptp(x) <= 1e-12 * scale:
        return ZeroOneResult(0.0, readonly(np.zeros(c.size)), readonly(c), n_total, cut, seed)
    n = np.arange(1, cut + 1)
    xi = n - n.mean()
    mean_phi = float(x.mean())
    k_c = np.empty(c.size)
    width = scipy.fft.next_fast_len(n_total + cut + 1, real=True)  # 5-smooth: the inverse transform is real
    for s in range(0, c.size, _C_CHUNK):
        cc = c[s : s + _C_CHUNK]
        m = _mean_square_displacement(_translation_sums(x, cc, width), n_total, cut)
        v_osc = mean_phi**2 * (1.0 - np.cos(np.outer(cc, n))) / (1.0 - np.cos(cc))[:, None]
        d = m - v_osc
        d = d - d.mean(axis=1, keepdims=True)
        norm = np.sqrt(np.sum(d**2, axis=1) * np.sum(xi**2))
        with np.errstate(invalid="ignore", divide="ignore"):
            k_c[s : s + _C_CHUNK] = np.where(norm > 0.0, (d @ xi) / norm, 0.0)
    return ZeroOneResult(float(np.median(k_c)), readonly(k_c), readonly(c), n_total, cut, seed)


def zero_one_stride(x: npt.ArrayLike, *, samples_per_oscillation: float = 8.0, min_samples: int = 500) -> int:
    """Subsampling stride that keeps a sampled flow from being oversampled for the 0-1 test.

    The 0-1 test reads smooth, oversampled data of a chaotic flow as regular (Gottwald &
    Melbourne 2009): the samples must not be so dense that the graph looks smooth. The stride
    makes the mean spacing of consecutive local maxima of ``x`` about ``samples_per_oscillation``
    samples, but never leaves fewer than ``min_samples`` samples (nor is it below 1).

    Parameters
    ----------
    x : array_like, shape (n,)
        Uniformly sampled signal.
    samples_per_oscillation : float
        Target samples between consecutive maxima after subsampling; default 8.
    min_samples : int
        Minimum length of the subsampled series; default 500.

    Returns
    -------
    int
        Use ``x[::stride]``.
    """
    xx = as_1d("x", x, min_size=3)
    d = np.diff(xx)
    n_max = int(np.count_nonzero((d[:-1] > 0.0) & (d[1:] <= 0.0)))
    if n_max == 0:
        return 1
    stride = int(np.floor(xx.size / n_max / samples_per_oscillation))
    return max(1, min(stride, xx.size // max(int(min_samples), 1)))


@dataclass(frozen=True)
class LogSeparationFit:
    """Least-squares line through a log-separation history.

    Attributes
    ----------
    exponent : float
        Slope: the Lyapunov exponent [1 / time unit] (natural log).
    intercept : float
        Log separation at t = 0 of the fitted line.
    stderr : float
        Standard error of the slope [1 / time unit] (NaN with fewer than 3 points).
    t_min, t_max : float
        Fitted time window [time units].
    n_points : int
        Samples in the window.
    """

    exponent: float
    intercept: float
    stderr: float
    t_min: float
    t_max: float
    n_points: int


def lyapunov_from_separation(
    log_growth: npt.ArrayLike,
    t: npt.ArrayLike,
    *,
    t_min: float | None = None,
    t_max: float | None = None,
) -> LogSeparationFit:
    """Fit ``log_growth ≈ λ t + b`` over ``[t_min, t_max]``: λ is the (largest) Lyapunov exponent.

    Parameters
    ----------
    log_growth : array_like, shape (n,)
        Natural log of the separation of two nearby trajectories (or the running sum of the log
        renormalisation factors of a Benettin-type computation), sampled at ``t``.
    t : array_like, shape (n,)
        Times [time units].
    t_min, t_max : float, optional
        Fit window: choose the linear range, after alignment with the unstable direction and
        before saturation at the attractor size. Default: the whole record.

    Returns
    -------
    LogSeparationFit
    """
    g = as_1d("log_growth", log_growth, min_size=2)
    tt = as_1d("t", t, min_size=2)
    same_length(log_growth=g, t=tt)
    lo = tt.min() if t_min is None else float(t_min)
    hi = tt.max() if t_max is None else float(t_max)
    sel = (tt >= lo) & (tt <= hi)
    if np.count_nonzero(sel) < 2:
        raise ValueError("the fit window holds fewer than two samples")
    ts, gs = tt[sel], g[sel]
    tc = ts - ts.mean()
    slope = float(np.sum(tc * (gs - gs.mean())) / np.sum(tc**2))
    intercept = float(gs.mean() - slope * ts.mean())
    resid = gs - (slope * ts + intercept)
    stderr = float(np.sqrt(np.sum(resid**2) / (ts.size - 2) / np.sum(tc**2))) if ts.size > 2 else float("nan")
    return LogSeparationFit(slope, intercept, stderr, float(ts.min()), float(ts.max()), int(ts.size))
