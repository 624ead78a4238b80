"""The fin model in SI units for the node: a stepper (the exact one by default) driven in nanoseconds of sim time,
commands in m/s and rad, disturbances in rad/s, outputs in rad, rad/s and N·m, and the divergence hold.

Thread-safe: the node's stepping thread and its executor (commands, parameters, services) share it.
"""

from __future__ import annotations

import math
import threading
from typing import NamedTuple

import numpy as np

from flutter_ros.fin.actuator import IDEAL, Actuator, ActuatorModel
from flutter_ros.fin.envelope import Envelope, envelope
from flutter_ros.integrate.base import Stepper
from flutter_ros.integrate.methods import make_stepper
from flutter_ros.model.config import FinConfig, ReferenceScales
from flutter_ros.model.system import AeroelasticSystem

__all__ = ["FinSample", "FinSimulation", "OutsideEnvelope", "advance_fin", "initial_rates_with_jumps",
           "support_moments"]


class OutsideEnvelope(ValueError):
    """A condition or disturbance beyond the model's :class:`~flutter_ros.fin.envelope.Envelope`; nothing changed."""


class FinSample(NamedTuple):
    """One state on the wire (REP-103 units): what the node publishes at one sim time."""

    stamp_ns: int
    alpha: float  #: body pitch α [rad], positive nose up
    beta: float  #: fin rotation β relative to the body [rad], positive leading edge up
    alpha_rate: float  #: dα/dt [rad/s]
    beta_rate: float  #: dβ/dt [rad/s]
    hinge_moment: float  #: moment of the fin's root spring, through the actuator [N·m] (:func:`support_moments`)
    pitch_moment: float  #: moment of the pitch support [N·m] (:func:`support_moments`)
    airspeed_mps: float  #: flight speed U∞ [m/s]
    speed_nd: float  #: non-dimensional speed V = U∞/(ω0 L)
    offset: float  #: actuator offset, the centre of the freeplay band [rad] (the actuator's position)
    offset_rate: float = 0.0  #: the actuator's rate [rad/s] (0 for the ideal actuator)
    offset_command: float = 0.0  #: the offset commanded [rad] (= offset for the ideal actuator)


def support_moments(stepper: Stepper) -> tuple[float, float]:
    """The structural moments (α, β) of the supports, in units of m0 L³ ω0², each DOF's own spring.

    The DOF that carries the freeplay (``freeplay.dof``) has the piecewise-linear spring with its dead band
    (:class:`~flutter_ros.model.freeplay.PiecewiseLinearSpring`, in the stepper's current region); the other has
    its linear support K̂_ii ξ_i (eq. 25). With the paper's β freeplay: (K̂_α α, M̂_h of the band).
    """
    return stepper.support_moment("alpha"), stepper.support_moment("beta")


def initial_rates_with_jumps(config: FinConfig, alpha_rate: float, beta_rate: float) -> tuple[float, float]:
    """``config``'s initial rates with the jumps Δα̇, Δβ̇ of a kick at t = 0 added, in the configuration's units.

    Parameters
    ----------
    config : FinConfig
        The model; its ``initial.alpha_dot`` / ``initial.beta_dot`` are rad per unit ω0 t, ω0 its
        ``reference.omega0`` [rad/s].
    alpha_rate, beta_rate : float
        Δα̇, Δβ̇ [rad/s].

    Returns
    -------
    tuple of float
        (``initial.alpha_dot``, ``initial.beta_dot``) that start the model with the kick in its state.
    """
    omega0 = config.reference.omega0
    return config.initial.alpha_dot + alpha_rate / omega0, config.initial.beta_dot + beta_rate / omega0


def advance_fin(stepper: Stepper, actuator: Actuator, dt: float, omega0: float) -> None:
    """Step the fin by ``dt`` [s] with the band centre where ``actuator`` puts it (ideal: one stepper step).

    ``stepper`` runs in non-dimensional time, so each step is h·``omega0`` (ω0 [rad/s] of
    ``config.reference``); a non-ideal actuator's sub-steps each set the stepper's offset first.

    The one stepping rule of the node and the core loop, so that they agree bit for bit for the same steps.
    """
    if actuator.model.ideal:
        stepper.step(dt * omega0)
        return
    for h, centre in actuator.substeps(dt):
        stepper.set_conditions(offset=centre)
        stepper.step(h * omega0)


class FinSimulation:
    """A stepper (:class:`~flutter_ros.integrate.exact.ExactStepper` by default) behind SI units, with sim time
    kept as an exact integer of nanoseconds.

    Divergence: the stepper declares it past ``divergence_bound`` [rad] on |α| or |β| (or on inf/NaN)
    and holds the last state inside the bound, never inf/NaN; a lower speed or a reset resumes.

    Offset commands go through ``actuator`` (:mod:`flutter_ros.fin.actuator`; default ideal: the band centre is
    the command at once); :func:`advance_fin` steps the fin and the actuator together.

    Parameters
    ----------
    config : FinConfig
        The model; its ``initial`` section is the state at start and after :meth:`reset`, its ``reference``
        section the SI scales.
    speed : float
        Flight speed U∞ at start [m/s], within the envelope's speed ceiling.
    divergence_bound : float
        |α| or |β| beyond this [rad] is divergence.
    actuator : ActuatorModel
        What drives the band centre (default :data:`~flutter_ros.fin.actuator.IDEAL`).
    method : str
        The stepper (:func:`~flutter_ros.integrate.methods.make_stepper`): "exact" (the node's: the fastest
        per tick), "henon" or "compiled".

    Raises
    ------
    OutsideEnvelope
        If ``speed`` is not finite, negative or above the envelope's ceiling.
    """

    def __init__(self, config: FinConfig, speed: float, divergence_bound: float,
                 actuator: ActuatorModel = IDEAL, method: str = "exact") -> None:
        self.config = config
        self.envelope: Envelope = envelope(config)
        self._check_speed(speed)
        self.scales: ReferenceScales = config.reference
        self._moment_scale = self.scales.moment_scale(config.structure.mu)
        self._omega0 = self.scales.omega0
        self._stepper = make_stepper(method, config, self.scales.speed_from_si(speed),
                                     divergence_bound=divergence_bound)
        self.actuator = Actuator(actuator, config.freeplay.offset)
        system = self._stepper.system
        # state indices of α, β and their rates ([h,] α, β, [h',] α', β')
        self._index = tuple(system.mode_names.index(n) + k * system.n_dof for k in (0, 1) for n in ("alpha", "beta"))
        self._lock = threading.Lock()
        self.sim_ns = 0  #: sim time advanced since start [ns], never reset (stamps stay monotonic)
        self.steps = 0  #: stepper calls since start
        self._model_time_before_reset = 0.0

    # ---- commands (validated by the caller against its limits; the envelope is checked here) ----
    def _check_speed(self, speed: float) -> None:
        if not (math.isfinite(speed) and 0 <= speed <= self.envelope.speed_ceiling):
            raise OutsideEnvelope(f"speed {speed!r} m/s is outside the model's range [0, "
                                  f"{self.envelope.describe_speed()}]")

    def set_airspeed(self, airspeed_mps: float) -> None:
        """Flight speed U∞ [m/s] from the next step; a speed below the one that diverged resumes.

        Raises :class:`OutsideEnvelope` beyond the envelope's speed ceiling (nothing changes).
        """
        self._check_speed(airspeed_mps)
        with self._lock:
            self._stepper.set_conditions(speed_nd=self.scales.speed_from_si(airspeed_mps))

    def set_offset(self, offset: float) -> None:
        """Actuator offset command [rad] from the next step (the actuator moves the band centre there)."""
        with self._lock:
            self.actuator.command(offset)
            if self.actuator.model.ideal:
                self._stepper.set_conditions(offset=offset)

    def set_half_width(self, half_width: float) -> None:
        """Freeplay half width δ [rad] from the next step."""
        with self._lock:
            self._stepper.set_conditions(half_width=half_width)

    def set_divergence_bound(self, bound: float) -> None:
        """Divergence bound on |α|, |β| [rad] from the next step."""
        with self._lock:
            self._stepper.divergence_bound = bound

    def disturb(self, alpha_rate: float, beta_rate: float) -> None:
        """Add Δα̇, Δβ̇ [rad/s] to the rates at the current sim time (what an impulse leaves); positions unchanged.

        Parameters
        ----------
        alpha_rate, beta_rate : float
            Δα̇, Δβ̇ [rad/s], each finite and within ± the envelope's ``disturbance_ceiling``.

        Raises
        ------
        OutsideEnvelope
            For a jump beyond the envelope or one that would make the state non-finite (nothing changes).
        """
        ceiling = self.envelope.disturbance_ceiling
        if not all(math.isfinite(v) and abs(v) <= ceiling for v in (alpha_rate, beta_rate)):
            raise OutsideEnvelope(f"disturbance [{alpha_rate!r}, {beta_rate!r}] rad/s is beyond the model's "
                                  f"±{ceiling:g} rad/s")
        with self._lock:
            st = self._stepper
            x = st.state
            x[self._index[2]] += alpha_rate / self._omega0
            x[self._index[3]] += beta_rate / self._omega0
            if not np.all(np.isfinite(x)):
                raise OutsideEnvelope("disturbance would leave the state non-finite; state unchanged")
            st.set_state(x)

    def reset(self) -> None:
        """The model back to its initial conditions; sim time goes on (stamps never go back)."""
        with self._lock:
            self._model_time_before_reset += self._stepper.t / self._omega0
            self._stepper.reset()
            self.actuator.reset()

    # ---- stepping ----
    def advance(self, dt_ns: int) -> bool:
        """Advance the model by ``dt_ns`` of sim time, exactly across any freeplay switches.

        Returns ``True`` when this step made the response diverge (the caller reports it once).
        """
        with self._lock:
            st = self._stepper
            was_diverged = st.diverged
            advance_fin(st, self.actuator, dt_ns * 1e-9, self._omega0)
            self.sim_ns += dt_ns
            self.steps += 1
            return st.diverged and not was_diverged

    # ---- outputs ----
    @property
    def system(self) -> AeroelasticSystem:
        """The model's matrices (immutable; shared with the stepper)."""
        return self._stepper.system

    @property
    def diverged(self) -> bool:
        """The response is past the divergence bound (held at its last state inside it)."""
        return self._stepper.diverged

    @property
    def switch_count(self) -> int:
        """Freeplay switches since start (or the last reset)."""
        return self._stepper.switch_count

    @property
    def model_elapsed(self) -> float:
        """The stepper's own time t = t̂/ω0 summed since start [s] (``sim_ns`` in floating point)."""
        return self._model_time_before_reset + self._stepper.t / self._omega0

    @property
    def airspeed_mps(self) -> float:
        """Flight speed U∞ in force [m/s] (the stepper's non-dimensional ``speed_nd`` in SI)."""
        return self.scales.speed_to_si(self._stepper.conditions.speed_nd)

    @property
    def offset(self) -> float:
        """The actuator's position [rad] (the band centre; the command for the ideal actuator)."""
        return self.actuator.position

    @property
    def half_width(self) -> float:
        """Freeplay half width δ [rad] in force (the configuration's until a live change)."""
        return self._stepper.conditions.half_width

    def sample(self, stamp_ns: int) -> FinSample:
        """The current state in SI units, stamped ``stamp_ns``."""
        with self._lock:
            st = self._stepper
            x = st.state
            alpha, beta, alpha_dot, beta_dot = (float(x[i]) for i in self._index)
            w0, m = self._omega0, self._moment_scale
            v = st.conditions.speed_nd
            pitch_moment, hinge_moment = support_moments(st)
            act = self.actuator.state
            return FinSample(stamp_ns, alpha, beta, alpha_dot * w0, beta_dot * w0, hinge_moment * m,
                             pitch_moment * m, self.scales.speed_to_si(v), v, act.position, act.rate, act.command)
