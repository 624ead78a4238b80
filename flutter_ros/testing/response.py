"""The record of one closed-loop run (SI units) with the analysis API on it."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from flutter_ros.analysis import ResponseAnalysis, TransientRule
from flutter_ros.analysis.regime import RegimeCriteria, RegimeResult

__all__ = ["ClosedLoopResponse"]

_SIGNALS = ("alpha", "beta", "hinge_moment", "offset")


@dataclass(frozen=True, eq=False)
class ClosedLoopResponse:
    """Uniformly sampled closed-loop run: state, hinge moment and the offset the fin saw.

    Attributes
    ----------
    t : ndarray
        Sim time of each state [s], uniform.
    alpha, beta : ndarray
        Body pitch and fin rotation [rad].
    alpha_rate, beta_rate : ndarray
        [rad/s].
    hinge_moment : ndarray
        Structural moment through the actuator [N·m].
    offset : ndarray
        Actuator offset in force over the step that ends at ``t`` [rad].
    speed : ndarray
        Flight speed [m/s].
    commands_sent, commands_dropped : int
        Controller commands issued, and dropped by the injected link.
    bag : Path or None
        The run's MCAP bag (ROS runs with recording on).
    """

    t: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    alpha_rate: np.ndarray
    beta_rate: np.ndarray
    hinge_moment: np.ndarray
    offset: np.ndarray
    speed: np.ndarray
    commands_sent: int = 0
    commands_dropped: int = 0
    bag: Path | None = None

    @property
    def dt(self) -> float:
        """Sample spacing [s]."""
        return (float(self.t[-1]) - float(self.t[0])) / (self.t.size - 1)

    def state_bytes(self) -> bytes:
        """The state stream (t, α, β, α̇, β̇, hinge moment) as float64 bytes, for determinism checks."""
        cols = (self.t, self.alpha, self.beta, self.alpha_rate, self.beta_rate, self.hinge_moment)
        return np.ascontiguousarray(np.column_stack(cols), dtype="<f8").tobytes()

    def window(self, start: float, end: float = math.inf) -> ClosedLoopResponse:
        """The part with ``start <= t <= end`` [s]."""
        keep = (self.t >= start) & (self.t <= end)
        arrays = {n: getattr(self, n)[keep] for n in ("t", "alpha", "beta", "alpha_rate", "beta_rate",
                                                        "hinge_moment", "offset", "speed")}
        return ClosedLoopResponse(**arrays, commands_sent=self.commands_sent,
                                  commands_dropped=self.commands_dropped, bag=self.bag)

    # ---- analysis ----
    def analysis(self, signal: str = "beta", *, transient: TransientRule | None = None) -> ResponseAnalysis:
        """:class:`~flutter_ros.analysis.ResponseAnalysis` of α, β [rad], the hinge moment [N·m] or the offset."""
        if signal not in _SIGNALS:
            raise ValueError(f"signal must be one of {_SIGNALS}, got {signal!r}")
        rate = {"alpha": self.alpha_rate, "beta": self.beta_rate}.get(signal)
        unit = "N·m" if signal == "hinge_moment" else "rad"
        return ResponseAnalysis(self.t, getattr(self, signal), rate, x_label=f"{signal} [{unit}]",
                                time_label="t [s]", transient=transient or TransientRule())

    @cached_property
    def _beta(self) -> ResponseAnalysis:
        return self.analysis("beta")

    def lco_amplitude(self, signal: str = "beta") -> float:
        """Half peak-to-peak after the transient [rad, or N·m for the hinge moment]."""
        a = self._beta if signal == "beta" else self.analysis(signal)
        return a.amplitude().half_peak_to_peak

    def dominant_frequency(self, signal: str = "beta") -> float:
        """Strongest spectral peak of the steady part [Hz] (NaN for a constant signal)."""
        a = self._beta if signal == "beta" else self.analysis(signal)
        return a.characteristic_frequencies().dominant_frequency

    def regime(self, signal: str = "beta", *, criteria: RegimeCriteria | None = None) -> RegimeResult:
        """damped / limit_cycle / chaotic / divergent (:func:`~flutter_ros.analysis.classify_response`)."""
        a = self._beta if signal == "beta" else self.analysis(signal)
        return a.regime(criteria=criteria)

    def settling_time(self, target: float, tolerance: float, signal: str = "beta", *, after: float = 0.0) -> float:
        """First time [s] from which |signal − target| ≤ tolerance to the end (inf if never; ≥ ``after``)."""
        x = getattr(self, signal)
        outside = np.flatnonzero((np.abs(x - target) > tolerance) & (self.t >= after))
        if outside.size == 0:
            return max(float(self.t[0]), after)
        last = int(outside[-1])
        return math.inf if last == self.t.size - 1 else float(self.t[last + 1])

    def peak_hinge_moment(self, *, after: float = 0.0) -> float:
        """max |hinge moment| from ``after`` [s] [N·m]."""
        return float(np.max(np.abs(self.hinge_moment[self.t >= after])))
