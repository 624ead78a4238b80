"""Sampling that resolves the fin: the configured model's modes in Hz, the rate checks of a live run, and
where a frequency above Nyquist folds to (no ROS).

The model's frequencies are non-dimensional (cycles per unit ω0 t); in Hz they are ``f̂ ω0`` with the
reference frequency ω0 [rad/s] of ``config.reference`` (docs/node.md, "SI scales"). The modes are the
eigenvalues of every region's state matrix (the fin on its root spring, and inside the freeplay band) at
V = 0 and at the run's speed; the highest of them fixes the rates:

* physics_rate ≥ ``PHYSICS_FACTOR`` × the highest mode, so that a command held over one tick (the
  sample-and-hold of the loop) and the tick jitter stay small against the fastest period;
* publish_rate > ``PUBLISH_FACTOR`` × the highest mode (Nyquist), or the published states alias it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from flutter_ros.model.config import ConfigError, FinConfig, field_specs
from flutter_ros.model.system import AeroelasticSystem

__all__ = [
    "PHYSICS_FACTOR",
    "PUBLISH_FACTOR",
    "ModeFrequencies",
    "RateCheck",
    "alias_frequency",
    "check_rates",
    "model_modes",
    "run_config",
]

PHYSICS_FACTOR = 4.0  #: physics_rate ≥ this × the highest mode
PUBLISH_FACTOR = 2.0  #: publish_rate > this × the highest mode (Nyquist)


@dataclass(frozen=True)
class ModeFrequencies:
    """The model's oscillatory modes (damped frequencies) at V = 0 and at ``speed``.

    Attributes
    ----------
    speed : float
        Non-dimensional speed V = U∞/(ω0 L) of the second set.
    frequencies : tuple of float
        |Im λ|/(2π) of every region's state matrix, ascending, duplicates merged [cycles per unit ω0 t].
    omega0 : float
        Reference frequency ω0 [rad/s]: a frequency f̂ is f̂ ω0 Hz.
    """

    speed: float
    frequencies: tuple[float, ...]
    omega0: float

    @property
    def frequencies_hz(self) -> tuple[float, ...]:
        """:attr:`frequencies` in Hz (f̂ ω0)."""
        return tuple(f * self.omega0 for f in self.frequencies)

    @property
    def highest(self) -> float:
        """The highest mode [cycles per unit ω0 t] (0 if none oscillates)."""
        return max(self.frequencies, default=0.0)

    @property
    def highest_hz(self) -> float:
        """:attr:`highest` in Hz."""
        return self.highest * self.omega0


def model_modes(config: FinConfig, speed: float = 0.0, system: AeroelasticSystem | None = None) -> ModeFrequencies:
    """The modes of ``config`` at V = 0 and at the non-dimensional ``speed``, every freeplay region.

    ``system`` is ``config``'s :class:`~flutter_ros.model.system.AeroelasticSystem` if the caller has it
    already (default: built here).
    """
    system = system or AeroelasticSystem(config)
    found: list[float] = []
    for v in sorted({0.0, float(speed)}):
        for region in system.regions():
            a, _ = system.state_space(v, region)
            lam = np.linalg.eigvals(a)
            found += [float(abs(z.imag)) / (2 * math.pi) for z in lam if z.imag > 1e-12]
    merged: list[float] = []
    for f in sorted(found):
        if not merged or f - merged[-1] > 1e-9 * max(f, 1.0):
            merged.append(f)
    return ModeFrequencies(float(speed), tuple(merged), config.reference.omega0)


@dataclass(frozen=True)
class RateCheck:
    """physics_rate and publish_rate [Hz] against the highest mode [Hz]; ``problems`` in words (empty: ok).

    ``highest_mode_hz`` is :attr:`ModeFrequencies.highest_hz` (0: no oscillatory mode, nothing to resolve).
    """

    physics_rate: float
    publish_rate: float
    highest_mode_hz: float
    problems: tuple[str, ...]

    @property
    def ok(self) -> bool:
        """Both rates resolve the highest mode."""
        return not self.problems

    def summary(self) -> str:
        """One line for the start-up log."""
        return (f"highest mode {self.highest_mode_hz:.4g} Hz: physics {self.physics_rate:.6g} Hz "
                f"({self.physics_rate / self.highest_mode_hz:.3g}x), publish {self.publish_rate:.6g} Hz "
                f"({self.publish_rate / self.highest_mode_hz:.3g}x)" if self.highest_mode_hz > 0 else
                "no oscillatory mode")


def check_rates(modes: ModeFrequencies, physics_rate: float, publish_rate: float) -> RateCheck:
    """Whether the rates [Hz] resolve ``modes`` (module docstring), with the numbers of what does not.

    ``physics_rate`` must be ≥ ``PHYSICS_FACTOR`` × the highest mode, ``publish_rate`` > ``PUBLISH_FACTOR``
    × it (else the message says where the published states alias it to).
    """
    f = modes.highest_hz
    problems = []
    if f > 0 and physics_rate < PHYSICS_FACTOR * f:
        problems.append(f"time.physics_rate = {physics_rate:.6g} Hz is below {PHYSICS_FACTOR:g} x the model's "
                        f"highest mode {f:.4g} Hz (= {modes.highest:.4g} cycles per unit omega0 t at omega0 = "
                        f"{modes.omega0:.6g} rad/s): use >= {PHYSICS_FACTOR * f:.0f} Hz")
    if f > 0 and publish_rate <= PUBLISH_FACTOR * f:
        folded = alias_frequency(f, publish_rate)
        problems.append(f"time.publish_rate = {publish_rate:.6g} Hz is not above {PUBLISH_FACTOR:g} x the model's "
                        f"highest mode {f:.4g} Hz: the published states alias it to {folded:.4g} Hz; use > "
                        f"{PUBLISH_FACTOR * f:.0f} Hz")
    return RateCheck(physics_rate, publish_rate, f, tuple(problems))


def alias_frequency(frequency: float, sample_rate: float) -> float:
    """Where a sine of ``frequency`` appears when sampled at ``sample_rate`` (same units): in [0, rate/2]."""
    folded = math.fmod(frequency, sample_rate)
    return min(folded, sample_rate - folded)


def run_config(parameters: Mapping[str, Any]) -> FinConfig | None:
    """The model a run was recorded with: Table 1 with the recorded model parameters (``section.field`` keys)
    applied; None when the bag recorded none of them (a foreign bag), or they do not make a valid model."""
    specs = field_specs()
    model = {k: v for k, v in parameters.items() if k in specs}
    if not model:
        return None
    try:
        return FinConfig.from_flat_dict(model)
    except (ConfigError, TypeError, ValueError):
        return None
