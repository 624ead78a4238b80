"""The single-trajectory stepper base, after scipy's ``OdeSolver``: it owns the stepping, the state, the status
and divergence hold, the live conditions, the dense output and the tangent flow, and calls its subclass's hooks.

A stepper is a small stateful object a timer can drive:

* ``t`` — its time t̂ = ω0 t (non-dimensional), ``state`` — [ξ..., ξ'...] at ``t`` (a copy),
  ``status`` — a :class:`StepperStatus`, ``region`` — the freeplay region of the state;
* ``step(dt)`` — advance by ``dt`` (t̂ units, ≥ 0), returns the number of freeplay switches taken;
* ``dense_output()`` — the solution within the last step, a :class:`DenseOutput` on [``t_old``, ``t``];
* ``conditions`` — the live :class:`StepConditions` (speed, actuator offset, band half width), the only
  copy anywhere: change them through ``set_conditions(...)`` alone, from the next step on;
* ``reset()`` and ``set_state(x, t)``;
* the tangent flow: ``start_tangent()``, then ``jacobian()`` is the state-transition matrix
  Φ(t, t_start) = ∂x(t)/∂x(t_start) — the region exponentials e^{A_r τ} and, at each freeplay switch,
  the saltation matrix (:func:`saltation_matrix`) — and ``step_jacobian()`` the last step's.

A subclass integrates: :meth:`Stepper._step_impl` (one step from the current state, in the current
region), :meth:`Stepper._step_transition` (the tangent map of that step), :meth:`Stepper._dense_impl`
(its dense output), and may react to :meth:`Stepper._conditions_changed` and :meth:`Stepper._forget_last_step`.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Protocol, runtime_checkable

import numpy as np

from flutter_ros.model.config import FinConfig
from flutter_ros.model.freeplay import Guard, PiecewiseLinearSpring, Region
from flutter_ros.model.system import AeroelasticSystem

__all__ = [
    "DenseOutput",
    "PiecewiseDenseOutput",
    "StepConditions",
    "Stepper",
    "StepperError",
    "StepperStatus",
    "saltation_matrix",
]


class StepperError(RuntimeError):
    """The stepper cannot continue (for example a sliding motion on a band edge with preload)."""


class StepperStatus(str, enum.Enum):
    """What the stepper is doing (scipy's ``OdeSolver.status``, with our divergence hold)."""

    RUNNING = "running"
    #: |ξ| passed the divergence bound: the last state inside it is held until reset or a lower speed
    DIVERGED = "diverged"


@dataclass(frozen=True)
class StepConditions:
    """Live conditions of a stepper, in the core's units.

    Attributes
    ----------
    speed_nd : float
        Non-dimensional flight speed V = U∞/(ω0 L) (not an airspeed in m/s).
    offset : float
        Actuator offset, the centre of the freeplay band [rad].
    half_width : float
        Freeplay half width δ [rad].
    """

    speed_nd: float
    offset: float
    half_width: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.speed_nd) and self.speed_nd >= 0):
            raise ValueError(f"speed_nd must be finite and >= 0, got {self.speed_nd!r}")
        if not math.isfinite(self.offset):
            raise ValueError(f"offset must be finite, got {self.offset!r}")
        if not (math.isfinite(self.half_width) and self.half_width >= 0):
            raise ValueError(f"half_width must be finite and >= 0, got {self.half_width!r}")

    def updated(self, *, speed_nd: float | None = None, offset: float | None = None,
                half_width: float | None = None) -> StepConditions:
        """A copy with the given fields changed (validated); None keeps a field.

        Parameters
        ----------
        speed_nd : float, optional
            Non-dimensional speed V = U∞/(ω0 L), ≥ 0.
        offset : float, optional
            Actuator offset, the centre of the band [rad].
        half_width : float, optional
            Freeplay half width δ [rad], ≥ 0.
        """
        changes = {name: float(value) for name, value in
                   (("speed_nd", speed_nd), ("offset", offset), ("half_width", half_width)) if value is not None}
        return replace(self, **changes)


@runtime_checkable
class DenseOutput(Protocol):
    """The solution within one step: ``dense(t)`` is the state at t̂ = ``t`` in [``t_min``, ``t_max``]."""

    t_min: float
    t_max: float

    def __call__(self, t: float) -> np.ndarray: ...


class PiecewiseDenseOutput:
    """A step's solution made of pieces: piece k covers [``breaks[k]``, ``breaks[k + 1]``] and maps an
    absolute time t̂ to the state (for the exact stepper, the closed form of the piece's region).

    Parameters
    ----------
    breaks : sequence of float
        Increasing piece boundaries, ``len(pieces) + 1`` of them (t̂).
    pieces : sequence of callables
        ``piece(t) -> state`` for t in its interval.
    """

    def __init__(self, breaks: Sequence[float], pieces: Sequence[Callable[[float], np.ndarray]]) -> None:
        if len(breaks) != len(pieces) + 1 or not pieces:
            raise ValueError("need one more break than pieces, and at least one piece")
        self.breaks = np.asarray(breaks, dtype=float)
        self.pieces = list(pieces)
        self.t_min = float(self.breaks[0])
        self.t_max = float(self.breaks[-1])

    @classmethod
    def constant(cls, t_min: float, t_max: float, x: np.ndarray) -> PiecewiseDenseOutput:
        """The state ``x`` (copied) held over [``t_min``, ``t_max``] (a held, zero or no step).

        Parameters
        ----------
        t_min, t_max : float
            The interval (t̂).
        x : ndarray, shape (2·n_dof,)
            The state held.
        """
        held = np.array(x, dtype=float)
        return cls([t_min, t_max], [lambda t: held.copy()])

    def __call__(self, t: float) -> np.ndarray:
        if not (self.t_min <= t <= self.t_max):
            raise ValueError(f"t = {t!r} is outside the last step [{self.t_min}, {self.t_max}]")
        k = int(np.searchsorted(self.breaks, t, side="right")) - 1
        return self.pieces[min(max(k, 0), len(self.pieces) - 1)](t)


def saltation_matrix(f_minus: np.ndarray, f_plus: np.ndarray, index: int) -> np.ndarray:
    """S = I + (f⁺ − f⁻) n̂ᵀ / (n̂ᵀ f⁻) at a crossing of the surface x_index = edge (n̂ = e_index).

    The tangent map of the flow across the switching surface (Müller 1995; Leine & Nijmeijer 2004):
    f⁻ and f⁺ are the vector fields before and after at the crossing point. S = I when they agree there
    (a hinge moment continuous across the edge); a grazing crossing (n̂ᵀ f⁻ = 0, where S is singular)
    gives the identity too.

    Parameters
    ----------
    f_minus, f_plus : ndarray, shape (n,)
        x' in the region left and in the region entered, at the crossing state.
    index : int
        State index of the freeplay coordinate (the surface's normal).

    Returns
    -------
    ndarray, shape (n, n)
    """
    out = np.eye(f_minus.size)
    rate = float(f_minus[index])
    if rate != 0.0:
        out[:, index] += (f_plus - f_minus) / rate
    return out


class Stepper:
    """Base of the single-trajectory steppers (:class:`~flutter_ros.integrate.exact.ExactStepper`,
    :class:`~flutter_ros.integrate.henon.HenonRK4Stepper`, :class:`~flutter_ros.integrate.compiled.CompiledStepper`).

    Parameters
    ----------
    config : FinConfig
        Model configuration; its ``freeplay`` section gives the initial offset and half width, and
        (through ``system``) its ``initial`` section the initial state.
    speed_nd : float
        Non-dimensional flight speed V = U∞/(ω0 L).
    divergence_bound : float
        |ξ| [rad] beyond which the response is declared divergent: the last state inside the bound
        (the start of the step that crossed it) is then held, never inf/NaN, until :meth:`reset` or
        a lower speed.
    system : AeroelasticSystem, optional
        Prebuilt matrices (to share between steppers).

    A subclass sets up what its hooks use before calling ``super().__init__``, which ends with :meth:`reset`.
    """

    #: the state [ξ..., ξ'...] at :attr:`t` (the subclass's hooks read it; never handed out)
    _x: np.ndarray

    def __init__(self, config: FinConfig, speed_nd: float = 0.0, *, divergence_bound: float = math.radians(20.0),
                 system: AeroelasticSystem | None = None) -> None:
        self.system = system if system is not None else AeroelasticSystem(config)
        #: |ξ| [rad] past which a step is divergent (may be changed between steps)
        self.divergence_bound = float(divergence_bound)
        self._freeplay_enabled = config.freeplay.enabled
        self._conditions = StepConditions(float(speed_nd), config.freeplay.offset, config.freeplay.half_width)
        self._matrices: dict[Region, tuple[np.ndarray, np.ndarray]] = {}
        self._set_spring()
        self._phi: np.ndarray | None = None
        self._step_phi: np.ndarray | None = None
        self._tangent0: np.ndarray | None = None
        self.reset()

    # ---- state ----
    def reset(self) -> None:
        """Back to the configuration's initial conditions at t = 0 (the live conditions stay; a tracked
        tangent restarts at the identity)."""
        self._x = self.system.initial_state()
        self.t = 0.0
        self.t_old = 0.0
        self.switch_count = 0
        self._status = StepperStatus.RUNNING
        self._diverged_speed = math.inf
        self._stepped = False
        self._forget_last_step()
        self._state_replaced()
        self.region = self._classify(self._x)
        self._restart_tangent()

    @property
    def state(self) -> np.ndarray:
        """[ξ..., ξ'...]: for the paper's modes [α, β, α', β'] (rad, rad per unit ω0 t). A copy."""
        return self._x.copy()

    def set_state(self, x: np.ndarray, t: float | None = None) -> None:
        """Replace the state (and the time, if given); the last step's dense output is dropped, the region
        re-classified and a tracked tangent restarted at the identity.

        Parameters
        ----------
        x : ndarray, shape (2·n_dof,)
            Finite state [ξ..., ξ'...] (rad, rad per unit t̂).
        t : float, optional
            New time t̂; default: keep the current one.
        """
        x = np.asarray(x, dtype=float)
        if x.shape != self._x.shape or not np.all(np.isfinite(x)):
            raise ValueError(f"state must be {self._x.shape} finite, got {x!r}")
        if t is not None and not math.isfinite(t):
            raise ValueError(f"t must be finite, got {t!r}")
        self._x = x.copy()
        if t is not None:
            self.t = float(t)
        self.t_old = self.t
        self._stepped = False
        self._forget_last_step()
        self._state_replaced()
        self.region = self._classify(self._x)
        self._restart_tangent()

    @property
    def status(self) -> StepperStatus:
        """RUNNING, or DIVERGED while the last state inside the divergence bound is held."""
        return self._status

    @property
    def diverged(self) -> bool:
        """``status is StepperStatus.DIVERGED``."""
        return self._status is StepperStatus.DIVERGED

    def set_status(self, status: StepperStatus) -> None:
        """Impose a status from outside (a batch stepper that delegates a trajectory to this one holds
        the divergence itself): DIVERGED holds the current state, RUNNING releases it.

        Parameters
        ----------
        status : StepperStatus
            The status from now on.
        """
        self._status = StepperStatus(status)
        if self._status is StepperStatus.RUNNING:
            self._diverged_speed = math.inf

    # ---- conditions ----
    @property
    def conditions(self) -> StepConditions:
        """The live speed, offset and half width (the only copy: change them with :meth:`set_conditions`)."""
        return self._conditions

    def set_conditions(self, *, speed_nd: float | None = None, offset: float | None = None,
                       half_width: float | None = None) -> StepConditions:
        """New conditions from the next step (None keeps one); returns them. Invalid values raise
        ValueError and change nothing. A speed below the one that diverged clears the divergence; a
        moved band re-classifies the region (on an edge: where the velocity, else the acceleration, points).

        Parameters
        ----------
        speed_nd : float, optional
            Non-dimensional speed V = U∞/(ω0 L), ≥ 0.
        offset : float, optional
            Actuator offset, the centre of the band [rad].
        half_width : float, optional
            Freeplay half width δ [rad], ≥ 0.
        """
        new = self._conditions.updated(speed_nd=speed_nd, offset=offset, half_width=half_width)
        old = self._conditions
        if new == old:
            return new
        self._conditions = new
        self._matrices.clear()
        band_moved = (new.offset, new.half_width) != (old.offset, old.half_width)
        if band_moved:
            self._set_spring()
        self._conditions_changed(old, new)
        if new.speed_nd != old.speed_nd and self.diverged and new.speed_nd < self._diverged_speed:
            self._status = StepperStatus.RUNNING
        if band_moved:
            self.region = self._classify(self._x)
        return new

    @property
    def spring(self) -> PiecewiseLinearSpring:
        """The freeplay spring at the live offset and half width."""
        return self._spring

    def _set_spring(self) -> None:
        c = self._conditions
        self._spring = self.system.spring(c.offset, c.half_width)
        self._guards: dict[Region, tuple[Guard, ...]] = {
            r: self._spring.guards(r) for r in self.system.regions() if r != Region.LINEAR}

    # ---- regions ----
    def matrices(self, region: Region) -> tuple[np.ndarray, np.ndarray]:
        """(A_r, b_r) of x' = A_r x + b_r in ``region`` at the live conditions.

        Parameters
        ----------
        region : Region
            The freeplay region (LINEAR for the system without freeplay).
        """
        matrices = self._matrices.get(region)
        if matrices is None:
            matrices = self._matrices[region] = self.system.state_space(self._conditions.speed_nd, region,
                                                                        self._spring)
        return matrices

    def _rhs(self, region: Region, x: np.ndarray) -> np.ndarray:
        a, b = self.matrices(region)
        return a @ x + b

    def _classify(self, x: np.ndarray) -> Region:
        """Region of x; exactly on an edge: where the velocity, else the acceleration, points (inside on a tie)."""
        if not self._freeplay_enabled:
            return Region.LINEAR
        index, n_dof = self._spring.dof, self.system.n_dof
        return self._spring.start_region(x[index], x[n_dof + index],
                                         lambda region: self._rhs(region, x)[n_dof + index])

    # ---- stepping ----
    def step(self, dt: float) -> int:
        """Advance by dt (non-dimensional, ≥ 0); returns the number of freeplay switches in this step.

        A step that ends past the divergence bound (or non-finite) is not taken: the state it started
        from is held and the status becomes DIVERGED (the step's time still passes).

        Parameters
        ----------
        dt : float
            Step length in t̂ = ω0 t, finite and ≥ 0.
        """
        if not (dt >= 0 and math.isfinite(dt)):
            raise ValueError(f"dt must be finite and >= 0, got {dt!r}")
        t_start = self.t
        self.t_old = t_start
        if self._status is StepperStatus.DIVERGED or dt == 0:
            self.t = t_start + dt
            self._stepped = False
            self._forget_last_step()
            if self._phi is not None:
                self._step_phi = np.eye(self._x.size) if dt == 0 else np.full((self._x.size,) * 2, np.nan)
                self._phi = self._step_phi @ self._phi
            return 0
        x, switches = self._step_impl(dt)
        self.t = t_start + dt
        if self._out_of_bounds(x):
            # hold the last state inside the bound (the one this step started from), never inf/NaN
            self._status = StepperStatus.DIVERGED
            self._diverged_speed = self._conditions.speed_nd
            self.region = self._classify(self._x)
            self._stepped = False
            self._forget_last_step()
            self._state_replaced()
            if self._phi is not None:
                self._step_phi = np.full((self._x.size,) * 2, np.nan)
                self._phi = self._step_phi @ self._phi
        else:
            self._x = x
            self._stepped = True
            if self._phi is not None:
                self._step_phi = self._step_transition()
                self._phi = self._step_phi @ self._phi
        self.switch_count += switches
        return switches

    def _out_of_bounds(self, x: np.ndarray) -> bool:
        """A non-finite state, or |ξ| beyond the divergence bound (scalar code: this runs every step)."""
        values = x.tolist()
        n_dof, bound = self.system.n_dof, self.divergence_bound
        return (not all(abs(v) <= bound for v in values[:n_dof])) or not all(math.isfinite(v) for v in values[n_dof:])

    def dense_output(self) -> DenseOutput:
        """The state within the last step [``t_old``, ``t``]; a held or zero step (or none since a reset or
        a new state) gives the constant current state."""
        if not self._stepped:
            return PiecewiseDenseOutput.constant(self.t_old, self.t, self._x)
        return self._dense_impl()

    # ---- the tangent flow ----
    def start_tangent(self, vectors: np.ndarray | None = None) -> None:
        """Carry the tangent flow from now on: Φ = I here, then each step multiplies it by the step's map.

        Parameters
        ----------
        vectors : ndarray, shape (n,) or (n, m), optional
            Perturbation vectors δx (columns) carried as :attr:`tangent` = Φ·vectors; default the identity
            (then :attr:`tangent` is Φ itself). n = 2·n_dof.
        """
        n = self._x.size
        if vectors is None:
            v0 = np.eye(n)
        else:
            v0 = np.array(vectors, dtype=float)
            if v0.ndim == 1:
                v0 = v0[:, None]
            if v0.ndim != 2 or v0.shape[0] != n or v0.shape[1] == 0 or not np.all(np.isfinite(v0)):
                raise ValueError(f"tangent vectors must be finite of shape ({n},) or ({n}, m), got {v0.shape}")
        self._tangent0 = v0
        self._phi = np.eye(n)
        self._step_phi = np.eye(n)

    def stop_tangent(self) -> None:
        """Carry no tangent any more (:attr:`tangent` is None; stepping costs nothing for it)."""
        self._phi = self._step_phi = self._tangent0 = None

    @property
    def tracks_tangent(self) -> bool:
        """Whether the tangent flow is carried (:meth:`start_tangent`)."""
        return self._phi is not None

    @property
    def tangent(self) -> np.ndarray | None:
        """(n, m) perturbation vectors Φ·V0 carried since :meth:`start_tangent` (V0 its ``vectors``), or None."""
        if self._phi is None or self._tangent0 is None:
            return None
        return self._phi @ self._tangent0

    def jacobian(self) -> np.ndarray:
        """(n, n) state-transition matrix Φ(t, t_start) = ∂x(t)/∂x(t_start) since :meth:`start_tangent` (or
        the last :meth:`reset` / :meth:`set_state` after it): the product of the steps' maps, each the region
        exponentials and the saltation matrices of its switches. NaN after a divergent (held) step.

        Raises
        ------
        ValueError
            If no tangent is carried.
        """
        if self._phi is None:
            raise ValueError("no tangent is carried: call start_tangent() first")
        return self._phi.copy()

    def step_jacobian(self) -> np.ndarray:
        """(n, n) state-transition matrix Φ(t, t_old) of the last step alone (identity for a zero step).

        Raises
        ------
        ValueError
            If no tangent is carried.
        """
        if self._step_phi is None:
            raise ValueError("no tangent is carried: call start_tangent() first")
        return self._step_phi.copy()

    def _restart_tangent(self) -> None:
        if self._phi is not None:
            n = self._x.size
            self._phi = np.eye(n)
            self._step_phi = np.eye(n)

    # ---- outputs (non-dimensional, units m0 L^3 omega0^2) ----
    def rate(self) -> np.ndarray:
        """x' = A_r x + b_r at the current state in the current region (the vector field f(x))."""
        return self._rhs(self.region, self._x)

    def acceleration(self) -> np.ndarray:
        """ξ'' of the current state in the current region."""
        return self.rate()[self.system.n_dof:]

    def support_moment(self, name: str) -> float:
        """Structural moment of DOF ``name``'s own support: the piecewise-linear spring (in the current
        region) on the freeplay DOF, the linear K̂_ii ξ_i on the others.

        Parameters
        ----------
        name : str
            A mode name of the system, e.g. "alpha" or "beta".
        """
        index = self.system.mode_names.index(name)
        if self._freeplay_enabled and index == self.system.nonlinear_dof:
            return float(self._spring.moment(self._x[index], self.region))
        return float(self.system.support[index, index] * self._x[index])

    def hinge_moment(self) -> float:
        """Structural moment through the actuator: the fin root spring's moment on β."""
        return self.support_moment("beta")

    def pitch_moment(self) -> float:
        """Structural pitch-support moment (K̂_α α, or the band's spring if the freeplay is on α)."""
        return self.support_moment("alpha")

    def aero_hinge_moment(self) -> float:
        """Aerodynamic generalized force on the freeplay DOF, Q/(m0 L³ ω0²)."""
        q = self.system.aero_generalized_force(self._conditions.speed_nd, self._x, self.acceleration())
        return float(q[self.system.nonlinear_dof])

    # ---- hooks ----
    def _step_impl(self, dt: float) -> tuple[np.ndarray, int]:
        """One step of ``dt`` > 0 from :attr:`_x` in :attr:`region`: (the state at its end, the switches taken).

        It may update :attr:`region` as it switches and keeps what :meth:`_dense_impl` and
        :meth:`_step_transition` need of the step; it leaves :attr:`_x` alone (the base accepts the new
        state, or holds the old one if it is past the divergence bound)."""
        raise NotImplementedError

    def _step_transition(self) -> np.ndarray:
        """Φ(t, t_old) of the step :meth:`_step_impl` just took, called after the base accepted it (:attr:`t`
        and :attr:`_x` at its end) and only while a tangent is carried."""
        raise NotImplementedError

    def _dense_impl(self) -> DenseOutput:
        """The dense output of the step :meth:`_step_impl` just took."""
        raise NotImplementedError

    def _forget_last_step(self) -> None:
        """Drop what :meth:`_dense_impl` and :meth:`_step_transition` would read of the last step."""

    def _state_replaced(self) -> None:
        """:attr:`_x` was set from outside the stepping (a reset, a new state, or the start state held after a
        divergent step)."""

    def _conditions_changed(self, old: StepConditions, new: StepConditions) -> None:
        """The live conditions changed from ``old`` to ``new`` (the base's matrices and spring are updated)."""
