"""A batch of single-trajectory steppers: B exact (or Hénon RK4) steppers behind the batch base.

:class:`StepperBatch` is the batch form of ``method="exact"`` and ``method="henon"`` (the sweeps and maps
accept a method): every trajectory is its own :class:`~flutter_ros.integrate.base.Stepper`, stepped in turn
in this thread, and its tangent vector is that stepper's tangent flow. It is the compiled batch's
independent reference in the tests (the same records, the same Lyapunov fit).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from flutter_ros.integrate.base import DenseOutput, Stepper, StepperStatus
from flutter_ros.integrate.batch_base import DIVERGED, FIT_COLUMNS, FIT_TOTAL, RUNNING, BatchStepper, lyapunov_sample
from flutter_ros.integrate.batch_dense import Evaluator
from flutter_ros.model.config import FinConfig
from flutter_ros.model.system import AeroelasticSystem

__all__ = ["StepperBatch"]


class StepperBatch(BatchStepper):
    """B single-trajectory steppers as one batch (see the module docstring).

    Parameters
    ----------
    config : FinConfig
        Shared configuration (modes, mass, aerodynamics, freeplay law).
    speeds : array_like, shape (B,)
        Non-dimensional flight speed V = U∞/(ω0 L) of each trajectory, ≥ 0.
    make : callable
        ``make(config, speed_nd, divergence_bound, system)`` → the :class:`Stepper` of one trajectory.
    offsets, half_widths : array_like, shape (B,), optional
        Actuator offset (band centre) and band half width δ [rad]; default each system's configuration's.
    initial_states : array_like, shape (B, 2n) or (2n,), optional
        Initial [ξ, ξ'] (rad, rad per unit ω0·t); default each configuration's ``initial`` section.
    systems : sequence of AeroelasticSystem, optional
        One system per trajectory; default one from ``config``.
    divergence_bound : float
        |ξ| [rad] beyond which a trajectory is divergent (each stepper's hold).
    tangent : bool
        Also propagate a tangent vector per trajectory (each stepper's tangent flow).
    """

    def __init__(self, config: FinConfig, speeds: Sequence[float] | np.ndarray,
                 make: Callable[[FinConfig, float, float, AeroelasticSystem], Stepper], *,
                 offsets: Sequence[float] | np.ndarray | None = None,
                 half_widths: Sequence[float] | np.ndarray | None = None,
                 initial_states: np.ndarray | None = None,
                 systems: Sequence[AeroelasticSystem] | None = None,
                 divergence_bound: float = math.radians(20.0), tangent: bool = False) -> None:
        super().__init__(config, speeds, offsets=offsets, half_widths=half_widths, systems=systems,
                         divergence_bound=divergence_bound, tangent=tangent)
        self.steppers = [make(system.config, float(v), self.divergence_bound, system)
                         for system, v in zip(self._systems, self.speeds.tolist())]
        for j, stepper in enumerate(self.steppers):
            stepper.set_conditions(offset=float(self.offsets[j]), half_width=float(self.half_widths[j]))
        self.reset(initial_states)

    # ---- hooks ----
    def _reset_impl(self) -> None:
        for j, stepper in enumerate(self.steppers):
            stepper.reset()
            stepper.set_state(self._x[j], 0.0)

    def _states_replaced(self, which: np.ndarray) -> None:
        for j in which.tolist():
            self.steppers[j].set_state(self._x[j], self.t)

    def _conditions_changed(self, changed: np.ndarray, moved: np.ndarray) -> None:
        for j in changed.tolist():
            stepper = self.steppers[j]
            stepper.set_conditions(speed_nd=float(self.speeds[j]), offset=float(self.offsets[j]),
                                   half_width=float(self.half_widths[j]))
            stepper.set_status(StepperStatus.DIVERGED if self._status[j] == DIVERGED else StepperStatus.RUNNING)

    @property
    def regions(self) -> np.ndarray:
        """(B,) region per trajectory: −1 below the band, 0 inside, +1 above, 2 linear (freeplay disabled)."""
        return np.array([int(stepper.region) for stepper in self.steppers], dtype=np.int64)

    def _step_impl(self, dt: float, starts: np.ndarray) -> tuple[Evaluator | None, Mapping[int, DenseOutput]]:
        for j, stepper in enumerate(self.steppers):
            self._carry_tangent(j)
            self.switch_count[j] += stepper.step(dt)
            self._collect(j)
        return None, {j: stepper.dense_output() for j, stepper in enumerate(self.steppers)}

    def _run_impl(self, dts: np.ndarray, every: int, transient: float | None, sample_times: np.ndarray,
                  ) -> tuple[np.ndarray, np.ndarray | None]:
        states = np.empty((dts.size // every + 1, self.size, 2 * self.n_dof))
        states[0] = self._x
        fit = np.zeros((self.size, FIT_COLUMNS))
        fitting = self.track_tangent and transient is not None
        if fitting:
            self.renormalize_tangent()
        lengths = dts.tolist()
        for j, stepper in enumerate(self.steppers):
            if fitting and transient is not None:
                lyapunov_sample(fit, j, 0.0, 0.0, transient)
            self._carry_tangent(j)
            k_out = since = 0
            for dt in lengths:
                self.switch_count[j] += stepper.step(dt)
                since += 1
                if since == every:
                    since = 0
                    k_out += 1
                    states[k_out, j] = stepper.state
                    if self.track_tangent and not stepper.diverged:
                        self._renormalize(j, fit)
                        if fitting and transient is not None:
                            lyapunov_sample(fit, j, float(sample_times[k_out]), float(fit[j, FIT_TOTAL]), transient)
            self._collect(j)
        return states, fit if fitting else None

    # ---- tangent vectors through the steppers' tangent flow ----
    def _carry_tangent(self, j: int) -> None:
        if self.track_tangent:
            self.steppers[j].start_tangent(self._v[j])

    def _renormalize(self, j: int, fit: np.ndarray) -> None:
        """Trajectory j's tangent vector to unit length, its log growth into ``fit``."""
        stepper = self.steppers[j]
        tangent = stepper.tangent
        assert tangent is not None  # carried while track_tangent
        v = tangent[:, 0]
        norm = math.sqrt(float(v @ v))
        if norm > 0:
            fit[j, FIT_TOTAL] += math.log(norm)
            stepper.start_tangent(v / norm)

    def _collect(self, j: int) -> None:
        """Trajectory j's state, status and tangent vector from its stepper."""
        stepper = self.steppers[j]
        self._x[j] = stepper.state
        self._status[j] = DIVERGED if stepper.diverged else RUNNING
        tangent = stepper.tangent
        if tangent is not None and not stepper.diverged:
            self._v[j] = tangent[:, 0]
