"""The range of conditions the fin model is stepped in: physical upper bounds that no parameter can lift.

The speed ceiling is a stated multiple of the model's own linear flutter speed (computed from the
configuration, not a constant: a new mass model moves it). Above it the stepper's eigenvalues grow
without a physical meaning for this model and a step costs without bound; below it a divergent
response is caught by the divergence hold. The disturbance ceiling bounds a rate jump so that one
step of the exact propagator stays many decades inside float range.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

from flutter_ros.model.config import FinConfig
from flutter_ros.model.system import AeroelasticSystem
from flutter_ros.studies.flutter import FlutterError, flutter_point

__all__ = ["DISTURBANCE_CEILING", "DIVERGENCE_BOUND_CEILING", "SPEED_CEILING_FLUTTER_MULTIPLE", "Envelope",
           "envelope"]

#: The speed ceiling in linear flutter speeds: commands and ``limits.max_speed`` stop at this many U_F.
SPEED_CEILING_FLUTTER_MULTIPLE = 5.0
#: The largest rate jump a disturbance may carry [rad/s] (a fin of this model never turns 60 000 °/s).
DISTURBANCE_CEILING = 1000.0
#: The largest divergence bound [rad]: past a quarter turn the small-angle model means nothing.
DIVERGENCE_BOUND_CEILING = math.pi / 2
_FLUTTER_SEARCH_MAX_ND = 1000.0  # non-dimensional speed searched for the flutter point


@dataclass(frozen=True)
class Envelope:
    """Upper bounds for one model configuration, in SI."""

    flutter_speed: float  #: linear flutter speed U_F [m/s] (the search limit if none was found below it)
    speed_ceiling: float  #: largest speed a command or parameter may ask for [m/s]
    disturbance_ceiling: float = DISTURBANCE_CEILING  #: largest |rate jump| [rad/s]
    divergence_bound_ceiling: float = DIVERGENCE_BOUND_CEILING  #: largest divergence bound [rad]

    def describe_speed(self) -> str:
        return (f"{self.speed_ceiling:.6g} m/s (= {SPEED_CEILING_FLUTTER_MULTIPLE:g} x the model's linear "
                f"flutter speed {self.flutter_speed:.6g} m/s)")


@functools.lru_cache(maxsize=8)
def envelope(config: FinConfig) -> Envelope:
    """The envelope of ``config`` (its linear flutter point is computed once per configuration)."""
    system = AeroelasticSystem(config)
    try:
        v_flutter = flutter_point(system, v_max=_FLUTTER_SEARCH_MAX_ND).speed
    except FlutterError:
        v_flutter = _FLUTTER_SEARCH_MAX_ND
    u_flutter = config.reference.speed_to_si(v_flutter)
    return Envelope(u_flutter, SPEED_CEILING_FLUTTER_MULTIPLE * u_flutter)
