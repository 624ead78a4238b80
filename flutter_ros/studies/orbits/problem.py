"""The piecewise-linear fin as a family of region flows in one parameter (the speed or a dotted
configuration field): the matrices, switching edges and their parameter derivatives the shooting needs."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flutter_ros.model.config import FIELD_SPECS, ConfigError, FinConfig
from flutter_ros.model.freeplay import Region
from flutter_ros.model.system import AeroelasticSystem
from flutter_ros.studies.orbits.flows import RegionFlow

__all__ = ["FinFamily", "RegionSet", "OrbitError", "SPEED"]

#: the parameter name of a continuation in speed
SPEED = "speed"

_REGIONS = (Region.BELOW, Region.INSIDE, Region.ABOVE)


class OrbitError(ValueError):
    """A periodic-orbit computation that cannot be set up (invalid parameter, configuration or sequence)."""


@dataclass(frozen=True)
class RegionSet:
    """The three region flows and the band edges at one parameter value.

    Attributes
    ----------
    parameter : float
        The parameter value (the speed V = U∞/(ω0 L), or the dotted field in configuration units).
    speed : float
        The speed V at this point.
    flows : dict of Region to RegionFlow
        BELOW, INSIDE and ABOVE (INSIDE absent for a band of zero width).
    upper, lower : float
        The band edges offset ± δ [rad].
    derivatives : dict of Region to (ndarray, ndarray)
        (∂A/∂p, ∂b/∂p) of each region.
    edge_rates : tuple of float
        (∂upper/∂p, ∂lower/∂p).
    """

    parameter: float
    speed: float
    flows: dict[Region, RegionFlow]
    upper: float
    lower: float
    derivatives: dict[Region, tuple[np.ndarray, np.ndarray]]
    edge_rates: tuple[float, float]

    def edge(self, before: Region, after: Region) -> float:
        """The edge crossed from region ``before`` into region ``after`` [rad] (the band centre when δ = 0).

        Parameters
        ----------
        before, after : Region
            The regions on either side.
        """
        if Region.INSIDE not in (before, after):
            return 0.5 * (self.upper + self.lower)
        return self.upper if Region.ABOVE in (before, after) else self.lower

    def edge_rate(self, before: Region, after: Region) -> float:
        """∂(edge)/∂p of :meth:`edge` [rad per unit of the parameter].

        Parameters
        ----------
        before, after : Region
            The regions on either side.
        """
        up, low = self.edge_rates
        if Region.INSIDE not in (before, after):
            return 0.5 * (up + low)
        return up if Region.ABOVE in (before, after) else low


class FinFamily:
    """The fin's region flows as functions of one parameter (pacopy's problem, before the orbit equations).

    Parameters
    ----------
    config : FinConfig
        The configuration; with ``parameter = "speed"`` it is fixed and only V moves.
    parameter : str
        ``"speed"`` or a dotted numeric configuration field (e.g. ``freeplay.half_width``).
    speed : float, optional
        The fixed speed V when ``parameter`` is a configuration field.

    Raises
    ------
    OrbitError
        A freeplay that is disabled or not piecewise linear in β, an unknown or non-numeric parameter.
    ConfigError
        A configuration the model refuses (through :class:`AeroelasticSystem`).
    """

    def __init__(self, config: FinConfig, parameter: str = SPEED, *, speed: float | None = None) -> None:
        if not config.freeplay.enabled:
            raise OrbitError("periodic orbits need the freeplay (freeplay.enabled = true): the linear fin has none")
        if parameter != SPEED:
            spec = FIELD_SPECS.get(parameter)
            if spec is None:
                raise OrbitError(f"unknown configuration parameter {parameter!r} (a dotted name, e.g. "
                                 "freeplay.half_width)")
            if spec.choices is not None or not isinstance(_value_of(config, parameter), float):
                raise OrbitError(f"{parameter} is not a real number: it cannot be continued")
            if speed is None or not (math.isfinite(speed) and speed >= 0):
                raise OrbitError(f"a continuation in {parameter} needs a fixed speed >= 0, got {speed!r}")
        self.config = config
        self.parameter = parameter
        self.fixed_speed = speed
        self.system = AeroelasticSystem(config)
        self.n_state = 2 * self.system.n_dof
        #: index of the freeplay coordinate in the state
        self.index = self.system.nonlinear_dof
        self._systems: dict[float, AeroelasticSystem] = {}
        self._sets: dict[float, RegionSet] = {}
        self._polynomial = self._speed_polynomial() if parameter == SPEED else None

    def _speed_polynomial(self) -> dict[Region, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
        """A_r(V) = A0 + V A1 + V² A2 and b_r, exactly (the forces are quadratic in V, b does not depend on it)."""
        spring = self.system.spring()
        out = {}
        for r in self.regions_of(spring.half_width):
            a0, b = self.system.state_space(0.0, r, spring)
            a_plus, _ = self.system.state_space(1.0, r, spring)
            a_minus, _ = self.system.state_space(-1.0, r, spring)
            out[r] = (a0, 0.5 * (a_plus - a_minus), 0.5 * (a_plus + a_minus) - a0, b)
        return out

    def _system_at(self, value: float) -> AeroelasticSystem:
        if self.parameter == SPEED:
            return self.system
        sys_ = self._systems.get(value)
        if sys_ is None:
            try:
                cfg = self.config.replace_dotted(**{self.parameter: value})
            except ConfigError as exc:
                raise OrbitError(str(exc)) from exc
            if len(self._systems) > 64:
                self._systems.clear()
            sys_ = self._systems[value] = AeroelasticSystem(cfg)
        return sys_

    def _matrices(self, value: float) -> tuple[dict[Region, tuple[np.ndarray, np.ndarray]], float, float]:
        speed = value if self.parameter == SPEED else float(self.fixed_speed)  # type: ignore[arg-type]
        sys_ = self._system_at(value)
        spring = sys_.spring()
        mats = {r: sys_.state_space(speed, r, spring) for r in self.regions_of(spring.half_width)}
        return mats, spring.upper_edge, spring.lower_edge

    @staticmethod
    def regions_of(half_width: float) -> tuple[Region, ...]:
        """The regions of a band of half width δ [rad] (no INSIDE when δ = 0)."""
        return _REGIONS if half_width > 0 else (Region.BELOW, Region.ABOVE)

    def speed_at(self, value: float) -> float:
        """The speed V at parameter ``value``."""
        return value if self.parameter == SPEED else float(self.fixed_speed)  # type: ignore[arg-type]

    def at(self, value: float) -> RegionSet:
        """Region flows, edges and their parameter derivatives at ``value`` (cached).

        The speed enters A quadratically and b not at all, so the central difference over ±1 is the
        exact derivative; another field is differenced over ±1e-6 relative.
        """
        value = float(value)
        found = self._sets.get(value)
        if found is not None:
            return found
        if self.parameter == SPEED and value < 0:
            raise OrbitError(f"speed must be >= 0, got {value}")
        if self._polynomial is not None:
            spring = self.system.spring()
            derivs = {r: (a1 + 2.0 * value * a2, np.zeros_like(b)) for r, (_, a1, a2, b) in self._polynomial.items()}
            flows = _flows({r: (a0 + value * a1 + value * value * a2, b) for r, (a0, a1, a2, b)
                            in self._polynomial.items()}, derivs)
            result = RegionSet(value, value, flows, spring.upper_edge, spring.lower_edge, derivs, (0.0, 0.0))
        else:
            mats, upper, lower = self._matrices(value)
            h = 1e-6 * max(1.0, abs(value))
            mats_hi, up_hi, low_hi = self._matrices(value + h)
            mats_lo, up_lo, low_lo = self._matrices(value - h)
            derivs = {r: ((mats_hi[r][0] - mats_lo[r][0]) / (2 * h), (mats_hi[r][1] - mats_lo[r][1]) / (2 * h))
                      for r in mats}
            flows = _flows(mats, derivs)
            result = RegionSet(value, self.speed_at(value), flows, upper, lower, derivs,
                               ((up_hi - up_lo) / (2 * h), (low_hi - low_lo) / (2 * h)))
        if len(self._sets) > 256:
            self._sets.clear()
        self._sets[value] = result
        return result


def _flows(mats: dict[Region, tuple[np.ndarray, np.ndarray]],
           derivs: dict[Region, tuple[np.ndarray, np.ndarray]]) -> dict[Region, RegionFlow]:
    """The region flows, the eigen-decomposition shared between regions with the same A (the two outer
    regions of a band with equal outer stiffnesses)."""
    out: dict[Region, RegionFlow] = {}
    for r, (a, b) in mats.items():
        twin = next((f for q, f in out.items()
                     if np.array_equal(f.a, a) and np.array_equal(derivs[q][0], derivs[r][0])), None)
        out[r] = twin.with_forcing(b, derivs[r][1]) if twin is not None else RegionFlow(a, b, *derivs[r])
    return out


def _value_of(config: FinConfig, dotted: str) -> object:
    return config.to_flat_dict()[dotted]
