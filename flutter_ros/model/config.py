"""Typed, validated, immutable configuration of the fin model; the paper's Table 1 is the default.

Every field is non-dimensional as in the paper (lengths in L, time in 1/ω0, angles in radians)
except :class:`ReferenceScales`, which carries the SI scales used on the ROS wire. The model
sections are read from and written to a standard ROS 2 parameter file (``msg_config/sim.yaml``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import yaml

from flutter_ros.model.config_fields import ConfigError, FieldSpec, validate_section
from flutter_ros.model.config_fields import spec_field as _f

__all__ = [
    "ConfigError",
    "FieldSpec",
    "FIELD_SPECS",
    "BodyConfig",
    "WingConfig",
    "StructureConfig",
    "MassConfig",
    "FreeplayConfig",
    "InitialConditions",
    "AeroConfig",
    "ReferenceScales",
    "FinConfig",
    "DEFAULT_NODE_NAME",
    "RAD_PER_DEG",
    "DEG_PER_RAD",
]

DEFAULT_NODE_NAME = "flutter_sim"
#: radians per degree (multiply an angle in degrees by it)
RAD_PER_DEG = math.pi / 180.0
#: degrees per radian (multiply an angle in radians by it)
DEG_PER_RAD = 180.0 / math.pi


@dataclass(frozen=True)
class BodyConfig:
    """Body of revolution R(x). ``paper_ogive``: R = 2τx(1−x) for x ≤ 0.5, τ/2 behind (Table 1).

    ``radius_law``: paper_ogive, cylinder (R = τ/2) or cone (R = τx/2); ``tau``: τ [L] in (0, 0.5];
    ``pitch_axis``: x_α, the station of the rigid pitching mode's axis [L].
    """

    radius_law: str = _f("paper_ogive", FieldSpec(
        "body radius law: paper_ogive (Table 1), cylinder (R = tau/2), cone (R = tau/2 * x)",
        choices=("paper_ogive", "cylinder", "cone")))
    tau: float = _f(0.1, FieldSpec("thickness parameter tau of the radius law (max radius tau/2)", "L",
                                   0.0, 0.5, min_exclusive=True))
    pitch_axis: float = _f(0.5, FieldSpec("x_alpha, centre of the rigid pitching mode", "L", 0.0, 1.0))

    def __post_init__(self) -> None:
        validate_section(self, "body")


@dataclass(frozen=True)
class WingConfig:
    """All-movable wing (fin) panels: delta planform from x0 to xf, unswept trailing edge.

    ``x_leading`` x0 < ``x_trailing`` xf, root stations [L] in [0, 1]; ``sweep_deg``, leading-edge sweep
    [deg] in (0, 89] from the axis ``sweep_reference`` names (body_axis: ds/dx = tan, span_normal: ds/dx =
    cot); ``hinge_fraction`` f: hinge x_β = x0 + f (xf − x0). Raises :class:`ConfigError` if x0 ≥ xf.
    """

    x_leading: float = _f(0.75, FieldSpec("x0, wing root leading edge station", "L", 0.0, 1.0))
    x_trailing: float = _f(0.95, FieldSpec("xf, wing trailing edge station (maximum span)", "L", 0.0, 1.0))
    sweep_deg: float = _f(30.0, FieldSpec("leading-edge sweep angle", "deg", 0.0, 89.0, min_exclusive=True))
    sweep_reference: str = _f("body_axis", FieldSpec(
        "what the sweep is measured from: body_axis (leading edge at sweep_deg to the body axis: "
        "ds/dx = tan(sweep)) or span_normal (classical sweep from the spanwise normal: ds/dx = cot(sweep))",
        choices=("body_axis", "span_normal")))
    hinge_fraction: float = _f(0.75, FieldSpec(
        "hinge position as a fraction of the root chord: x_beta = x0 + f (xf - x0) (Table 1: 3/4)", "-", 0.0, 1.0))

    def __post_init__(self) -> None:
        validate_section(self, "wing")
        if not self.x_leading < self.x_trailing:
            raise ConfigError(
                f"wing.x_leading = {self.x_leading} must be < wing.x_trailing = {self.x_trailing} (both in [0, 1])")

    @property
    def hinge(self) -> float:
        """x_beta, the hinge station [L]."""
        return self.x_leading + self.hinge_fraction * (self.x_trailing - self.x_leading)

    @property
    def span_slope(self) -> float:
        """ds/dx of the leading edge."""
        t = math.tan(self.sweep_deg * RAD_PER_DEG)
        return t if self.sweep_reference == "body_axis" else 1.0 / t


@dataclass(frozen=True)
class StructureConfig:
    """Support springs and density ratio (Table 1).

    ``omega_h_ratio``, ``omega_alpha_ratio``, ``omega_beta_ratio``: plunge (with ``plunge`` only), pitch and
    fin-root support frequencies over ω0 [-]; ``mu`` = m0/(π ρ L²) > 0; ``stiffness_convention``: K̂ =
    diag((ω_i/ω0)²) (stiffness_parameter) or K_ii = J_ii ω_i²; ``plunge``: include the rigid plunge ψ = 1.
    """

    omega_h_ratio: float = _f(1.0, FieldSpec("omega_h/omega0, plunge support (used only with modes.plunge)",
                                             "-", 0.0, None))
    omega_alpha_ratio: float = _f(1.0, FieldSpec("omega_alpha/omega0, pitch support", "-", 0.0, None))
    omega_beta_ratio: float = _f(2.0, FieldSpec("omega_beta/omega0, fin root (actuator) spring", "-", 0.0, None))
    mu: float = _f(1.0, FieldSpec("mass parameter mu = m0/(pi rho L^2)", "-", 0.0, None, min_exclusive=True))
    stiffness_convention: str = _f("stiffness_parameter", FieldSpec(
        "how the frequency ratios set K: stiffness_parameter (K^ = diag((omega_i/omega0)^2) in m0 L^3 omega0^2; "
        "default, see docs/model.md) or inertia_times_frequency (K_ii = J_ii omega_i^2)",
        choices=("stiffness_parameter", "inertia_times_frequency")))
    plunge: bool = _f(False, FieldSpec("include the rigid plunge mode psi = 1 (not in the paper's results)"))

    def __post_init__(self) -> None:
        validate_section(self, "structure")


@dataclass(frozen=True)
class MassConfig:
    """The inertia matrix J^ (in m0 L^3), which the paper does not give (flutter_ros.model.mass_models).

    ``flutter_speed`` (default): J_alpha and J_beta are solved so that the in-vacuo natural frequencies
    are the paper's 0.42 and 13.25 cycles per unit of omega0 t, and the coupling, fixed by the fin's
    static unbalance about its hinge (J_alpha_beta = J_beta + (x_beta - x_alpha) S_beta), is identified
    so that the linear (eigenvalue) flutter speed is ``flutter_speed`` (the paper's 115).
    ``in_vacuo_frequencies``: the same two frequencies with the given ``fin_static_unbalance``.
    ``explicit``: J_alpha, J_alpha_beta, J_beta as given.

    ``pitch_frequency`` < ``fin_frequency``: in-vacuo f_α, f_β [cycles per unit ω0 t]; ``j_alpha``,
    ``j_alpha_beta``, ``j_beta``: explicit Ĵ [m0 L³]; ``j_plunge`` [m0 L] and ``plunge_alpha_coupling``
    (static moment about the pitch axis [m0 L²]): the plunge row, with ``structure.plunge`` only.
    """

    model: str = _f("flutter_speed", FieldSpec(
        "mass model: flutter_speed (S_beta identified from mass.flutter_speed), in_vacuo_frequencies "
        "(S_beta = mass.fin_static_unbalance) or explicit (mass.j_*)",
        choices=("flutter_speed", "in_vacuo_frequencies", "explicit")))
    flutter_speed: float = _f(115.0, FieldSpec(
        "mass.model = flutter_speed: the linear flutter speed U/(omega0 L) that identifies S_beta "
        "(paper Fig. 4 and 11: 115; or one measured on a real fin)", "-", 0.0, None, min_exclusive=True))
    pitch_frequency: float = _f(0.42, FieldSpec(
        "in-vacuo pitch natural frequency f_alpha (paper: 0.42)", "cycles per unit omega0 t", 0.0, None,
        min_exclusive=True))
    fin_frequency: float = _f(13.25, FieldSpec(
        "in-vacuo fin natural frequency (paper Fig. 5: 13.25)", "cycles per unit omega0 t", 0.0, None,
        min_exclusive=True))
    fin_static_unbalance: float = _f(0.0, FieldSpec(
        "mass.model = in_vacuo_frequencies (and the plunge coupling of explicit): fin static moment about "
        "the hinge S_beta = int m_w (x - x_beta) dx, + when the fin cg is aft of the hinge (0: mass-balanced)",
        "m0 L^2", None, None))
    j_alpha: float = _f(0.1436, FieldSpec("explicit J_alpha_alpha", "m0 L^3", 0.0, None, min_exclusive=True))
    j_alpha_beta: float = _f(5.79e-4, FieldSpec("explicit J_alpha_beta", "m0 L^3", None, None))
    j_beta: float = _f(5.79e-4, FieldSpec("explicit J_beta_beta", "m0 L^3", 0.0, None, min_exclusive=True))
    j_plunge: float = _f(1.0, FieldSpec("plunge generalized mass (total mass)", "m0 L", 0.0, None,
                                        min_exclusive=True))
    plunge_alpha_coupling: float = _f(0.0, FieldSpec(
        "int m (x - x_alpha) dx over body and wing (static moment about the pitch axis)", "m0 L^2", None, None))

    def __post_init__(self) -> None:
        validate_section(self, "mass")


@dataclass(frozen=True)
class FreeplayConfig:
    """Piecewise-linear restoring moment on one degree of freedom (the paper: β, ±0.1°, zero inside).

    Outside the band |q − offset| > δ the stiffness is ``outer_stiffness_ratio`` times the support
    stiffness, inside it ``inner_stiffness_ratio`` times it (0: freeplay; > 0: bilinear), and
    ``preload`` is a moment step at the band edges. A state exactly on an edge starts in the region its
    velocity points into, or, at zero velocity, the one its acceleration points into (inside on a tie).
    ``dof``: "beta" or "alpha"; ``half_width`` δ [rad] in [0, 0.5]; ``offset`` [rad]; ``preload``
    [m0 L³ ω0²]; ``enabled`` false: the linear system (support stiffness everywhere).
    """

    dof: str = _f("beta", FieldSpec("degree of freedom carrying the nonlinearity", choices=("beta", "alpha")))
    half_width: float = _f(0.1 * RAD_PER_DEG, FieldSpec("dead-band half width delta (Table 1: 0.1 deg)", "rad",
                                                0.0, 0.5))
    offset: float = _f(0.0, FieldSpec("actuator offset: centre of the band", "rad", -0.5, 0.5))
    inner_stiffness_ratio: float = _f(0.0, FieldSpec("stiffness inside the band / support stiffness", "-",
                                                     0.0, None))
    outer_stiffness_ratio: float = _f(1.0, FieldSpec("stiffness outside the band / support stiffness", "-",
                                                     0.0, None))
    preload: float = _f(0.0, FieldSpec("moment step at the band edge (contact preload)", "m0 L^3 omega0^2",
                                       None, None))
    enabled: bool = _f(True, FieldSpec("false: the linear system (no band, support stiffness everywhere)"))

    def __post_init__(self) -> None:
        validate_section(self, "freeplay")


@dataclass(frozen=True)
class InitialConditions:
    """Initial state (Table 1: α = α̇ = β̇ = 0, β = 0.1°): ``alpha``, ``beta`` [rad] in [−0.5, 0.5],
    ``alpha_dot``, ``beta_dot`` [rad per unit ω0 t]; ``plunge`` h/L, ``plunge_dot`` (``structure.plunge``)."""

    alpha: float = _f(0.0, FieldSpec("alpha(0)", "rad", -0.5, 0.5))
    alpha_dot: float = _f(0.0, FieldSpec("d alpha/d(omega0 t) at 0", "rad per unit omega0 t", -10.0, 10.0))
    beta: float = _f(0.1 * RAD_PER_DEG, FieldSpec("beta(0)", "rad", -0.5, 0.5))
    beta_dot: float = _f(0.0, FieldSpec("d beta/d(omega0 t) at 0", "rad per unit omega0 t", -10.0, 10.0))
    plunge: float = _f(0.0, FieldSpec("h(0)/L (modes.plunge only)", "L", -1.0, 1.0))
    plunge_dot: float = _f(0.0, FieldSpec("dh/d(omega0 t)/L at 0", "L per unit omega0 t", -10.0, 10.0))

    def __post_init__(self) -> None:
        validate_section(self, "initial")


@dataclass(frozen=True)
class AeroConfig:
    """Numerics of the generalized-force integration: ``quadrature_order``, Gauss-Legendre points per smooth
    stretch of the geometry."""

    quadrature_order: int = _f(64, FieldSpec("Gauss-Legendre points per smooth stretch of the geometry", "-", 8, 2048))

    def __post_init__(self) -> None:
        validate_section(self, "aero")


@dataclass(frozen=True)
class ReferenceScales:
    """SI reference scales: U∞ = V ω0 L, t = t̂/ω0, moments in m0 L³ ω0² with m0 = μ π ρ L².

    ``length`` L [m] (body length), ``omega0`` ω0 [rad/s], ``air_density`` ρ [kg/m³]; all > 0.
    """

    length: float = _f(1.0, FieldSpec("reference length L (body length)", "m", 0.0, None, min_exclusive=True))
    omega0: float = _f(10.0, FieldSpec("reference frequency omega0 (in-vacuo pitch scale)", "rad/s", 0.0, None,
                                       min_exclusive=True))
    air_density: float = _f(1.225, FieldSpec("air density rho at flight level", "kg/m^3", 0.0, None,
                                             min_exclusive=True))

    def __post_init__(self) -> None:
        validate_section(self, "reference")

    def reference_mass_per_length(self, mu: float) -> float:
        """m0 = μ π ρ L² [kg/m]."""
        return mu * math.pi * self.air_density * self.length**2

    def moment_scale(self, mu: float) -> float:
        """m0 L³ ω0² [N·m]: multiply a non-dimensional moment by this."""
        return self.reference_mass_per_length(mu) * self.length**3 * self.omega0**2

    def speed_to_si(self, v: float) -> float:
        """Non-dimensional V = U∞/(ω0 L) → U∞ [m/s]."""
        return v * self.omega0 * self.length

    def speed_from_si(self, u: float) -> float:
        """U∞ [m/s] → V = U∞/(ω0 L)."""
        return u / (self.omega0 * self.length)


_SECTIONS: dict[str, type] = {
    "body": BodyConfig,
    "wing": WingConfig,
    "structure": StructureConfig,
    "mass": MassConfig,
    "freeplay": FreeplayConfig,
    "initial": InitialConditions,
    "aero": AeroConfig,
    "reference": ReferenceScales,
}


@dataclass(frozen=True)
class FinConfig:
    """The whole model configuration (Table 1 by default). Immutable; use :meth:`replace_dotted`.

    One field per parameter-file section: ``body``, ``wing``, ``structure``, ``mass``, ``freeplay``,
    ``initial``, ``aero``, ``reference`` (:class:`BodyConfig` ... :class:`ReferenceScales`).
    """

    body: BodyConfig = field(default_factory=BodyConfig)
    wing: WingConfig = field(default_factory=WingConfig)
    structure: StructureConfig = field(default_factory=StructureConfig)
    mass: MassConfig = field(default_factory=MassConfig)
    freeplay: FreeplayConfig = field(default_factory=FreeplayConfig)
    initial: InitialConditions = field(default_factory=InitialConditions)
    aero: AeroConfig = field(default_factory=AeroConfig)
    reference: ReferenceScales = field(default_factory=ReferenceScales)

    # ---- flat (dotted) views, as ROS parameters ----
    def to_flat_dict(self) -> dict[str, Any]:
        """``{"freeplay.half_width": 0.00174..., ...}`` in declaration order."""
        out: dict[str, Any] = {}
        for name in _SECTIONS:
            for key, value in asdict(getattr(self, name)).items():
                out[f"{name}.{key}"] = value
        return out

    @classmethod
    def from_flat_dict(cls, values: Mapping[str, Any], base: FinConfig | None = None) -> FinConfig:
        """Build from dotted names; unknown names raise :class:`ConfigError`; missing ones keep ``base``.

        ``values`` maps ``"section.field"`` to a value (a float field also takes an int, an int field an
        integral float; a bool field only a bool); a wrong type or a value out of range raises too.
        """
        base = base or cls()
        grouped: dict[str, dict[str, Any]] = {}
        for key, value in values.items():
            section, _, name = key.partition(".")
            if section not in _SECTIONS or name not in {f.name for f in fields(_SECTIONS[section])}:
                raise ConfigError(f"unknown configuration field {key!r}")
            grouped.setdefault(section, {})[name] = _coerce(_SECTIONS[section], name, value, key)
        kwargs = {s: replace(getattr(base, s), **kv) for s, kv in grouped.items()}
        return replace(base, **kwargs)

    def replace_dotted(self, **values: Any) -> FinConfig:
        """``cfg.replace_dotted(**{"freeplay.half_width": 0.002})``."""
        return FinConfig.from_flat_dict(values, base=self)

    # ---- nested views, as a ROS 2 parameter file ----
    def to_nested_dict(self) -> dict[str, dict[str, Any]]:
        return {name: asdict(getattr(self, name)) for name in _SECTIONS}

    @classmethod
    def from_nested_dict(cls, data: Mapping[str, Any], *, ignore_unknown_sections: bool = True) -> FinConfig:
        """Build from ``data`` = ``{"section": {"field": value}}`` (a node's ``ros__parameters``); other
        top-level keys are skipped, or raise :class:`ConfigError` if not ``ignore_unknown_sections``."""
        flat: dict[str, Any] = {}
        for section, values in data.items():
            if section not in _SECTIONS:
                if ignore_unknown_sections:
                    continue
                raise ConfigError(f"unknown configuration section {section!r}")
            if not isinstance(values, Mapping):
                raise ConfigError(f"section {section!r} must be a mapping, got {values!r}")
            for key, value in values.items():
                flat[f"{section}.{key}"] = value
        return cls.from_flat_dict(flat)

    @classmethod
    def from_params_file(cls, path: str | Path, node_name: str = DEFAULT_NODE_NAME) -> FinConfig:
        """Read the model sections of a ROS 2 parameter file (``<node>: ros__parameters:`` or ``/**``).

        The file at ``path`` is searched for ``node_name``, ``/node_name``, then ``/**``; no such section
        or an invalid value raises :class:`ConfigError`.
        """
        data = yaml.safe_load(Path(path).read_text())
        return cls.from_nested_dict(_ros_parameters(data, node_name, path))

    def write_params_file(self, path: str | Path, node_name: str = DEFAULT_NODE_NAME,
                          extra: Mapping[str, Any] | None = None) -> None:
        """Write the model sections (plus ``extra`` node sections) as a ROS 2 parameter file.

        ``path`` is replaced; its top key is ``node_name``. ``extra`` entries come first; a model section
        of the same name is replaced by the configuration's.
        """
        params: dict[str, Any] = dict(extra or {})
        params.update(self.to_nested_dict())
        Path(path).write_text(yaml.safe_dump({node_name: {"ros__parameters": params}}, sort_keys=False))


def field_specs() -> dict[str, FieldSpec]:
    """Dotted name → :class:`FieldSpec` for every configuration field."""
    return {f"{name}.{f.name}": f.metadata["spec"] for name, cls in _SECTIONS.items() for f in fields(cls)}


FIELD_SPECS: dict[str, FieldSpec] = field_specs()


def _coerce(section_cls: type, name: str, value: Any, dotted: str) -> Any:
    default = next(f.default for f in fields(section_cls) if f.name == name)
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ConfigError(f"{dotted} = {value!r} must be true or false")
        return value
    if isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or float(value) != int(value):
            raise ConfigError(f"{dotted} = {value!r} must be an integer in {FIELD_SPECS[dotted].range_text()}")
        return int(value)
    if isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{dotted} = {value!r} must be a number in {FIELD_SPECS[dotted].range_text()}")
        return float(value)
    if isinstance(default, str) and not isinstance(value, str):
        raise ConfigError(f"{dotted} = {value!r} must be {FIELD_SPECS[dotted].range_text()}")
    return value


def _ros_parameters(data: Any, node_name: str, path: Any) -> Mapping[str, Any]:
    if not isinstance(data, Mapping):
        raise ConfigError(f"{path}: not a ROS 2 parameter file (top level is not a mapping)")
    for key in (node_name, f"/{node_name}", "/**"):
        entry = data.get(key)
        if isinstance(entry, Mapping) and "ros__parameters" in entry:
            return entry["ros__parameters"]
    raise ConfigError(f"{path}: no '{node_name}: ros__parameters:' (or '/**') section")
