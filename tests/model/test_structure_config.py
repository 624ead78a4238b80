"""Structure (Ĵ, K̂, in-vacuo frequencies) and the validated configuration (Table 1, refusals, ROS file)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from flutter_ros.model.config import DEG_PER_RAD, RAD_PER_DEG, ConfigError, FinConfig
from flutter_ros.model.structure import in_vacuo_frequencies, inertia_matrix, support_stiffness


def _frequencies_closed_form(j: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Roots of det(K − λ J) = 0 for 2×2 J, diagonal K, as cycles per unit ω0 t."""
    a = j[0, 0] * j[1, 1] - j[0, 1] ** 2
    b = -(k[0, 0] * j[1, 1] + k[1, 1] * j[0, 0])
    c = k[0, 0] * k[1, 1]
    disc = math.sqrt(b * b - 4 * a * c)
    lam = sorted(((-b - disc) / (2 * a), (-b + disc) / (2 * a)))
    return np.sqrt(lam) / (2 * math.pi)


# ---- structure ----

def test_default_in_vacuo_frequencies_are_the_papers() -> None:
    """0.42 (f_α, Fig. 4) and 13.25 (Fig. 5 at V = 2) cycles per unit ω0 t, with K̂ = diag(1, 4)."""
    cfg = FinConfig()
    j, k = inertia_matrix(cfg), support_stiffness(cfg)
    np.testing.assert_array_equal(k, np.diag([1.0, 4.0]))
    np.testing.assert_allclose(in_vacuo_frequencies(cfg), [0.42, 13.25], rtol=1e-12)
    np.testing.assert_allclose(_frequencies_closed_form(j, k), [0.42, 13.25], rtol=1e-12)


@pytest.mark.parametrize("unbalance", (0.0, 1e-3, -1e-3, 1e-2))
def test_inertia_is_positive_definite_with_the_hinge_coupling(unbalance: float) -> None:
    """J_αβ = J_ββ + (x_β − x_α) S_β, since ψ1 = ψ2 + (x_β − x_α) on the fin."""
    cfg = FinConfig().replace_dotted(**{"mass.model": "in_vacuo_frequencies", "mass.fin_static_unbalance": unbalance})
    j = inertia_matrix(cfg)
    assert np.all(np.linalg.eigvalsh(j) > 0)
    assert j[0, 1] == j[1, 0]
    assert j[0, 1] - j[1, 1] == pytest.approx((cfg.wing.hinge - cfg.body.pitch_axis) * unbalance, abs=1e-15)
    np.testing.assert_allclose(_frequencies_closed_form(j, support_stiffness(cfg)), [0.42, 13.25], rtol=1e-10)


def test_explicit_uncoupled_inertia_with_textbook_stiffness() -> None:
    """K_ii = J_ii ω_i² and J diagonal: the in-vacuo frequencies are the ratios themselves (/2π)."""
    cfg = FinConfig().replace_dotted(**{
        "mass.model": "explicit", "mass.j_alpha": 0.2, "mass.j_alpha_beta": 0.0, "mass.j_beta": 0.003,
        "structure.stiffness_convention": "inertia_times_frequency"})
    np.testing.assert_allclose(in_vacuo_frequencies(cfg), np.array([1.0, 2.0]) / (2 * math.pi), rtol=1e-12)


@pytest.mark.parametrize(("values", "field"), [
    ({"mass.pitch_frequency": 20.0}, "mass.pitch_frequency"),
    ({"mass.model": "in_vacuo_frequencies", "mass.fin_static_unbalance": 0.1}, "mass.fin_static_unbalance"),
    ({"mass.model": "explicit", "mass.j_alpha_beta": 1.0}, "mass.j_alpha_beta"),
    ({"structure.stiffness_convention": "inertia_times_frequency"}, "structure.stiffness_convention"),
    ({"mass.model": "in_vacuo_frequencies", "structure.stiffness_convention": "inertia_times_frequency"},
     "structure.stiffness_convention"),
])
def test_impossible_mass_models_are_refused(values: dict, field: str) -> None:
    cfg = FinConfig().replace_dotted(**values)
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        inertia_matrix(cfg)


# ---- configuration ----

def test_table_1_defaults() -> None:
    c = FinConfig()
    assert (c.body.radius_law, c.body.tau, c.body.pitch_axis) == ("paper_ogive", 0.1, 0.5)
    assert (c.wing.x_leading, c.wing.x_trailing, c.wing.sweep_deg) == (0.75, 0.95, 30.0)
    assert c.wing.hinge == pytest.approx(0.75 + 3 * (0.95 - 0.75) / 4, abs=1e-15)
    assert c.wing.hinge == pytest.approx(0.9, abs=1e-15)
    s = c.structure
    assert (s.omega_h_ratio, s.omega_alpha_ratio, s.omega_beta_ratio, s.mu) == (1.0, 1.0, 2.0, 1.0)
    assert c.freeplay.half_width == pytest.approx(0.1 * math.pi / 180, rel=1e-15)
    assert (c.freeplay.dof, c.freeplay.offset, c.freeplay.inner_stiffness_ratio) == ("beta", 0.0, 0.0)
    ic = c.initial
    assert (ic.alpha, ic.alpha_dot, ic.beta_dot) == (0.0, 0.0, 0.0)
    assert ic.beta == pytest.approx(0.1 * RAD_PER_DEG, rel=1e-15)
    assert ic.beta == c.freeplay.half_width  # the paper starts exactly on the band edge


def test_angle_factors_say_which_way_they_convert() -> None:
    # 180 degrees are pi radians: RAD_PER_DEG takes degrees to radians (as math.radians), DEG_PER_RAD back
    assert 180.0 * RAD_PER_DEG == math.pi and math.radians(1.0) == RAD_PER_DEG
    assert math.pi * DEG_PER_RAD == 180.0 and math.degrees(1.0) == DEG_PER_RAD


@pytest.mark.parametrize(("name", "value", "allowed"), [
    ("body.tau", -0.1, "(0.0, 0.5]"),
    ("body.tau", 0.0, "(0.0, 0.5]"),
    ("wing.hinge_fraction", 1.5, "[0.0, 1.0]"),
    ("wing.hinge_fraction", -0.1, "[0.0, 1.0]"),
    ("structure.mu", 0.0, "(0.0, inf)"),
    ("structure.mu", -1.0, "(0.0, inf)"),
    ("freeplay.half_width", -1e-3, "[0.0, 0.5]"),
    ("body.pitch_axis", float("nan"), "[0.0, 1.0]"),
    ("initial.beta", float("inf"), "[-0.5, 0.5]"),
    ("structure.omega_beta_ratio", -2.0, "[0.0, inf)"),
])
def test_invalid_values_are_refused_naming_field_and_range(name: str, value: float, allowed: str) -> None:
    with pytest.raises(ConfigError) as err:
        FinConfig().replace_dotted(**{name: value})
    msg = str(err.value)
    assert name in msg and allowed in msg, msg


def test_wing_stations_must_be_ordered_and_types_checked() -> None:
    with pytest.raises(ConfigError, match=r"wing\.x_leading"):
        FinConfig().replace_dotted(**{"wing.x_leading": 0.96})
    with pytest.raises(ConfigError, match=r"structure\.mu"):
        FinConfig().replace_dotted(**{"structure.mu": "heavy"})
    with pytest.raises(ConfigError, match="unknown"):
        FinConfig().replace_dotted(**{"structure.mass": 1.0})
    with pytest.raises(ConfigError, match=r"body\.radius_law"):
        FinConfig().replace_dotted(**{"body.radius_law": "sphere"})


def test_configuration_is_immutable() -> None:
    cfg = FinConfig()
    with pytest.raises(AttributeError):
        cfg.structure.mu = 2.0  # type: ignore[misc]


def test_round_trip_through_a_ros2_parameter_file(tmp_path) -> None:
    cfg = FinConfig().replace_dotted(**{
        "structure.mu": 2.5, "freeplay.half_width": 0.003, "freeplay.offset": -0.01, "freeplay.preload": 0.02,
        "mass.fin_static_unbalance": 1e-3, "initial.alpha": 0.002, "body.radius_law": "cylinder",
        "aero.quadrature_order": 48, "structure.plunge": True})
    path = tmp_path / "sim.yaml"
    cfg.write_params_file(path, extra={"publish_rate_hz": 100.0})
    raw = yaml.safe_load(path.read_text())
    params = raw["flutter_sim"]["ros__parameters"]
    assert params["structure"]["mu"] == 2.5 and params["publish_rate_hz"] == 100.0
    back = FinConfig.from_params_file(path)
    assert back == cfg
    assert back.to_flat_dict() == cfg.to_flat_dict()
    # the wildcard node section of ROS 2 parameter files is read as well
    path2 = tmp_path / "wild.yaml"
    path2.write_text(yaml.safe_dump({"/**": {"ros__parameters": {"structure": {"mu": 3.0}}}}))
    assert FinConfig.from_params_file(path2).structure.mu == 3.0


def test_parameter_file_with_bad_values_is_refused(tmp_path) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump({"flutter_sim": {"ros__parameters": {"freeplay": {"half_width": -0.1}}}}))
    with pytest.raises(ConfigError, match=r"freeplay\.half_width"):
        FinConfig.from_params_file(path)
    path.write_text(yaml.safe_dump({"other_node": {"ros__parameters": {}}}))
    with pytest.raises(ConfigError, match="ros__parameters"):
        FinConfig.from_params_file(path)
