"""How sim time advances in each clock mode, and the thread that paces the physics ticks.

The ticks run on their own thread, not on an rclpy timer: a 1 kHz timer in a node with this one's
subscriptions, services and QoS event handlers costs a do-nothing SingleThreadedExecutor about 28 %
of a core with a p99 tick period of 7 ms here, while a thread sleeping to absolute deadlines costs
about 3 % with a p99 of 1.3 ms (bench/bench_node.py measures both).
"""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable

__all__ = ["PacedThread", "RealTimeSchedule", "SimTimeSchedule"]


class PacedThread:
    """Calls ``tick()`` every ``period_ns`` of monotonic time on a thread of its own.

    Deadlines are absolute (no drift); a tick that is more than one period late skips the missed
    deadlines instead of bursting to catch up. ``period_ns = 0`` calls back to back, yielding the GIL
    between calls. An exception out of ``tick()`` ends the thread and is kept in :attr:`error`
    (the caller's tick is expected to catch its own faults; this is the last boundary).

    Parameters
    ----------
    period_ns : int
        Tick period [ns] of monotonic time, ≥ 0 (0: back to back).
    tick : callable
        Called with no arguments on the thread; its duration counts against the period.
    name : str
        Name of the thread (shown by debuggers and ``threading.enumerate``).
    """

    def __init__(self, period_ns: int, tick: Callable[[], None], name: str) -> None:
        self._period_ns = period_ns
        self._tick = tick
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._guarded_run, name=name, daemon=True)
        self.error: BaseException | None = None  #: what ended the thread early, if anything

    def start(self, fifo_priority: int = 0) -> str | None:
        """Start the thread; the first tick is one period from now.

        ``fifo_priority`` in 1..99 puts the thread (only it) under the real-time ``SCHED_FIFO`` policy at
        that priority, so that no other thread of the host's default policy delays its wake-ups; 0 leaves
        the default policy. Returns why the host refused it (no ``CAP_SYS_NICE`` / ``RLIMIT_RTPRIO``, not
        Linux), else None; the thread runs either way.
        """
        self._thread.start()
        if fifo_priority <= 0:
            return None
        native_id = self._thread.native_id
        if not hasattr(os, "sched_setscheduler") or native_id is None:
            return "SCHED_FIFO is not available on this platform"
        try:
            os.sched_setscheduler(native_id, os.SCHED_FIFO, os.sched_param(fifo_priority))
        except OSError as err:
            return f"SCHED_FIFO priority {fifo_priority} refused: {err.strerror or err}"
        return None

    def _guarded_run(self) -> None:
        try:
            self._run()
        except BaseException as err:  # kept for the owner's health check, not hidden
            self.error = err

    def stop(self) -> None:
        """Stop and wait for the thread (the tick in progress completes)."""
        self._stop.set()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join()

    def _run(self) -> None:
        period = self._period_ns
        deadline = time.monotonic_ns() + period
        while not self._stop.is_set():
            wait = deadline - time.monotonic_ns()
            if wait > 0:
                time.sleep(wait * 1e-9)
            elif period == 0:
                time.sleep(0)
            self._tick()
            deadline += period
            now = time.monotonic_ns()
            if now - deadline > period:
                deadline = now + period


class RealTimeSchedule:
    """Real-time mode: each tick advances the model by the exact time elapsed on the node's clock.

    A tick later than ``(1 + tolerance)`` periods after the previous one is counted as an overrun; its
    whole elapsed time is still simulated (never absorbed by stretching sim time).

    Parameters
    ----------
    period_ns : int
        Nominal tick period [ns] (1/``time.physics_rate``).
    tolerance : float
        Lateness beyond one period, as a fraction of it, before a tick counts as an overrun (≥ 0).
    """

    def __init__(self, period_ns: int, tolerance: float) -> None:
        self.period_ns = period_ns
        self._late_ns = round(period_ns * (1.0 + tolerance))
        self._last_ns: int | None = None
        self.overruns = 0
        self.periods_ns: list[int] = []  #: tick periods since the last :meth:`take_periods`

    def skip(self, now_ns: int) -> None:
        """A tick that simulates nothing (paused): its time is skipped, not simulated later."""
        self._last_ns = now_ns

    def elapsed(self, now_ns: int) -> int:
        """Node-clock time since the previous tick [ns] (0 at the first tick or for a clock that went back)."""
        last = now_ns if self._last_ns is None else self._last_ns
        dt = now_ns - last
        self._last_ns = now_ns
        if dt <= 0:
            return 0
        self.periods_ns.append(dt)
        if dt > self._late_ns:
            self.overruns += 1
        return dt

    def take_periods(self) -> list[int]:
        """The tick periods [ns] measured since the last call (for the diagnostics), and forget them."""
        periods, self.periods_ns = self.periods_ns, []
        return periods


class SimTimeSchedule:
    """Sim-time mode: fixed steps of ``step_ns``; ``real_time_factor`` sim seconds per wall second.

    ``real_time_factor = 0`` runs as fast as possible: each tick steps for ``budget_ns`` of wall time.
    When the sim falls more than ``max_lag_steps`` behind the requested factor it is counted as an
    overrun and the schedule restarts from now: the sim runs slower, its clock stays uniform.
    """

    def __init__(self, step_ns: int, real_time_factor: float, budget_ns: int, max_lag_steps: int = 50) -> None:
        self.step_ns = step_ns
        self.budget_ns = budget_ns
        self.max_lag_steps = max_lag_steps
        self.overruns = 0
        self.real_time_factor = real_time_factor
        self._factor = real_time_factor
        self._anchor_wall_ns = 0
        self._anchor_sim_ns = 0

    def restart(self, wall_ns: int, sim_ns: int) -> None:
        """Anchor the schedule (at start and on every tick while paused): wall time ``wall_ns`` [ns] on the
        schedule's clock corresponds to sim time ``sim_ns`` [ns]; the factor is counted from there."""
        self._anchor_wall_ns = wall_ns
        self._anchor_sim_ns = sim_ns

    def steps_due(self, wall_ns: int, sim_ns: int) -> int:
        """How many steps bring the sim to where the factor wants it at ``wall_ns`` (not for factor 0).

        ``sim_ns`` is the sim time reached [ns]. More than ``max_lag_steps`` due counts an overrun,
        re-anchors at (``wall_ns``, ``sim_ns``) and returns 1; a sim ahead of the factor gets 0.
        """
        target = self._anchor_sim_ns + (wall_ns - self._anchor_wall_ns) * self._factor
        due = int((target - sim_ns) // self.step_ns)
        if due > self.max_lag_steps:
            self.overruns += 1
            self.restart(wall_ns, sim_ns)
            return 1
        return max(due, 0)

    def lag_s(self, wall_ns: int, sim_ns: int) -> float:
        """Requested minus achieved sim time since the anchor [s] (0 for as fast as possible), at wall time
        ``wall_ns`` with the sim at ``sim_ns`` [ns] (> 0: the sim is behind)."""
        if self._factor == 0:
            return 0.0
        return ((wall_ns - self._anchor_wall_ns) * self._factor - (sim_ns - self._anchor_sim_ns)) * 1e-9
