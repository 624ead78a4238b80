"""One uniformly sampled signal with its analyses and the paper's three-panel figure: what
:meth:`Trajectory.analysis <flutter_ros.analysis.trajectory.Trajectory.analysis>` returns for one signal of
a record, whose arrays it views (no second record of the run)."""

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
    same_length,
    split_label,
    time_label,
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

__all__ = ["ResponseAnalysis"]


def _read_only_view(a: np.ndarray) -> np.ndarray:
    """``a`` itself seen read-only (no copy): the view cannot change the record it looks at."""
    view = a.view()
    view.setflags(write=False)
    return view


@dataclass(frozen=True, eq=False)
class ResponseAnalysis:
    """One uniformly sampled signal with its analyses (compute methods) and its figure (:meth:`plot`).

    Usually obtained as ``trajectory.analysis(signal)``
    (:meth:`~flutter_ros.analysis.trajectory.Trajectory.analysis`): :attr:`t` and, for a signal in its own
    units, :attr:`x` and :attr:`xdot` are then read-only views of the record's arrays, not copies (an angle
    in degrees is the record's radians scaled). A bare signal: :meth:`from_signal`.

    Parameters
    ----------
    t : array_like, shape (n,)
        Uniform sample times, n >= 64 [time units] (resample first:
        :meth:`~flutter_ros.analysis.trajectory.Trajectory.resample`,
        :func:`~flutter_ros.analysis.resample.resample_uniform`).
    x : array_like, shape (n,)
        The signal, finite [x units].
    xdot : array_like, shape (n,), optional
        Its recorded derivative [x units per time unit]. Without it, or when it is not finite throughout
        (NaN: not recorded), the analyses estimate ẋ from a cubic spline of x (:attr:`xdot` is then None).
    x_label : str
        Axis label of x with unit, e.g. ``"β [deg]"``, ``"hinge moment [N·m]"``.
    time_label : str
        Axis label of the time with unit: ``"t [s]"`` or ``"t ω0"`` (non-dimensional time).
    transient : TransientRule
        Transient discarded by the steady-state analyses.
    """

    t: np.ndarray
    x: np.ndarray
    xdot: np.ndarray | None = None
    x_label: str = "x"
    time_label: str = "t [s]"
    transient: TransientRule = field(default_factory=TransientRule)

    def __post_init__(self) -> None:
        t = as_1d("t", self.t, min_size=64)
        x = as_1d("x", self.x)
        rates = None if self.xdot is None else as_1d("xdot", self.xdot, finite=False)
        same_length(t=t, x=x, xdot=rates)
        if rates is not None and not np.all(np.isfinite(rates)):
            rates = None
        uniform_step(t)
        object.__setattr__(self, "t", _read_only_view(t))
        object.__setattr__(self, "x", _read_only_view(x))
        object.__setattr__(self, "xdot", None if rates is None else _read_only_view(rates))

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
        """A bare signal with the time label of ``units``.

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
        """
        return cls(np.asarray(t, dtype=float), np.asarray(x, dtype=float),
                   None if xdot is None else np.asarray(xdot, dtype=float), x_label, time_label(units),
                   transient or TransientRule())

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
