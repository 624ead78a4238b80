"""Fin control laws as plain objects (the pure core, no rclpy): a measured fin state in, an actuator offset out.

Everything is in the units of the wire (REP-103): time [s], angles [rad], rates [rad/s], moments
[N·m]. The only actuator is the offset, the centre of the freeplay band ``/fin/offset_cmd`` [rad]:
the fin is pushed only while it touches a band edge, which is what makes the laws below non-trivial.
The measurement and calling convention are :mod:`.measurement`'s; the preload law is :mod:`.preload`'s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from flutter_ros.controllers.measurement import ControlLaw, FinMeasurement, clip
from flutter_ros.controllers.preload import FreeplayPreload, contact_stiffness

__all__ = [
    "FinMeasurement",
    "ControlLaw",
    "ZeroOffset",
    "PdHold",
    "LcoSuppressor",
    "FreeplayPreload",
    "clip",
    "contact_stiffness",
]


@dataclass
class ZeroOffset:
    """The do-nothing controller: the actuator holds ``offset`` [rad] whatever the fin does."""

    offset: float = 0.0

    def __call__(self, m: FinMeasurement) -> float:
        return self.offset

    def reset(self) -> None:
        """Stateless."""


@dataclass
class PdHold:
    """Fin-position hold through the actuator offset: PD on β, low-passed.

    ``raw = target + kp (target − β) − kd β̇``; the offset is ``raw`` through a first-order filter of corner
    ``filter_bandwidth`` (``u ← u + a (raw − u)``, ``a = 1 − exp(−2π f_c Δt)``), saturated to
    ±``offset_limit``. While the fin touches a band edge it follows the band, so ``offset = target`` alone
    holds it only to within the half width δ; the proportional term cuts the static error to δ/(1 + kp).

    The gains come from the sampled loop of the fin resting on an edge
    (:func:`flutter_ros.controllers.tuning.hold_loop_decay`): a position feedback that moves the stiff
    edge spring's zero every sample excites the fin's own mode (132 Hz at ω0 = 10 rad/s) and, near the
    flutter speed, the coupled pitch-fin mode. Over V = 5-110, states every 1 or 2 ms, zero or one period of
    extra delay and both actuator presets, no unfiltered gain kp ≥ 0.05 is stable with the ideal actuator,
    and the defaults (kp = 0.1, kd = 0, f_c = 3 Hz) are the largest filtered gains that keep every case as
    damped as the open loop's slowest mode (docs/controller-testing.md).

    Parameters
    ----------
    target : float
        Fin angle to hold [rad].
    kp : float
        Proportional gain [-].
    kd : float
        Derivative gain [s].
    offset_limit : float
        Actuator saturation |offset| ≤ this [rad].
    filter_bandwidth : float
        Corner f_c of the output filter [Hz] (0: none).
    """

    target: float = 0.0
    kp: float = 0.1
    kd: float = 0.0
    offset_limit: float = math.radians(5.0)
    filter_bandwidth: float = 3.0

    def __post_init__(self) -> None:
        self.reset()

    def __call__(self, m: FinMeasurement) -> float:
        raw = self.target + self.kp * (self.target - m.beta) - self.kd * m.beta_rate
        if self.filter_bandwidth <= 0 or self._last_t is None:
            u = raw if self.filter_bandwidth <= 0 else self.target
        else:
            a = 1.0 - math.exp(-2 * math.pi * self.filter_bandwidth * max(m.t - self._last_t, 0.0))
            u = self._u + a * (raw - self._u)
        self._u, self._last_t = u, m.t
        return clip(u, self.offset_limit)

    def reset(self) -> None:
        """The filter back to the target."""
        self._u = self.target
        self._last_t: float | None = None


@dataclass
class LcoSuppressor:
    """Freeplay compensation with phase-lead switching: keeps the fin on a band edge, so no LCO.

    ``offset = target − δ tanh((β − target + T_lead β̇) / w)``, saturated to ±``offset_limit``.

    When β is above the target the band is moved down by δ, so its upper edge sits at the target and
    the fin rests on it; below the target the band moves up. The fin then sees the actuator spring
    about the target without the dead band: the piecewise-linear system becomes the linear one,
    which is stable below the linear flutter speed V_F, and the freeplay limit cycle has
    nothing left to live on. The switch uses β predicted ``lead_time`` ahead, which compensates the
    sample-and-hold of the loop; ``switch_width`` smooths the switch. The law needs δ (the sim's
    ``freeplay.half_width``) and a fast loop: with the sim's 1 kHz control period it tolerates one
    period of extra command delay and is destroyed by two (docs/controller-testing.md); ``max_loop_delay``
    is what its node checks at start (:class:`~flutter_ros.controllers.node.LawNode`), refusing to switch
    over a slower loop.

    Parameters
    ----------
    half_width : float
        Freeplay half width δ the law compensates [rad] (Table 1: 0.1°).
    lead_time : float
        Prediction horizon T_lead of the switch [s].
    switch_width : float
        Width w of the smoothed switch, in predicted β [rad].
    target : float
        Fin angle held [rad].
    offset_limit : float
        Actuator saturation |offset| ≤ this [rad].
    """

    half_width: float = math.radians(0.1)
    lead_time: float = 0.004
    switch_width: float = 2.5e-5
    target: float = 0.0
    offset_limit: float = math.radians(1.0)

    #: The longest loop delay (state sampled → its command acting) the law is known to survive [s]: the 1 kHz
    #: lockstep period plus one period of extra delay, with the ideal actuator.
    max_loop_delay: float = 0.002

    def __call__(self, m: FinMeasurement) -> float:
        predicted = m.beta - self.target + self.lead_time * m.beta_rate
        u = self.target - self.half_width * math.tanh(predicted / self.switch_width)
        return clip(u, self.offset_limit)

    def reset(self) -> None:
        """Stateless."""
