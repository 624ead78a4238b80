"""The steppers by name: ``method`` is "exact" (the closed form, the node's), "henon" (the paper's RK4 with
Hénon's landing) or "compiled" (the closed form in numba); every consumer takes one instead of a class."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal, cast, get_args

import numpy as np

from flutter_ros.integrate.base import Stepper
from flutter_ros.integrate.batch_base import BatchStepper
from flutter_ros.model.config import FinConfig
from flutter_ros.model.system import AeroelasticSystem

__all__ = ["METHODS", "Method", "check_method", "make_batch", "make_stepper"]

Method = Literal["exact", "henon", "compiled"]
#: the method names, in the order the CLI lists them
METHODS: tuple[str, ...] = get_args(Method)


def check_method(method: str) -> Method:
    """``method`` if it names a stepper, else ValueError naming the choices.

    Parameters
    ----------
    method : str
        "exact", "henon" or "compiled".
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}; got {method!r}")
    return cast(Method, method)


def make_stepper(method: str, config: FinConfig, speed_nd: float = 0.0, *,
                 divergence_bound: float = math.radians(20.0), system: AeroelasticSystem | None = None,
                 henon_step: float = 1e-3) -> Stepper:
    """One trajectory's stepper of ``method`` (the compiled kernels are loaded on first use).

    Parameters
    ----------
    method : str
        "exact" (:class:`~flutter_ros.integrate.exact.ExactStepper`), "henon"
        (:class:`~flutter_ros.integrate.henon.HenonRK4Stepper`) or "compiled"
        (:class:`~flutter_ros.integrate.compiled.CompiledStepper`).
    config : FinConfig
        Model configuration (freeplay band, initial state).
    speed_nd : float
        Non-dimensional flight speed V = U∞/(ω0 L).
    divergence_bound : float
        |ξ| [rad] past which the response is divergent and the last state inside the bound held.
    system : AeroelasticSystem, optional
        Prebuilt matrices (to share between steppers).
    henon_step : float
        The Hénon stepper's RK4 substep [ω0·t] (unused by the others).

    Returns
    -------
    Stepper
    """
    method = check_method(method)
    if method == "exact":
        from flutter_ros.integrate.exact import ExactStepper

        return ExactStepper(config, speed_nd, divergence_bound=divergence_bound, system=system)
    if method == "henon":
        from flutter_ros.integrate.henon import HenonRK4Stepper

        return HenonRK4Stepper(config, speed_nd, step_size=henon_step, divergence_bound=divergence_bound,
                               system=system)
    from flutter_ros.integrate.compiled import CompiledStepper

    return CompiledStepper(config, speed_nd, divergence_bound=divergence_bound, system=system)


def make_batch(method: str, config: FinConfig, speeds: Sequence[float] | np.ndarray, *,
               offsets: Sequence[float] | np.ndarray | None = None,
               half_widths: Sequence[float] | np.ndarray | None = None,
               initial_states: np.ndarray | None = None, systems: Sequence[AeroelasticSystem] | None = None,
               divergence_bound: float = math.radians(20.0), tangent: bool = False, threads: int | None = None,
               henon_step: float = 1e-3) -> BatchStepper:
    """B trajectories of ``method``: the compiled batch, or a batch of exact or Hénon steppers.

    Parameters
    ----------
    method : str
        "compiled" (:class:`~flutter_ros.integrate.compiled.CompiledBatchStepper`), "exact" or "henon"
        (:class:`~flutter_ros.integrate.stepper_batch.StepperBatch` of that stepper, in this thread).
    config : FinConfig
        Shared configuration.
    speeds : array_like, shape (B,)
        Non-dimensional speed V of each trajectory.
    offsets, half_widths : array_like, shape (B,), optional
        Band centre and half width δ [rad] per trajectory; default each system's configuration's.
    initial_states : array_like, shape (B, 2n) or (2n,), optional
        Initial [ξ, ξ'] (rad, rad per unit ω0·t); default each configuration's ``initial`` section.
    systems : sequence of AeroelasticSystem, optional
        One system per trajectory; default one from ``config``.
    divergence_bound : float
        |ξ| [rad] beyond which a trajectory is divergent and held.
    tangent : bool
        Carry a tangent vector per trajectory (Lyapunov exponents).
    threads : int, optional
        The compiled batch's threads (default numba's); the others run in this thread.
    henon_step : float
        The Hénon steppers' RK4 substep [ω0·t].

    Returns
    -------
    BatchStepper
    """
    method = check_method(method)
    if method == "compiled":
        from flutter_ros.integrate.compiled import CompiledBatchStepper

        return CompiledBatchStepper(config, speeds, offsets=offsets, half_widths=half_widths,
                                    initial_states=initial_states, systems=systems,
                                    divergence_bound=divergence_bound, tangent=tangent, threads=threads)
    from flutter_ros.integrate.stepper_batch import StepperBatch

    def make(cfg: FinConfig, speed: float, bound: float, system: AeroelasticSystem) -> Stepper:
        return make_stepper(method, cfg, speed, divergence_bound=bound, system=system, henon_step=henon_step)

    return StepperBatch(config, speeds, make, offsets=offsets, half_widths=half_widths,
                        initial_states=initial_states, systems=systems, divergence_bound=divergence_bound,
                        tangent=tangent)
