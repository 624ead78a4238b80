"""The one record of a fin trajectory: raw arrays plus named views and the analyses on them.

Modelled on python-control's ``TimeResponseData``: a compute function (``studies.simulate``, the
closed-loop kit, the bag reader, replay) returns a :class:`Trajectory`; the record has named views
(``alpha``, ``beta``, ``alpha_rate``, ``beta_rate``, :meth:`~Trajectory.coordinate`,
:meth:`~Trajectory.rate`), the analyses (:meth:`~Trajectory.psd`, :meth:`~Trajectory.phase_portrait`,
:meth:`~Trajectory.poincare`, :meth:`~Trajectory.regime`, ...) and :meth:`~Trajectory.plot`.

API (stable; the bag reader and the kit build records through it)
-----------------------------------------------------------------
``Trajectory(t, states, mode_names=("alpha", "beta"), *, units="si", hinge_moment=None, offset=None,
speed_nd=None, airspeed_mps=None, region=None, diverged=False, switch_count=0, signals={}, conditions=
ConditionHistory(), metadata={})``

``Trajectory.from_fin_arrays(t, alpha, alpha_rate, beta, beta_rate, hinge_moment=None, *, speed_t=None,
airspeed_mps=None, offset_t=None, offset=None, speed_nd=None, signals=None, conditions=None, metadata=None)``
— from the arrays of a recorded or closed-loop run in SI units (conditions given at their own stamps are
held onto ``t``).

Named views beyond the states: :meth:`~Trajectory.signal` (a series at its own stamps: commands, the
recorded hinge moment, the actuator joint), :attr:`~Trajectory.conditions` (step functions of time:
``run.conditions.at(t)``, ``run.conditions["freeplay.half_width"]``) and :meth:`~Trajectory.condition`
(one condition sampled at ``t``).

Units: with ``units="si"`` time is in s, angles in rad, rates in rad/s, moments in N·m; with
``units="nondim"`` time is t̂ = ω0 t, rates in rad per unit t̂, moments in m0 L³ ω0².
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, TextIO

import numpy as np
import numpy.typing as npt

from flutter_ros.analysis._util import time_label
from flutter_ros.analysis.amplitude import Amplitude
from flutter_ros.analysis.conditions import ConditionHistory, StepFunction
from flutter_ros.analysis.portrait import PhasePortrait
from flutter_ros.analysis.regime import RegimeCriteria, RegimeResult
from flutter_ros.analysis.resample import (
    InterpolationMethod,
    TransientRule,
    distinct_samples,
    interpolate,
    uniform_grid,
)
from flutter_ros.analysis.response import ResponseAnalysis
from flutter_ros.analysis.sections import PoincareSection
from flutter_ros.analysis.spectral import PowerSpectrum
from flutter_ros.model.config import DEG_PER_RAD

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = ["Trajectory", "Units"]

#: "si": s, rad, rad/s, N·m; "nondim": t̂ = ω0 t, rad, rad per unit t̂, m0 L³ ω0²
Units = Literal["si", "nondim"]

_ANGLE_SYMBOL = {"alpha": "\u03b1", "beta": "\u03b2"}


def _column(name: str, values: npt.ArrayLike | None, size: int) -> np.ndarray | None:
    if values is None:
        return None
    arr = np.asarray(values, dtype=float)
    if arr.shape != (size,):
        raise ValueError(f"{name} must have shape ({size},), got {arr.shape}")
    return arr


def _hold(t: np.ndarray, stamps: npt.ArrayLike | None, values: npt.ArrayLike | None) -> np.ndarray | None:
    """``values`` given at ``stamps`` held (zero order) onto ``t``; before the first stamp, the first value."""
    if stamps is None or values is None:
        return None
    stamps, values = np.asarray(stamps, dtype=float), np.asarray(values, dtype=float)
    if values.size == 0:
        return None
    if stamps.shape != values.shape:
        raise ValueError(f"stamps and values differ in shape: {stamps.shape} vs {values.shape}")
    index = np.clip(np.searchsorted(stamps, t, side="right") - 1, 0, values.size - 1)
    return values[index]


@dataclass(frozen=True, eq=False)
class Trajectory:
    """One fin trajectory: states on a time grid, the moments and conditions there, and its analyses.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Sample times, increasing [s, or t̂ with ``units="nondim"``].
    states : ndarray, shape (n, 2·n_dof)
        [ξ..., ξ'...] per sample in the order of ``mode_names`` (rad, and rad/s or rad per unit t̂); a rate
        not recorded is NaN (the analyses then estimate it from a spline of its coordinate).
    mode_names : tuple of str
        Degrees of freedom, e.g. ("alpha", "beta") or ("plunge", "alpha", "beta").
    units : {"si", "nondim"}
        Units of time, rates and moments (see the module docstring).
    hinge_moment : ndarray, shape (n,), optional
        Structural moment through the actuator [N·m, or m0 L³ ω0²].
    offset : ndarray, shape (n,), optional
        Actuator offset in force at each sample [rad].
    speed_nd : ndarray, shape (n,), optional
        Non-dimensional speed V = U∞/(ω0 L) at each sample.
    airspeed_mps : ndarray, shape (n,), optional
        Flight speed U∞ [m/s] at each sample.
    region : ndarray of int, shape (n,), optional
        Freeplay region at each sample (:class:`~flutter_ros.model.freeplay.Region` values).
    diverged : bool
        Whether the run was declared divergent (the samples after it hold the last state inside the bound).
    switch_count : int
        Freeplay switches over the run.
    signals : mapping of str to (stamps, values)
        Further time series at their own stamps (commands, the recorded hinge moment, the actuator joint).
    conditions : ConditionHistory
        The run's conditions as step functions of time (flight speed, offset, live parameters).
    metadata : mapping
        Anything else about the run (recorded parameters, bag path, command counts).
    """

    t: np.ndarray
    states: np.ndarray
    mode_names: tuple[str, ...] = ("alpha", "beta")
    units: Units = "si"
    hinge_moment: np.ndarray | None = None
    offset: np.ndarray | None = None
    speed_nd: np.ndarray | None = None
    airspeed_mps: np.ndarray | None = None
    region: np.ndarray | None = None
    diverged: bool = False
    switch_count: int = 0
    signals: Mapping[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    conditions: ConditionHistory = field(default_factory=ConditionHistory)
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float)
        if t.ndim != 1:
            raise ValueError(f"t must be 1-D, got shape {t.shape}")
        states = np.asarray(self.states, dtype=float)
        if states.shape != (t.size, 2 * len(self.mode_names)):
            raise ValueError(f"states must have shape ({t.size}, {2 * len(self.mode_names)}), got {states.shape}")
        if self.units not in ("si", "nondim"):
            raise ValueError(f"units must be 'si' or 'nondim', got {self.units!r}")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "states", states)
        object.__setattr__(self, "mode_names", tuple(self.mode_names))
        for name in ("hinge_moment", "offset", "speed_nd", "airspeed_mps"):
            object.__setattr__(self, name, _column(name, getattr(self, name), t.size))
        if self.region is not None:
            region = np.asarray(self.region, dtype=int)
            if region.shape != t.shape:
                raise ValueError(f"region must have shape {t.shape}, got {region.shape}")
            object.__setattr__(self, "region", region)

    # ---- constructors ----
    @classmethod
    def from_fin_arrays(
        cls,
        t: npt.ArrayLike,
        alpha: npt.ArrayLike,
        alpha_rate: npt.ArrayLike,
        beta: npt.ArrayLike,
        beta_rate: npt.ArrayLike,
        hinge_moment: npt.ArrayLike | None = None,
        *,
        speed_t: npt.ArrayLike | None = None,
        airspeed_mps: npt.ArrayLike | None = None,
        offset_t: npt.ArrayLike | None = None,
        offset: npt.ArrayLike | None = None,
        speed_nd: npt.ArrayLike | None = None,
        signals: Mapping[str, tuple[np.ndarray, np.ndarray]] | None = None,
        conditions: ConditionHistory | None = None,
        metadata: Mapping[str, Any] | None = None,
    ) -> Trajectory:
        """A record in SI units from the arrays of a recorded or closed-loop run (α, β first-mode order).

        Parameters
        ----------
        t : array_like, shape (n,)
            Sample times [s].
        alpha, beta : array_like, shape (n,)
            Body pitch α and fin rotation β [rad].
        alpha_rate, beta_rate : array_like, shape (n,)
            dα/dt, dβ/dt [rad/s].
        hinge_moment : array_like, shape (n,), optional
            Moment through the actuator [N·m].
        speed_t, airspeed_mps : array_like, optional
            Flight speed U∞ [m/s] at the stamps ``speed_t`` [s], held onto ``t``; without ``speed_t``,
            ``airspeed_mps`` is taken as sampled at ``t``.
        offset_t, offset : array_like, optional
            Actuator offset [rad] at the stamps ``offset_t`` [s], held onto ``t`` (or sampled at ``t``
            without ``offset_t``).
        speed_nd : array_like, shape (n,), optional
            Non-dimensional speed at ``t``.
        signals : mapping, optional
            Further series at their own stamps (e.g. ``{"speed_cmd": (stamps, values)}``).
        conditions : ConditionHistory, optional
            The run's conditions as step functions of time [s].
        metadata : mapping, optional
            Recorded parameters and the like.
        """
        times = np.asarray(t, dtype=float)
        states = np.column_stack([np.asarray(v, dtype=float) for v in (alpha, beta, alpha_rate, beta_rate)]) \
            if times.size else np.empty((0, 4))
        airspeed = _hold(times, speed_t, airspeed_mps) if speed_t is not None else airspeed_mps
        offsets = _hold(times, offset_t, offset) if offset_t is not None else offset
        return cls(times, states, ("alpha", "beta"), units="si", hinge_moment=None if hinge_moment is None
                   else np.asarray(hinge_moment, dtype=float),
                   offset=None if offsets is None else np.asarray(offsets, dtype=float),
                   speed_nd=None if speed_nd is None else np.asarray(speed_nd, dtype=float),
                   airspeed_mps=None if airspeed is None else np.asarray(airspeed, dtype=float),
                   signals=dict(signals or {}), conditions=conditions or ConditionHistory(),
                   metadata=dict(metadata or {}))

    # ---- named views ----
    @property
    def n_dof(self) -> int:
        return len(self.mode_names)

    @property
    def dt(self) -> float:
        """Mean sample spacing [time units]."""
        return (float(self.t[-1]) - float(self.t[0])) / (self.t.size - 1)

    @property
    def state_rate(self) -> float:
        """The states' rate [1/time unit]: 1 / median sample spacing (NaN with fewer than two samples)."""
        if self.t.size < 2:
            return math.nan
        return float(1.0 / np.median(np.diff(self.t)))

    def signal(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """``(stamps, values)`` of the series ``name`` at its own stamps (see :attr:`signals`)."""
        try:
            return self.signals[name]
        except KeyError:
            raise KeyError(f"no signal {name!r} in this trajectory (have {sorted(self.signals)})") from None

    def condition(self, name: str) -> np.ndarray:
        """The condition ``name`` (see :attr:`conditions`) in force at each sample time ``t``."""
        return np.asarray(self.conditions[name].at(self.t))

    @property
    def time_label(self) -> str:
        """Axis label of the time with unit: ``"t [s]"``, or ``"t ω0"`` for a non-dimensional record."""
        return time_label(self.units)

    def coordinate(self, name: str) -> np.ndarray:
        """ξ of DOF ``name`` [rad, or m for a plunge]."""
        return self.states[:, self.mode_names.index(name)]

    def rate(self, name: str) -> np.ndarray:
        """dξ/dt of DOF ``name`` [rad/s, or rad per unit t̂]."""
        return self.states[:, self.n_dof + self.mode_names.index(name)]

    @property
    def alpha(self) -> np.ndarray:
        """Body pitch α [rad]."""
        return self.coordinate("alpha")

    @property
    def beta(self) -> np.ndarray:
        """Fin rotation β relative to the body [rad]."""
        return self.coordinate("beta")

    @property
    def alpha_rate(self) -> np.ndarray:
        return self.rate("alpha")

    @property
    def beta_rate(self) -> np.ndarray:
        return self.rate("beta")

    # ---- new records from this one ----
    def _derived(self, **changes: Any) -> Trajectory:
        """A :class:`Trajectory` (whatever subclass this is) with this record's fields but ``changes``."""
        return Trajectory(**{f.name: getattr(self, f.name) for f in fields(Trajectory)} | changes)

    def _select(self, keep: np.ndarray | slice) -> Trajectory:
        """The samples ``keep`` (a mask or a slice of ``t``); signals, conditions and metadata kept whole."""

        def cut(values: np.ndarray | None) -> np.ndarray | None:
            return None if values is None else values[keep]

        return self._derived(t=self.t[keep], states=self.states[keep], hinge_moment=cut(self.hinge_moment),
                             offset=cut(self.offset), speed_nd=cut(self.speed_nd),
                             airspeed_mps=cut(self.airspeed_mps), region=cut(self.region))

    def window(self, start: float, end: float = math.inf) -> Trajectory:
        """The part with ``start <= t <= end`` [time units] (signals and metadata kept whole)."""
        return self._select((self.t >= start) & (self.t <= end))

    def head(self, n: int) -> Trajectory:
        """The first ``n`` samples (signals and metadata kept whole)."""
        return self._select(slice(0, max(0, int(n))))

    def tail(self, n: int) -> Trajectory:
        """The last ``n`` samples (signals and metadata kept whole)."""
        return self._select(slice(max(0, self.t.size - int(n)), None))

    def relative_to(self, t0: float) -> Trajectory:
        """This record with every time measured from ``t0`` [time units]: ``t``, the signals' stamps and the
        conditions' change times all less ``t0``."""
        signals = {name: (stamps - t0, values) for name, (stamps, values) in self.signals.items()}
        conditions = ConditionHistory({name: StepFunction(function.times - t0, function.values)
                                 for name, function in self.conditions.items()})
        return self._derived(t=self.t - t0, signals=signals, conditions=conditions)

    def resample(self, dt: float | None = None, *, method: InterpolationMethod = "cubic",
                 t_start: float | None = None, t_stop: float | None = None) -> Trajectory:
        """This record on a uniform time grid, as :func:`~flutter_ros.analysis.resample.resample_uniform`
        makes it (samples in time order, the first of repeated stamps kept; no extrapolation).

        The states and the hinge moment are interpolated with ``method`` where they are finite throughout,
        and linearly where they are not (a rate not recorded stays NaN; a non-finite stretch stays where it
        was). The conditions sampled per state (``offset``, ``speed_nd``, ``airspeed_mps``, ``region``) are
        held from the last sample at or before each grid time. Signals, conditions, metadata, ``diverged``
        and ``switch_count`` are kept.

        Parameters
        ----------
        dt : float, optional
            Grid step [time units]; default the median sample spacing.
        method : {"cubic", "linear"}
            Interpolation of the states and the hinge moment (see
            :func:`~flutter_ros.analysis.resample.interpolate`).
        t_start, t_stop : float, optional
            Grid limits [time units], default the first and last sample times; clipped to them.

        Returns
        -------
        Trajectory
            A new record on the grid (a :class:`Trajectory` whatever subclass this record is).
        """
        order, spacing = distinct_samples(self.t)
        t = self.t[order]
        grid = uniform_grid(t, spacing, dt, t_start, t_stop)
        smooth = self.states[order] if self.hinge_moment is None else \
            np.column_stack([self.states[order], self.hinge_moment[order]])
        values = np.empty((grid.size, smooth.shape[1]))
        finite = np.all(np.isfinite(smooth), axis=0)
        if finite.any():
            values[:, finite] = interpolate(t, smooth[:, finite], grid, method).reshape(grid.size, -1)
        for j in np.flatnonzero(~finite):
            values[:, j] = np.interp(grid, t, smooth[:, j])
        held_at = np.searchsorted(t, grid, side="right") - 1

        def held(column: np.ndarray | None) -> np.ndarray | None:
            return None if column is None else column[order][held_at]

        n_states = self.states.shape[1]
        return self._derived(t=grid, states=values[:, :n_states],
                             hinge_moment=None if self.hinge_moment is None else values[:, n_states],
                             offset=held(self.offset), speed_nd=held(self.speed_nd),
                             airspeed_mps=held(self.airspeed_mps), region=held(self.region))

    def state_bytes(self) -> bytes:
        """(t, α, β, α̇, β̇, hinge moment) as little-endian float64 bytes, for determinism checks."""
        moment = self.hinge_moment if self.hinge_moment is not None else np.full(self.t.size, np.nan)
        cols = (self.t, self.alpha, self.beta, self.alpha_rate, self.beta_rate, moment)
        return np.ascontiguousarray(np.column_stack(cols), dtype="<f8").tobytes()

    # ---- analyses ----
    def _analysed_signal(self, signal: str, angle_unit: str) -> tuple[np.ndarray, np.ndarray | None, str]:
        """(x, its recorded rate or None, label) of ``signal`` for :class:`ResponseAnalysis`: the record's
        own arrays for a DOF or moment in its units (no copy), angles scaled for ``angle_unit="deg"``."""
        if angle_unit not in ("rad", "deg"):
            raise ValueError(f"angle_unit must be 'rad' or 'deg', got {angle_unit!r}")
        scale = DEG_PER_RAD if angle_unit == "deg" else 1.0

        def scaled(values: np.ndarray) -> np.ndarray:
            return values * scale if scale != 1.0 else values

        if signal in self.mode_names:
            symbol = _ANGLE_SYMBOL.get(signal, signal)
            return scaled(self.coordinate(signal)), scaled(self.rate(signal)), f"{symbol} [{angle_unit}]"
        if signal == "hinge_moment" and self.hinge_moment is not None:
            unit = "N\u00b7m" if self.units == "si" else "m0 L\u00b3 \u03c90\u00b2"
            return self.hinge_moment, None, f"hinge moment [{unit}]"
        if signal == "offset" and self.offset is not None:
            return scaled(self.offset), None, f"offset [{angle_unit}]"
        raise ValueError(f"no signal {signal!r} in this trajectory (have {self.mode_names} and the recorded moments)")

    def analysis(self, signal: str = "beta", *, transient: TransientRule | None = None,
                 angle_unit: Literal["rad", "deg"] = "rad", label: str | None = None) -> ResponseAnalysis:
        """The :class:`~flutter_ros.analysis.response.ResponseAnalysis` of one signal: a view of this record.

        Parameters
        ----------
        signal : str
            A DOF name ("alpha", "beta"), "hinge_moment" or "offset".
        transient : TransientRule, optional
            Transient discarded by the steady-state analyses.
        angle_unit : {"rad", "deg"}
            Unit of angle signals in the analysis (and its labels).
        label : str, optional
            Axis label of the signal with unit (default e.g. ``"β [deg]"``).

        Returns
        -------
        ResponseAnalysis
            Views of this record's arrays (``t`` uniform, n >= 64), not copies: a DOF's recorded rate is its ẋ.
        """
        x, xdot, default_label = self._analysed_signal(signal, angle_unit)
        return ResponseAnalysis(self.t, x, xdot, label or default_label, self.time_label, transient or TransientRule())

    def psd(self, signal: str = "beta", **options: Any) -> PowerSpectrum:
        """Power spectral density of the steady part of ``signal``.

        Parameters
        ----------
        signal : str
            A DOF name, "hinge_moment" or "offset".
        **options
            Keyword options of :meth:`ResponseAnalysis.psd`.
        """
        return self.analysis(signal).psd(**options)

    def phase_portrait(self, signal: str = "beta") -> PhasePortrait:
        """(x, ẋ) of ``signal`` over the whole record."""
        return self.analysis(signal).phase_portrait()

    def poincare(self, signal: str = "beta", **options: Any) -> PoincareSection:
        """Poincaré section ẋ = 0 of ``signal``.

        Parameters
        ----------
        signal : str
            A DOF name.
        **options
            Keyword options of :meth:`ResponseAnalysis.poincare` (direction, method, discard_transient).
        """
        return self.analysis(signal).poincare(**options)

    def amplitude(self, signal: str = "beta") -> Amplitude:
        """LCO amplitude of the steady part of ``signal``."""
        return self.analysis(signal).amplitude()

    def regime(self, signal: str = "beta", *, criteria: RegimeCriteria | None = None) -> RegimeResult:
        """damped / limit_cycle / chaotic / divergent of ``signal``.

        Parameters
        ----------
        signal : str
            A DOF name, "hinge_moment" or "offset".
        criteria : RegimeCriteria, optional
            Thresholds (in the signal's units, rad for angles); default ``RegimeCriteria()``.
        """
        return self.analysis(signal).regime(criteria=criteria)

    def plot(self, signal: str = "beta", axes: Sequence[Axes] | None = None, *,
             angle_unit: Literal["rad", "deg"] = "deg", **options: Any) -> Sequence[Axes]:
        """The three panels of the paper's Figs. 5-11 for ``signal``: time history, phase diagram, PSD.

        Parameters
        ----------
        signal : str
            A DOF name, "hinge_moment" or "offset".
        axes : sequence of three matplotlib Axes, optional
            Default: a new pyplot figure.
        angle_unit : {"rad", "deg"}
            Unit of angle signals on the axes (default degrees, as the paper).
        **options
            Keyword options of :meth:`ResponseAnalysis.plot` (``regime``, ``peaks``, ``title``, ``f_max``).
        """
        return self.analysis(signal, angle_unit=angle_unit).plot(axes, **options)

    # ---- files ----
    def to_csv(self, path: str | Path) -> None:
        """Write :meth:`write_csv` to a file."""
        with Path(path).open("w", newline="") as stream:
            self.write_csv(stream)

    def write_csv(self, stream: TextIO) -> None:
        """t, α, α̇, β, β̇, hinge moment and (non-dimensional records) region, one row per sample.

        Columns ``t_hat, alpha_rad, alpha_dot_rad, beta_rad, beta_dot_rad, hinge_moment_nondim, region``
        for a non-dimensional record, ``t_s, alpha_rad, alpha_rate_radps, beta_rad, beta_rate_radps,
        hinge_moment_Nm`` for an SI one.
        """
        writer = csv.writer(stream)
        moment = self.hinge_moment if self.hinge_moment is not None else np.full(self.t.size, np.nan)
        cols = [self.t, self.alpha, self.alpha_rate, self.beta, self.beta_rate, moment]
        if self.units == "nondim":
            writer.writerow(["t_hat", "alpha_rad", "alpha_dot_rad", "beta_rad", "beta_dot_rad",
                             "hinge_moment_nondim", "region"])
            region = self.region if self.region is not None else np.zeros(self.t.size, dtype=int)
            for row, reg in zip(np.column_stack(cols), region):
                writer.writerow([repr(float(v)) for v in row] + [int(reg)])
        else:
            writer.writerow(["t_s", "alpha_rad", "alpha_rate_radps", "beta_rad", "beta_rate_radps", "hinge_moment_Nm"])
            for row in np.column_stack(cols):
                writer.writerow([repr(float(v)) for v in row])
