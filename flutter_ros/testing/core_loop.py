"""Closed loop on the node's model without ROS (:class:`~flutter_ros.fin.simulation.FinSimulation`, the SI adapter the
node steps): the same laws, profiles, link and response record.

Fast and exact, for designing a law and for tests that need no middleware. One control period per
step: the law sees the state at t_k, its command (through the link) acts over [t_k, t_k + period]. A
kick at t_k is in the state at t_k (the law sees it), as in the lockstep run over ROS.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np

from flutter_ros.controllers.measurement import FinMeasurement
from flutter_ros.fin.actuator import IDEAL, ActuatorModel
from flutter_ros.fin.simulation import FinSimulation
from flutter_ros.model.config import FinConfig
from flutter_ros.testing.link import CommandLink
from flutter_ros.testing.profiles import Disturbance, Profile, initial_kick, rate_jumps
from flutter_ros.testing.response import ClosedLoopResponse

__all__ = ["run_core_loop"]


def run_core_loop(
    law: Callable[[FinMeasurement], float] | None,
    *,
    speed: Profile | float,
    duration: float,
    period: float = 0.001,
    config: FinConfig | None = None,
    offset: Profile | float | None = None,
    disturbances: Sequence[Disturbance] = (),
    delay: float = 0.0,
    drop_rate: float = 0.0,
    seed: int = 0,
    actuator: ActuatorModel = IDEAL,
    divergence_bound: float = math.radians(20.0),
) -> ClosedLoopResponse:
    """Run ``law`` (None: the ``offset`` profile alone) against the node's model, :class:`FinSimulation`.

    Parameters
    ----------
    law : callable or None
        ``law(FinMeasurement) -> offset [rad]``, called once per ``period``.
    speed : Profile or float
        Flight speed U∞ [m/s] against sim time.
    duration : float
        Sim time [s].
    period : float
        Control period [s] (the sim's lockstep period).
    config : FinConfig
        Model (default Table 1); its ``reference`` scales convert SI to the core's units.
    offset : Profile or float, optional
        Offset [rad] when ``law`` is None, or added to the law's output.
    disturbances : sequence
        :class:`BetaKick` (β(0), or a β̇ jump at any time) and :class:`PitchImpulse` (an α̇ jump at any time).
    delay, drop_rate, seed
        Injected command delay [s] and drop share (:class:`CommandLink`).
    actuator : ActuatorModel
        Between the command and the band centre (:mod:`flutter_ros.fin.actuator`; default ideal), stepped as
        the node steps it (:func:`~flutter_ros.fin.simulation.advance_fin`).
    divergence_bound : float
        |α| or |β| beyond this [rad] is divergence (the state is held inside it, as in the node).

    Returns
    -------
    ClosedLoopResponse
        The states at t = 0, period, ..., duration, the offsets, the flight speed and the command record.

    Raises
    ------
    OutsideEnvelope
        For a speed or a kick the node would refuse (beyond the model's
        :class:`~flutter_ros.fin.envelope.Envelope`).
    """
    cfg = config or FinConfig()
    speed_p = speed if isinstance(speed, Profile) else Profile.hold(speed)
    offset_p = offset if isinstance(offset, Profile) else Profile.hold(offset or 0.0)
    beta0, alpha_rate0, beta_rate0 = initial_kick(disturbances)
    link = CommandLink(delay, drop_rate, initial=offset_p(0.0), seed=seed)
    # the run starts as the node does: β(0) and the band centre from its parameters, kicks at t = 0 as
    # rate jumps at sim time 0 (the harness sets the same through initial.* and freeplay.offset)
    start = replace(cfg, freeplay=replace(cfg.freeplay, offset=link.output(0.0)),
                    initial=cfg.initial if beta0 is None else replace(cfg.initial, beta=beta0))
    sim = FinSimulation(start, speed_p(0.0), divergence_bound, actuator)
    if alpha_rate0 or beta_rate0:
        sim.disturb(alpha_rate0, beta_rate0)
    jumps = rate_jumps(disturbances)
    period_ns = round(period * 1e9)
    n = int(round(duration / period))
    out = np.empty((n + 1, 8))
    arrivals: list[float] = []

    def measure(t: float) -> FinMeasurement:
        s = sim.sample(0)
        return FinMeasurement(t, s.alpha, s.beta, s.alpha_rate, s.beta_rate, s.hinge_moment, s.airspeed_mps)

    def record(k: int, t: float) -> None:
        s = sim.sample(0)
        out[k] = (t, s.alpha, s.beta, s.alpha_rate, s.beta_rate, s.hinge_moment, s.offset, s.airspeed_mps)

    record(0, 0.0)
    for k in range(n):
        t = k * period
        dropped = link.dropped
        if law is not None:
            link.send(t, law(measure(t)) + (offset_p(t) if offset is not None else 0.0))
        else:
            link.send(t, offset_p(t))
        if link.dropped == dropped:
            arrivals.append(t + delay)
        sim.set_airspeed(speed_p(t))
        sim.set_offset(link.output(t))
        sim.advance(period_ns)
        t_next = (k + 1) * period
        while jumps and jumps[0].at <= t_next + 1e-12:
            jump = jumps.pop(0)
            sim.disturb(jump.alpha_rate, jump.beta_rate)
        record(k + 1, t_next)
    cols = out.T
    # a command arriving at t_a acts from the first step that starts at or after it; the state at that step's
    # end is the first to reflect it (1 ns tolerance: sim stamps are integer nanoseconds)
    t_states = cols[0]
    first = np.searchsorted(t_states, np.asarray(arrivals) - 1e-9, side="left") + 1
    ok = first < t_states.size
    delays = t_states[first[ok]] - np.asarray(arrivals)[ok]
    return ClosedLoopResponse(*cols, commands_sent=link.sent, commands_dropped=link.dropped, command_delays=delays)
