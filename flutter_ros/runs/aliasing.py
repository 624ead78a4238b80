"""Whether a recording resolves the model it was made with: the run's modes against the state rate's Nyquist
frequency, and which reported frequency may be the alias of a mode above it.

A spectrum of states sampled at f_s shows nothing above f_s/2; a mode at f above it appears at
|f − k f_s| (:func:`flutter_ros.fin.sampling.alias_frequency`). So a frequency a recording reports is
only real when every mode of the run's model lies below Nyquist, or when it is not where an unresolved
mode folds to.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from flutter_ros.fin.sampling import alias_frequency, model_modes
from flutter_ros.model.config import FinConfig

__all__ = ["SamplingAssessment", "assess_sampling"]


@dataclass(frozen=True)
class SamplingAssessment:
    """The state rate of a recording against its model's modes.

    Attributes
    ----------
    state_rate : float
        Rate of the recorded states [Hz].
    modes_hz : tuple of float
        The run's model's modes at V = 0 and at the recorded speed [Hz] (empty: model unknown).
    speed_nd : float or None
        Non-dimensional speed the modes were computed at.
    """

    state_rate: float
    modes_hz: tuple[float, ...]
    speed_nd: float | None

    @property
    def nyquist(self) -> float:
        return 0.5 * self.state_rate

    @property
    def model_known(self) -> bool:
        return bool(self.modes_hz)

    @property
    def unresolved(self) -> tuple[tuple[float, float], ...]:
        """(mode, where it folds to) [Hz] for every mode above Nyquist."""
        return tuple((f, alias_frequency(f, self.state_rate)) for f in self.modes_hz if f >= self.nyquist)

    @property
    def resolved(self) -> bool:
        return self.model_known and not self.unresolved

    def alias_source(self, frequency: float, tolerance: float) -> float | None:
        """The unresolved mode [Hz] that folds to within ``tolerance`` of ``frequency`` [Hz], or None."""
        if not math.isfinite(frequency):
            return None
        best = None
        for mode, folded in self.unresolved:
            if abs(folded - frequency) <= tolerance and (best is None or abs(folded - frequency) < best[1]):
                best = (mode, abs(folded - frequency))
        return None if best is None else best[0]

    def note(self) -> str | None:
        """What a reader of the report must know (None when the recording resolves the model)."""
        if not self.model_known:
            return (f"model unknown (no model parameters recorded): frequencies up to Nyquist "
                    f"{self.nyquist:.4g} Hz are reported without an aliasing check")
        if not self.unresolved:
            return None
        folds = ", ".join(f"{m:.4g} Hz -> {a:.4g} Hz" for m, a in self.unresolved)
        return (f"states at {self.state_rate:.4g} Hz (Nyquist {self.nyquist:.4g} Hz) do not resolve the run's "
                f"mode(s) {folds}: a frequency there is an alias, and the harmonics of a limit cycle above Nyquist "
                f"fold back too (regimes may read chaotic); record with time.publish_rate above "
                f"{2 * max(self.modes_hz):.0f} Hz")

    def as_dict(self) -> dict[str, Any]:
        return {
            "state_rate_hz": self.state_rate,
            "nyquist_hz": self.nyquist,
            "model_modes_hz": list(self.modes_hz),
            "speed_nd": self.speed_nd,
            "resolved": self.resolved,
            "unresolved_modes": [{"mode_hz": m, "appears_at_hz": a} for m, a in self.unresolved],
        }


def assess_sampling(state_rate: float, config: FinConfig | None, speed: float | None) -> SamplingAssessment:
    """The recording at ``state_rate`` [Hz] against ``config``'s modes at flight speed ``speed`` [m/s]
    (None: V = 0 only); an unknown model (``config`` None) gives no modes."""
    if config is None:
        return SamplingAssessment(float(state_rate), (), None)
    v = 0.0 if speed is None or not math.isfinite(speed) else config.reference.speed_from_si(speed)
    modes = model_modes(config, v)
    return SamplingAssessment(float(state_rate), modes.frequencies_hz, v)
