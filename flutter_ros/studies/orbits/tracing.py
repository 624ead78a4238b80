"""Following one branch of orbits in the parameter: the continuation loop with its events (test
functions along the branch, located by bisection with the multipliers recomputed at each refinement),
the switch to a new region sequence at a grazing, and the seeds of the branches that bifurcate."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from flutter_ros.model.freeplay import Region
from flutter_ros.studies.orbits.continuation import (
    Continuation,
    ContinuationSettings,
    CorrectorFailed,
    Point,
    null_directions,
    tangent_of,
)
from flutter_ros.studies.orbits.problem import FinFamily, OrbitError
from flutter_ros.studies.orbits.records import BifurcationKind, Orbit
from flutter_ros.studies.orbits.segments import interior_extrema
from flutter_ros.studies.orbits.shooting import ShootingProblem

__all__ = ["TraceSettings", "Seed", "Event", "Piece", "Trace", "trace_branch", "turns", "OMEGA_REF", "letters",
           "PITCHFORK_TURN"]

#: reference rate [rad per unit ω0·t] that makes times and state rates comparable with angles
OMEGA_REF = 10.0
#: a crossing slower than this (β' in band half widths per 1/OMEGA_REF) is tangent to its edge
_TANGENT = 1e-3


def letters(regions: tuple[Region, ...] | list[Region]) -> str:
    """A region sequence as text: ``A`` above the band, ``I`` inside, ``B`` below."""
    return "".join({Region.ABOVE: "A", Region.INSIDE: "I", Region.BELOW: "B"}[r] for r in regions)


@dataclass(frozen=True)
class TraceSettings:
    """Where and how far a branch is followed.

    Attributes
    ----------
    low, high : float
        The parameter interval; the branch ends where it leaves it.
    max_steps : int
        Continuation steps per branch.
    amplitude_limit : float
        max |β| in band half widths beyond which the branch counts as having reached the linear
        flutter speed (the amplitude grows without bound there).
    parameter_scale : float
        The parameter's unit in the pseudo-arclength norm.
    location_tolerance : float
        Bisection stops when the bracket is below this (pseudo-arclength, scaled units).
    max_segments : int
        Longest region sequence followed: a period doubling beyond it is recorded, not followed.
    max_doublings : int
        Period doublings followed from a simulated orbit: deeper ones (the cascade) are recorded only.
    continuation : ContinuationSettings
        Step control.
    """

    low: float
    high: float
    max_steps: int = 1500
    amplitude_limit: float = 200.0
    parameter_scale: float = 1.0
    location_tolerance: float = 1e-8
    max_segments: int = 64
    max_doublings: int = 1
    continuation: ContinuationSettings = field(default_factory=ContinuationSettings)


@dataclass(frozen=True, eq=False)
class Seed:
    """A start for a branch: a sequence, its unknowns at a parameter value, and a direction (optional).

    Attributes
    ----------
    regions : tuple of Region
        The region sequence.
    y : ndarray
        Crossing states and flight times.
    value : float
        Parameter value.
    direction : ndarray or None
        A direction (dy, dp) to start along; None: along the branch's tangent, either way in the parameter.
    origin : str
        Where it came from (a simulation, a bifurcation).
    parent : int
        The branch it bifurcates from (−1: none).
    depth : int
        Period doublings between this seed and a simulated orbit.
    """

    regions: tuple[Region, ...]
    y: np.ndarray
    value: float
    direction: np.ndarray | None
    origin: str
    parent: int = -1
    depth: int = 0


@dataclass(frozen=True, eq=False)
class Event:
    """A special point found while tracing.

    Attributes
    ----------
    kind : BifurcationKind
        What it is.
    orbit : Orbit or None
        The orbit there.
    value : float
        Its parameter value.
    detail : str
        What changes there.
    piece : int
        The piece of the trace it lies on.
    seeds : tuple of Seed
        Starts of the branches it gives (a pitchfork's, a period doubling's).
    position : int
        Orbits of that piece before it.
    """

    kind: BifurcationKind
    orbit: Orbit | None
    value: float
    detail: str
    piece: int
    seeds: tuple[Seed, ...] = ()
    position: int = -1


@dataclass(eq=False)
class Piece:
    """Consecutive points of one region sequence.

    Attributes
    ----------
    regions : tuple of Region
        The sequence.
    orbits : list of Orbit
        The points, in order.
    arclength : list of float
        Pseudo-arclength of each from the trace's start (scaled units).
    """

    regions: tuple[Region, ...]
    orbits: list[Orbit]
    arclength: list[float]


@dataclass(eq=False)
class Trace:
    """What one call of :func:`trace_branch` found.

    Attributes
    ----------
    pieces : list of Piece
        The points, one piece per region sequence met.
    events : list of Event
        The special points.
    end : str
        How it ended (``range``, ``flutter``, ``shrink``, ``closed``, ``period_doubling``, ``steps``,
        ``failed: …``).
    """

    pieces: list[Piece]
    events: list[Event]
    end: str


@dataclass(frozen=True)
class _Tests:
    fold: float
    branch: float
    doubling: float
    torus: float
    valid: np.ndarray


class _Stepper:
    """The continuation of one region sequence with the test functions at its points."""

    def __init__(self, family: FinFamily, regions: tuple[Region, ...], settings: TraceSettings,
                 amplitude: float | None = None) -> None:
        self.problem = ShootingProblem(family, regions)
        self.family = family
        self.settings = settings
        self.width = self.problem.scale(0.5 * (settings.low + settings.high))
        self.state_scale = max(self.width, 0.0 if amplitude is None else 0.25 * amplitude)
        m, n = self.problem.m, self.problem.n
        s = self.state_scale
        unit = np.tile(np.concatenate([np.full(n // 2, s), np.full(n // 2, s * OMEGA_REF)]), m)
        scales = np.concatenate([unit, np.full(m, 1.0 / OMEGA_REF)])
        self.cont = Continuation(self.problem, scales, settings.parameter_scale, settings.continuation)

    def point(self, y: np.ndarray, value: float, previous: np.ndarray | None) -> Point:
        z = self.cont.to_z(y, value)
        return Point(z, self.cont.tangent(z, previous), 0)

    def rescaled(self, point: Point, amplitude: float) -> tuple[_Stepper, Point]:
        """The same point in a stepper whose state scale follows the amplitude (few steps up to flutter)."""
        other = _Stepper(self.family, self.problem.regions, self.settings, amplitude)
        y, value = self.cont.from_z(point.z)
        direction = np.append(point.tangent[:-1] * self.cont.scales / other.cont.scales, point.tangent[-1])
        return other, other.point(y, value, direction / np.linalg.norm(direction))

    def fixed(self, z: np.ndarray, unscaled: bool = False) -> np.ndarray:
        """z (or, with ``unscaled``, (y, p)) in units that do not follow the amplitude: states in band half
        widths (rates per 1/OMEGA_REF), times in 1/OMEGA_REF, the parameter in its scale."""
        yp = z if unscaled else z * self.cont.scale_vector
        m, n = self.problem.m, self.problem.n
        unit = np.tile(np.concatenate([np.full(n // 2, self.width), np.full(n // 2, self.width * OMEGA_REF)]), m)
        return yp / np.concatenate([unit, np.full(m, 1.0 / OMEGA_REF), [self.cont.parameter_scale]])

    def yv(self, point: Point) -> tuple[np.ndarray, float]:
        return self.cont.from_z(point.z)

    def analyse(self, point: Point) -> tuple[Orbit, _Tests]:
        """The orbit at a point and its test functions (one analysis)."""
        y, value = self.yv(point)
        with np.errstate(over="ignore", invalid="ignore"):
            orbit = self.problem.orbit(y, value, residual=float(np.max(np.abs(self.problem.residual(y, value)))),
                                       alpha=False)
        return orbit, self._tests(point, orbit.section_multipliers, orbit.margins, orbit.crossing_rates, orbit.times)

    def _tests(self, point: Point, mu: np.ndarray, margins: np.ndarray, rates: np.ndarray,
               times: np.ndarray) -> _Tests:
        valid = np.concatenate([np.minimum(margins / self.width, 1e3), rates / (self.width * OMEGA_REF),
                                times * OMEGA_REF])
        return _Tests(float(point.tangent[-1]), float(np.prod(mu - 1.0).real), float(np.prod(mu + 1.0).real),
                      _pair_product(mu), valid)

    def multiplier_test(self, point: Point, name: str) -> float:
        """One multiplier test function at a point (the multipliers recomputed, nothing else)."""
        y, value = self.yv(point)
        with np.errstate(over="ignore", invalid="ignore"):
            _, _, mu = self.problem.floquet(y, value)
        return float({"branch": np.prod(mu - 1.0).real, "doubling": np.prod(mu + 1.0).real,
                      "torus": _pair_product(mu)}[name])

    def validity(self, point: Point) -> np.ndarray:
        y, value = self.yv(point)
        margins, rates = self.problem.checks(y, value)
        _, t = self.problem.unpack(y)
        return np.concatenate([np.minimum(margins / self.width, 1e3), rates / (self.width * OMEGA_REF),
                               t * OMEGA_REF])


def _finite(orbit: Orbit, tests: _Tests) -> bool:
    return bool(np.all(np.isfinite(orbit.monodromy)) and np.all(np.isfinite(orbit.section_multipliers))
                and not np.any(np.isnan(tests.valid)))


def _pair_product(mu: np.ndarray) -> float:
    out = 1.0 + 0j
    for i in range(mu.size):
        for j in range(i + 1, mu.size):
            out *= mu[i] * mu[j] - 1.0
    return float(out.real)


def _locate(stepper: _Stepper, start: Point, end: Point, ds: float, value_of: Callable[[Point], float],
            tol: float) -> tuple[Point, Point, float]:
    """The zero of ``value_of`` between ``start`` (θ = 0) and ``end`` (θ = 1, a step ds along the start's
    tangent) by bisection sped up with regula falsi (the Illinois variant; a plain halving whenever the
    bracket does not shrink by half), each refinement a corrected point with its test function
    recomputed: (the last point before the zero, the first point past it, the step to the latter)."""
    lo, f_lo = 0.0, value_of(start)
    hi, f_hi = 1.0, value_of(end)
    near, far = start, end
    side = 0
    slow = 0
    while (hi - lo) * abs(ds) > tol:
        if slow >= 3 or not (math.isfinite(f_lo) and math.isfinite(f_hi)) or f_hi == f_lo:
            mid = 0.5 * (lo + hi)
        else:
            margin = 1e-3 * (hi - lo)
            mid = min(max((lo * f_hi - hi * f_lo) / (f_hi - f_lo), lo + margin), hi - margin)
        try:
            p = stepper.cont.point_at(start, mid * ds)
        except CorrectorFailed:
            hi, slow = mid, 3
            continue
        value = value_of(p)
        before = hi - lo
        if np.sign(value) == np.sign(f_lo):
            lo, f_lo, near = mid, value, p
            if side == -1:
                f_hi *= 0.5
            side = -1
        else:
            hi, f_hi, far = mid, value, p
            if side == 1:
                f_lo *= 0.5
            side = 1
        if value == 0.0:
            break
        # a bracket that keeps shrinking by less than half: bisect from the third such step on
        slow = slow + 1 if hi - lo > 0.5 * before else 0
    return near, far, lo * ds


def trace_branch(family: FinFamily, seed: Seed, settings: TraceSettings, sign: float,
                 log: Callable[[str], None] | None = None) -> Trace:
    """Follow the branch through ``seed`` one way, across grazings, until it leaves the interval,
    reaches flutter, shrinks into the band, closes on itself or the step budget ends.

    Parameters
    ----------
    family : FinFamily
        The fin and its parameter.
    seed : Seed
        The start.
    settings : TraceSettings
        Interval, budgets and step control.
    sign : float
        +1: increasing parameter (or along ``seed.direction``), −1 the other way.
    log : callable, optional
        Called with one line per step.
    """
    trace = _Tracing(family, seed, settings, sign)
    for _ in range(settings.max_steps):
        if not trace.advance(log):
            break
    return Trace(trace.pieces, trace.events, trace.end)


@dataclass(frozen=True, eq=False)
class _Step:
    """A corrected continuation step: the new point, the step taken, its orbit and test functions."""

    point: Point
    taken: float
    orbit: Orbit
    tests: _Tests


class _Tracing:
    """One trace as it goes: the points so far (one :class:`Piece` per region sequence), the events, the
    step size and the arclength; :meth:`advance` takes one step and says whether the trace goes on."""

    def __init__(self, family: FinFamily, seed: Seed, settings: TraceSettings, sign: float) -> None:
        self.seed, self.settings = seed, settings
        self.stepper = _Stepper(family, seed.regions, settings)
        cont = self.stepper.cont
        if seed.direction is not None:
            # off a branch point: along the new direction itself (the kernel there is two-dimensional)
            scaled = np.append(seed.direction[:-1] / cont.scales, seed.direction[-1] / cont.parameter_scale)
            self.point = Point(cont.to_z(seed.y, seed.value), sign * scaled / np.linalg.norm(scaled), 0)
        else:
            self.point = self.stepper.point(seed.y, seed.value, None)
            if sign < 0:
                self.point = Point(self.point.z, -self.point.tangent, 0)
        orbit, self.tests = self.stepper.analyse(self.point)
        self.pieces = [Piece(self.stepper.problem.regions, [orbit], [0.0])]
        self.events: list[Event] = []
        self.ds = settings.continuation.initial_step
        self.s_total = 0.0
        self.end = "steps"
        self.origin = (self.stepper.problem.regions, self.point.z * cont.scale_vector)
        #: the grazing just crossed: (its event's index, its parameter, the parameter's change up to it)
        self.pending: tuple[int, float, float] | None = None
        self.turning: list[Orbit] = []
        # a doubled orbit from a period doubling: the sign of its half-period difference along the first one
        self.doubled: np.ndarray | None = np.empty(0) if seed.origin == "period doubling" else None

    def advance(self, log: Callable[[str], None] | None) -> bool:
        """One continuation step with what it meets; False when the trace has ended (:attr:`end` says how)."""
        step = self._corrected()
        if step is None:
            return False
        if np.any(step.tests.valid <= 0):
            return self._cross_grazing(step)
        if self._closed_at_a_turn(step):
            self.end = "closed"
            return False
        if self._doubled_orbit_closed(step.orbit):
            self.end = "period_doubling"
            return False
        if self._closes_on_its_start(step):
            self.end = "closed"
            return False
        self.s_total += abs(step.taken)
        if not self.settings.low <= step.orbit.parameter <= self.settings.high:
            self._end_at_the_interval(step)
            self.end = "range"
            return False
        self._accept(step)
        if step.orbit.amplitude_beta / self.stepper.width > self.settings.amplitude_limit:
            self.end = "flutter"
            self.events.append(Event(BifurcationKind.FLUTTER, step.orbit, step.orbit.parameter,
                                     "the amplitude grows without bound", len(self.pieces) - 1,
                                     position=len(self.pieces[-1].orbits)))
            return False
        if step.orbit.amplitude_beta > 8.0 * self.stepper.state_scale:
            self.stepper, self.point = self.stepper.rescaled(self.point, step.orbit.amplitude_beta)
        self.ds = self.stepper.cont.next_step(step.taken, step.point.iterations)
        if log is not None:
            log(f"  {step.orbit.sequence} p={step.orbit.parameter:.5f} "
                f"A={step.orbit.amplitude_beta / self.stepper.width:.4f} "
                f"|mu|={abs(step.orbit.largest_multiplier()):.4g} ds={step.taken:.3g}")
        return True

    def _corrected(self) -> _Step | None:
        """The next point, the step halved until its multipliers are finite (None: the corrector failed)."""
        stepper = self.stepper
        try:
            new, taken = stepper.cont.step(self.point, self.ds)
            orbit, tests = stepper.analyse(new)
            while not _finite(orbit, tests):
                self.ds = 0.5 * taken
                if abs(self.ds) < self.settings.continuation.min_step:
                    raise CorrectorFailed("non-finite multipliers")
                new, taken = stepper.cont.step(self.point, self.ds)
                orbit, tests = stepper.analyse(new)
        except CorrectorFailed as exc:
            self.end = f"failed: {exc}"
            return None
        return _Step(new, taken, orbit, tests)

    def _add(self, orbit: Orbit, arclength: float) -> None:
        self.pieces[-1].orbits.append(orbit)
        self.pieces[-1].arclength.append(arclength)

    def _cross_grazing(self, step: _Step) -> bool:
        """A step that left the sequence's validity: the grazing located, its events, and the trace on in the
        sequence that continues it (False: it ends there, shrunk onto the edge or not located)."""
        stepper, settings = self.stepper, self.settings
        located = _first_invalid(stepper, self.point, step.point, step.taken, self.tests.valid, step.tests.valid,
                                 settings)
        if located is None:
            self.end = "failed: the grazing could not be located"
            return False
        gpoint, gstep, component = located
        graze_orbit, graze_tests = stepper.analyse(gpoint)
        for event in _events_between(stepper, self.point, gpoint, gstep, self.tests, graze_tests,
                                     len(self.pieces) - 1, settings, depth=self.seed.depth):
            self.events.append(_placed(event, len(self.pieces[-1].orbits)))
            if turns(event) and event.orbit is not None:
                self._add(event.orbit, self.s_total + 0.5 * abs(gstep))
        self.s_total += abs(gstep)
        self._add(graze_orbit, self.s_total)
        switched = _switch_sequence(stepper, gpoint, component, settings)
        if switched is None:
            self.events.append(Event(BifurcationKind.SHRINK, graze_orbit, graze_orbit.parameter,
                                     "the orbit shrinks onto the band edge: no sequence continues it",
                                     len(self.pieces) - 1, position=len(self.pieces[-1].orbits)))
            self.end = "shrink"
            return False
        self.stepper, self.point, detail = switched
        orbit, self.tests = self.stepper.analyse(self.point)
        self.events.append(Event(BifurcationKind.GRAZING, graze_orbit, graze_orbit.parameter, detail,
                                 len(self.pieces) - 1, position=len(self.pieces[-1].orbits)))
        piece = self.pieces[-1].orbits
        before = piece[-2].parameter if len(piece) > 1 else graze_orbit.parameter
        self.pending = (len(self.events) - 1, graze_orbit.parameter, graze_orbit.parameter - before)
        self.pieces.append(Piece(self.stepper.problem.regions, [orbit], [self.s_total]))
        self.ds = settings.continuation.initial_step
        return True

    def _closed_at_a_turn(self, step: _Step) -> bool:
        """The events of the step recorded (a turning point is a point of the branch: where it splits); True
        when one is a turning point met before: the curve is closed."""
        # the first step off a branch point or a grazing starts from a degenerate tangent (no component in
        # the parameter): its test functions there are not those of the branch
        first_step = len(self.pieces[-1].orbits) == 1 and (self.seed.direction is not None or len(self.pieces) > 1)
        if first_step:
            return False
        for event in _events_between(self.stepper, self.point, step.point, step.taken, self.tests, step.tests,
                                     len(self.pieces) - 1, self.settings, depth=self.seed.depth):
            if turns(event) and event.orbit is not None:
                if any(_same_turn(event.orbit, earlier, self.stepper.width) for earlier in self.turning):
                    return True
                self.turning.append(event.orbit)
            self.events.append(_placed(event, len(self.pieces[-1].orbits)))
            if turns(event) and event.orbit is not None:
                self._add(event.orbit, self.s_total + 0.5 * abs(step.taken))
        return False

    def _doubled_orbit_closed(self, orbit: Orbit) -> bool:
        """On a doubled branch: whether the orbit has closed onto the orbit it doubles (another of its period
        doublings; the events at that end, which are the doubling's own, dropped)."""
        shift = _half_difference(orbit)
        if shift is None or self.doubled is None:
            return False
        if self.doubled.shape != shift.shape:
            self.doubled = shift / max(float(np.linalg.norm(shift)), 1e-300)
            return False
        if float(shift.ravel() @ self.doubled.ravel()) > 0:
            return False
        events = self.events
        while events and events[-1].orbit is not None and events[-1].position >= len(self.pieces[-1].orbits) - 1:
            half = _half_difference(events[-1].orbit)
            if half is None or float(np.max(np.abs(half))) >= 1e-2 * self.stepper.width:
                break
            events.pop()
        return True

    def _closes_on_its_start(self, step: _Step) -> bool:
        """Whether the step passes the trace's first point (in any layout of its sequence): the curve is
        closed, its last point its first."""
        stepper = self.stepper
        closing = [target for target in _same_orbit_on(stepper.problem.regions, self.origin[0], self.origin[1],
                                                       stepper.problem.n)
                   if self.s_total > 4 * abs(step.taken)
                   and _passes(stepper.fixed(self.point.z), stepper.fixed(step.point.z),
                               stepper.fixed(target, unscaled=True))]
        if not closing:
            return False
        y_first, p_first = closing[0][:-1], float(closing[0][-1])
        first = stepper.problem.orbit(y_first, p_first, residual=self.pieces[0].orbits[0].residual)
        self._add(first, self.s_total + abs(step.taken))
        return True

    def _end_at_the_interval(self, step: _Step) -> None:
        """The last point: the step's end located on the interval's bound (the step's own if that fails)."""
        orbit = step.orbit
        bound = self.settings.high if orbit.parameter > self.settings.high else self.settings.low
        try:
            edge, _, _ = _locate(self.stepper, self.point, step.point, step.taken,
                                 _distance_to(self.stepper, bound), self.settings.location_tolerance)
            orbit, _ = self.stepper.analyse(edge)
        except CorrectorFailed:
            pass
        self._add(orbit, self.s_total)

    def _accept(self, step: _Step) -> None:
        """The step's point onto the branch; a grazing just crossed says whether the branch turned back there."""
        self._add(step.orbit, self.s_total)
        self.point, self.tests = step.point, step.tests
        if self.pending is not None:
            k, p_graze, came = self.pending
            if (step.orbit.parameter - p_graze) * came < 0:
                e = self.events[k]
                self.events[k] = Event(e.kind, e.orbit, e.value, e.detail + "; the branch turns back in the parameter",
                                       e.piece, e.seeds, e.position)
            self.pending = None


def _mirror_distance(orbit: Orbit) -> float:
    """max |x + x'| over the crossings of the orbit and its mirror image x' (aligned by the rotation that
    maps one sequence onto the other; inf when none does): 0 for a symmetric orbit [rad]."""
    swap = {Region.ABOVE: Region.BELOW, Region.BELOW: Region.ABOVE, Region.INSIDE: Region.INSIDE}
    regions = tuple(swap.get(r, r) for r in orbit.regions)
    m = len(regions)
    best = math.inf
    for shift in range(m):
        if all(regions[(j + shift) % m] == orbit.regions[j] for j in range(m)):
            order = [(j + shift) % m for j in range(m)]
            best = min(best, float(np.max(np.abs(orbit.crossings + orbit.crossings[order]))))
    return best


def _self_mirror(orbit: Orbit, width: float, tolerance: float = 1e-6) -> bool:
    """Whether the orbit is its own image under x → −x (its sequence and states, up to a rotation, within
    ``tolerance`` band half widths)."""
    return _mirror_distance(orbit) <= tolerance * width


def _half_difference(orbit: Orbit) -> np.ndarray | None:
    """x_k − x_{k+m/2} of an orbit whose sequence is a half repeated twice (None otherwise)."""
    m = len(orbit.regions)
    if m % 2 or orbit.regions[: m // 2] != orbit.regions[m // 2:]:
        return None
    return orbit.crossings[: m // 2] - orbit.crossings[m // 2:]


#: the detail of a pitchfork seen from its asymmetric branch (where that branch turns)
PITCHFORK_TURN = "the asymmetric branch meets the symmetric orbit: a symmetry-breaking pitchfork, seen from it"


def turns(event: Event) -> bool:
    """Whether the parameter turns at the event: a fold, or a pitchfork seen from its asymmetric branch."""
    return event.kind is BifurcationKind.FOLD or (event.kind is BifurcationKind.PITCHFORK
                                                   and event.detail == PITCHFORK_TURN)


def _same_turn(a: Orbit, b: Orbit, width: float) -> bool:
    """Whether two located turning points are one (the same orbit, up to the first crossing)."""
    if abs(a.parameter - b.parameter) > 1e-7 * max(1.0, abs(a.parameter)) or len(a.regions) != len(b.regions):
        return False
    m = len(a.regions)
    for shift in range(m):
        if all(b.regions[(j + shift) % m] == a.regions[j] for j in range(m)):
            order = [(j + shift) % m for j in range(m)]
            if np.max(np.abs(a.crossings - b.crossings[order])) <= 1e-5 * width:
                return True
    return False


def _placed(event: Event, position: int) -> Event:
    return Event(event.kind, event.orbit, event.value, event.detail, event.piece, event.seeds, position)


def _passes(a: np.ndarray, b: np.ndarray, target: np.ndarray) -> bool:
    """Whether the step from ``a`` to ``b`` passes through ``target`` (a branch closing on itself)."""
    d = b - a
    length = float(d @ d)
    if length == 0:
        return False
    theta = float((target - a) @ d) / length
    if not 0.0 <= theta <= 1.0:
        return False
    miss = np.linalg.norm(a + theta * d - target)
    return bool(miss <= 0.15 * math.sqrt(length))


def _distance_to(stepper: _Stepper, bound: float) -> Callable[[Point], float]:
    """The test function p − bound (the end of the interval)."""
    def value_of(q: Point) -> float:
        return stepper.yv(q)[1] - bound
    return value_of


def _validity_of(stepper: _Stepper, component: int) -> Callable[[Point], float]:
    """The test function of one validity component (a margin, a crossing rate, a flight time)."""
    def value_of(q: Point) -> float:
        return float(stepper.validity(q)[component])
    return value_of


def _first_invalid(stepper: _Stepper, start: Point, end: Point, ds: float, valid0: np.ndarray, valid1: np.ndarray,
                   settings: TraceSettings) -> tuple[Point, float, int] | None:
    """The first component of the validity vector to reach zero between ``start`` and the step ``ds``: the
    one the linear interpolation puts first, checked (another one already negative at the located point
    crosses earlier and is located in turn)."""
    candidates = np.flatnonzero((valid1 <= 0) & (valid0 > 0))
    if candidates.size == 0:
        return None
    theta = valid0[candidates] / (valid0[candidates] - valid1[candidates])
    c = int(candidates[int(np.argmin(theta))])
    for _ in range(4):
        try:
            p, _, step = _locate(stepper, start, end, ds, _validity_of(stepper, c), settings.location_tolerance)
        except CorrectorFailed:
            return None
        valid = stepper.validity(p)
        earlier = np.flatnonzero((valid <= 0) & (valid0 > 0))
        if earlier.size == 0 or step == 0.0:
            return p, step, c
        end, ds, c = p, step, int(earlier[int(np.argmin(valid[earlier]))])
    return p, step, c


def _events_between(stepper: _Stepper, a: Point, b: Point, ds: float, ta: _Tests, tb: _Tests, piece: int,
                    settings: TraceSettings, depth: int = 0) -> list[Event]:
    """Locate the test-function sign changes between two valid points (``depth``: period doublings from
    a simulated orbit to this branch)."""
    tol = settings.location_tolerance
    out: list[Event] = []
    found: list[tuple[BifurcationKind, Point, str]] = []
    if np.sign(ta.fold) != np.sign(tb.fold):
        _, p, _ = _locate(stepper, a, b, ds, lambda q: float(q.tangent[-1]), tol)
        found.append((BifurcationKind.FOLD, p, "fold of cycles: a real multiplier through +1, the speed turns"))
    elif np.sign(ta.branch) != np.sign(tb.branch):
        _, p, _ = _locate(stepper, a, b, ds, lambda q: stepper.multiplier_test(q, "branch"), tol)
        found.append((BifurcationKind.PITCHFORK, p, "a real multiplier through +1 without a turn: a branch point"))
    if np.sign(ta.doubling) != np.sign(tb.doubling):
        _, p, _ = _locate(stepper, a, b, ds, lambda q: stepper.multiplier_test(q, "doubling"), tol)
        found.append((BifurcationKind.PERIOD_DOUBLING, p, "a real multiplier through -1"))
    if np.sign(ta.torus) != np.sign(tb.torus):
        _, p, _ = _locate(stepper, a, b, ds, lambda q: stepper.multiplier_test(q, "torus"), tol)
        found.append((BifurcationKind.NEIMARK_SACKER, p, "a complex pair through |mu| = 1"))
    asymmetry = _mirror_distance(stepper.analyse(a)[0])
    for kind, p, detail in found:
        orbit, _ = stepper.analyse(p)
        if kind is BifurcationKind.FOLD and asymmetry > 1e-3 * stepper.width \
                and _mirror_distance(orbit) < 0.5 * asymmetry:
            # an asymmetric branch turning on a symmetric orbit: the pitchfork it bifurcates from, seen
            # from its side (its mirror image continues it)
            kind = BifurcationKind.PITCHFORK
            detail = PITCHFORK_TURN
        tangency = float(np.min(np.abs(orbit.crossing_rates))) / (stepper.width * OMEGA_REF)
        if tangency < _TANGENT:
            # within a grazing's own unfolding (a crossing almost tangent, the multipliers swinging
            # through ±1 over the last sliver of the excursion, the speed turning at a nonsmooth fold):
            # part of the grazing
            continue
        mu = orbit.section_multipliers
        if kind is BifurcationKind.NEIMARK_SACKER:
            k = int(np.argmin(np.abs(np.abs(mu) - 1.0)))
            if abs(mu[k].imag) <= 1e-9:
                continue  # a real pair with μ_i μ_j = 1: a neutral saddle, not a bifurcation
            detail += f" at angle {math.degrees(abs(float(np.angle(mu[k])))):.2f} deg"
        seeds: tuple[Seed, ...] = ()
        if kind is BifurcationKind.PITCHFORK and detail != PITCHFORK_TURN:
            if _self_mirror(orbit, stepper.width, 1e-4):  # at a branch point the corrector drifts a little
                detail = "a real multiplier through +1 on a symmetric orbit: symmetry-breaking pitchfork"
                seeds = tuple(replace(s, depth=depth) for s in _branch_seeds(stepper, p, doubled=False)[:1])
            else:
                detail += " (an orbit without the mirror symmetry: not followed)"
        elif kind is BifurcationKind.PERIOD_DOUBLING:
            if 2 * stepper.problem.m > settings.max_segments:
                detail += f" (the doubled orbit has more than {settings.max_segments} segments: not followed)"
            elif depth >= settings.max_doublings:
                detail += f" (a period doubling {depth + 1} levels down the cascade: not followed)"
            else:
                seeds = tuple(replace(s, depth=depth + 1) for s in _branch_seeds(stepper, p, doubled=True))
        out.append(Event(kind, orbit, orbit.parameter, detail, piece, seeds))
    return out


def _branch_seeds(stepper: _Stepper, point: Point, doubled: bool) -> list[Seed]:
    """Seeds of the branch through a branch point (same sequence, both ways) or a period doubling (the
    sequence twice): the null direction of [F_y F_p] not along the old tangent."""
    prob = stepper.problem
    y, value = stepper.yv(point)
    mn = prob.m * prob.n
    if doubled:
        x, t = prob.unpack(y)
        regions = prob.regions * 2
        y_seed = np.concatenate([np.vstack([x, x]).ravel(), np.concatenate([t, t])])
        sub = _Stepper(stepper.family, regions, stepper.settings, stepper.state_scale * 4)
        tau = point.tangent
        old = np.concatenate([tau[:mn], tau[:mn], tau[mn:-1], tau[mn:-1], tau[-1:]])
        old = old / np.linalg.norm(old)
    else:
        regions = prob.regions
        sub = stepper
        y_seed = y
        old = point.tangent
    _, jac = sub.cont.augmented_jacobian(sub.cont.to_z(y_seed, value))
    basis = null_directions(jac, 2)
    new = basis[:, 0] - (basis[:, 0] @ old) * old
    other = basis[:, 1] - (basis[:, 1] @ old) * old
    new = new if np.linalg.norm(new) >= np.linalg.norm(other) else other
    new = new / np.linalg.norm(new)
    new = np.append(new[:-1] * sub.cont.scales, new[-1] * sub.cont.parameter_scale)
    origin = "period doubling" if doubled else "branch point"
    seeds = [Seed(regions, y_seed, value, new, origin)]
    if not doubled:
        seeds.append(Seed(regions, y_seed, value, -new, origin))
    return seeds


def _switch_sequence(stepper: _Stepper, point: Point, component: int, settings: TraceSettings,
                     ) -> tuple[_Stepper, Point, str] | None:
    """At a grazing located on validity component ``component``: the new sequence, its stepper and the
    start point with a tangent into the valid side (None when no sequence continues the orbit: it
    shrinks into the band)."""
    prob = stepper.problem
    y, value = stepper.yv(point)
    x, t = prob.unpack(y)
    m, n, i = prob.m, prob.n, prob.index
    rs = stepper.family.at(value)
    regions = list(prob.regions)
    _, rates = prob.checks(y, value)
    tangent = np.abs(rates) / (stepper.width * OMEGA_REF) < _TANGENT
    if component >= m or np.any(tangent):
        # excursions vanish: a short segment between two tangent crossings goes, its neighbours merge
        short = [j for j in range(m) if tangent[j] and tangent[(j + 1) % m]
                 and abs(t[j]) <= abs(t[j - 1]) and abs(t[j]) <= abs(t[(j + 1) % m])]
        if not short:
            c = (component - m) % m
            short = [c if abs(t[c]) <= abs(t[c - 1]) else (c - 1) % m]
        drop = set(short) | {(j + 1) % m for j in short}
        if len(drop) >= m - 1:
            return None
        keep = [j for j in range(m) if j not in drop]
        new_t = np.array([float(t[j]) for j in keep])
        for j in short:
            merged = (j - 1) % m
            while merged in drop:
                merged = (merged - 1) % m
            new_t[keep.index(merged)] += float(t[j] + t[(j + 1) % m])
        new_regions = [regions[j] for j in keep]
        new_x = x[keep]
        detail = (f"the excursion{'s' if len(short) > 1 else ''} of segment{'s' if len(short) > 1 else ''} "
                  f"{', '.join(str(j) for j in short)} ({', '.join(regions[j].name for j in short)}) vanish"
                  f"{'' if len(short) > 1 else 'es'}: {letters(regions)} -> {letters(new_regions)}")
        split = None
    else:
        # an interior extremum of segment k touches an edge: split the segment there
        k = component
        flow = rs.flows[regions[k]]
        taus, values = interior_extrema(flow, x[k], i, float(t[k]))
        if taus.size == 0:
            return None
        lo, hi = prob.bounds(rs, regions[k])
        j = int(np.argmin(np.minimum(values - lo, hi - values)))
        tau = float(taus[j])
        beyond = Region(int(regions[k]) + (1 if hi - values[j] < values[j] - lo else -1))
        mid, _ = flow.flow(x[k], tau)
        mid[i] = rs.edge(regions[k], beyond)
        new_regions = regions[:k + 1] + [beyond, regions[k]] + regions[k + 1:]
        new_x = np.vstack([x[:k + 1], mid, mid, x[k + 1:]])
        new_t = np.concatenate([t[:k], [tau, 0.0, float(t[k]) - tau], t[k + 1:]])
        split = (k, flow.field(mid))
        detail = f"segment {k} ({regions[k].name}) touches the edge: {letters(regions)} -> {letters(new_regions)}"
    try:
        new_stepper = _Stepper(stepper.family, tuple(new_regions), settings, stepper.state_scale * 4)
    except OrbitError:
        return None
    y_new = new_stepper.problem.pack(new_x, new_t)
    z = new_stepper.cont.to_z(y_new, value)
    if split is not None:
        # the grazing point is where the new sequence's true branch (the new segment's time growing from
        # zero as x(τ* ∓ t/2)) crosses a spurious one (the overshooting old orbit cut at an edge root,
        # time zero): start along the true direction
        k, f = split
        mm = new_stepper.problem.m
        d = np.zeros(mm * n + mm + 1)
        d[(k + 1) * n:(k + 2) * n] = -0.5 * f
        d[(k + 2) * n:(k + 3) * n] = 0.5 * f
        d[mm * n + k] = -0.5
        d[mm * n + k + 1] = 1.0
        d[mm * n + k + 2] = -0.5
        scaled = np.append(d[:-1] / new_stepper.cont.scales, 0.0)
        return new_stepper, Point(z, scaled / np.linalg.norm(scaled), 0), detail
    try:
        _, jac = new_stepper.cont.augmented_jacobian(z)
    except CorrectorFailed:
        return None
    direction = tangent_of(jac, None)
    return new_stepper, Point(z, _valid_side(new_stepper, Point(z, direction, 0)) * direction, 0), detail


def _valid_side(stepper: _Stepper, start: Point) -> float:
    """+1 or −1: the orientation of ``start``'s tangent along which the orbit is valid."""
    best, best_sign = -math.inf, 1.0
    for sign in (1.0, -1.0):
        try:
            p = stepper.cont.point_at(Point(start.z, sign * start.tangent, 0), 1e-3)
        except CorrectorFailed:
            continue
        worst = float(np.min(stepper.validity(p)))
        if worst > best:
            best, best_sign = worst, sign
    return best_sign


def _same_orbit_on(regions: tuple[Region, ...], target_regions: tuple[Region, ...], target_z: np.ndarray,
                   n: int) -> list[np.ndarray]:
    """``target_z`` rearranged into the layout of ``regions`` for every rotation that maps the target's
    sequence onto it (empty if none does)."""
    m = len(regions)
    if len(target_regions) != m:
        return []
    out = []
    for shift in range(m):
        if all(target_regions[(j + shift) % m] == regions[j] for j in range(m)):
            order = [(j + shift) % m for j in range(m)]
            states = target_z[:m * n].reshape(m, n)[order].ravel()
            times = target_z[m * n:m * n + m][order]
            out.append(np.concatenate([states, times, target_z[-1:]]))
    return out
