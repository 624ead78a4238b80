"""Starting orbits from simulation: trajectories from a few initial states at a few speeds, integrated
past their transient (compiled batch), then followed by the exact stepper for their edge crossings; a
closest return of the crossing sequence is the first guess of Newton's method."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from flutter_ros.integrate.base import PiecewiseDenseOutput
from flutter_ros.integrate.compiled import CompiledBatchStepper
from flutter_ros.integrate.exact import ExactStepper
from flutter_ros.model.freeplay import Region
from flutter_ros.studies.orbits.problem import FinFamily, OrbitError
from flutter_ros.studies.orbits.records import Orbit, OrbitNotConverged
from flutter_ros.studies.orbits.shooting import ShootingProblem

__all__ = ["StartSettings", "Start", "final_states", "simulated_starts", "start_from_state", "crossings_of",
           "closest_return", "entered_regions"]


@dataclass(frozen=True)
class StartSettings:
    """Where the simulated starts are taken.

    Attributes
    ----------
    speeds : int
        Speeds of the simulations, spread evenly over the continuation interval (ends included).
    initial_states : tuple of (α, β) pairs
        Initial angles [rad] (rates zero) of the runs at every speed.
    transient : float
        Integration before the crossings are read [units of ω0·t].
    record : float
        Longest stretch read for crossings after the transient [units of ω0·t].
    max_crossings : int
        At most this many crossings read.
    return_tolerance : float
        Closest return (max state difference, in band half widths) below which a crossing sequence is
        taken as periodic without a second look.
    accept_return : float
        Closest return still tried as a Newton start (a near-periodic stretch of a chaotic or
        quasi-periodic run, near an unstable orbit).
    max_segments : int
        Longest sequence tried.
    """

    speeds: int = 12
    initial_states: tuple[tuple[float, float], ...] = (
        (0.0, math.radians(0.1)), (0.0, math.radians(0.3)), (math.radians(0.3), math.radians(0.1)))
    transient: float = 300.0
    record: float = 8.0
    max_crossings: int = 64
    return_tolerance: float = 1e-4
    accept_return: float = 0.05
    max_segments: int = 32


@dataclass(frozen=True, eq=False)
class Start:
    """What one simulated start gave.

    Attributes
    ----------
    speed : float
        Speed V of the run.
    initial_state : ndarray
        Its initial state [rad, rad per unit ω0·t].
    outcome : str
        ``orbit`` (Newton converged), ``not_followed`` (converged to an orbit longer than the branches
        followed), ``not_converged`` (Newton failed: see ``residual``), ``no_return`` (no near-periodic
        stretch: chaotic or quasi-periodic), ``equilibrium`` (no crossings after the transient), ``diverged``.
    return_distance : float
        Closest return of the crossing sequence [band half widths] (NaN without crossings).
    residual : float
        Newton's final residual (NaN when Newton was not tried).
    orbit : Orbit or None
        The converged orbit.
    message : str
        Why Newton failed, when it did.
    """

    speed: float
    initial_state: np.ndarray
    outcome: str
    return_distance: float
    residual: float
    orbit: Orbit | None
    message: str = ""


def crossings_of(stepper: ExactStepper, duration: float, max_crossings: int, dt: float = 0.05,
                 ) -> tuple[np.ndarray, np.ndarray]:
    """The edge crossings of an exact stepper from its state: (times (k,), states (k, n)), read from its
    dense output (the closed form of each region between switches).

    Parameters
    ----------
    stepper : ExactStepper
        The stepper, at the state to start from.
    duration : float
        Longest stretch integrated [ω0·t].
    max_crossings : int
        Stop after this many crossings.
    dt : float
        Step of the stepper [ω0·t].
    """
    times: list[float] = []
    states: list[np.ndarray] = []
    steps = int(math.ceil(duration / dt))
    for _ in range(steps):
        stepper.step(dt)
        if stepper.diverged:
            break
        dense = stepper.dense_output()
        if not isinstance(dense, PiecewiseDenseOutput):
            continue
        for k in range(1, len(dense.pieces)):
            times.append(float(dense.breaks[k]))
            states.append(np.asarray(dense.pieces[k](float(dense.breaks[k])), dtype=float))
        if len(times) >= max_crossings:
            break
    n = stepper.state.size
    return np.array(times), np.array(states).reshape(len(states), n)


def entered_regions(states: np.ndarray, index: int, upper: float, lower: float) -> list[Region]:
    """The region each crossing enters, from the edge it is on and the sign of β'.

    Parameters
    ----------
    states : ndarray, shape (k, n)
        Crossing states (β on an edge).
    index : int
        Index of β in the state.
    upper, lower : float
        The band edges [rad].
    """
    out = []
    n = states.shape[1] // 2
    for x in states:
        rate = x[n + index]
        if abs(x[index] - upper) <= abs(x[index] - lower):
            out.append(Region.ABOVE if rate > 0 else Region.INSIDE)
        else:
            out.append(Region.BELOW if rate < 0 else Region.INSIDE)
    return out


def closest_return(times: np.ndarray, states: np.ndarray, regions: Sequence[Region], scale: np.ndarray,
                   max_segments: int, tolerance: float) -> tuple[float, int, int]:
    """(distance, period in crossings p, first crossing s) of the closest return X[s + p] ≈ X[s] with the
    same region; the smallest p within ``tolerance`` wins, else the closest overall.

    Parameters
    ----------
    times : ndarray, shape (k,)
        Crossing times [ω0·t].
    states : ndarray, shape (k, n)
        Crossing states.
    regions : sequence of Region
        The region each crossing enters.
    scale : ndarray, shape (n,)
        Per-component scale of the distance.
    max_segments : int
        Longest period tried (in crossings).
    tolerance : float
        Distance (in units of ``scale``) accepted as periodic.
    """
    count = len(regions)
    best = (math.inf, 0, 0)
    for p in range(2, min(max_segments, count // 2) + 1):
        for s in range(count - p):
            if regions[s] != regions[s + p]:
                continue
            d = float(np.max(np.abs(states[s + p] - states[s]) / scale))
            if d < best[0]:
                best = (d, p, s)
        if best[0] <= tolerance:
            return best
    return best


def final_states(family: FinFamily, speeds: np.ndarray, settings: StartSettings, threads: int | None = None,
                 ) -> list[tuple[float, np.ndarray, np.ndarray | None]]:
    """(speed, initial state, state after the transient — None if it diverged) of every (speed, initial
    state) pair, integrated together by the compiled batch stepper.

    Parameters
    ----------
    family : FinFamily
        The fin.
    speeds : ndarray
        Speeds V of the runs.
    settings : StartSettings
        Initial angles and transient.
    threads : int, optional
        Threads of the batch (default numba's).
    """
    system = family.system
    n = family.n_state
    names = system.mode_names
    starts = []
    for alpha, beta in settings.initial_states:
        x0 = np.zeros(n)
        x0[names.index("alpha")] = alpha
        x0[names.index("beta")] = beta
        starts.append(x0)
    pairs = [(float(v), x0) for v in speeds for x0 in starts]
    batch = CompiledBatchStepper(family.config, [v for v, _ in pairs], initial_states=np.array([x for _, x in pairs]),
                                 systems=[system] * len(pairs), threads=threads)
    dt = 0.05
    steps = int(round(settings.transient / dt))
    batch.run(steps, dt, every=max(steps, 1))
    finals = batch.states
    diverged = batch.diverged
    return [(v, x0, None if diverged[j] else finals[j].copy()) for j, (v, x0) in enumerate(pairs)]


def simulated_starts(family: FinFamily, speeds: np.ndarray, settings: StartSettings,
                     threads: int | None = None) -> list[Start]:
    """Simulate every (speed, initial state) pair and turn each run's crossings into an orbit if it can.

    Parameters
    ----------
    family : FinFamily
        The fin (a speed continuation: the runs are at fixed configuration).
    speeds : ndarray
        The speeds of the runs.
    settings : StartSettings
        Initial states, transient, record and return tolerances.
    threads : int, optional
        Threads of the compiled batch (default numba's).
    """
    out = []
    for speed, x0, state in final_states(family, speeds, settings, threads):
        if state is None:
            out.append(Start(speed, x0, "diverged", math.nan, math.nan, None))
        else:
            out.append(start_from_state(family, speed, state, settings, initial_state=x0))
    return out


def start_from_state(family: FinFamily, speed: float, state: np.ndarray, settings: StartSettings | None = None,
                     *, initial_state: np.ndarray | None = None) -> Start:
    """The orbit a simulated state (after its transient) is near: the exact stepper's crossings from it,
    their closest return, Newton from there.

    Parameters
    ----------
    family : FinFamily
        The fin.
    speed : float
        Speed V of the run.
    state : ndarray
        The state after the transient [rad, rad per unit ω0·t].
    settings : StartSettings, optional
        Record length and return tolerances.
    initial_state : ndarray, optional
        The run's initial state, kept in the record (default ``state``).
    """
    settings = settings or StartSettings()
    x0 = np.asarray(state if initial_state is None else initial_state, dtype=float)
    stepper = ExactStepper(family.config, speed, system=family.system)
    stepper.set_state(state, 0.0)
    times, states = crossings_of(stepper, settings.record, settings.max_crossings)
    if stepper.diverged:
        return Start(speed, x0, "diverged", math.nan, math.nan, None)
    if len(times) < 4:
        return Start(speed, x0, "equilibrium", math.nan, math.nan, None)
    rs = family.at(speed)
    width = 0.5 * (rs.upper - rs.lower)
    n = states.shape[1]
    scale = np.concatenate([np.full(n // 2, width), np.full(n // 2, width * 10.0)])
    regions = entered_regions(states, family.index, rs.upper, rs.lower)
    distance, p, s = closest_return(times, states, regions, scale, settings.max_segments, settings.return_tolerance)
    if p == 0 or distance > settings.accept_return:
        return Start(speed, x0, "no_return", distance, math.nan, None)
    seq = regions[s:s + p]
    try:
        prob = ShootingProblem(family, seq)
        y, residual, iterations = prob.solve(prob.pack(states[s:s + p], np.diff(times[s:s + p + 1])), speed)
    except OrbitNotConverged as exc:
        return Start(speed, x0, "not_converged", distance, exc.residual, None, str(exc))
    except OrbitError as exc:
        return Start(speed, x0, "not_converged", distance, math.nan, None, str(exc))
    orbit = prob.orbit(y, speed, residual=residual, iterations=iterations)
    if not orbit.valid:
        return Start(speed, x0, "not_converged", distance, residual, None,
                     "Newton converged to an orbit that leaves its regions (another sequence)")
    return Start(speed, x0, "orbit", distance, residual, orbit)
