"""The freeplay preload law: the fin trimmed off the band centre so that its aerodynamic hinge moment holds it on
one band edge (:class:`FreeplayPreload`), and the model's static hinge stiffness that chooses the trim angle
(:func:`contact_stiffness`). Units of the wire, as :mod:`flutter_ros.controllers.laws`."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from flutter_ros.controllers.measurement import FinMeasurement, clip
from flutter_ros.model.config import FinConfig
from flutter_ros.model.freeplay import Region
from flutter_ros.model.system import AeroelasticSystem

__all__ = ["FreeplayPreload", "contact_stiffness"]


def contact_stiffness(system: AeroelasticSystem, speed_nd: float) -> float:
    """The fin's static aerodynamic hinge stiffness with every other DOF at its static equilibrium, on the
    freeplay DOF inside the band (non-dimensional moment per rad, m0 L³ ω0² / rad).

    At rest on a band edge the structural (contact) moment balances the aerodynamic one, and the other DOFs
    (the body pitch on its support) are in static equilibrium, so the contact moment of a fin trimmed at β is
    ``k_c(V) · β`` with ``k_c`` the Schur complement of the in-band stiffness ``K_struct + K_aero(V)`` on β:
    ``k_c = K_ββ − K_βo K_oo⁻¹ K_oβ``. Its sign is the stop the fin rests on (negative: the aerodynamic moment
    pushes the fin away from 0, onto the outer edge; positive: back towards 0, onto the inner edge) and
    ``|k_c|`` is the contact moment per unit trim. It changes sign where the pitch coupling cancels the fin's
    own (destabilizing) aerodynamic stiffness: V ≈ 19.2 in the default model, where no trim preloads the stop.

    ``system`` is the model (its freeplay DOF is the one condensed onto), ``speed_nd`` the non-dimensional
    flight speed V = U∞/(ω0 L).
    """
    k = system.second_order(speed_nd, Region.INSIDE).stiffness
    i = system.nonlinear_dof
    other = [j for j in range(system.n_dof) if j != i]
    coupling = k[np.ix_(other, [i])]
    return float(k[i, i] - (k[np.ix_([i], other)] @ np.linalg.solve(k[np.ix_(other, other)], coupling))[0, 0])


@dataclass
class FreeplayPreload:
    """Freeplay preload: trim the fin off the band centre, at an angle chosen from the model's static hinge
    stiffness at the live speed, so that its aerodynamic hinge moment presses it on one band edge and the
    limit cycle has no free play to live on.

    ``c_{k+1} = clip(c_k + k_i (θ(V) − β_k) Δt_k)``: an integral trim of the actuator offset c towards the
    trim angle θ. While the fin rests on an edge, β = c ± δ, so c settles a half width from θ and the fin
    sees the linear (stiff) spring about it, stable below the linear flutter speed. The loop is slow (time
    constant 1/k_i, default 67 ms; with a delay T it is stable for k_i T < π/2, T < 0.1 s) next to the
    actuator and the DDS round trip, so delays of tens of milliseconds and the second-order actuator do not
    matter.

    The trim angle is what it takes to hold the fin on its stop (docs/controller-testing.md): the contact
    moment at the trim is ``|k_c(V)| θ`` (:func:`contact_stiffness`), so

        θ(V) = min(θ_max, max(θ_min, p K_β δ / |k_c(V)|, κ A0)),

    with p = ``preload`` the contact moment wanted as a fraction of the stop's moment at one half width
    (K_β δ), and κ A0 (``capture_ratio`` times the open-loop amplitude A0) so that a large cycle is trimmed
    out of the band rather than around it. Where even ``min_preload`` K_β δ / |k_c| or κ A0 exceeds
    θ_max = ``max_trim`` (the speeds around the sign change of k_c, V ≈ 18.5-19.97 in the default model, and
    the largest cycles just below flutter) no reachable trim preloads the stop and the law holds the offset
    at 0: the open loop.

    Whether the trim captures the fin on its stop depends on the phase of the cycle when the moving edge
    meets the fin: near the sign change of k_c, where the contact margin p δ is a few hundredths of δ, about
    half the approaches end on the stop and the others leave the cycle running about the trim. So the law
    checks itself and tries again: it watches β for ``window`` at zero offset (A0). Below ``rest_amplitude``
    δ the fin is at rest and nothing is done (it keeps watching, window after window); otherwise it trims,
    and after ``settle_time`` compares the amplitude over the next ``judge_window`` with A0. At most
    ``give_up_ratio`` A0: trimmed. Above it, the next attempt trims to the other stop (−θ), with the
    integral gain scaled by the next of :attr:`APPROACH_GAINS` (so that it meets the cycle at another phase:
    the model is symmetric, and the same approach mirrored would end the same way), up to ``attempts``
    approaches; then it ramps the offset back to zero within ``window`` and holds it there for
    good (the open loop). The cost of the preload is the trim: the fin flies at ±θ instead of 0.

    Parameters
    ----------
    config : FinConfig
        The model the trim is computed from (the sim's; default: the default model).
    integral_gain : float
        k_i [1/s].
    min_trim, max_trim : float
        θ_min and the largest trim used [rad] (at most the sim's ``limits.max_offset``, 0.1 rad).
    preload : float
        p: contact moment wanted at the stop, as a fraction of K_β δ [-].
    min_preload : float
        The least contact moment a trim must give to be used, as a fraction of K_β δ [-].
    capture_ratio : float
        κ: the trim is at least this many open-loop amplitudes [-].
    rest_amplitude : float
        Open-loop amplitude below which the fin counts as at rest, in half widths δ [-].
    offset_limit : float
        Actuator saturation |c| ≤ this [rad].
    window : float
        Length of the open-loop amplitude window [s].
    settle_time : float
        Time allowed for a trim to act before it is judged [s].
    judge_window : float
        Length of the window a trim is judged over [s].
    attempts : int
        Approaches (alternating stops) before the law gives up.
    give_up_ratio : float
        Trimmed amplitude / open-loop amplitude above which the trim is released.
    max_step : float
        Longest Δt integrated at once [s] (a gap in the states does not kick the trim).
    speed : float
        Flight speed U∞ [m/s] used when a measurement carries none (NaN: the measurement's).
    """

    config: FinConfig = field(default_factory=FinConfig)
    integral_gain: float = 15.0
    min_trim: float = math.radians(1.0)
    max_trim: float = 0.095
    preload: float = 0.06
    min_preload: float = 0.021
    capture_ratio: float = 3.5
    rest_amplitude: float = 0.05
    offset_limit: float = 0.1
    window: float = 1.0
    settle_time: float = 1.5
    judge_window: float = 0.5
    attempts: int = 4
    give_up_ratio: float = 0.5
    max_step: float = 0.05
    speed: float = math.nan

    #: Integral gain factor of each approach (cycled).
    APPROACH_GAINS = (1.0, 1.6, 0.7, 2.0)

    def __post_init__(self) -> None:
        self._system = AeroelasticSystem(self.config)
        self._half_width = self.config.freeplay.half_width
        self._stop_moment = self._system.spring().outer_stiffness * self._half_width  # K_β δ, non-dimensional
        self._stiffness_cache: dict[float, float] = {}
        self.reset()

    @property
    def phase(self) -> str:
        """``watching`` (open loop, measuring A0), ``resting`` (the fin at rest: open loop), ``out_of_reach``
        (no trim within ``max_trim`` preloads the stop: open loop), ``trimming``, ``judging``, ``trimmed`` or
        ``released``."""
        return self._phase

    @property
    def target(self) -> float:
        """The trim angle ±θ in use [rad] (0 before the first trim)."""
        return self._target

    @property
    def attempt(self) -> int:
        """Approaches made after the first (0: the first captured or is on its way)."""
        return self._attempt

    def trim_angle(self, speed: float, open_amplitude: float = 0.0) -> float | None:
        """θ(V) at flight speed ``speed`` [m/s] for an open-loop amplitude [rad]; None: beyond ``max_trim``.

        ``open_amplitude`` is the half peak-to-peak of β measured open loop [rad] (0: not measured); the
        trim is at least ``capture_ratio`` times it, at least ``min_trim`` and enough for ``min_preload``.
        """
        speed_nd = self.config.reference.speed_from_si(speed)
        key = round(speed_nd, 3)
        if key not in self._stiffness_cache:
            self._stiffness_cache[key] = contact_stiffness(self._system, key)
        k_c = abs(self._stiffness_cache[key])
        per_preload = self._stop_moment / k_c if k_c > 0 else math.inf  # trim per unit p [rad]
        least = max(self.min_trim, self.min_preload * per_preload, self.capture_ratio * open_amplitude)
        if least > self.max_trim:
            return None
        return min(self.max_trim, max(least, self.preload * per_preload))

    def __call__(self, m: FinMeasurement) -> float:
        if self._start is None:
            self._start = m.t
            self._phase_start = m.t
        speed = m.speed if math.isfinite(m.speed) else self.speed
        if self._phase in ("watching", "resting", "out_of_reach"):
            self._track(m.beta)
            if m.t - self._phase_start >= self.window:
                self._open_amplitude = self._amplitude()
                self._decide(speed, m.t)
        elif self._phase == "trimming" and m.t - self._phase_start >= self.settle_time:
            self._lo, self._hi = math.inf, -math.inf
            self._phase, self._phase_start = "judging", m.t
        elif self._phase == "judging":
            self._track(m.beta)
            if m.t - self._phase_start >= self.judge_window:
                if self._amplitude() <= self.give_up_ratio * self._open_amplitude:
                    self._phase = "trimmed"
                elif self._attempt + 1 < self.attempts:  # not captured: approach the other stop
                    self._attempt += 1
                    self._target = -self._target
                    self._phase, self._phase_start = "trimming", m.t
                else:
                    self._release()
        if self._phase in ("trimming", "judging", "trimmed") and math.isfinite(speed) and speed != self._speed:
            theta = self.trim_angle(speed, self._open_amplitude)  # a live speed change moves the trim
            self._speed = speed
            if theta is None:
                self._release()
            else:
                self._target = math.copysign(theta, self._target)
        if self._last_t is not None:
            dt = min(max(m.t - self._last_t, 0.0), self.max_step)
            if self._phase in ("trimming", "judging", "trimmed"):
                gain = self.integral_gain * self.APPROACH_GAINS[self._attempt % len(self.APPROACH_GAINS)]
                self._offset = clip(self._offset + gain * (self._target - m.beta) * dt, self.offset_limit)
            elif self._offset != 0.0:  # back to zero offset in ``window``, then held: the open loop
                step = self._release_rate * dt
                self._offset = self._offset - max(-step, min(step, self._offset))
        self._last_t = m.t
        return self._offset

    def _release(self) -> None:
        """Give up: back to zero offset within ``window``, then held."""
        self._phase = "released"
        self._release_rate = abs(self._offset) / self.window

    def _decide(self, speed: float, t: float) -> None:
        """After a watching window: rest, out of reach, or trim."""
        self._phase_start = t
        if self._open_amplitude < self.rest_amplitude * self._half_width:
            self._phase = "resting"
        else:
            theta = self.trim_angle(speed, self._open_amplitude) if math.isfinite(speed) else None
            if theta is None:
                self._phase = "out_of_reach"
            else:
                self._target, self._speed, self._phase = theta, speed, "trimming"
        if self._phase != "trimming":
            self._lo, self._hi = math.inf, -math.inf

    def _track(self, beta: float) -> None:
        self._lo, self._hi = min(self._lo, beta), max(self._hi, beta)

    def _amplitude(self) -> float:
        return 0.5 * (self._hi - self._lo) if self._hi >= self._lo else 0.0

    def reset(self) -> None:
        """Back to the start: zero offset, watching."""
        self._offset = 0.0
        self._target = 0.0
        self._speed = math.nan
        self._last_t: float | None = None
        self._start: float | None = None
        self._phase = "watching"
        self._phase_start = 0.0
        self._attempt = 0
        self._release_rate = 0.0
        self._open_amplitude = 0.0
        self._lo, self._hi = math.inf, -math.inf
