"""The fin actuator between the controller's command and the centre of the freeplay band (SI units).

The paper's actuator is ideal: the band centre (the offset) is the command, at once. A real fin actuator
is a servo with a bandwidth, a rate limit and a travel limit, which is what a fin controller is designed
around. :class:`ActuatorModel` describes one; :class:`Actuator` runs it:

* optional second-order dynamics ``p̈ = ω_a² (u − p) − 2 ζ ω_a ṗ`` (natural frequency ``bandwidth`` [Hz],
  damping ratio ``damping``), advanced by its exact discretization (the matrix exponential of the
  linear part, cached per step length);
* a rate limit ``|ṗ| ≤ rate_limit`` [rad/s] and a travel limit ``|p| ≤ travel_limit`` [rad], applied
  at the end of every sub-step (a rate-limited sub-step moves by at most ``rate_limit·h``; at a stop the
  rate into the stop is zeroed).

The fin sees, over each sub-step of length h ≤ ``max_step``, the mean of the actuator position at its
two ends (the trapezoid of the motion, no half-step lag). The sub-steps of an ``advance(dt)`` are
``ceil(dt / max_step)`` equal pieces, so the actuator and the fin it drives depend only on the sequence
of step lengths: the core loop (:func:`flutter_ros.testing.core_loop.run_core_loop`), the node in
lockstep and the node in sim time, given the same periods, agree bit for bit.

:data:`IDEAL` is the default (the paper's). :data:`ELECTROMECHANICAL` is a typical electromechanical
fin actuator of a tactical missile: second order with ω_a = 150 rad/s (23.9 Hz) and ζ = 0.7 (the
actuator model of Zarchan, *Tactical and Strategic Missile Guidance*, the autopilot chapters), rate
limit 300°/s and travel ±20°.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

__all__ = ["ACTUATOR_PRESETS", "ELECTROMECHANICAL", "IDEAL", "Actuator", "ActuatorModel", "ActuatorState"]


@dataclass(frozen=True)
class ActuatorModel:
    """What the actuator does to a command [SI]. ``bandwidth = 0`` (no dynamics), infinite limits: ideal.

    Attributes
    ----------
    bandwidth : float
        Natural frequency f_a of the second-order dynamics [Hz]; 0: none (position = command, subject to
        the limits).
    damping : float
        Damping ratio ζ of the dynamics [-] (> 0).
    rate_limit : float
        |ṗ| ≤ this [rad/s]; ``inf``: none.
    travel_limit : float
        |p| ≤ this [rad]; ``inf``: none.
    max_step : float
        Longest sub-step the actuator is advanced by [s] (the fin sees one mean position per sub-step).
    """

    bandwidth: float = 0.0
    damping: float = 0.7
    rate_limit: float = math.inf
    travel_limit: float = math.inf
    max_step: float = 0.002

    def __post_init__(self) -> None:
        if not (math.isfinite(self.bandwidth) and self.bandwidth >= 0):
            raise ValueError(f"actuator bandwidth must be finite and >= 0 Hz, got {self.bandwidth!r}")
        if not (math.isfinite(self.damping) and self.damping > 0):
            raise ValueError(f"actuator damping must be finite and > 0, got {self.damping!r}")
        if not self.rate_limit > 0:
            raise ValueError(f"actuator rate_limit must be > 0 rad/s (inf: none), got {self.rate_limit!r}")
        if not self.travel_limit > 0:
            raise ValueError(f"actuator travel_limit must be > 0 rad (inf: none), got {self.travel_limit!r}")
        if not (math.isfinite(self.max_step) and self.max_step > 0):
            raise ValueError(f"actuator max_step must be finite and > 0 s, got {self.max_step!r}")

    @property
    def ideal(self) -> bool:
        """No dynamics and no limits: the position is the command at once (the paper's actuator)."""
        return self.bandwidth == 0 and math.isinf(self.rate_limit) and math.isinf(self.travel_limit)

    @property
    def natural_frequency(self) -> float:
        """ω_a = 2π f_a [rad/s] (0: no dynamics)."""
        return 2 * math.pi * self.bandwidth

    def describe(self) -> str:
        """One line for logs: 'ideal' or the dynamics and limits in SI units."""
        if self.ideal:
            return "ideal (offset = command)"
        parts = [f"2nd order {self.bandwidth:.4g} Hz, zeta {self.damping:.3g}" if self.bandwidth else "no dynamics"]
        if math.isfinite(self.rate_limit):
            parts.append(f"rate limit {self.rate_limit:.4g} rad/s")
        if math.isfinite(self.travel_limit):
            parts.append(f"travel limit ±{self.travel_limit:.4g} rad")
        return ", ".join(parts)


#: The paper's actuator: the band centre is the command.
IDEAL = ActuatorModel()
#: A typical electromechanical fin actuator (module docstring): 150 rad/s, ζ 0.7, 300°/s, ±20°.
ELECTROMECHANICAL = ActuatorModel(bandwidth=150.0 / (2 * math.pi), damping=0.7, rate_limit=math.radians(300.0),
                                  travel_limit=math.radians(20.0))
#: Presets by name (the node's ``actuator.preset`` parameter).
ACTUATOR_PRESETS: dict[str, ActuatorModel] = {"ideal": IDEAL, "electromechanical": ELECTROMECHANICAL}


@dataclass(frozen=True)
class ActuatorState:
    """The actuator now: ``command`` the commanded and ``position`` the actual position [rad], ``rate`` ṗ [rad/s]."""

    command: float
    position: float
    rate: float


class Actuator:
    """One actuator: :meth:`command` sets its input, :meth:`substeps` advances it and yields what the fin sees.

    Not thread-safe on its own (the owner, :class:`~flutter_ros.fin.simulation.FinSimulation`, locks).

    Parameters
    ----------
    model : ActuatorModel
        Dynamics and limits (:data:`IDEAL`: the position is the command at once).
    position : float
        Initial position [rad], at rest and commanded there (clamped to the travel limit); :meth:`reset`
        without an argument returns to it. The simulation starts it at ``freeplay.offset``.
    """

    def __init__(self, model: ActuatorModel, position: float = 0.0) -> None:
        self.model = model
        self._initial = float(position)
        self._transitions: dict[float, tuple[np.ndarray, np.ndarray]] = {}
        self.reset(position)

    def reset(self, position: float | None = None) -> None:
        """At rest at ``position`` [rad] (default: where it started), commanded there."""
        p = self._clamp(self._initial if position is None else float(position))
        self._command = p
        self._position = p
        self._rate = 0.0

    @property
    def state(self) -> ActuatorState:
        """Command, position and rate now."""
        return ActuatorState(self._command, self._position, self._rate)

    @property
    def position(self) -> float:
        """Actual position p [rad] (the freeplay band centre the fin sees at the end of the last sub-step)."""
        return self._position

    @property
    def rate(self) -> float:
        """ṗ [rad/s] (0 for an ideal actuator)."""
        return self._rate

    def command(self, value: float) -> None:
        """The commanded position [rad] from now on; an ideal actuator is there at once."""
        if not math.isfinite(value):
            raise ValueError(f"actuator command must be finite, got {value!r}")
        self._command = float(value)
        if self.model.ideal:
            self._position = self._command

    def substeps(self, dt: float) -> list[tuple[float, float]]:
        """Advance by ``dt`` [s]: ``(h, p̄)`` per sub-step, the fin to be stepped by h with the band centre at p̄.

        An ideal actuator gives one sub-step ``(dt, command)``.
        """
        if self.model.ideal or dt <= 0:
            return [(dt, self._position)]
        n = max(1, math.ceil(dt / self.model.max_step - 1e-9))
        h = dt / n
        out = []
        for _ in range(n):
            start = self._position
            self._advance(h)
            out.append((h, 0.5 * (start + self._position)))
        return out

    # ---- one sub-step ----
    def _advance(self, h: float) -> None:
        m = self.model
        p0, r0, u = self._position, self._rate, self._command
        reach = m.rate_limit * h
        if m.bandwidth > 0:
            phi, gamma = self._transition(h)
            p = phi[0, 0] * p0 + phi[0, 1] * r0 + gamma[0] * u
            r = phi[1, 0] * p0 + phi[1, 1] * r0 + gamma[1] * u
            if abs(r) > m.rate_limit:
                r = math.copysign(m.rate_limit, r)
                p = min(max(p, p0 - reach), p0 + reach)
        else:  # no dynamics: straight at the command, as fast as the rate limit lets it
            p = min(max(u, p0 - reach), p0 + reach)
            r = (p - p0) / h
        if abs(p) > m.travel_limit:
            p = math.copysign(m.travel_limit, p)
            if r * p > 0:
                r = 0.0
        self._position, self._rate = float(p), float(r)

    def _transition(self, h: float) -> tuple[np.ndarray, np.ndarray]:
        """Φ = e^{A h} and Γ = ∫₀ʰ e^{A s} ds B of the linear dynamics, cached per h."""
        cached = self._transitions.get(h)
        if cached is None:
            w, z = self.model.natural_frequency, self.model.damping
            aug = np.zeros((3, 3))
            aug[:2, :2] = [[0.0, 1.0], [-w * w, -2 * z * w]]
            aug[1, 2] = w * w
            e = expm(aug * h)
            cached = (e[:2, :2].copy(), e[:2, 2].copy())
            if len(self._transitions) > 16:
                self._transitions.clear()
            self._transitions[h] = cached
        return cached

    def _clamp(self, p: float) -> float:
        return min(max(p, -self.model.travel_limit), self.model.travel_limit)
