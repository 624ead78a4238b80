"""How the PD hold's gains are chosen: the sampled-data loop of the fin resting on a band edge, PD on β
through the actuator offset, with the loop's sample period, its command delay and the actuator, from the
model's matrices (no simulation).

While the fin presses on one edge of the band it sees the linear outer spring, and the offset moves that
spring's zero: ``M ξ'' + C(V) ξ' + K(V) ξ = b c`` with ``b = K_β e_β``. The law samples β, β̇ every period
h and commands ``c = −k_p β − k_d β̇`` (target 0), which acts from ``1 + extra_delay`` periods after the
sample (lockstep: exactly one period) through the actuator (ideal, or the second-order servo of
:mod:`flutter_ros.fin.actuator`, whose rate and travel limits are not active for small motions). The loop
is stable when every eigenvalue of its one-period map lies inside the unit circle; :func:`hold_loop_decay`
gives the slowest decay rate of that map [1/s] (negative: stable). Inside the band the offset does nothing
(no contact), which is why a position hold through freeplay can at best hold to within δ/(1 + k_p).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm

from flutter_ros.fin.actuator import ActuatorModel
from flutter_ros.model.freeplay import Region
from flutter_ros.model.system import AeroelasticSystem

__all__ = ["hold_loop_decay"]


def _plant(system: AeroelasticSystem, speed_nd: float, actuator: ActuatorModel, omega0: float,
           ) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of the on-edge fin (+ actuator states) in non-dimensional time, input: the command."""
    m = system.second_order(speed_nd, Region.ABOVE)
    n = system.n_dof
    i = system.nonlinear_dof
    minv = np.linalg.inv(m.mass)
    b = np.zeros(n)
    b[i] = system.spring().outer_stiffness
    fin = np.zeros((2 * n, 2 * n))
    fin[:n, n:] = np.eye(n)
    fin[n:, :n] = -minv @ m.stiffness
    fin[n:, n:] = -minv @ m.damping
    drive = np.concatenate([np.zeros(n), minv @ b])
    if actuator.bandwidth == 0:
        return fin, drive[:, None]
    wa = actuator.natural_frequency / omega0  # per unit ω0 t
    za = actuator.damping
    a = np.zeros((2 * n + 2, 2 * n + 2))
    a[:2 * n, :2 * n] = fin
    a[:2 * n, 2 * n] = drive  # the band centre is the actuator's position
    a[2 * n, 2 * n + 1] = 1.0
    a[2 * n + 1, 2 * n] = -wa * wa
    a[2 * n + 1, 2 * n + 1] = -2 * za * wa
    bb = np.zeros((2 * n + 2, 1))
    bb[2 * n + 1, 0] = wa * wa
    return a, bb


def hold_loop_decay(system: AeroelasticSystem, speed_nd: float, kp: float, kd: float, period: float,
                    extra_delay: int = 0, actuator: ActuatorModel | None = None,
                    filter_bandwidth: float = 0.0) -> float:
    """Slowest decay rate of the sampled PD hold loop on a band edge [1/s] (< 0: stable).

    Parameters
    ----------
    system : AeroelasticSystem
        The model.
    speed_nd : float
        Non-dimensional speed V.
    kp : float
        Proportional gain [-].
    kd : float
        Derivative gain [s].
    period : float
        Sample (control) period h [s].
    extra_delay : int
        Periods of command delay beyond the one of lockstep.
    actuator : ActuatorModel, optional
        Default ideal.
    filter_bandwidth : float
        Corner f_c of the law's first-order output filter [Hz] (0: none), as
        :class:`~flutter_ros.controllers.laws.PdHold` runs it: ``u_k = u_{k−1} + a (raw_k − u_{k−1})``,
        ``a = 1 − exp(−2π f_c h)``.
    """
    omega0 = system.config.reference.omega0
    a, b = _plant(system, speed_nd, actuator or ActuatorModel(), omega0)
    n = a.shape[0]
    h = period * omega0
    big = np.zeros((n + 1, n + 1))
    big[:n, :n] = a
    big[:n, n:] = b
    e = expm(big * h)
    ad, bd = e[:n, :n], e[:n, n:]
    i = system.nonlinear_dof
    nd = system.n_dof
    gain = np.zeros((1, n))
    gain[0, i] = -kp
    gain[0, nd + i] = -kd * omega0  # β̇ [rad/s] = ω0 β' [rad per unit ω0 t]
    # one period of the loop on z = [x (plant), u_f (the filter's last output, with a filter), q_1..q_d (the
    # commands in flight, newest first)]: raw = K x, u = (1 − a) u_f + a raw (no filter: u = raw), the plant
    # gets q_d (no delay: u), then u_f ← u, q_1 ← u, q_j ← q_{j−1}
    filtered = filter_bandwidth > 0
    d = extra_delay
    i_f = n
    i_q = n + (1 if filtered else 0)
    size = i_q + d
    u = np.zeros(size)
    if filtered:
        a_f = 1.0 - math.exp(-2 * math.pi * filter_bandwidth * period)
        u[:n] = a_f * gain[0]
        u[i_f] = 1.0 - a_f
    else:
        u[:n] = gain[0]
    phi = np.zeros((size, size))
    phi[:n, :n] = ad
    if d == 0:
        phi[:n, :] += bd @ u[None, :]
    else:
        phi[:n, i_q + d - 1] += bd[:, 0]
        phi[i_q, :] = u
        for k in range(1, d):
            phi[i_q + k, i_q + k - 1] = 1.0
    if filtered:
        phi[i_f, :] = u
    rho = max(abs(np.linalg.eigvals(phi)))
    return math.log(rho) / period if rho > 0 else -math.inf
