"""Real-time runs as users run them: the sim executable in its default real-time mode and the controller as
another process, over DDS on a leased domain; the run is read back from the sim's own bag.

Nothing is paced for the test: the loop is whatever the machine achieves, so one run is a sample of a
distribution. :func:`run_real_time` gives one run's record and its command-to-effect delays (from a
command's arrival at the sim to the first state that reflects it, from the recorded command log times and
the recorded actuator joint); :func:`repeat_real_time` gives N of them, for a statistical requirement
(e.g. "the amplitude ratio is below 1/5 in at least 4 of 5 runs") that holds on a loaded machine.

Each run also checks what a real-time test assumes of the machine (:class:`RealTimeTiming`: the states at
their period, the command-to-effect delay within two physics periods); a run that misses it warns
(:class:`RealTimeMissed`, in pytest's summary) and :func:`timing_report` says it in an assertion's message,
so that a slow machine shows as such rather than as a controller failing.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import tempfile
import time
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flutter_ros.fin.run_reader import read_fin_run
from flutter_ros.testing.domains import lease_domain
from flutter_ros.testing.processes import sim_command
from flutter_ros.testing.response import ClosedLoopResponse, command_effect_delays

__all__ = ["LATE_STATE_SHARE", "DELAY_P99_PERIODS", "RealTimeMissed", "RealTimeRun", "RealTimeTiming",
           "repeat_real_time", "run_real_time", "timing_report"]

#: A real-time test assumes at most this share of the state intervals late (longer than 1.5 state periods: a
#: tick the machine did not deliver on time; a command's early state makes an interval shorter, never longer)
LATE_STATE_SHARE = 0.01
#: ... and the command-to-effect delay's p99 within this many physics periods (a command shows at the next tick)
DELAY_P99_PERIODS = 2.0


class RealTimeMissed(UserWarning):
    """A real-time run on a machine that did not keep the timing the test assumes (:class:`RealTimeTiming`)."""


@dataclass(frozen=True)
class RealTimeTiming:
    """How well one run kept real time, against what a real-time test assumes of the machine.

    Attributes
    ----------
    state_period : float
        The sim's state period [s] (its ``time.publish_rate`` decimation of ``time.physics_rate``).
    physics_period : float
        Its physics tick period [s].
    states : int
        States recorded.
    late_share : float
        Share of the state intervals longer than 1.5 state periods.
    longest_gap : float
        The longest state interval [s].
    delay_p50, delay_p99 : float
        Command-to-effect delay [s] (NaN without commands).
    """

    state_period: float
    physics_period: float
    states: int
    late_share: float
    longest_gap: float
    delay_p50: float
    delay_p99: float

    @classmethod
    def of(cls, t: np.ndarray, delays: np.ndarray, physics_rate: float, publish_rate: float) -> RealTimeTiming:
        """The timing of one run.

        Parameters
        ----------
        t : ndarray
            The state stamps [s].
        delays : ndarray
            Its command-to-effect delays [s] (:func:`command_effect_delays`).
        physics_rate, publish_rate : float
            The sim's ``time.physics_rate`` and ``time.publish_rate`` [Hz].
        """
        physics_period = 1.0 / physics_rate
        state_period = physics_period * max(1, round(physics_rate / publish_rate))
        gaps = np.diff(t)
        late = float(np.mean(gaps > 1.5 * state_period)) if gaps.size else 1.0
        p50, p99 = (float(v) for v in np.percentile(delays, (50, 99))) if delays.size else (math.nan, math.nan)
        return cls(state_period, physics_period, int(t.size), late, float(gaps.max()) if gaps.size else math.inf,
                   p50, p99)

    @property
    def met(self) -> bool:
        """The run kept the timing a real-time test assumes (a run without commands: the states only)."""
        delay_ok = math.isnan(self.delay_p99) or self.delay_p99 <= DELAY_P99_PERIODS * self.physics_period
        return self.late_share <= LATE_STATE_SHARE and delay_ok

    def describe(self) -> str:
        """One line: the assumption, this run's figures, met or missed."""
        ms = 1e3
        return (f"real-time assumption {'met' if self.met else 'MISSED (a slow or loaded machine)'}: "
                f"late states (> {1.5 * self.state_period * ms:.3g} ms apart) {100 * self.late_share:.2f} % "
                f"(assumed <= {100 * LATE_STATE_SHARE:g} %), longest gap {self.longest_gap * ms:.3g} ms, "
                f"{self.states} states; command-to-effect p50 {self.delay_p50 * ms:.3g} / p99 "
                f"{self.delay_p99 * ms:.3g} ms (assumed p99 <= {DELAY_P99_PERIODS * self.physics_period * ms:.3g} ms)")


@dataclass(frozen=True, eq=False)
class RealTimeRun:
    """One real-time run: the record read back from its bag (states at the recorded stamps), which holds
    the run's command-to-effect delays and the bag's path too, and how well the run kept real time."""

    response: ClosedLoopResponse  #: the record read back from the bag
    timing: RealTimeTiming  #: the run's timing against what a real-time test assumes

    @property
    def command_delays(self) -> np.ndarray:
        """Command arrival → first state reflecting it [s], one per effective command (the record's)."""
        return self.response.command_delays

    @property
    def bag(self) -> Path | None:
        """The run's bag (a real-time run is always recorded)."""
        return self.response.bag

    def amplitude(self, after: float, signal: str = "beta") -> float:
        """Half peak-to-peak of ``signal`` from ``after`` [s] of the run to its end [rad]."""
        x = getattr(self.response, signal)[self.response.t >= self.response.t[0] + after]
        return float(0.5 * (x.max() - x.min())) if x.size else math.nan


def _ros_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value) if isinstance(value, float) else str(value)


def _stop(p: subprocess.Popen[bytes], timeout: float = 10.0) -> None:
    if p.poll() is None:
        p.send_signal(signal.SIGINT)
        try:
            p.wait(timeout)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def run_real_time(controller: Sequence[str] | None, *, speed: float, duration: float,
                  sim_parameters: Mapping[str, Any] | None = None,
                  controller_parameters: Mapping[str, Any] | None = None,
                  bag_folder: str | Path | None = None, run_name: str = "run",
                  startup_timeout: float = 60.0) -> RealTimeRun:
    """One real-time run of ``duration`` wall seconds at ``speed`` [m/s], counted from the sim's start
    (its bag opening; the processes' imports can take seconds on a loaded machine).

    Parameters
    ----------
    controller : sequence of str or None
        argv of the controller process (e.g. ``[sys.executable, "-m", "flutter_ros.controllers.freeplay_preload"]``);
        None: open loop.
    speed : float
        Flight speed U∞ [m/s] (the sim's ``flight.speed``).
    duration : float
        Wall time the run lasts once the bag is open [s].
    sim_parameters, controller_parameters : mapping
        Extra ``-p name:=value`` for each process (``flight.speed`` and recording are set here).
    bag_folder : path, optional
        Where the sim's bag goes (default: a fresh temporary folder).
    run_name : str
        The bag's directory name inside ``bag_folder``.
    startup_timeout : float
        Longest wait for the sim's bag to appear [s] (the run then goes on for ``duration`` anyway).

    Raises
    ------
    RuntimeError
        If the sim exits before the run's end (its stderr's tail in the message).
    """
    folder = Path(bag_folder) if bag_folder is not None else Path(tempfile.mkdtemp(prefix="flutter_rt_"))
    params = {"flight.speed": float(speed), "record.enabled": True, "record.folder": str(folder),
              "record.run_name": run_name, **(sim_parameters or {})}
    with lease_domain() as lease:
        env = dict(os.environ, ROS_DOMAIN_ID=str(lease.domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                   OPENBLAS_NUM_THREADS="1")
        procs: list[subprocess.Popen[bytes]] = []
        try:
            if controller is not None:
                c_args = [a for k, v in (controller_parameters or {}).items() for a in ("-p", f"{k}:={_ros_value(v)}")]
                procs.append(subprocess.Popen([*controller, "--ros-args", *c_args], env=env,
                                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
            s_args = [a for k, v in params.items() for a in ("-p", f"{k}:={_ros_value(v)}")]
            sim = subprocess.Popen([*sim_command(), "--ros-args", *s_args], env=env, stdout=subprocess.DEVNULL,
                                   stderr=subprocess.PIPE)
            procs.append(sim)
            deadline = time.monotonic() + startup_timeout
            while not (folder / run_name).exists():  # the bag opens just before the sim starts stepping
                if sim.poll() is not None or time.monotonic() > deadline:
                    break
                time.sleep(0.05)
            time.sleep(duration)
            if sim.poll() is not None:
                raise RuntimeError(f"the sim exited early ({sim.returncode}): {sim.stderr.read().decode()[-2000:]}")
        finally:
            for p in reversed(procs):
                _stop(p)
    bag = folder / run_name
    run = read_fin_run(bag)
    offset = run.signal("actuator")[1] if "actuator" in run.signals else run.offset
    delays = command_effect_delays(run)
    response = ClosedLoopResponse(
        t=run.t, alpha=run.alpha, beta=run.beta, alpha_rate=run.alpha_rate, beta_rate=run.beta_rate,
        hinge_moment=run.hinge_moment, offset=offset, airspeed_mps=run.airspeed_mps,
        commands_sent=int(run.signal("offset_cmd")[0].size), bag=bag, command_delays=delays)
    recorded = run.metadata.get("parameters", {})
    timing = RealTimeTiming.of(run.t, delays, float(recorded.get("time.physics_rate", 1000.0)),
                               float(recorded.get("time.publish_rate", 500.0)))
    if not timing.met:
        warnings.warn(f"real-time run {bag}: {timing.describe()}", RealTimeMissed, stacklevel=2)
    return RealTimeRun(response, timing)


def timing_report(runs: Iterable[RealTimeRun]) -> str:
    """One line per run (its bag's name and :meth:`RealTimeTiming.describe`): for an assertion's message."""
    return "; ".join(f"{r.bag.name if r.bag is not None else 'run'}: {r.timing.describe()}" for r in runs)


def repeat_real_time(n: int, controller: Sequence[str] | None, **options: Any) -> list[RealTimeRun]:
    """``n`` runs of :func:`run_real_time` (the same options; each in its own bag ``run_<k>``).

    ``controller`` is the controller process's argv (None: open loop); ``options`` are
    :func:`run_real_time`'s keyword arguments (its ``bag_folder`` holds all the bags).
    """
    folder = Path(options.pop("bag_folder", None) or tempfile.mkdtemp(prefix="flutter_rt_"))
    return [run_real_time(controller, bag_folder=folder, run_name=f"run_{k}", **options) for k in range(n)]


def python_module(name: str) -> list[str]:
    """argv running ``python -m name`` with this interpreter."""
    return [sys.executable, "-m", name]
