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
from flutter_ros.model.mass_models import identify_static_unbalance
from flutter_ros.model.system import AeroelasticSystem
from flutter_ros.studies.flutter import FlutterError, flutter_point

__all__ = ["DISTURBANCE_CEILING", "DIVERGENCE_BOUND_CEILING", "FLUTTER_SEARCH_MAX_ND",
           "SPEED_CEILING_FLUTTER_MULTIPLE", "Envelope", "envelope", "linear_flutter"]

#: The speed ceiling in linear flutter speeds: commands and ``limits.max_speed`` stop at this many U_F.
SPEED_CEILING_FLUTTER_MULTIPLE = 5.0
#: The largest rate jump a disturbance may carry [rad/s] (a fin of this model never turns 60 000 °/s).
DISTURBANCE_CEILING = 1000.0
#: The largest divergence bound [rad]: past a quarter turn the small-angle model means nothing.
DIVERGENCE_BOUND_CEILING = math.pi / 2
#: The highest non-dimensional speed searched for the linear flutter point.
FLUTTER_SEARCH_MAX_ND = 1000.0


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
def linear_flutter(config: FinConfig) -> tuple[float, float]:
    """The linear (eigenvalue) flutter point of ``config``: (speed V_F, frequency f_F), non-dimensional.

    The identified mass model gives it from its identification; otherwise it is searched up to
    :data:`FLUTTER_SEARCH_MAX_ND`, and (NaN, NaN) means no flutter below that. Computed once per
    configuration.
    """
    if config.mass.model == "flutter_speed":
        ident = identify_static_unbalance(config)
        return float(ident.flutter_speed), float(ident.flutter_frequency)
    try:
        point = flutter_point(AeroelasticSystem(config), v_max=FLUTTER_SEARCH_MAX_ND)
    except FlutterError:
        return float("nan"), float("nan")
    return float(point.speed), float(point.frequency)


@functools.lru_cache(maxsize=8)
def envelope(config: FinConfig) -> Envelope:
    """The envelope of ``config`` (the search limit stands in for the flutter speed if none was found)."""
    v_flutter, _ = linear_flutter(config)
    if math.isnan(v_flutter):
        v_flutter = FLUTTER_SEARCH_MAX_ND
    u_flutter = config.reference.speed_to_si(v_flutter)
    return Envelope(u_flutter, SPEED_CEILING_FLUTTER_MULTIPLE * u_flutter)
