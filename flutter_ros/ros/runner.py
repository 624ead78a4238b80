"""The sim node's work loop: steps :class:`FinSimulation` in the configured clock mode and hands each
/clock and state message out, serialized, to the node's publishers.

real_time and sim_time run on a :class:`PacedThread`; lockstep steps only when the node says so
(an offset command or a ``~/step`` call) and publishes a state that changed without a step (start,
reset, disturbance) at once. See docs/node.md for the three modes.

Every step and publication runs behind one fault boundary: an exception there (or a non-finite output)
does not end the physics thread but puts the runner in a *fault hold* — no more steps or states until
``~/reset`` — and is handed once to ``on_fault`` (the node logs it and /diagnostics turns ERROR).
"""

from __future__ import annotations

import math
import time
import traceback
from collections.abc import Callable

from flutter_ros.fin.pacing import PacedThread, RealTimeSchedule, SimTimeSchedule
from flutter_ros.fin.simulation import FinSimulation
from flutter_ros.ros.messages import StateEncoder
from flutter_ros.ros.parameters import NodeSettings

__all__ = ["Emit", "SimRunner", "describe_exception"]


def describe_exception(err: BaseException) -> str:
    """``Type: message (file.py:line in function)``, the innermost frame: enough to find a fault in one line."""
    frames = traceback.extract_tb(err.__traceback__)
    where = f" ({frames[-1].filename.rsplit('/', 1)[-1]}:{frames[-1].lineno} in {frames[-1].name})" if frames else ""
    return f"{type(err).__name__}: {str(err)[:200]}{where}"

#: ``emit(topic key, CDR bytes, stamp ns)``; keys: clock, joint_states, hinge_moment, flight_condition.
Emit = Callable[[str, bytes, int], None]


class SimRunner:
    """Advances the model and publishes through ``emit``; ``now_ns`` is the node clock [ns].

    Parameters
    ----------
    sim : FinSimulation
        The model it steps.
    settings : NodeSettings
        The node's parameters: ``time.mode``, the physics and publish rates, the lockstep period, the
        real-time factor and overrun tolerance.
    now_ns : callable
        The node clock now [ns] (stamps in real-time mode).
    emit : Emit
        ``emit(topic key, CDR bytes, stamp ns)`` for /clock and each state message.
    on_diverged : callable
        Called (from the stepping thread) when a step made the response diverge.
    on_fault : callable, optional
        Told the reason of the first fault that puts the runner in its fault hold.
    """

    def __init__(self, sim: FinSimulation, settings: NodeSettings, now_ns: Callable[[], int], emit: Emit,
                 on_diverged: Callable[[], None], on_fault: Callable[[str], None] | None = None) -> None:
        self.sim = sim
        self.mode: str = settings["time.mode"]
        self._now_ns = now_ns
        self._emit = emit
        self._on_diverged = on_diverged
        self._on_fault = on_fault
        self.fault: str | None = None  #: why stepping is held (an exception or a non-finite output), until reset
        self._encoder = StateEncoder()
        self._lockstep_ns = round(settings["time.lockstep_period"] * 1e9)
        self._publish_every = settings.publish_every if self.mode != "lockstep" else 1
        self._ticks_to_publish = 1  # the state goes out when this reaches 0; a command sets it to 1
        self._paused = False
        self._unpublished_change = False  # lockstep: the state changed while paused; published on resume
        self.publishes = 0  #: state publications since start
        self._commands_pending: list[int] = []  # clock stamps of commands not yet reflected in a state [ns]
        self._command_delays_ns: list[int] = []  # command arrival -> first state reflecting it, this window
        period_ns = settings.physics_period_ns
        self.schedule: RealTimeSchedule | SimTimeSchedule | None = None
        self._thread: PacedThread | None = None
        if self.mode == "real_time":
            self.schedule = RealTimeSchedule(period_ns, settings["time.overrun_tolerance"])
            self._thread = PacedThread(period_ns, self._guarded(self._real_time_tick), "flutter_sim physics")
        elif self.mode == "sim_time":
            factor = settings["time.real_time_factor"]
            self.schedule = SimTimeSchedule(period_ns, factor, budget_ns=period_ns)
            self.schedule.restart(time.monotonic_ns(), 0)
            self._thread = PacedThread(period_ns if factor > 0 else 0, self._guarded(self._sim_time_tick),
                                       "flutter_sim physics")
        #: physics steps per second of wall time asked for (``None``: on demand, lockstep or as fast as possible)
        self.requested_rate: float | None = None
        if self.mode == "real_time" or (self.mode == "sim_time" and settings["time.real_time_factor"] > 0):
            factor = 1.0 if self.mode == "real_time" else settings["time.real_time_factor"]
            self.requested_rate = 1e9 / period_ns * factor

    @property
    def publish_every(self) -> int:
        """Physics steps per state publication (1 in lockstep)."""
        return self._publish_every

    def start(self, fifo_priority: int = 0) -> str | None:
        """Start the physics thread (real_time and sim_time; lockstep has none), under ``SCHED_FIFO`` at
        ``fifo_priority`` if > 0 (:meth:`PacedThread.start`); returns why the host refused that, else None."""
        if self._thread is not None:
            return self._thread.start(fifo_priority)
        return None

    def stop(self) -> None:
        """Stop the physics thread and wait for the tick in progress."""
        if self._thread is not None:
            self._thread.stop()

    @property
    def thread_error(self) -> BaseException | None:
        """What ended the physics thread, if it ended on its own (past every fault boundary)."""
        return self._thread.error if self._thread is not None else None

    # ---- the fault boundary ----
    def _guarded(self, tick: Callable[[], None]) -> Callable[[], None]:
        def guarded_tick() -> None:
            if self.fault is not None:
                if self.schedule is not None:
                    self._hold_schedule()
                return
            try:
                tick()
            except Exception as err:  # the boundary: held, reported once with its reason and where
                self.report_fault(describe_exception(err))
        return guarded_tick

    def _hold_schedule(self) -> None:
        """Held time is skipped, not simulated later."""
        if isinstance(self.schedule, RealTimeSchedule):
            self.schedule.skip(self._now_ns())
        elif isinstance(self.schedule, SimTimeSchedule):
            self.schedule.restart(time.monotonic_ns(), self.sim.sim_ns)

    def report_fault(self, reason: str) -> None:
        """Hold stepping and publishing until :meth:`clear_fault`; ``on_fault`` hears of the first reason."""
        if self.fault is not None:
            return
        self.fault = reason[:500]
        if self._on_fault is not None:
            self._on_fault(self.fault)

    def clear_fault(self) -> None:
        """After a reset: stepping resumes from the (new) state."""
        self.fault = None

    def clock_ns(self) -> int:
        """Now on the sim clock: the node clock in real-time mode, else the sim time."""
        return self._now_ns() if self.mode == "real_time" else self.sim.sim_ns

    @property
    def paused(self) -> bool:
        """Stepping and publishing are paused (:meth:`set_paused`)."""
        return self._paused

    def set_paused(self, paused: bool) -> None:
        """Stop or resume stepping and publishing; in lockstep a state changed while paused goes out on resume."""
        self._paused = paused
        if not paused and self._unpublished_change:
            self.state_changed()

    def publish_next(self) -> None:
        """Publish the state at the next step: a condition it shows (speed, offset, band) changed.

        In lockstep that is the next offset command's step: a change of conditions does not advance the sim.
        """
        self._ticks_to_publish = 1

    def command_applied(self) -> None:
        """A controller's (offset) command was applied: it shows at the next step; in lockstep that step is now."""
        self._ticks_to_publish = 1
        self._commands_pending.append(self.clock_ns())
        if self.mode == "lockstep":
            self.lockstep_step()

    def state_changed(self) -> None:
        """The state changed without a step (reset, disturbance): in lockstep it is published at once, at the
        current sim time, and waits for its command (on resume, if paused); otherwise the next tick shows it."""
        if self.mode != "lockstep":
            self._ticks_to_publish = 1
        elif self._paused:
            self._unpublished_change = True
        elif self.fault is None:
            self._publish_state(self.sim.sim_ns)

    def offer_initial_state(self) -> None:
        """Lockstep: publish the t = 0 state for the controller to answer, unless a state went out already."""
        if self.mode == "lockstep" and self.publishes == 0:
            self.state_changed()

    def lockstep_step(self) -> str | None:
        """Lockstep: advance one control period; the reason if it cannot."""
        if self.mode != "lockstep":
            return "~/step is for lockstep mode (time.mode = lockstep)"
        if self._paused:
            return "paused"
        if self.fault is not None:
            return f"held after a fault ({self.fault}); call ~/reset"
        try:
            self._advance(self._lockstep_ns, None)
        except Exception as err:  # the boundary: held, reported once with its reason and where
            self.report_fault(describe_exception(err))
            return self.fault
        return None

    def drift_s(self) -> float:
        """Sim-wall drift [s]: real time (and lockstep), node-clock time simulated minus the stepper's own
        accumulated time; sim time, requested minus achieved sim time at the real-time factor."""
        if isinstance(self.schedule, SimTimeSchedule):
            return self.schedule.lag_s(time.monotonic_ns(), self.sim.sim_ns)
        return self.sim.sim_ns * 1e-9 - self.sim.model_elapsed

    # ---- the thread's ticks ----
    def _real_time_tick(self) -> None:
        now = self._now_ns()
        if self._paused:
            self.schedule.skip(now)
            return
        self._advance(self.schedule.elapsed(now), now)

    def _sim_time_tick(self) -> None:
        schedule, step_ns = self.schedule, self.schedule.step_ns
        wall = time.monotonic_ns()
        if self._paused:
            schedule.restart(wall, self.sim.sim_ns)
            return
        if schedule.real_time_factor == 0:
            deadline = wall + schedule.budget_ns
            while time.monotonic_ns() < deadline and not self._paused:
                self._advance(step_ns, None)
            return
        for _ in range(schedule.steps_due(wall, self.sim.sim_ns)):
            self._advance(step_ns, None)

    def _advance(self, dt_ns: int, stamp_ns: int | None) -> None:
        """One physics step, then /clock (sim time) and the state every k-th step, or at the first step
        after a command or parameter change (the decimation restarts there), so a command shows within one tick."""
        if self.sim.advance(dt_ns):
            self._on_diverged()
        stamp = self.sim.sim_ns if stamp_ns is None else stamp_ns
        if self.mode != "real_time":
            self._emit("clock", self._encoder.clock(stamp), stamp)
        self._ticks_to_publish -= 1
        if self._ticks_to_publish <= 0:
            self._publish_state(stamp)

    def take_command_delays(self) -> list[int]:
        """Command-to-effect delays [ns] (a command's arrival to the first state reflecting it) since the last call."""
        delays, self._command_delays_ns = self._command_delays_ns, []
        return delays

    def _publish_state(self, stamp: int) -> None:
        """The state topics, one stamp; the decimation restarts here."""
        self._ticks_to_publish = self._publish_every
        if self._commands_pending:
            self._command_delays_ns += [stamp - t for t in self._commands_pending]
            self._commands_pending = []
        self._unpublished_change = False
        sample = self.sim.sample(stamp)
        if not all(math.isfinite(v) for v in sample[1:]):
            self.report_fault(f"non-finite output at sim time {self.sim.sim_ns * 1e-9:.6f} s: {sample!r}"[:300])
            return
        enc = self._encoder
        self._emit("joint_states", enc.joint_state(sample), stamp)
        self._emit("hinge_moment", enc.hinge_moment(sample), stamp)
        self._emit("flight_condition", enc.flight_condition(sample), stamp)
        self._emit("actuator_states", enc.actuator_state(sample), stamp)
        self.publishes += 1
