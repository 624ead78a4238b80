"""Private helpers shared by the analysis modules: input validation, read-only arrays, axis labels."""

from __future__ import annotations

import re
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
from scipy.interpolate import CubicHermiteSpline, CubicSpline, PPoly

from flutter_ros.extras import require

if TYPE_CHECKING:
    from matplotlib.axes import Axes

#: relative tolerance on the sample spacing below which a time vector counts as uniform
UNIFORM_RTOL = 1e-3

_LABEL_RE = re.compile(r"^\s*(?P<symbol>.*?)\s*\[(?P<unit>[^\]]*)\]\s*$")


def as_1d(name: str, values: npt.ArrayLike, *, min_size: int = 1, finite: bool = True) -> np.ndarray:
    """``values`` as a 1-D float64 array, with a ValueError naming ``name`` if it is not one.

    Also raised if it has fewer than ``min_size`` samples, or, with ``finite`` (the default), if any
    value is NaN or infinite.
    """
    a = np.asarray(values, dtype=float)
    if a.ndim != 1:
        raise ValueError(f"{name} must be one-dimensional, got shape {a.shape}")
    if a.size < min_size:
        raise ValueError(f"{name} needs at least {min_size} samples, got {a.size}")
    if finite and not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must contain only finite values")
    return a


def same_length(**arrays: np.ndarray | None) -> None:
    """Raise ValueError unless every array given (None ones are skipped) has the same length."""
    sizes = {name: a.shape[0] for name, a in arrays.items() if a is not None}
    if len(set(sizes.values())) > 1:
        raise ValueError("lengths differ: " + ", ".join(f"{k}={v}" for k, v in sizes.items()))


def uniform_step(t: np.ndarray, *, rtol: float = UNIFORM_RTOL) -> float:
    """The sample spacing of ``t``, a uniformly sampled, increasing time vector (same units as ``t``).

    Raises ValueError if the spacing varies by more than ``rtol`` times the mean step, pointing
    to :func:`flutter_ros.analysis.resample.resample_uniform`.
    """
    if t.size < 2:
        raise ValueError("a time vector needs at least 2 samples")
    d = np.diff(t)
    dt = (t[-1] - t[0]) / (t.size - 1)
    if not dt > 0.0:
        raise ValueError("t must be strictly increasing")
    if np.max(np.abs(d - dt)) > rtol * dt:
        raise ValueError(
            f"t is not uniformly sampled (step varies by more than {rtol:g} of dt = {dt:g}); "
            "resample it first with flutter_ros.analysis.resample.resample_uniform"
        )
    return float(dt)


def readonly(a: npt.ArrayLike) -> np.ndarray:
    """A read-only float64 copy of ``a`` (result objects are immutable)."""
    out = np.array(a, dtype=float)
    out.setflags(write=False)
    return out


def split_label(label: str) -> tuple[str, str]:
    """Split ``"β [deg]"`` into ``("β", "deg")``; a label without brackets has an empty unit."""
    m = _LABEL_RE.match(label)
    if m is None:
        return label.strip(), ""
    return m.group("symbol"), m.group("unit").strip()


def derivative_label(x_label: str, time_label: str) -> str:
    """Axis label of dx/dt built from the labels of x and t, e.g. ``"dβ/dt [deg/s]"``.

    ``x_label`` and ``time_label`` are ``"symbol [unit]"`` labels (a missing unit is left out of the
    result's; a time symbol longer than two characters is parenthesised, ``d(ω0 t)``).
    """
    xs, xu = split_label(x_label)
    ts, tu = split_label(time_label)
    tsym = ts if len(ts) <= 2 else f"({ts})"
    name = f"d{xs}/d{tsym}"
    if xu and tu:
        return f"{name} [{xu}/{tu}]"
    if xu:
        return f"{name} [{xu}]"
    if tu:
        return f"{name} [1/{tu}]"
    return name


def time_label(units: str) -> str:
    """Axis label of time for a record in ``units``: ``"t [s]"`` ("si") or ``"t ω0"`` ("nondim", t̂ = ω0 t)."""
    if units not in ("si", "nondim"):
        raise ValueError(f"units must be 'si' or 'nondim', got {units!r}")
    return "t [s]" if units == "si" else "t \u03c90"


def frequency_label(time_label: str) -> str:
    """Axis label of frequency in cycles per unit of the time axis, e.g. ``"f [Hz]"``."""
    ts, tu = split_label(time_label)
    if tu == "s":
        return "f [Hz]"
    if tu:
        return f"f [cycles/{tu}]"
    return f"f [cycles per unit {ts}]"


def get_axes(ax: Axes | None) -> Axes:
    """``ax``, or the current pyplot axes (pyplot imported only here, lazily)."""
    if ax is not None:
        return ax
    require("matplotlib", extra="plot", purpose="plotting")
    import matplotlib.pyplot as plt

    return plt.gca()


def json_number(value: Any) -> float | int | None:
    """A float or int for JSON, with NaN and infinities as None."""
    if value is None:
        return None
    if isinstance(value, (int, np.integer)):
        return int(value)
    v = float(value)
    return v if np.isfinite(v) else None


def increasing_t(t: npt.ArrayLike) -> np.ndarray:
    """``t`` as a 1-D float array of at least four samples, checked strictly increasing."""
    tt = as_1d("t", t, min_size=4)
    if not np.all(np.diff(tt) > 0.0):
        raise ValueError("t must be strictly increasing")
    return tt


def interpolant(t: np.ndarray, x: np.ndarray, xdot: np.ndarray | None) -> PPoly:
    """C2 not-a-knot cubic spline of x, or the C1 cubic Hermite interpolant of (x, ẋ) if ẋ is known.

    ``t`` are the (strictly increasing) sample times, ``x`` the samples and ``xdot`` their derivative
    with respect to ``t`` (None if not measured); the result is a piecewise polynomial in ``t``.
    """
    if xdot is None:
        return CubicSpline(t, x, bc_type="not-a-knot")
    return CubicHermiteSpline(t, x, xdot)

