"""The record of one closed-loop run (SI units) with the analysis API on it."""

from __future__ import annotations

import math
from functools import cached_property
from pathlib import Path
from typing import Literal

import numpy as np

from flutter_ros.analysis import ResponseAnalysis, TransientRule
from flutter_ros.analysis.regime import RegimeCriteria, RegimeResult
from flutter_ros.analysis.trajectory import Trajectory
from flutter_ros.fin.monitor import ResponseSummary, ResponseWindow

__all__ = ["ClosedLoopResponse", "command_effect_delays"]

_SIGNALS = ("alpha", "beta", "hinge_moment", "offset")


class ClosedLoopResponse(Trajectory):
    """Uniformly sampled closed-loop run (a :class:`~flutter_ros.analysis.trajectory.Trajectory` in SI
    units): state, hinge moment and the offset the fin saw, with the kit's figures of merit.

    Parameters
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
    airspeed_mps : ndarray
        Flight speed U∞ at each state [m/s].
    commands_sent, commands_dropped : int
        Controller commands issued, and dropped by the injected link.
    bag : Path or None
        The run's MCAP bag (ROS runs with recording on).
    command_delays : ndarray, optional
        Command-to-effect delay of each command that reached the fin: from its arrival at the sim to the first
        state that reflects it [s] (:meth:`delay_summary`); empty when not measured.

    The record's fields are the :class:`~flutter_ros.analysis.trajectory.Trajectory`'s: ``states`` is
    [α, β, α̇, β̇] per sample, ``mode_names`` ("alpha", "beta"); ``speed_nd`` and ``region`` are None
    (not measured through ROS), ``diverged`` False and ``switch_count`` 0, ``signals`` and ``conditions``
    empty; ``metadata`` holds the command counts and the bag.
    """

    def __init__(self, t: np.ndarray, alpha: np.ndarray, beta: np.ndarray, alpha_rate: np.ndarray,
                 beta_rate: np.ndarray, hinge_moment: np.ndarray, offset: np.ndarray, airspeed_mps: np.ndarray,
                 commands_sent: int = 0, commands_dropped: int = 0, bag: Path | None = None,
                 command_delays: np.ndarray | None = None) -> None:
        super().__init__(np.asarray(t, dtype=float),
                         np.column_stack([np.asarray(v, dtype=float) for v in (alpha, beta, alpha_rate, beta_rate)]),
                         ("alpha", "beta"), units="si", hinge_moment=hinge_moment, offset=offset,
                         airspeed_mps=airspeed_mps, metadata={"commands_sent": int(commands_sent),
                                                       "commands_dropped": int(commands_dropped), "bag": bag})
        self.command_delays = np.empty(0) if command_delays is None else np.asarray(command_delays, dtype=float)

    def delay_summary(self) -> dict[str, float]:
        """Command-to-effect delay distribution [s]: count, p50, p90, p99, max (NaN when none measured)."""
        d = self.command_delays
        if d.size == 0:
            return {"count": 0, "p50": math.nan, "p90": math.nan, "p99": math.nan, "max": math.nan}
        p50, p90, p99 = (float(v) for v in np.percentile(d, (50, 90, 99)))
        return {"count": int(d.size), "p50": p50, "p90": p90, "p99": p99, "max": float(d.max())}

    @property
    def commands_sent(self) -> int:
        """Controller commands issued."""
        return int(self.metadata["commands_sent"])

    @property
    def commands_dropped(self) -> int:
        """Commands dropped by the injected link."""
        return int(self.metadata["commands_dropped"])

    @property
    def bag(self) -> Path | None:
        """The run's bag (None: not recorded)."""
        bag: Path | None = self.metadata["bag"]
        return bag

    def window(self, start: float, end: float = math.inf) -> ClosedLoopResponse:
        """The part with ``start <= t <= end`` [s]."""
        keep = (self.t >= start) & (self.t <= end)
        assert self.hinge_moment is not None and self.offset is not None and self.airspeed_mps is not None
        return ClosedLoopResponse(self.t[keep], self.alpha[keep], self.beta[keep], self.alpha_rate[keep],
                                  self.beta_rate[keep], self.hinge_moment[keep], self.offset[keep],
                                  self.airspeed_mps[keep], self.commands_sent, self.commands_dropped, self.bag,
                                  self.command_delays)

    # ---- analysis ----
    def analysis(self, signal: str = "beta", *, transient: TransientRule | None = None,
                 angle_unit: Literal["rad", "deg"] = "rad", label: str | None = None) -> ResponseAnalysis:
        """:class:`~flutter_ros.analysis.ResponseAnalysis` of ``signal``: α, β [rad], the hinge moment [N·m] or
        the offset (``transient``, ``angle_unit`` and ``label`` as in :meth:`Trajectory.analysis`)."""
        if signal not in _SIGNALS:
            raise ValueError(f"signal must be one of {_SIGNALS}, got {signal!r}")
        return super().analysis(signal, transient=transient, angle_unit=angle_unit, label=label)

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
        """damped / limit_cycle / chaotic / divergent of ``signal`` (:func:`~flutter_ros.analysis.classify_response`
        with the thresholds ``criteria``)."""
        a = self._beta if signal == "beta" else self.analysis(signal)
        return a.regime(criteria=criteria)

    def monitor_summary(self, window_s: float = 10.0, divergence_bound: float = math.inf) -> ResponseSummary | None:
        """What the live response monitor (``response_monitor``, /fin/response) reports for the last
        ``window_s`` [s] of this run: the same :class:`~flutter_ros.fin.monitor.ResponseWindow`; None when
        the run is shorter than half a window. ``divergence_bound`` [rad] is the monitor's parameter of that
        name."""
        window = ResponseWindow(window_s, capacity=max(16, self.t.size), divergence_bound=divergence_bound)
        for row in zip(self.t, self.alpha, self.beta, self.beta_rate):
            window.add(*(float(v) for v in row))
        return window.classify()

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


def command_effect_delays(run: Trajectory) -> np.ndarray:
    """For each recorded offset command (the ``offset_cmd`` signal of ``run``, a record
    :func:`~flutter_ros.fin.run_reader.read_fin_run` read): the time from its arrival (the sim's receive stamp) to
    the first state stamped after it [s] (the state that reflects it)."""
    t_cmd = np.asarray(run.signal("offset_cmd")[0], dtype=float)
    t_state = run.t
    if t_cmd.size == 0 or t_state.size == 0:
        return np.empty(0)
    first = np.searchsorted(t_state, t_cmd, side="right")
    ok = first < t_state.size
    return t_state[first[ok]] - t_cmd[ok]
