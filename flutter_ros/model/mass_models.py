"""The structural inertia Ĵ (units m0 L³), which the paper does not give, by one of three mass models.

- ``flutter_speed`` (default): the two in-vacuo natural frequencies pin two of Ĵ's three 2×2 entries
  (the paper's 0.42 and 13.25 cycles per unit ω0 t); the third, the fin's static unbalance S_β about
  its hinge, is identified from a linear flutter speed (the paper's ≈ 115, or one measured on a real fin
  in a wind tunnel or flight test) by safeguarded root bracketing on the eigenvalue flutter speed.
- ``in_vacuo_frequencies``: the same two frequencies with a given S_β.
- ``explicit``: J_αα, J_αβ, J_ββ as given.

With ψ1 = ψ2 + (x_β − x_α) on the wing, J_αβ = J_ββ + (x_β − x_α) S_β (docs/model.md §4).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from flutter_ros.model.aero import AeroMatrices, aero_matrices_for_config
from flutter_ros.model.config import ConfigError, FinConfig
from flutter_ros.model.stability import (
    InstabilityNotFound,
    aeroelastic_damping_stiffness,
    critical_frequency,
    lowest_instability_speed,
    max_growth_rate,
    state_matrix_of,
)

__all__ = ["MassIdentification", "admissible_static_unbalance", "identify_static_unbalance", "inertia_matrix",
           "solve_inertia_from_frequencies", "static_unbalance", "support_ratios_squared"]

#: grid step of the flutter-speed search during identification (as in studies.flutter.flutter_point)
_SPEED_STEP = 0.5
#: the identification searches flutter up to this multiple of the target speed
_SPEED_SPAN = 2.0


def support_ratios_squared(cfg: FinConfig) -> list[float]:
    """(ω_i/ω0)² of the support springs ([h,] α, β): K̂'s diagonal under ``stiffness_parameter``."""
    s = cfg.structure
    ratios = ([s.omega_h_ratio] if s.plunge else []) + [s.omega_alpha_ratio, s.omega_beta_ratio]
    return [r * r for r in ratios]


def _eigenvalue_pair(f_alpha: float, f_beta: float) -> tuple[float, float]:
    l1, l2 = (2 * math.pi * f_alpha) ** 2, (2 * math.pi * f_beta) ** 2
    if not l1 < l2:
        raise ConfigError(f"mass.pitch_frequency = {f_alpha} must be below mass.fin_frequency = {f_beta}")
    return l1, l2


def solve_inertia_from_frequencies(k_alpha: float, k_beta: float, f_alpha: float, f_beta: float,
                                   lever: float, static_unbalance: float) -> np.ndarray:
    """2×2 Ĵ whose in-vacuo frequencies with K̂ = diag(k_α, k_β) are f_α < f_β [cycles per unit t̂].

    The coupling is J_αβ = J_ββ + lever·S_β (lever = x_β − x_α, S_β the fin static moment about the
    hinge). With λ1,2 = (2π f)², det(K − λJ) = 0 gives D = J_αα J_ββ − J_αβ² = k_α k_β/(λ1 λ2) and
    k_α J_ββ + k_β J_αα = (λ1 + λ2) D, a quadratic in J_ββ; the root with the lighter fin
    (pitch-dominated lower mode) is taken.

    Parameters
    ----------
    k_alpha, k_beta : float
        Diagonal support stiffnesses K̂_αα, K̂_ββ [m0 L³ ω0²], > 0.
    f_alpha, f_beta : float
        In-vacuo natural frequencies of the lower (pitch) and upper (fin) mode [cycles per unit ω0 t].
    lever : float
        x_β − x_α, hinge minus pitch-axis station [L].
    static_unbalance : float
        S_β, the fin's static moment about its hinge [m0 L²] (+ when its centre of mass is aft).

    Returns
    -------
    numpy.ndarray
        Ĵ = [[J_αα, J_αβ], [J_αβ, J_ββ]] [m0 L³], positive definite.

    Raises
    ------
    ConfigError
        If f_alpha ≥ f_beta, or no positive-definite Ĵ has these frequencies with this S_β (see
        :func:`admissible_static_unbalance`).
    """
    l1, l2 = _eigenvalue_pair(f_alpha, f_beta)
    det = k_alpha * k_beta / (l1 * l2)
    trace_sum = (l1 + l2) * det
    coupling = lever * static_unbalance
    # J_aa = (trace_sum - k_a J_bb)/k_b ;  J_aa J_bb - (J_bb + coupling)^2 = det
    qa = -k_alpha / k_beta - 1.0
    qb = trace_sum / k_beta - 2 * coupling
    qc = -(coupling * coupling) - det
    disc = qb * qb - 4 * qa * qc
    if disc < 0:
        raise ConfigError("no positive-definite inertia gives these in-vacuo frequencies with this "
                          f"mass.fin_static_unbalance = {static_unbalance}")
    roots = sorted((-qb + sign * math.sqrt(disc)) / (2 * qa) for sign in (1.0, -1.0))
    for j_bb in roots:
        j_aa = (trace_sum - k_alpha * j_bb) / k_beta
        j_ab = j_bb + coupling
        if j_bb > 0 and j_aa > 0 and j_aa * j_bb - j_ab**2 > 0:
            return np.array([[j_aa, j_ab], [j_ab, j_bb]])
    raise ConfigError("no positive-definite inertia gives these in-vacuo frequencies "
                      f"(mass.fin_static_unbalance = {static_unbalance})")


def admissible_static_unbalance(cfg: FinConfig) -> tuple[float, float]:
    """The open interval of S_β [m0 L²] for which a positive-definite Ĵ has the configured in-vacuo frequencies.

    The discriminant of :func:`solve_inertia_from_frequencies`' quadratic is concave in e = lever·S_β:
    −4r e² − 4(Σ/k_β) e + (Σ/k_β)² − 4(1 + r) D ≥ 0 with r = k_α/k_β, Σ = (λ1 + λ2) D.
    """
    k = support_ratios_squared(cfg)
    k_alpha, k_beta = k[-2], k[-1]
    l1, l2 = _eigenvalue_pair(cfg.mass.pitch_frequency, cfg.mass.fin_frequency)
    det = k_alpha * k_beta / (l1 * l2)
    p = (l1 + l2) * det / k_beta
    r = k_alpha / k_beta
    root = math.sqrt(p * p + r * (p * p - 4 * (1 + r) * det))
    lever = cfg.wing.hinge - cfg.body.pitch_axis
    if lever == 0:
        raise ConfigError("mass.model = flutter_speed needs the hinge away from the pitch axis "
                          "(S_beta does not enter J otherwise)")
    e_lo, e_hi = (-p - root) / (2 * r), (-p + root) / (2 * r)
    return tuple(sorted((e_lo / lever, e_hi / lever)))  # type: ignore[return-value]


def _inertia_for_unbalance(cfg: FinConfig, static_unbalance: float) -> np.ndarray:
    k = support_ratios_squared(cfg)
    m = cfg.mass
    j2 = solve_inertia_from_frequencies(k[-2], k[-1], m.pitch_frequency, m.fin_frequency,
                                        cfg.wing.hinge - cfg.body.pitch_axis, static_unbalance)
    return _with_plunge(cfg, j2, static_unbalance)


def _with_plunge(cfg: FinConfig, j2: np.ndarray, static_unbalance: float) -> np.ndarray:
    if not cfg.structure.plunge:
        return j2
    m = cfg.mass
    j = np.zeros((3, 3))
    j[1:, 1:] = j2
    j[0, 0] = m.j_plunge
    j[0, 1] = j[1, 0] = m.plunge_alpha_coupling
    # the fin static moment about the hinge couples plunge and fin rotation
    j[0, 2] = j[2, 0] = static_unbalance
    if np.linalg.eigvalsh(j)[0] <= 0:
        raise ConfigError("the plunge mass terms make the inertia matrix indefinite")
    return j


@dataclass(frozen=True)
class MassIdentification:
    """S_β identified from a linear flutter speed, and what it gives.

    ``static_unbalance`` [m0 L²] (+ when the fin's centre of mass is aft of its hinge), ``inertia`` Ĵ
    [m0 L³], the eigenvalue ``flutter_speed`` V_F = U∞/(ω0 L) and ``flutter_frequency`` [cycles per unit
    ω0 t] of the identified system, and the ``admissible_unbalance`` interval searched.
    """

    static_unbalance: float
    inertia: np.ndarray
    flutter_speed: float
    flutter_frequency: float
    admissible_unbalance: tuple[float, float]


class _FlutterSpeedOfUnbalance:
    """V_F(S_β) of the linear system (freeplay off), with the flutter search capped at ``v_cap``."""

    def __init__(self, cfg: FinConfig, aero: AeroMatrices, v_cap: float) -> None:
        self.cfg = cfg
        self.aero = aero
        self.support = np.diag(support_ratios_squared(cfg))
        self.two_pi_mu = 2.0 * math.pi * cfg.structure.mu
        self.v_cap = v_cap
        self.n_grid = max(2, math.ceil(v_cap / _SPEED_STEP))

    def state_matrix(self, inertia: np.ndarray, speed: float) -> np.ndarray:
        mass = inertia - self.aero.mass / self.two_pi_mu
        damping, stiffness = aeroelastic_damping_stiffness(self.aero.damping, self.aero.stiffness, self.support,
                                                           self.two_pi_mu, speed)
        return state_matrix_of(mass, damping, stiffness)

    def __call__(self, static_unbalance: float) -> float:
        """V_F, or +inf when the system is stable up to ``v_cap``."""
        inertia = _inertia_for_unbalance(self.cfg, static_unbalance)
        try:
            return lowest_instability_speed(lambda v: max_growth_rate(self.state_matrix(inertia, v)),
                                            self.v_cap, self.n_grid)
        except InstabilityNotFound as exc:
            if "already" in str(exc):
                return 0.0
            return math.inf


def _refuse(target: float, speed_of: _FlutterSpeedOfUnbalance, lo: float, hi: float) -> ConfigError:
    edges = np.linspace(lo, hi, 25)
    speeds = [speed_of(float(s)) for s in edges]
    finite = [v for v in speeds if math.isfinite(v)]
    where = f"over the admissible fin static unbalance S_beta in ({lo:.4g}, {hi:.4g}) m0 L^2"
    if not finite:
        reach = f"the linear system is stable up to V = {speed_of.v_cap:g} for every S_beta"
    else:
        top = f"above {speed_of.v_cap:g}" if len(finite) < len(speeds) else f"{max(finite):.4g}"
        reach = f"the linear flutter speed spans {min(finite):.4g} to {top} (U/(omega0 L))"
    return ConfigError(f"mass.flutter_speed = {target:g} cannot be reached: {where} {reach}; "
                       "change mass.flutter_speed or the other model inputs")


def identify_static_unbalance(cfg: FinConfig) -> MassIdentification:
    """Solve S_β so that the eigenvalue flutter speed of the linear system is ``cfg.mass.flutter_speed``.

    Safeguarded root bracketing: starting from the mass-balanced fin (S_β = 0, or the middle of the
    admissible interval if 0 is not admissible), steps grow geometrically towards the side that moves
    V_F towards the target until the sign of V_F − target changes, always inside the admissible
    interval; then Brent's method to 1e-15 in S_β. A target outside what any admissible S_β reaches is
    refused with the attainable range. Cached per model configuration (solve once per process).
    """
    return _identify_cached(_identification_key(cfg))


def _identification_key(cfg: FinConfig) -> FinConfig:
    # Everything but the freeplay, the initial state and the SI scales: V_F is the linear system's.
    base = FinConfig()
    return FinConfig(body=cfg.body, wing=cfg.wing, structure=cfg.structure, mass=cfg.mass, aero=cfg.aero,
                     freeplay=base.freeplay, initial=base.initial, reference=base.reference)


@functools.lru_cache(maxsize=32)
def _identify_cached(cfg: FinConfig) -> MassIdentification:
    if cfg.structure.stiffness_convention != "stiffness_parameter":
        raise ConfigError("mass.model = flutter_speed needs structure.stiffness_convention = stiffness_parameter")
    target = cfg.mass.flutter_speed
    lo, hi = admissible_static_unbalance(cfg)
    margin = 1e-9 * (hi - lo)
    lo, hi = lo + margin, hi - margin
    speed_of = _FlutterSpeedOfUnbalance(cfg, aero_matrices_for_config(cfg), _SPEED_SPAN * target)

    def excess(s: float) -> float:
        v = speed_of(s)
        return (speed_of.v_cap if not math.isfinite(v) else v) - target

    start = 0.0 if lo < 0.0 < hi else 0.5 * (lo + hi)
    f0 = excess(start)
    bracket: tuple[float, float] | None = None
    if f0 == 0.0:
        bracket = (start, start)
    else:
        # V_F rises as S_beta goes negative (centre of mass ahead of the hinge): search that way first
        for direction in ((-1.0, 1.0) if f0 < 0 else (1.0, -1.0)):
            edge = lo if direction < 0 else hi
            step = 1e-3 * (hi - lo)
            previous, f_prev = start, f0
            while bracket is None:
                s = max(lo, min(hi, start + direction * step))
                f = excess(s)
                if f == 0.0 or (f > 0) != (f_prev > 0):
                    bracket = (min(previous, s), max(previous, s))
                    break
                if s == edge:
                    break
                previous, f_prev, step = s, f, 2.0 * step
            if bracket is not None:
                break
    if bracket is None:
        raise _refuse(target, speed_of, lo, hi)
    s_beta = bracket[0] if bracket[0] == bracket[1] else float(
        brentq(excess, bracket[0], bracket[1], xtol=1e-15, rtol=4 * np.finfo(float).eps))
    inertia = _inertia_for_unbalance(cfg, s_beta)
    v_f = speed_of(s_beta)
    if not abs(v_f - target) <= 1e-7 * target:
        # V_F(S_beta) jumps here (the lowest unstable branch changes): no S_beta gives the target exactly
        raise ConfigError(f"mass.flutter_speed = {target:g} falls in a jump of the linear flutter speed "
                          f"(V_F = {v_f:.6g} at S_beta = {s_beta:.6g}); choose another target")
    frequency = critical_frequency(speed_of.state_matrix(inertia, v_f))
    inertia.setflags(write=False)
    return MassIdentification(s_beta, inertia, v_f, frequency, (lo, hi))


def inertia_matrix(cfg: FinConfig) -> np.ndarray:
    """Ĵ [m0 L³] for the configuration's modes ([h,] α, β) by its ``mass.model``."""
    m = cfg.mass
    if m.model == "flutter_speed":
        return identify_static_unbalance(cfg).inertia.copy()
    if m.model == "in_vacuo_frequencies":
        if cfg.structure.stiffness_convention != "stiffness_parameter":
            raise ConfigError("mass.model = in_vacuo_frequencies needs structure.stiffness_convention = "
                              "stiffness_parameter (with K = J omega^2 the frequencies are the ratios themselves)")
        return _inertia_for_unbalance(cfg, m.fin_static_unbalance)
    j2 = np.array([[m.j_alpha, m.j_alpha_beta], [m.j_alpha_beta, m.j_beta]])
    if np.linalg.eigvalsh(j2)[0] <= 0:
        raise ConfigError("mass.j_alpha, mass.j_alpha_beta, mass.j_beta must form a positive-definite matrix "
                          "(j_alpha_beta^2 < j_alpha j_beta)")
    return _with_plunge(cfg, j2, m.fin_static_unbalance)


def static_unbalance(cfg: FinConfig) -> float:
    """S_β [m0 L²] in effect: identified (``flutter_speed``) or as configured."""
    if cfg.mass.model == "flutter_speed":
        return identify_static_unbalance(cfg).static_unbalance
    return cfg.mass.fin_static_unbalance
