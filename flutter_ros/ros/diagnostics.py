"""The sim node's /diagnostics: what one window of running looked like, as ``DiagnosticStatus`` entries.

Keys (values are strings, as diagnostic_msgs requires): achieved physics step and publish rates [Hz] and
their totals, tick period p50/p99/p99.9/max [ms] (real-time mode), command-to-effect delay p50/p99/max [ms]
(a command's arrival to the first state that reflects it), overruns (total and in the window), sim-wall drift [ms],
freeplay switches per second, diverged, rejected commands, incompatible-QoS peers, recording.

The timing status is also the physics watchdog: against the requested step rate (real time, or sim time at
a factor > 0) an achieved rate below :data:`RATE_WARN_FRACTION` of it is WARN, below
:data:`RATE_ERROR_FRACTION` ERROR, and a physics thread that ended is ERROR whatever the counters say.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

__all__ = ["DiagnosticsSnapshot", "RATE_ERROR_FRACTION", "RATE_WARN_FRACTION", "SimDiagnostics", "WindowStats"]

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR
#: achieved / requested physics rate below which the timing status is WARN, and ERROR
RATE_WARN_FRACTION = 0.9
RATE_ERROR_FRACTION = 0.5


@dataclass
class WindowStats:
    """Counters the node adds to between two diagnostics messages (and totals that never reset)."""

    rejected: dict[str, int] = field(default_factory=dict)  #: rejected commands per reason, total
    received: dict[str, int] = field(default_factory=dict)  #: commands received per topic, total
    lost: dict[str, int] = field(default_factory=dict)  #: samples DDS reported lost per topic, total
    faults: int = 0  #: exceptions caught at a callback or physics boundary, total
    last_fault: str = ""  #: the reason of the latest one
    incompatible_qos: dict[str, str] = field(default_factory=dict)  #: topic → last incompatible policy
    recording: str = "off"  #: recorder state: "off", "<bag dir>", or "failed: <why>"
    recording_ok: bool = True  #: False once the recorder failed (``recording`` says why)


@dataclass(frozen=True)
class DiagnosticsSnapshot:
    """What the node reads once per diagnostics period for :meth:`SimDiagnostics.message`.

    Attributes:
        stamp_ns: header stamp of the array, on the sim clock [ns].
        wall_ns: monotonic wall time now [ns]: the window's rates are per second of it.
        steps, publishes, switches, overruns: totals since start of physics steps, state publications, freeplay
            switches and schedule overruns; the window's share is the difference from the previous snapshot.
        periods_ns: tick periods of the window [ns] (real-time mode; empty otherwise).
        drift_s: sim-wall drift [s] (:meth:`~flutter_ros.ros.runner.SimRunner.drift_s`).
        speed, speed_nd, offset: flight speed U∞ [m/s], V = U∞/(ω0 L) and actuator offset [rad] now.
        diverged: the response is held after a divergence.
        paused: stepping is paused (the watchdog then stays quiet).
        dropped: messages the recorder dropped so far (> 0: the recording status is WARN).
        command_delays_ns: command-to-effect delays of the window [ns].
        requested_rate: physics steps per second of wall time asked for [Hz]: arms the watchdog (None: on demand).
        fault: why stepping is held (the model status is then ERROR).
        physics_alive: False once the physics thread has ended (the timing status is then ERROR).
        half_width: freeplay half width δ in force [rad] (shown when given).
    """

    stamp_ns: int
    wall_ns: int
    steps: int
    publishes: int
    switches: int
    overruns: int
    periods_ns: list[int]
    drift_s: float
    speed: float
    speed_nd: float
    offset: float
    diverged: bool
    paused: bool
    dropped: int
    command_delays_ns: list[int] = field(default_factory=list)
    requested_rate: float | None = None
    fault: str | None = None
    physics_alive: bool = True
    half_width: float | None = None


@dataclass(frozen=True)
class _Window:
    """The span since the previous snapshot: its length [s] and the counters' increments."""

    first: bool
    span: float
    steps: int
    publishes: int
    switches: int
    overruns: int


Values = list[tuple[str, str]]


class SimDiagnostics:
    """Builds one ``DiagnosticArray`` per window from counters sampled at the window's ends.

    ``node_name`` (the node's fully qualified name) names the statuses (``<node>: timing`` ...) and is
    their hardware id; ``mode`` is the clock mode shown (real_time, sim_time or lockstep).
    """

    def __init__(self, node_name: str, mode: str) -> None:
        self.name = node_name
        self.mode = mode
        self.stats = WindowStats()
        self._last: tuple[int, int, int, int, int] | None = None  # wall ns, steps, publishes, switches, overruns
        self._faults_reported = 0

    def message(self, now: DiagnosticsSnapshot) -> DiagnosticArray:
        """The array for the window since the previous call (the first call only starts the window): the timing,
        model, commands and recording statuses of the snapshot ``now``."""
        window = self._window(now)
        array = DiagnosticArray()
        array.header.stamp.sec, array.header.stamp.nanosec = divmod(now.stamp_ns, 1_000_000_000)
        array.status = [self._timing(now, window), self._model(now, window), self._commands(),
                        self._recording(now)]
        return array

    def _window(self, now: DiagnosticsSnapshot) -> _Window:
        """The window since the previous snapshot (the first one: an empty window), which ``now`` then ends."""
        totals = (now.wall_ns, now.steps, now.publishes, now.switches, now.overruns)
        first = self._last is None
        last = self._last or totals
        self._last = totals
        return _Window(first, max((now.wall_ns - last[0]) * 1e-9, 1e-9), now.steps - last[1], now.publishes - last[2],
                       now.switches - last[3], now.overruns - last[4])

    def _timing(self, now: DiagnosticsSnapshot, window: _Window) -> DiagnosticStatus:
        """Rates, totals, tick periods and command delays; the physics watchdog decides the level."""
        span = window.span
        timing: Values = [
            ("mode", self.mode),
            ("paused", str(now.paused).lower()),
            ("physics step rate [Hz]", f"{window.steps / span:.1f}"),
            ("publish rate [Hz]", f"{window.publishes / span:.1f}"),
            ("physics steps", str(now.steps)),
            ("state publications", str(now.publishes)),
            ("overruns", str(now.overruns)),
            ("overruns in window", str(window.overruns)),
            ("sim-wall drift [ms]", f"{now.drift_s * 1e3:.4f}"),
        ]
        if now.periods_ns:
            p = np.asarray(now.periods_ns, dtype=float) * 1e-6
            p50, p99, p999 = np.percentile(p, (50, 99, 99.9))
            timing += [("tick period p50 [ms]", f"{p50:.4f}"), ("tick period p99 [ms]", f"{p99:.4f}"),
                       ("tick period p99.9 [ms]", f"{p999:.4f}"), ("tick period max [ms]", f"{p.max():.4f}"),
                       ("ticks in window", str(p.size))]
        if now.command_delays_ns:
            d = np.asarray(now.command_delays_ns, dtype=float) * 1e-6
            d50, d99 = np.percentile(d, (50, 99))
            timing += [("command-to-effect p50 [ms]", f"{d50:.4f}"), ("command-to-effect p99 [ms]", f"{d99:.4f}"),
                       ("command-to-effect max [ms]", f"{d.max():.4f}"), ("commands in window", str(d.size))]
        if now.requested_rate is not None:
            timing.append(("requested physics rate [Hz]", f"{now.requested_rate:.1f}"))
        level, message = self._watchdog(now, window)
        return self._status("timing", level, message, timing)

    @staticmethod
    def _watchdog(now: DiagnosticsSnapshot, window: _Window) -> tuple[bytes, str]:
        """The timing level: overruns WARN; against the requested rate, too few steps WARN or ERROR (not in the
        first window, nor while paused, held or diverged); a stopped physics thread ERROR."""
        level, message = (WARN, "overruns in the last window") if window.overruns else (OK, "on time")
        requested, achieved = now.requested_rate, window.steps / window.span
        if requested is not None and not (window.first or now.paused or now.fault or now.diverged):
            for fraction, below in ((RATE_ERROR_FRACTION, ERROR), (RATE_WARN_FRACTION, WARN)):
                if achieved < fraction * requested:
                    level, message = below, (f"physics at {achieved:.1f} Hz, below {fraction:g} of the requested "
                                             f"{requested:.1f} Hz")
                    break
        if not now.physics_alive:
            level, message = ERROR, "the physics thread has stopped: no steps"
        return level, message

    def _model(self, now: DiagnosticsSnapshot, window: _Window) -> DiagnosticStatus:
        """The flight condition, the switch rate and whether the model diverged or is held on a fault."""
        model: Values = [
            ("flight speed [m/s]", f"{now.speed:.6g}"),
            ("speed U/(omega0 L)", f"{now.speed_nd:.6g}"),
            ("actuator offset [rad]", f"{now.offset:.6g}"),
            ("freeplay switches per second", f"{window.switches / window.span:.1f}"),
            ("diverged", str(now.diverged).lower()),
        ]
        if now.half_width is not None:
            model.insert(3, ("freeplay half width [rad]", f"{now.half_width:.6g}"))
        level = ERROR if now.diverged else OK
        message = "diverged: state held until reset or a lower speed" if now.diverged else "running"
        if now.fault is not None:
            model.append(("fault", now.fault))
            level, message = ERROR, f"fault: stepping held until ~/reset ({now.fault[:120]})"
        return self._status("model", level, message, model)

    def _commands(self) -> DiagnosticStatus:
        """Received, rejected and lost commands, callback faults and incompatible-QoS peers (:attr:`stats`)."""
        st = self.stats
        inputs: Values = [("rejected commands", str(sum(st.rejected.values())))]
        inputs += [(f"rejected: {reason}", str(n)) for reason, n in sorted(st.rejected.items())]
        inputs += [(f"received on {topic}", str(n)) for topic, n in sorted(st.received.items())]
        inputs += [(f"lost (DDS sample-lost) on {topic}", str(n)) for topic, n in sorted(st.lost.items())]
        inputs += [("callback faults", str(st.faults))]
        if st.last_fault:
            inputs.append(("last callback fault", st.last_fault))
        inputs += [(f"incompatible QoS peer on {topic}", policy)
                   for topic, policy in sorted(st.incompatible_qos.items())]
        level = WARN if st.incompatible_qos else OK
        message = "incompatible QoS peer(s): their messages never arrive" if st.incompatible_qos else "ok"
        if st.faults > self._faults_reported:
            level, message = ERROR, (f"{st.faults - self._faults_reported} callback fault(s) in the window; last: "
                                     f"{st.last_fault[:120]}")
        self._faults_reported = st.faults
        return self._status("commands", level, message, inputs)

    def _recording(self, now: DiagnosticsSnapshot) -> DiagnosticStatus:
        """The bag and the messages the recorder dropped."""
        st = self.stats
        level = OK if st.recording_ok and not now.dropped else WARN
        message = st.recording if not st.recording_ok else ("dropping messages" if now.dropped else "ok")
        values = [("bag", st.recording), ("dropped messages", str(now.dropped))]
        return self._status("recording", level, message, values)

    def _status(self, part: str, level: bytes, message: str, values: Values) -> DiagnosticStatus:
        return DiagnosticStatus(level=level, name=f"{self.name}: {part}", message=message, hardware_id=self.name,
                                values=[KeyValue(key=k, value=v) for k, v in values])
