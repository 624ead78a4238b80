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

__all__ = ["RATE_ERROR_FRACTION", "RATE_WARN_FRACTION", "SimDiagnostics", "WindowStats"]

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

    def message(self, *, stamp_ns: int, wall_ns: int, steps: int, publishes: int, switches: int, overruns: int,
                periods_ns: list[int], drift_s: float, speed: float, speed_nd: float, offset: float,
                diverged: bool, paused: bool, dropped: int, command_delays_ns: list[int] | None = None,
                requested_rate: float | None = None, fault: str | None = None, physics_alive: bool = True,
                half_width: float | None = None) -> DiagnosticArray:
        """The array for the window since the previous call (the first call only starts the window).

        Parameters
        ----------
        stamp_ns : int
            Header stamp of the array, on the sim clock [ns].
        wall_ns : int
            Monotonic wall time now [ns]: the window's rates are per second of it.
        steps, publishes, switches, overruns : int
            Totals since start of physics steps, state publications, freeplay switches and schedule
            overruns; the window's share is the difference from the previous call.
        periods_ns : list of int
            Tick periods of the window [ns] (real-time mode; empty otherwise).
        drift_s : float
            Sim-wall drift [s] (:meth:`~flutter_ros.ros.runner.SimRunner.drift_s`).
        speed, speed_nd, offset : float
            Flight speed U∞ [m/s], V = U∞/(ω0 L) and actuator offset [rad] now.
        diverged, paused : bool
            The response is held after a divergence; stepping is paused (the watchdog then stays quiet).
        dropped : int
            Messages the recorder dropped so far (> 0: the recording status is WARN).
        command_delays_ns : list of int, optional
            Command-to-effect delays of the window [ns].
        requested_rate : float, optional
            Physics steps per second of wall time asked for [Hz]: arms the watchdog (None: on demand).
        fault : str, optional
            Why stepping is held (the model status is then ERROR).
        physics_alive : bool
            False once the physics thread has ended (the timing status is then ERROR).
        half_width : float, optional
            Freeplay half width δ in force [rad] (shown when given).
        """
        first = self._last is None
        last = self._last or (wall_ns, steps, publishes, switches, overruns)
        self._last = (wall_ns, steps, publishes, switches, overruns)
        span = max((wall_ns - last[0]) * 1e-9, 1e-9)
        new_overruns = overruns - last[4]

        timing = [
            ("mode", self.mode),
            ("paused", str(paused).lower()),
            ("physics step rate [Hz]", f"{(steps - last[1]) / span:.1f}"),
            ("publish rate [Hz]", f"{(publishes - last[2]) / span:.1f}"),
            ("physics steps", str(steps)),
            ("state publications", str(publishes)),
            ("overruns", str(overruns)),
            ("overruns in window", str(new_overruns)),
            ("sim-wall drift [ms]", f"{drift_s * 1e3:.4f}"),
        ]
        if periods_ns:
            p = np.asarray(periods_ns, dtype=float) * 1e-6
            p50, p99, p999 = np.percentile(p, (50, 99, 99.9))
            timing += [("tick period p50 [ms]", f"{p50:.4f}"), ("tick period p99 [ms]", f"{p99:.4f}"),
                       ("tick period p99.9 [ms]", f"{p999:.4f}"), ("tick period max [ms]", f"{p.max():.4f}"),
                       ("ticks in window", str(p.size))]
        if command_delays_ns:
            d = np.asarray(command_delays_ns, dtype=float) * 1e-6
            d50, d99 = np.percentile(d, (50, 99))
            timing += [("command-to-effect p50 [ms]", f"{d50:.4f}"), ("command-to-effect p99 [ms]", f"{d99:.4f}"),
                       ("command-to-effect max [ms]", f"{d.max():.4f}"), ("commands in window", str(d.size))]
        level = WARN if new_overruns else OK
        msg_timing = "overruns in the last window" if new_overruns else "on time"
        achieved = (steps - last[1]) / span
        if requested_rate is not None:
            timing.append(("requested physics rate [Hz]", f"{requested_rate:.1f}"))
            if not (first or paused or fault or diverged):
                if achieved < RATE_ERROR_FRACTION * requested_rate:
                    level, msg_timing = ERROR, (f"physics at {achieved:.1f} Hz, below "
                                                f"{RATE_ERROR_FRACTION:g} of the requested {requested_rate:.1f} Hz")
                elif achieved < RATE_WARN_FRACTION * requested_rate:
                    level, msg_timing = WARN, (f"physics at {achieved:.1f} Hz, below "
                                               f"{RATE_WARN_FRACTION:g} of the requested {requested_rate:.1f} Hz")
        if not physics_alive:
            level, msg_timing = ERROR, "the physics thread has stopped: no steps"

        model = [
            ("flight speed [m/s]", f"{speed:.6g}"),
            ("speed U/(omega0 L)", f"{speed_nd:.6g}"),
            ("actuator offset [rad]", f"{offset:.6g}"),
            ("freeplay switches per second", f"{(switches - last[3]) / span:.1f}"),
            ("diverged", str(diverged).lower()),
        ]
        if half_width is not None:
            model.insert(3, ("freeplay half width [rad]", f"{half_width:.6g}"))
        model_level = ERROR if diverged else OK
        model_msg = "diverged: state held until reset or a lower speed" if diverged else "running"
        if fault is not None:
            model.append(("fault", fault))
            model_level, model_msg = ERROR, f"fault: stepping held until ~/reset ({fault[:120]})"

        st = self.stats
        inputs = [("rejected commands", str(sum(st.rejected.values())))]
        inputs += [(f"rejected: {reason}", str(n)) for reason, n in sorted(st.rejected.items())]
        inputs += [(f"received on {topic}", str(n)) for topic, n in sorted(st.received.items())]
        inputs += [(f"lost (DDS sample-lost) on {topic}", str(n)) for topic, n in sorted(st.lost.items())]
        inputs += [("callback faults", str(st.faults))]
        if st.last_fault:
            inputs.append(("last callback fault", st.last_fault))
        inputs += [(f"incompatible QoS peer on {topic}", policy)
                   for topic, policy in sorted(st.incompatible_qos.items())]
        inputs_level = WARN if st.incompatible_qos else OK
        inputs_msg = "incompatible QoS peer(s): their messages never arrive" if st.incompatible_qos else "ok"
        if st.faults > self._faults_reported:
            inputs_level, inputs_msg = ERROR, (f"{st.faults - self._faults_reported} callback fault(s) in the "
                                               f"window; last: {st.last_fault[:120]}")
        self._faults_reported = st.faults

        recording = [("bag", st.recording), ("dropped messages", str(dropped))]
        rec_level = OK if st.recording_ok and not dropped else WARN
        rec_msg = st.recording if not st.recording_ok else ("dropping messages" if dropped else "ok")

        array = DiagnosticArray()
        array.header.stamp.sec, array.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        array.status = [
            self._status("timing", level, msg_timing, timing),
            self._status("model", model_level, model_msg, model),
            self._status("commands", inputs_level, inputs_msg, inputs),
            self._status("recording", rec_level, rec_msg, recording),
        ]
        return array

    def _status(self, part: str, level: bytes, message: str, values: list[tuple[str, str]]) -> DiagnosticStatus:
        return DiagnosticStatus(level=level, name=f"{self.name}: {part}", message=message, hardware_id=self.name,
                                values=[KeyValue(key=k, value=v) for k, v in values])
