"""mass.model = flutter_speed: S_β identified from one linear flutter speed, everything else pinned.

Checked against independent routes: the V-g method (a different formulation of the same flutter
problem), the closed-form in-vacuo frequencies of the 2×2 problem, and the round trip through the
in_vacuo_frequencies model with a given S_β.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from flutter_ros.model.config import ConfigError, FinConfig
from flutter_ros.model.mass_models import admissible_static_unbalance, identify_static_unbalance
from flutter_ros.model.structure import inertia_matrix, support_stiffness
from flutter_ros.model.system import AeroelasticSystem
from flutter_ros.studies.flutter import flutter_point, vg_flutter_point


def _in_vacuo_closed_form(j: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Roots of det(K − λ J) = 0 for 2×2 J and diagonal K, as cycles per unit ω0 t."""
    a = j[0, 0] * j[1, 1] - j[0, 1] ** 2
    b = -(k[0, 0] * j[1, 1] + k[1, 1] * j[0, 0])
    c = k[0, 0] * k[1, 1]
    disc = math.sqrt(b * b - 4 * a * c)
    return np.sqrt(sorted(((-b - disc) / (2 * a), (-b + disc) / (2 * a)))) / (2 * math.pi)


def test_default_is_the_paper_flutter_speed_identification() -> None:
    cfg = FinConfig()
    assert cfg.mass.model == "flutter_speed" and cfg.mass.flutter_speed == 115.0  # paper, Fig. 4 / Fig. 11
    ident = identify_static_unbalance(cfg)
    system = AeroelasticSystem(cfg)
    # the target, by the eigenvalue search and by V-g on the identified system
    assert flutter_point(system).speed == pytest.approx(115.0, rel=1e-6)
    vg = vg_flutter_point(system)
    assert vg.speed == pytest.approx(115.0, rel=1e-6)
    assert vg.frequency == pytest.approx(ident.flutter_frequency, rel=1e-9)
    # the in-vacuo frequencies stay pinned on the paper's 0.42 and 13.25
    np.testing.assert_allclose(_in_vacuo_closed_form(ident.inertia, support_stiffness(cfg)), [0.42, 13.25],
                               rtol=1e-9)
    # J_αβ = J_ββ + (x_β − x_α) S_β
    lever = cfg.wing.hinge - cfg.body.pitch_axis
    assert ident.inertia[0, 1] - ident.inertia[1, 1] == pytest.approx(lever * ident.static_unbalance, abs=1e-15)
    np.testing.assert_array_equal(inertia_matrix(cfg), ident.inertia)


def test_a_higher_flutter_speed_needs_the_fin_mass_ahead_of_its_hinge() -> None:
    """Classical mass balancing: moving the control surface's centre of mass forward of the hinge
    (S_β < 0) raises its flutter speed (Bisplinghoff, Ashley & Halfman, Aeroelasticity, §9)."""
    balanced = FinConfig().replace_dotted(**{"mass.model": "in_vacuo_frequencies", "mass.fin_static_unbalance": 0.0})
    v_balanced = flutter_point(AeroelasticSystem(balanced)).speed
    assert v_balanced < 115.0
    assert identify_static_unbalance(FinConfig()).static_unbalance < 0.0
    lower = FinConfig().replace_dotted(**{"mass.flutter_speed": 0.6 * v_balanced})
    assert identify_static_unbalance(lower).static_unbalance > 0.0


def test_round_trip_through_a_given_static_unbalance() -> None:
    """The flutter speed of a fin with a given S_β, fed back as the target, returns that S_β."""
    for s_beta in (0.0, -0.004, 0.003):
        given = FinConfig().replace_dotted(**{"mass.model": "in_vacuo_frequencies",
                                              "mass.fin_static_unbalance": s_beta})
        v_f = flutter_point(AeroelasticSystem(given)).speed
        ident = identify_static_unbalance(FinConfig().replace_dotted(**{"mass.flutter_speed": v_f}))
        assert ident.static_unbalance == pytest.approx(s_beta, abs=1e-9)
        assert ident.flutter_speed == pytest.approx(v_f, rel=1e-9)


def test_admissible_interval_edges_are_where_the_inertia_stops_existing() -> None:
    cfg = FinConfig().replace_dotted(**{"mass.model": "in_vacuo_frequencies"})
    lo, hi = admissible_static_unbalance(cfg)
    assert lo < 0.0 < hi
    span = hi - lo
    for inside in (lo + 1e-6 * span, hi - 1e-6 * span):
        j = inertia_matrix(cfg.replace_dotted(**{"mass.fin_static_unbalance": inside}))
        assert np.all(np.linalg.eigvalsh(j) > 0)
    for outside in (lo - 1e-3 * span, hi + 1e-3 * span):
        with pytest.raises(ConfigError, match=r"mass\.fin_static_unbalance"):
            inertia_matrix(cfg.replace_dotted(**{"mass.fin_static_unbalance": outside}))


def test_an_unreachable_flutter_speed_is_refused_with_the_attainable_range() -> None:
    cfg = FinConfig().replace_dotted(**{"mass.flutter_speed": 5000.0})
    with pytest.raises(ConfigError, match=r"mass\.flutter_speed = 5000 cannot be reached.*spans [0-9.]+ to") as err:
        AeroelasticSystem(cfg)
    assert "S_beta" in str(err.value)


def test_identification_is_solved_once_per_model() -> None:
    cfg = FinConfig().replace_dotted(**{"mass.flutter_speed": 101.0})
    first = identify_static_unbalance(cfg)
    # the freeplay, the initial state and the SI scales do not enter the linear flutter speed
    other = cfg.replace_dotted(**{"freeplay.half_width": 0.003, "initial.alpha": 0.001, "reference.omega0": 20.0})
    assert identify_static_unbalance(other) is first


def test_a_target_below_any_flutter_speed_is_refused_as_stable() -> None:
    with pytest.raises(ConfigError, match=r"mass\.flutter_speed = 1 cannot be reached.*stable up to V = 2"):
        AeroelasticSystem(FinConfig().replace_dotted(**{"mass.flutter_speed": 1.0}))
