"""What every control law sees and returns: the measured fin state (:class:`FinMeasurement`, the units of the
wire, REP-103), the law's calling convention (:class:`ControlLaw`) and the actuator saturation (:func:`clip`)."""

from __future__ import annotations

import math
from typing import NamedTuple, Protocol, runtime_checkable

__all__ = ["ControlLaw", "FinMeasurement", "clip"]


class FinMeasurement(NamedTuple):
    """One state sample as the sim publishes it on ``/fin/joint_states``."""

    t: float  #: stamp, sim time [s]
    alpha: float  #: body pitch α [rad]
    beta: float  #: fin rotation β relative to the body [rad]
    alpha_rate: float  #: dα/dt [rad/s]
    beta_rate: float  #: dβ/dt [rad/s]
    hinge_moment: float  #: structural moment through the actuator [N·m]
    speed: float = math.nan  #: flight speed U∞ [m/s] (``/fin/flight_condition`` x; NaN: not known)


@runtime_checkable
class ControlLaw(Protocol):
    """Anything callable as ``law(measurement) -> offset [rad]``; ``reset()`` is optional."""

    def __call__(self, m: FinMeasurement) -> float: ...


def clip(value: float, limit: float) -> float:
    """``value`` saturated to ``[-limit, limit]``."""
    return max(-limit, min(limit, value))
