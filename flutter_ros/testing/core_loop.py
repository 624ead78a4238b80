"""Closed loop on the physics core directly (no ROS): the same laws, profiles, link and response record.

Fast and exact, for designing a law and for tests that need no middleware. One control period per
step: the law sees the state at t_k, its command (through the link) acts over [t_k, t_k + period]. A
kick at t_k is in the state at t_k (the law sees it), as in the lockstep run over ROS.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from flutter_ros.controllers.laws import FinMeasurement
from flutter_ros.fin.actuator import IDEAL, Actuator, ActuatorModel
from flutter_ros.fin.simulation import advance_fin, support_moments
from flutter_ros.integrate.exact import ExactStepper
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
) -> ClosedLoopResponse:
    """Run ``law`` (None: the ``offset`` profile alone) against the exact stepper.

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
    """
    cfg = config or FinConfig()
    scales = cfg.reference
    w0 = scales.omega0
    moment = scales.moment_scale(cfg.structure.mu)
    speed_p = speed if isinstance(speed, Profile) else Profile.hold(speed)
    offset_p = offset if isinstance(offset, Profile) else Profile.hold(offset or 0.0)
    stepper = ExactStepper(cfg, scales.speed_from_si(speed_p(0.0)))
    names = stepper.system.mode_names
    n_dof = stepper.system.n_dof
    ia, ib = names.index("alpha"), names.index("beta")
    x0 = stepper.state
    beta0, alpha_rate0, beta_rate0 = initial_kick(disturbances)
    if beta0 is not None:
        x0[ib] = beta0
    x0[n_dof + ia] += alpha_rate0 / w0
    x0[n_dof + ib] += beta_rate0 / w0
    stepper.set_state(x0, 0.0)
    jumps = rate_jumps(disturbances)
    link = CommandLink(delay, drop_rate, initial=offset_p(0.0), seed=seed)
    drive = Actuator(actuator, link.output(0.0))
    n = int(round(duration / period))
    out = np.empty((n + 1, 8))
    arrivals: list[float] = []

    def kick(t: float) -> None:
        while jumps and jumps[0].at <= t + 1e-12:
            jump = jumps.pop(0)
            x = stepper.state
            x[n_dof + ia] += jump.alpha_rate / w0
            x[n_dof + ib] += jump.beta_rate / w0
            stepper.set_state(x)

    def measure(t: float) -> FinMeasurement:
        x = stepper.state
        return FinMeasurement(t, x[ia], x[ib], x[n_dof + ia] * w0, x[n_dof + ib] * w0,
                              support_moments(stepper)[1] * moment, scales.speed_to_si(stepper.conditions.speed_nd))

    def sample(k: int, t: float, u: float) -> None:
        m = measure(t)
        airspeed_mps = scales.speed_to_si(stepper.conditions.speed_nd)
        out[k] = (t, m.alpha, m.beta, m.alpha_rate, m.beta_rate, m.hinge_moment, u, airspeed_mps)

    sample(0, 0.0, drive.position)
    for k in range(n):
        t = k * period
        dropped = link.dropped
        if law is not None:
            link.send(t, law(measure(t)) + (offset_p(t) if offset is not None else 0.0))
        else:
            link.send(t, offset_p(t))
        if link.dropped == dropped:
            arrivals.append(t + delay)
        drive.command(link.output(t))
        if actuator.ideal:
            stepper.set_conditions(speed_nd=scales.speed_from_si(speed_p(t)), offset=drive.position)
        else:
            stepper.set_conditions(speed_nd=scales.speed_from_si(speed_p(t)))
        advance_fin(stepper, drive, period, w0)
        t_next = (k + 1) * period
        kick(t_next)
        sample(k + 1, t_next, drive.position)
    cols = out.T
    # a command arriving at t_a acts from the first step that starts at or after it; the state at that step's
    # end is the first to reflect it (1 ns tolerance: sim stamps are integer nanoseconds)
    t_states = cols[0]
    first = np.searchsorted(t_states, np.asarray(arrivals) - 1e-9, side="left") + 1
    ok = first < t_states.size
    delays = t_states[first[ok]] - np.asarray(arrivals)[ok]
    return ClosedLoopResponse(*cols, commands_sent=link.sent, commands_dropped=link.dropped, command_delays=delays)
