"""Largest Lyapunov exponent of the piecewise-linear aeroelastic flow, exactly integrated.

The tangent vector δx is carried by any batch stepper (:class:`~flutter_ros.integrate.batch_base.BatchStepper`:
the compiled batch by default, or a batch of exact or Hénon steppers, ``method``) alongside the state: in
a region its map over τ is the region's transition matrix e^{Aτ}, and at a switch it is multiplied
by the saltation matrix S = I + (f⁺ − f⁻) nᵀ/(nᵀ f⁻) (n the normal of the band edge, f∓ the vector
fields before and after; for the paper's continuous freeplay moment f⁺ = f⁻ and S = I). Benettin's
method renormalises δx at every output sample and fits the slope of the accumulated log growth
after a transient. :func:`separation_lyapunov` is the two-trajectory estimate for cross-checks.
Exponents are per unit of non-dimensional time ω0·t.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from flutter_ros.integrate.batch_base import BatchRun, BatchStepper
from flutter_ros.integrate.methods import make_batch
from flutter_ros.model.config import FinConfig
from flutter_ros.model.freeplay import Region
from flutter_ros.model.system import AeroelasticSystem

__all__ = [
    "LyapunovResult",
    "run_with_lyapunov",
    "largest_lyapunov",
    "separation_lyapunov",
    "region_exponent",
]


@dataclass(frozen=True)
class LyapunovResult:
    """Benettin estimates of the largest Lyapunov exponent of each trajectory of a batch.

    Attributes
    ----------
    exponent : ndarray, shape (B,)
        λ_max per unit ω0·t: the least-squares slope of the accumulated log growth L(t) over
        [transient_time, duration]. On a limit cycle the tangent norm oscillates with the orbit
        (by the ratio of the largest to the smallest phase speed); the slope fit averages that
        out, with an error O(P/T²) against O(1/T) for the end-point average. NaN for
        trajectories that diverged or were delegated to the scalar stepper (no tangent).
    exponent_endpoint : ndarray, shape (B,)
        The classical Benettin average (L(end) − L(transient_time)) / (end − transient_time).
    transient_time, duration : float
        The averaging window [ω0·t].
    """

    exponent: np.ndarray
    exponent_endpoint: np.ndarray
    transient_time: float
    duration: float


def run_with_lyapunov(stepper: BatchStepper, n_steps: int, dt: float, *,
                      transient_time: float = 0.0, every: int = 1) -> tuple[BatchRun, LyapunovResult]:
    """Advance a tangent-tracking batch by ``n_steps`` steps of ``dt``, recording the states every
    ``every`` steps and estimating the largest Lyapunov exponents.

    The tangent vector is renormalised at every output sample and its log growth fitted from
    ``transient_time`` [ω0·t after the start] on; see :meth:`~flutter_ros.integrate.batch_base.BatchStepper.run`.

    Parameters
    ----------
    stepper : BatchStepper
        A batch built with ``tangent=True``, at its start (or wherever the caller left it).
    n_steps : int
        Steps to run, ≥ 1.
    dt : float
        Step length [ω0·t].
    transient_time : float
        Start of the fit [ω0·t], in [0, n_steps·dt).
    every : int
        Record the states every this many steps, ≥ 1.

    Returns
    -------
    BatchRun, LyapunovResult
        The recorded states and the exponents per trajectory.

    Raises
    ------
    ValueError
        If the stepper tracks no tangent, or an argument is out of range.
    """
    if not stepper.track_tangent:
        raise ValueError("run_with_lyapunov needs a batch stepper built with tangent=True")
    if n_steps < 1 or every < 1:
        raise ValueError("n_steps and every must be >= 1")
    if not 0 <= transient_time < n_steps * dt:
        raise ValueError(f"transient_time = {transient_time} must be in [0, {n_steps * dt})")
    run = stepper.run(n_steps, dt, every=every, lyapunov_transient=transient_time)
    # a tangent-tracking run with a transient always fits the exponents
    assert run.lyapunov is not None and run.lyapunov_endpoint is not None
    result = LyapunovResult(exponent=run.lyapunov, exponent_endpoint=run.lyapunov_endpoint,
                            transient_time=float(transient_time), duration=n_steps * dt)
    return run, result


def largest_lyapunov(config: FinConfig, speeds_nd: float | Sequence[float] | np.ndarray, *, duration: float = 400.0,
                     dt: float = 0.02, transient_time: float = 100.0, initial_states: np.ndarray | None = None,
                     system: AeroelasticSystem | None = None, method: str = "compiled") -> np.ndarray:
    """λ_max [per unit ω0·t] at each non-dimensional speed, from the configuration's initial conditions (B,).

    Parameters
    ----------
    config : FinConfig
        The model.
    speeds_nd : float or sequence of float
        Non-dimensional speeds V = U∞/(ω0 L), one trajectory each (B of them).
    duration : float
        Length of each run [ω0·t].
    dt : float
        Step (and tangent renormalisation) interval [ω0·t].
    transient_time : float
        Start of the slope fit [ω0·t], in [0, duration).
    initial_states : ndarray, shape (B, 2n) or (2n,), optional
        Initial [ξ, ξ'] (rad, rad per unit ω0·t); default the configuration's ``initial`` section.
    system : AeroelasticSystem, optional
        ``config``'s system if the caller has it (shared by all trajectories).
    method : str
        The stepper (:func:`~flutter_ros.integrate.methods.make_batch`): "compiled", "exact" or "henon".

    Returns
    -------
    ndarray, shape (B,)
        :attr:`LyapunovResult.exponent` (NaN for a trajectory that diverged).
    """
    speeds_arr = np.atleast_1d(np.asarray(speeds_nd, dtype=float))
    systems = None if system is None else [system] * speeds_arr.size
    stepper = make_batch(method, config, speeds_arr, initial_states=initial_states, systems=systems, tangent=True)
    n_steps = int(round(duration / dt))
    _, result = run_with_lyapunov(stepper, n_steps, dt, transient_time=transient_time)
    return result.exponent


def separation_lyapunov(config: FinConfig, speed_nd: float, *, duration: float = 400.0, dt: float = 0.02,
                        transient_time: float = 100.0, epsilon: float = 1e-9, renormalize_time: float = 0.5,
                        initial_state: np.ndarray | None = None, method: str = "compiled") -> float:
    """λ_max from two nearby trajectories (Benettin with a finite separation), for cross-checking.

    A companion starts ``epsilon`` away (state norm); every ``renormalize_time`` [ω0·t] the
    separation d is measured, log(d/ε) accumulated, and the companion pulled back to distance ε
    along the current separation. The exponent is the least-squares slope of the accumulated log
    over [transient_time, duration], as in :func:`run_with_lyapunov`. NaN if a trajectory diverges.

    Parameters
    ----------
    config : FinConfig
        The model.
    speed_nd : float
        Non-dimensional speed V = U∞/(ω0 L).
    duration, dt, transient_time : float
        Run length, step and start of the fit [ω0·t].
    epsilon : float
        Separation kept between the trajectories [state norm: rad and rad per unit ω0·t].
    renormalize_time : float
        Interval between renormalisations [ω0·t] (rounded to whole steps).
    initial_state : ndarray, shape (2n,), optional
        Initial [ξ, ξ'] of the reference trajectory (default the configuration's); the companion
        starts ε away along (1, ..., 1)/√(2n).
    method : str
        The stepper (:func:`~flutter_ros.integrate.methods.make_batch`): "compiled", "exact" or "henon".
    """
    stepper = make_batch(method, config, [speed_nd, speed_nd], initial_states=initial_state, threads=1)
    x = stepper.states
    n2 = x.shape[1]
    stepper.set_states(x[0] + epsilon * np.ones(n2) / math.sqrt(n2), which=np.array([1]))
    per = max(1, int(round(renormalize_time / dt)))
    n_steps = int(round(duration / dt))
    total = 0.0
    t_hist: list[float] = []
    hist: list[float] = []
    for k in range(1, n_steps + 1):
        stepper.step(dt)
        if k % per == 0 or k == n_steps:
            if stepper.diverged.any():
                return math.nan
            x = stepper.states
            sep = x[1] - x[0]
            d = float(np.linalg.norm(sep))
            total += math.log(d / epsilon)
            if k * dt >= transient_time:
                t_hist.append(k * dt)
                hist.append(total)
            stepper.set_states(x[0] + sep * (epsilon / d), which=np.array([1]))
    if len(t_hist) < 2:
        return math.nan
    t_arr, l_arr = np.array(t_hist), np.array(hist)
    tc = t_arr - t_arr.mean()
    return float(tc @ (l_arr - l_arr.mean()) / (tc @ tc))


def region_exponent(system: AeroelasticSystem, speed_nd: float, region: Region) -> float:
    """max Re λ of the region's state matrix at non-dimensional speed ``speed_nd``: the exact exponent of
    motion that stays in that region [per unit ω0·t].

    ``system`` is the model, ``region`` a :class:`~flutter_ros.model.freeplay.Region` (INSIDE, ABOVE,
    BELOW or LINEAR).
    """
    a, _ = system.state_space(speed_nd, region)
    return float(np.max(np.linalg.eigvals(a).real))
