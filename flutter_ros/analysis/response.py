"""One signal of a :class:`~flutter_ros.analysis.trajectory.Trajectory` with its analyses and the paper's
three-panel figure: what :meth:`Trajectory.analysis <flutter_ros.analysis.trajectory.Trajectory.analysis>`
returns, a view of the record (no second record of the run)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
import numpy.typing as npt

from flutter_ros.analysis._util import (
    as_1d,
    derivative_label,
    frequency_label,
    split_label,
    uniform_step,
)
from flutter_ros.analysis.amplitude import Amplitude, lco_amplitude
from flutter_ros.analysis.peaks import characteristic_frequencies
from flutter_ros.analysis.portrait import PhasePortrait, phase_portrait
from flutter_ros.analysis.regime import RegimeCriteria, RegimeResult, classify_response
from flutter_ros.analysis.resample import InterpolationMethod, TransientRule
from flutter_ros.analysis.sections import PoincareSection, SectionDirection, poincare_section
from flutter_ros.analysis.spectral import CharacteristicFrequencies, PowerSpectrum, power_spectral_density
from flutter_ros.extras import require

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from flutter_ros.analysis.trajectory import Trajectory

__all__ = ["ResponseAnalysis"]


def _read_only_view(a: np.ndarray) -> np.ndarray:
    """``a`` itself seen read-only (no copy): the view cannot change the record it looks at."""
    view = a.view()
    view.setflags(write=False)
    return view


@dataclass(frozen=True, eq=False)
class ResponseAnalysis:
    """One signal of a uniformly sampled trajectory with its analyses (compute methods) and its figure
    (:meth:`plot`): a view that holds the :class:`~flutter_ros.analysis.trajectory.Trajectory`, not a copy
    of its arrays (:attr:`t` and, for a signal in its own units, :attr:`x` and :attr:`xdot` are read-only
    views of the record's; an angle in degrees is the record's radians scaled).

    Usually obtained as ``trajectory.analysis(signal)``.

    Parameters
    ----------
    trajectory : Trajectory
        The record; its ``t`` must be uniform with n >= 64 samples (see
        :func:`~flutter_ros.analysis.resample.resample_uniform`) and the signal finite.
    signal : str
        A DOF name of the record (``"alpha"``, ``"beta"``, ...), ``"hinge_moment"`` or ``"offset"``. A DOF's
        recorded rate is its ẋ; a rate that is not finite throughout (NaN: not recorded), and the moments,
        have ẋ estimated from a cubic spline of x.
    angle_unit : {"rad", "deg"}
        Unit of an angle signal (DOF or offset) in the analyses and labels.
    transient : TransientRule
        Transient discarded by the steady-state analyses.
    label : str, optional
        Axis label of x with unit; default from the signal, e.g. ``"β [deg]"``, ``"hinge moment [N·m]"``.

    Attributes
    ----------
    t : ndarray, shape (n,)
        The record's sample times [time units], read-only.
    x : ndarray, shape (n,)
        The signal [x units], read-only.
    xdot : ndarray, shape (n,) or None
        Its recorded derivative [x units per time unit], or None (estimated by the analyses).
    x_label, xdot_label, time_label : str
        Axis labels with units (``"β [deg]"``, ``"dβ/dt [deg/s]"``, ``"t [s]"`` or ``"t ω0"``).
    """

    trajectory: Trajectory
    signal: str = "beta"
    angle_unit: Literal["rad", "deg"] = "rad"
    transient: TransientRule = field(default_factory=TransientRule)
    label: str | None = None
    t: np.ndarray = field(init=False, repr=False)
    x: np.ndarray = field(init=False, repr=False)
    xdot: np.ndarray | None = field(init=False, repr=False)
    x_label: str = field(init=False, repr=False)

    def __post_init__(self) -> None:
        values, rates, default_label = self.trajectory._analysed_signal(self.signal, self.angle_unit)
        t = as_1d("t", self.trajectory.t, min_size=64)
        as_1d("x", values)
        if rates is not None and not np.all(np.isfinite(rates)):
            rates = None
        uniform_step(t)
        object.__setattr__(self, "t", _read_only_view(t))
        object.__setattr__(self, "x", _read_only_view(values))
        object.__setattr__(self, "xdot", None if rates is None else _read_only_view(rates))
        object.__setattr__(self, "x_label", self.label or default_label)

    @classmethod
    def from_signal(
        cls,
        t: npt.ArrayLike,
        x: npt.ArrayLike,
        xdot: npt.ArrayLike | None = None,
        *,
        x_label: str = "x",
        units: Literal["si", "nondim"] = "si",
        transient: TransientRule | None = None,
    ) -> ResponseAnalysis:
        """A bare signal as a one-DOF :class:`~flutter_ros.analysis.trajectory.Trajectory` (DOF ``"x"``, in
        the signal's own units) and its view.

        Parameters
        ----------
        t : array_like, shape (n,)
            Uniform sample times, n >= 64 [s, or t̂ = ω0 t with ``units="nondim"``].
        x : array_like, shape (n,)
            Finite signal [x units].
        xdot : array_like, shape (n,), optional
            Its recorded derivative [x units per time unit]; estimated from a cubic spline when omitted.
        x_label : str
            Label of x with unit, e.g. ``"β [deg]"``.
        units : {"si", "nondim"}
            Units of time: labels ``"t [s]"`` or ``"t ω0"``.
        transient : TransientRule, optional
            Transient discarded by the steady-state analyses.

        Returns
        -------
        ResponseAnalysis
            The view of signal ``"x"`` of that record (``.trajectory``).
        """
        from flutter_ros.analysis.trajectory import Trajectory

        values = np.asarray(x, dtype=float)
        rates = np.full(values.shape, np.nan) if xdot is None else np.asarray(xdot, dtype=float)
        if rates.shape != values.shape:
            raise ValueError(f"lengths differ: x={values.shape}, xdot={rates.shape}")
        run = Trajectory(np.asarray(t, dtype=float), np.column_stack([values, rates]), ("x",), units=units)
        return cls(run, "x", "rad", transient or TransientRule(), x_label)

    @property
    def time_label(self) -> str:
        """Label of the time axis with unit: ``"t [s]"``, or ``"t ω0"`` for non-dimensional time."""
        return self.trajectory.time_label

    @property
    def xdot_label(self) -> str:
        """Label of ẋ built from :attr:`x_label` and :attr:`time_label` (``"dβ/dt [deg/s]"``)."""
        return derivative_label(self.x_label, self.time_label)

    @property
    def dt(self) -> float:
        """Sample spacing [time units]."""
        return (float(self.t[-1]) - float(self.t[0])) / (self.t.size - 1)

    @property
    def frequency_label(self) -> str:
        """Frequency axis label in cycles per unit of the time axis."""
        return frequency_label(self.time_label)

    @cached_property
    def steady_start(self) -> int:
        """First sample after the transient (slowest period from the whole-record spectrum)."""
        whole = characteristic_frequencies(power_spectral_density(self.x, self.dt))
        return min(self.transient.start_index(self.t, whole.slowest_period), self.t.size - 32)

    @property
    def transient_time(self) -> float:
        """Start of the steady part [time units]."""
        return float(self.t[self.steady_start])

    def _part(self, discard_transient: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        i0 = self.steady_start if discard_transient else 0
        return self.t[i0:], self.x[i0:], None if self.xdot is None else self.xdot[i0:]

    def psd(self, *, discard_transient: bool = True, **options: Any) -> PowerSpectrum:
        """:func:`~flutter_ros.analysis.spectral.power_spectral_density` of the steady part (or all of x).

        Parameters
        ----------
        discard_transient : bool
            Analyse only the samples after :attr:`transient_time` (default) or the whole record.
        **options
            Keyword options of :func:`~flutter_ros.analysis.spectral.power_spectral_density`.

        Returns
        -------
        PowerSpectrum
        """
        _, x, _ = self._part(discard_transient)
        return power_spectral_density(x, self.dt, **options)

    def characteristic_frequencies(
        self,
        *,
        discard_transient: bool = True,
        spectrum_options: dict[str, Any] | None = None,
        **peak_options: Any,
    ) -> CharacteristicFrequencies:
        """:func:`~flutter_ros.analysis.peaks.characteristic_frequencies` of :meth:`psd`.

        Parameters
        ----------
        discard_transient : bool
            As in :meth:`psd`.
        spectrum_options : dict, optional
            Keyword options of :meth:`psd`.
        **peak_options
            Keyword options of :func:`~flutter_ros.analysis.peaks.characteristic_frequencies`.

        Returns
        -------
        CharacteristicFrequencies
        """
        spectrum = self.psd(discard_transient=discard_transient, **(spectrum_options or {}))
        return characteristic_frequencies(spectrum, **peak_options)

    def phase_portrait(self) -> PhasePortrait:
        """:func:`~flutter_ros.analysis.portrait.phase_portrait` of the whole record."""
        return phase_portrait(self.t, self.x, self.xdot)

    def poincare(
        self,
        *,
        direction: SectionDirection = "decreasing",
        method: InterpolationMethod = "cubic",
        discard_transient: bool = True,
    ) -> PoincareSection:
        """:func:`~flutter_ros.analysis.sections.poincare_section` (ẋ = 0) of the steady part.

        Parameters
        ----------
        direction : {"decreasing", "increasing", "both"}
            Crossing direction of ẋ (default: the maxima of x).
        method : {"cubic", "linear"}
            Interpolation of the crossings.
        discard_transient : bool
            As in :meth:`psd`.

        Returns
        -------
        PoincareSection
        """
        t, x, xdot = self._part(discard_transient)
        return poincare_section(t, x, xdot, direction=direction, method=method)

    def amplitude(self) -> Amplitude:
        """:func:`~flutter_ros.analysis.amplitude.lco_amplitude` of the steady part."""
        t, x, xdot = self._part(True)
        return lco_amplitude(t, x, xdot=xdot, transient=TransientRule(0.0, 0.0, 0.0))

    def regime(self, *, criteria: RegimeCriteria | None = None, seed: int = 0) -> RegimeResult:
        """:func:`~flutter_ros.analysis.regime.classify_response` with this record's transient rule.

        Parameters
        ----------
        criteria : RegimeCriteria, optional
            Thresholds; default ``RegimeCriteria()``.
        seed : int
            Seed of the 0-1 test frequencies.

        Returns
        -------
        RegimeResult
        """
        return classify_response(self.t, self.x, self.xdot, criteria=criteria, transient=self.transient, seed=seed)

    def plot(
        self,
        axes: Sequence[Axes] | None = None,
        *,
        regime: RegimeResult | None = None,
        peaks: CharacteristicFrequencies | None = None,
        title: str | None = None,
        f_max: float | None = None,
    ) -> Sequence[Axes]:
        """The three panels of the paper's Figs. 5-11: (a) time history, (b) phase diagram, (c) PSD.

        Parameters
        ----------
        axes : sequence of three matplotlib Axes, optional
            Default: a new pyplot figure with three side-by-side panels.
        regime : RegimeResult, optional
            Named in the time-history panel title.
        peaks : CharacteristicFrequencies, optional
            Marked and listed on the PSD; default: those of the plotted spectrum, which is of the
            steady part, or of the whole record when ``regime`` is damped or divergent.
        title : str, optional
            Figure title.
        f_max : float, optional
            Upper frequency of the PSD panel [cycles per time unit].

        Returns
        -------
        sequence of three matplotlib Axes
        """
        if axes is None:
            require("matplotlib", extra="plot", purpose="plotting")
            import matplotlib.pyplot as plt

            fig, created = plt.subplots(1, 3, figsize=(15.0, 5.2))
            fig.subplots_adjust(left=0.07, right=0.99, bottom=0.11, top=0.78, wspace=0.32)
            axes = list(created)
        if len(axes) != 3:
            raise ValueError(f"axes must hold three Axes, got {len(axes)}")
        from matplotlib.ticker import ScalarFormatter

        ax_t, ax_p, ax_f = axes
        t_cut = self.transient_time
        ax_t.plot(self.t, self.x, lw=0.8, color="C0")
        ax_t.axvspan(float(self.t[0]), t_cut, color="0.9", zorder=0, label="transient (not analysed)")
        ax_t.set_xlim(float(self.t[0]), float(self.t[-1]))
        formatter = ax_t.yaxis.get_major_formatter()
        if isinstance(formatter, ScalarFormatter):
            formatter.set_useOffset(False)
        ax_t.set_xlabel(self.time_label)
        ax_t.set_ylabel(self.x_label)
        heading = "(a) time history"
        if regime is not None:
            heading += f": {regime.label}"
            if np.isfinite(regime.k_01):
                heading += f", 0-1 test K = {regime.k_01:.2f}"
        ax_t.set_title(heading, fontsize=10)
        ax_t.legend(loc="upper right", fontsize=8)
        ax_t.grid(True, alpha=0.3)
        self.phase_portrait().plot(
            ax_p,
            x_label=self.x_label,
            xdot_label=self.xdot_label,
            time_label=self.time_label,
            transient_time=t_cut,
        )
        ax_p.set_title("(b) phase diagram", fontsize=10)
        # damped and divergent responses are analysed over the whole record, as in classify_response
        whole = regime is not None and regime.regime in ("damped", "divergent")
        spectrum = self.psd(discard_transient=not whole)
        marked = peaks if peaks is not None else characteristic_frequencies(spectrum)
        spectrum.plot(ax_f, peaks=marked, f_max=f_max, frequency_label=self.frequency_label)
        unit = split_label(self.frequency_label)[1]
        ax_f.set_title(
            f"(c) PSD ({spectrum.method}, {spectrum.window}, Δf = {spectrum.resolution:.3g} {unit})\n"
            + marked.legend_text(),
            fontsize=9,
        )
        if title is not None:
            ax_t.figure.suptitle(title)
        return axes
