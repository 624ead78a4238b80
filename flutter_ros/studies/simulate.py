"""Time histories of the nonlinear model with one stepper (the exact one by default), as a
:class:`~flutter_ros.analysis.trajectory.Trajectory`."""

from __future__ import annotations

import math

import numpy as np

from flutter_ros.analysis.trajectory import Trajectory
from flutter_ros.integrate.methods import make_stepper
from flutter_ros.model.config import FinConfig

__all__ = ["simulate"]


def simulate(config: FinConfig, speed_nd: float, duration: float, dt: float = 0.01, *,
             divergence_bound: float = math.radians(20.0), method: str = "exact") -> Trajectory:
    """Integrate for ``duration`` (ω0 t) at non-dimensional speed V, sampled every ``dt`` (ω0 t).

    Parameters
    ----------
    config : FinConfig
        Model and initial conditions.
    speed_nd : float
        Non-dimensional speed V = U∞/(ω0 L).
    duration : float
        Length of the run in t̂ = ω0 t.
    dt : float
        Sample spacing in t̂.
    divergence_bound : float
        |ξ| [rad] past which the run is declared divergent and the last state inside the bound held.
    method : str
        The stepper (:func:`~flutter_ros.integrate.methods.make_stepper`): "exact", "henon" or "compiled".

    Returns
    -------
    Trajectory
        Non-dimensional record (``units="nondim"``): states, hinge moment, region, speed, switches.
    """
    stepper = make_stepper(method, config, speed_nd, divergence_bound=divergence_bound)
    n = int(round(duration / dt))
    t = np.empty(n + 1)
    x = np.empty((n + 1, 2 * stepper.system.n_dof))
    moment = np.empty(n + 1)
    region = np.empty(n + 1, dtype=int)
    for k in range(n + 1):
        if k:
            stepper.step(dt)
        t[k] = k * dt
        x[k] = stepper.state
        moment[k] = stepper.hinge_moment()
        region[k] = stepper.region
    conditions = stepper.conditions
    return Trajectory(t, x, stepper.system.mode_names, units="nondim", hinge_moment=moment,
                      offset=np.full(n + 1, conditions.offset), speed_nd=np.full(n + 1, conditions.speed_nd),
                      region=region, diverged=stepper.diverged, switch_count=stepper.switch_count)
