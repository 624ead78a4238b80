"""The records of a recorded run's report (:func:`flutter_ros.runs.report.analyze_fin_run`): one
:class:`ChannelReport` per analysed channel, and the :class:`BagReport` that
:func:`~flutter_ros.runs.report.write_report` writes."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from flutter_ros.analysis.regime_records import RegimeResult
from flutter_ros.analysis.resample import SampleSpacing
from flutter_ros.analysis.response import ResponseAnalysis
from flutter_ros.analysis.spectral import CharacteristicFrequencies
from flutter_ros.analysis.speed_curve import FrequencySpeedCurve
from flutter_ros.analysis.trajectory import Trajectory
from flutter_ros.runs.aliasing import SamplingAssessment

__all__ = ["AngleUnit", "BagReport", "ChannelReport"]

AngleUnit = Literal["deg", "rad"]


def _json_float(value: float) -> float | None:
    """``value`` for JSON: a float, None when NaN or infinite."""
    return float(value) if math.isfinite(value) else None


@dataclass(frozen=True, eq=False)
class ChannelReport:
    """Analysis of one recorded channel.

    Attributes
    ----------
    name : str
        ``"beta"``, ``"alpha"`` or ``"hinge_moment"``.
    label : str
        Axis label with unit, e.g. ``"β [deg]"``.
    unit : str
        Unit of the values, ``"deg"``, ``"rad"`` or ``"N·m"``.
    regime : RegimeResult
    characteristic : CharacteristicFrequencies or None
        Peaks of the spectrum the regime was decided on (steady part, or the whole record for
        damped and divergent responses; None if the channel is not finite).
    analysis : ResponseAnalysis or None
        The channel on the report's uniform record (:attr:`BagReport.record`; a view of it in the report's unit)
        with its figure (None if the channel is not finite).
    alias_of : float or None
        The model's mode above Nyquist [Hz] whose alias the dominant frequency may be (None: no such mode
        folds there, or the model is unknown); such a frequency is not reported as real.
    aliased_peaks : tuple of (float, float)
        (peak, mode) [Hz] for every spectral peak where a mode above Nyquist folds to.
    """

    name: str
    label: str
    unit: str
    regime: RegimeResult
    characteristic: CharacteristicFrequencies | None
    analysis: ResponseAnalysis | None
    alias_of: float | None = None
    aliased_peaks: tuple[tuple[float, float], ...] = ()

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready summary: the regime summary plus label and unit."""
        out: dict[str, Any] = {"label": self.label, "unit": self.unit}
        out.update(self.regime.as_dict())
        if self.characteristic is not None:
            out["characteristic_frequencies"] = self.characteristic.as_dict()
        out["possible_alias_of_hz"] = self.alias_of
        out["aliased_peaks"] = [{"peak_hz": p, "mode_hz": m} for p, m in self.aliased_peaks]
        return out


@dataclass(frozen=True, eq=False)
class BagReport:
    """Everything :func:`write_report` writes.

    Attributes
    ----------
    channels : tuple of ChannelReport
    frequency_vs_speed : FrequencySpeedCurve or None
        Present when the recorded speed is ramped (range above 1 % of its magnitude).
    series : dict of str to ndarray
        CSV columns at the recorded state stamps, keyed by header (``"t [s]"``, ``"beta [deg]"``, ...).
    unit : {"deg", "rad"}
        Unit of the angles.
    t0 : float
        Stamp of the first analysed state [s]; figure time axes start there.
    record : Trajectory
        The uniform SI record the analyses ran on (the analysed states resampled, cubic, step = median stamp
        spacing; times from :attr:`t0`); the channels' analyses are views of it converted to :attr:`unit`.
    spacing : SampleSpacing
        The spacing of the analysed states' stamps (median, largest gap, count).
    speed_range : (float, float) or None
        Minimum and maximum recorded speed [m/s].
    source : str or None
        Where the data came from (bag path).
    notes : tuple of str
        Channels skipped and why, and what the sampling does not resolve.
    sampling : SamplingAssessment or None
        The state rate against the run's model's modes (:mod:`flutter_ros.runs.aliasing`).
    """

    channels: tuple[ChannelReport, ...]
    frequency_vs_speed: FrequencySpeedCurve | None
    series: Mapping[str, np.ndarray]
    unit: AngleUnit
    t0: float
    record: Trajectory
    spacing: SampleSpacing
    speed_range: tuple[float, float] | None = None
    source: str | None = None
    notes: tuple[str, ...] = field(default_factory=tuple)
    sampling: SamplingAssessment | None = None

    def summary(self) -> dict[str, Any]:
        """JSON-ready summary (frequencies in Hz, angles in :attr:`unit`, moments in N·m)."""
        curve = self.frequency_vs_speed
        return {
            "source": self.source,
            "angle_unit": self.unit,
            "frequency_unit": "Hz",
            "t0_s": _json_float(self.t0),
            "duration_s": _json_float(float(self.record.t[-1] - self.record.t[0])),
            "n_samples": int(self.spacing.n_source),
            "sample_interval_s": {
                "median": _json_float(self.spacing.median_interval),
                "max_gap": _json_float(self.spacing.max_gap),
            },
            "channels": {c.name: c.as_dict() for c in self.channels},
            "speed_m_s": None if self.speed_range is None else {
                "min": _json_float(self.speed_range[0]),
                "max": _json_float(self.speed_range[1]),
                "ramp": curve is not None,
            },
            "frequency_vs_speed": None if curve is None else {
                "window_s": _json_float(curve.window_duration),
                "resolution_hz": _json_float(curve.resolution),
                "n_windows": int(curve.t.size),
                "regime_bands": curve.bands(),
            },
            "sampling": None if self.sampling is None else self.sampling.as_dict(),
            "notes": list(self.notes),
        }
