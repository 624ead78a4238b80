"""Fin control laws as plain objects (numpy only): a measured fin state in, an actuator offset out.

Everything is in the units of the wire (REP-103): time [s], angles [rad], rates [rad/s], moments
[N·m]. The only actuator is the offset, the centre of the freeplay band ``/fin/offset_cmd`` [rad]:
the fin is pushed only while it touches a band edge, which is what makes the laws below non-trivial.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple, Protocol, runtime_checkable

__all__ = [
    "FinMeasurement",
    "ControlLaw",
    "ZeroOffset",
    "PdHold",
    "LcoSuppressor",
    "FreeplayPreload",
    "clip",
]


class FinMeasurement(NamedTuple):
    """One state sample as the sim publishes it on ``/fin/joint_states``."""

    t: float  #: stamp, sim time [s]
    alpha: float  #: body pitch α [rad]
    beta: float  #: fin rotation β relative to the body [rad]
    alpha_rate: float  #: dα/dt [rad/s]
    beta_rate: float  #: dβ/dt [rad/s]
    hinge_moment: float  #: structural moment through the actuator [N·m]


@runtime_checkable
class ControlLaw(Protocol):
    """Anything callable as ``law(measurement) -> offset [rad]``; ``reset()`` is optional."""

    def __call__(self, m: FinMeasurement) -> float: ...


def clip(value: float, limit: float) -> float:
    """``value`` saturated to ``[-limit, limit]``."""
    return max(-limit, min(limit, value))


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
    """Fin-position hold through the actuator offset: PD on β.

    ``offset = target + kp (target − β) − kd β̇``, saturated to ±``offset_limit``. While the fin touches
    a band edge it follows the band, so ``offset = target`` alone holds it only to within the half
    width δ; the proportional term cuts the static error to δ/(1 + kp). The derivative term is not
    optional: the fin's own mode (13.25 cycles per unit ω0 t, 132 Hz at ω0 = 10 rad/s) is lightly
    damped, and a sampled position feedback without rate feedback destabilizes it at a 1 kHz loop
    (kd = 0.3 ms or less with kp = 1 diverges; kd = 3 ms with kp = 1 limit-cycles).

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
    """

    target: float = 0.0
    kp: float = 1.0
    kd: float = 0.001
    offset_limit: float = math.radians(5.0)

    def __call__(self, m: FinMeasurement) -> float:
        u = self.target + self.kp * (self.target - m.beta) - self.kd * m.beta_rate
        return clip(u, self.offset_limit)

    def reset(self) -> None:
        """Stateless."""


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


@dataclass
class FreeplayPreload:
    """Freeplay preload: hold the fin at a trim angle off the band centre, so that its aerodynamic hinge
    moment presses it on one band edge and the limit cycle has no free play to live on.

    ``c_{k+1} = clip(c_k + k_i (θ − β_k) Δt_k)``: a slow integral trim of the actuator offset c towards the
    trim angle θ. While the fin rests on an edge, β = c ± δ, so c settles a half width from θ and the fin
    sees the linear (stiff) spring about it, stable below the linear flutter speed. The loop is slow (time
    constant 1/k_i, default 1/6 s) next to the actuator and the DDS round trip, so delays of tens of
    milliseconds and the second-order actuator do not matter. What it needs is an aerodynamic hinge
    moment at the trim angle; where the fin's aerodynamic hinge stiffness changes sign (a narrow speed
    range, docs/controller-testing.md) there is none and the limit cycle stays. So the law checks itself:
    it first watches β for ``window`` at its start offset (the open-loop amplitude A0), trims, and after
    ``settle_time`` compares the amplitude over the next ``window`` with A0; above ``give_up_ratio`` A0 it
    ramps the offset back to zero within ``window`` and holds it there for good (the open loop, never
    worse). The cost of the preload is the trim: the fin flies at θ instead of 0.

    Parameters
    ----------
    target : float
        Trim angle θ [rad] (default 1°, ten Table 1 half widths).
    integral_gain : float
        k_i [1/s].
    offset_limit : float
        Actuator saturation |c| ≤ this [rad].
    window : float
        Length of the amplitude windows [s].
    settle_time : float
        Time allowed for the trim to act before it is judged [s].
    give_up_ratio : float
        Trimmed amplitude / open-loop amplitude above which the trim is released.
    max_step : float
        Longest Δt integrated at once [s] (a gap in the states does not kick the trim).
    """

    target: float = math.radians(1.0)
    integral_gain: float = 6.0
    offset_limit: float = math.radians(5.0)
    window: float = 1.0
    settle_time: float = 2.0
    give_up_ratio: float = 0.5
    max_step: float = 0.05

    def __post_init__(self) -> None:
        self.reset()

    @property
    def phase(self) -> str:
        """``watching`` (open loop, measuring A0), ``trimming``, ``judging``, ``trimmed`` or ``released``."""
        return self._phase

    def __call__(self, m: FinMeasurement) -> float:
        if self._start is None:
            self._start = m.t
        elapsed = m.t - self._start
        if self._phase == "watching":
            self._track(m.beta)
            if elapsed >= self.window:
                self._open_amplitude = self._amplitude()
                self._phase, self._phase_start = "trimming", m.t
        elif self._phase == "trimming" and m.t - self._phase_start >= self.settle_time:
            self._lo, self._hi = math.inf, -math.inf
            self._phase, self._phase_start = "judging", m.t
        elif self._phase == "judging":
            self._track(m.beta)
            if m.t - self._phase_start >= self.window:
                worse = self._amplitude() > self.give_up_ratio * self._open_amplitude
                self._phase = "released" if worse and self._open_amplitude > 0 else "trimmed"
        if self._phase != "watching" and self._last_t is not None:
            dt = min(max(m.t - self._last_t, 0.0), self.max_step)
            if self._phase == "released":  # back to the start offset in ``window``, then held: the open loop
                step = abs(self.target) / self.window * dt
                self._offset = self._offset - max(-step, min(step, self._offset))
            else:
                self._offset = clip(self._offset + self.integral_gain * (self.target - m.beta) * dt,
                                    self.offset_limit)
        self._last_t = m.t
        return self._offset

    def _track(self, beta: float) -> None:
        self._lo, self._hi = min(self._lo, beta), max(self._hi, beta)

    def _amplitude(self) -> float:
        return 0.5 * (self._hi - self._lo) if self._hi >= self._lo else 0.0

    def reset(self) -> None:
        """Back to the start: zero offset, watching."""
        self._offset = 0.0
        self._last_t: float | None = None
        self._start: float | None = None
        self._phase = "watching"
        self._phase_start = 0.0
        self._open_amplitude = 0.0
        self._lo, self._hi = math.inf, -math.inf
