"""What the model derives from its configuration and a user should be able to read back: the inertia
in effect (identified or given), the fin's static unbalance and the linear flutter point, in the
model's units and in SI. The node declares them as read-only parameters and records them in each bag.
"""

from __future__ import annotations

from typing import NamedTuple

from flutter_ros.fin.envelope import linear_flutter
from flutter_ros.model.config import FinConfig
from flutter_ros.model.mass_models import static_unbalance
from flutter_ros.model.system import AeroelasticSystem

__all__ = ["DerivedQuantity", "derived_quantities"]


class DerivedQuantity(NamedTuple):
    """One derived value, in ``units``, with its one-line ``description`` (the parameter descriptor's)."""

    value: float
    description: str
    units: str


def derived_quantities(config: FinConfig, system: AeroelasticSystem) -> dict[str, DerivedQuantity]:
    """``derived.*`` name → value with its description and units (NaN flutter values: none up to V = 1000).

    ``config`` gives the mass model and the SI scales, ``system`` (built from it) the inertia in effect;
    the linear flutter point is solved from ``config`` (:func:`~flutter_ros.fin.envelope.linear_flutter`).
    """
    inertia = system.inertia
    names = system.mode_names
    a, b = names.index("alpha"), names.index("beta")
    v_f, f_f = linear_flutter(config)
    scales = config.reference
    identified = config.mass.model == "flutter_speed"
    how = "identified from mass.flutter_speed" if identified else f"mass.model = {config.mass.model}"
    return {
        "derived.j_alpha": DerivedQuantity(float(inertia[a, a]), f"inertia J_alpha_alpha in effect ({how})", "m0 L^3"),
        "derived.j_alpha_beta": DerivedQuantity(float(inertia[a, b]), f"inertia J_alpha_beta in effect ({how})",
                                                "m0 L^3"),
        "derived.j_beta": DerivedQuantity(float(inertia[b, b]), f"inertia J_beta_beta in effect ({how})", "m0 L^3"),
        "derived.fin_static_unbalance": DerivedQuantity(
            float(static_unbalance(config)), f"fin static moment about the hinge S_beta in effect ({how})", "m0 L^2"),
        "derived.flutter_speed": DerivedQuantity(float(v_f), "linear (eigenvalue) flutter speed V_F = U/(omega0 L)",
                                                 "-"),
        "derived.flutter_airspeed": DerivedQuantity(float(scales.speed_to_si(v_f)),
                                                    "linear flutter airspeed U_F = V_F omega0 L", "m/s"),
        "derived.flutter_frequency": DerivedQuantity(float(f_f), "linear flutter frequency",
                                                     "cycles per unit omega0 t"),
    }
