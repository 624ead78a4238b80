"""Every branch of periodic orbits of a fin over a parameter interval, found without hints: starting
orbits from simulations (deduplicated against the branches already followed and their mirror images),
each branch followed both ways, the branches that bifurcate followed in turn; then the branches split
where the parameter turns, the orbits solved at the requested values, and the boundary equilibria."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.optimize import brentq

from flutter_ros.integrate.base import PiecewiseDenseOutput
from flutter_ros.integrate.exact import ExactStepper
from flutter_ros.model.config import FinConfig
from flutter_ros.model.freeplay import Region
from flutter_ros.studies.flutter import FlutterError, flutter_point
from flutter_ros.studies.orbits.problem import SPEED, FinFamily, OrbitError
from flutter_ros.studies.orbits.records import (
    Bifurcation,
    BifurcationKind,
    Branch,
    BranchPoint,
    Orbit,
    OrbitNotConverged,
)
from flutter_ros.studies.orbits.shooting import ShootingProblem
from flutter_ros.studies.orbits.starts import Start, StartSettings, final_states, simulated_starts, start_from_state
from flutter_ros.studies.orbits.tracing import OMEGA_REF, Event, Seed, Trace, TraceSettings, trace_branch, turns

__all__ = ["DiagramSettings", "Diagram", "Row", "bifurcation_diagram", "mirror_orbit"]


@dataclass(frozen=True)
class DiagramSettings:
    """How a diagram is searched.

    Attributes
    ----------
    starts : StartSettings
        The simulated starts.
    max_steps : int
        Continuation steps per branch and direction.
    max_segments : int
        Longest region sequence followed: a period doubling beyond it is recorded, a simulated orbit with more
        segments is reported (``not_followed``) with its multipliers, not continued.
    max_doublings : int
        Levels of a period-doubling cascade followed (deeper doublings are recorded only).
    max_curves : int
        Most solution curves followed.
    parameter_scale : float, optional
        The parameter's unit in the arclength norm (default 1 for the speed, a twentieth of the
        interval otherwise).
    check_states : tuple of (α, β) pairs
        Initial angles [rad] of the check runs (as long as the starts' transient) at every requested speed
        (a speed continuation): a run that ends on no stable orbit found starts a branch. Empty: no check.
    """

    starts: StartSettings = field(default_factory=StartSettings)
    max_steps: int = 1500
    max_segments: int = 16
    max_doublings: int = 1
    max_curves: int = 60
    parameter_scale: float | None = None
    check_states: tuple[tuple[float, float], ...] = ((0.0, math.radians(0.1)), (math.radians(0.3), math.radians(0.1)))


@dataclass(frozen=True, eq=False)
class Row:
    """A branch's orbit at one requested parameter value.

    Attributes
    ----------
    branch : int
        Branch number.
    value : float
        The requested value (the speed, or the parameter in configuration units).
    orbit : Orbit
        The orbit solved at exactly that value.
    """

    branch: int
    value: float
    orbit: Orbit


@dataclass(frozen=True, eq=False)
class Diagram:
    """The periodic orbits of a fin over a parameter interval.

    Attributes
    ----------
    parameter : str
        ``speed`` or the dotted configuration field continued.
    speed : float
        The fixed speed of a parameter continuation (NaN for a speed continuation).
    values : ndarray
        The requested parameter values.
    branches : tuple of Branch
        Every branch, split where the parameter turns.
    bifurcations : tuple of Bifurcation
        The special points.
    rows : tuple of Row
        Each branch's orbit at each requested value it spans.
    starts : tuple of Start
        The simulated starts and what each gave.
    flutter_speed : float
        The linear flutter speed V_F (NaN when none up to V = 1000 or not a speed continuation).
    elapsed : float
        Wall time of the computation [s].
    index : int
        Index of the freeplay coordinate (β) in the state.
    """

    parameter: str
    speed: float
    values: np.ndarray
    branches: tuple[Branch, ...]
    bifurcations: tuple[Bifurcation, ...]
    rows: tuple[Row, ...]
    starts: tuple[Start, ...]
    flutter_speed: float
    elapsed: float
    index: int = 1


@dataclass(eq=False)
class _Curve:
    """One solution curve: its orbits in order, the events on it, how it ends at both sides."""

    orbits: list[Orbit]
    events: list[tuple[Event, int]]
    start: str
    end: str
    mirror_of: int = -1
    symmetric: bool = False


def mirror_orbit(orbit: Orbit) -> Orbit:
    """The image of an orbit under x → −x (the fin with a centred band and no offset is symmetric under it):
    regions above and below swapped, states negated; times, multipliers and margins unchanged."""
    swap = {Region.ABOVE: Region.BELOW, Region.BELOW: Region.ABOVE, Region.INSIDE: Region.INSIDE,
            Region.LINEAR: Region.LINEAR}
    extrema = orbit.extrema_beta.copy()
    if extrema.size:
        extrema[:, 1] = -extrema[:, 1]
    return replace(orbit, regions=tuple(swap[r] for r in orbit.regions), crossings=-orbit.crossings,
                   extrema_beta=extrema)


def _symmetric(family: FinFamily, values: Sequence[float]) -> bool:
    """Whether x → −x maps the fin onto itself at these parameter values."""
    for v in values:
        rs = family.at(float(v))
        above, below = rs.flows.get(Region.ABOVE), rs.flows.get(Region.BELOW)
        if above is None or below is None or rs.upper != -rs.lower:
            return False
        if not (np.array_equal(above.a, below.a) and np.allclose(above.b, -below.b, rtol=1e-14, atol=0.0)):
            return False
    return True


def _rotations(regions: tuple[Region, ...], target: tuple[Region, ...]) -> list[int]:
    m = len(regions)
    if len(target) != m:
        return []
    return [s for s in range(m) if all(target[(j + s) % m] == regions[j] for j in range(m))]


def _same(a: Orbit, b: Orbit, width: float) -> bool:
    """Whether two orbits at the same parameter are one orbit (up to the choice of first crossing)."""
    if abs(a.parameter - b.parameter) > 1e-9 * max(1.0, abs(a.parameter)):
        return False
    for shift in _rotations(a.regions, b.regions):
        order = [(j + shift) % len(a.regions) for j in range(len(a.regions))]
        if np.max(np.abs(a.crossings - b.crossings[order])) <= 1e-5 * width \
                and np.max(np.abs(a.times - b.times[order])) <= 1e-6:
            return True
    return False


def _on_curve(family: FinFamily, curve: _Curve, orbit: Orbit, width: float) -> bool:
    """Whether ``orbit`` lies on ``curve``: Newton at its parameter from each bracketing pair of the
    curve's points with a matching sequence, compared."""
    value = orbit.parameter
    pts = curve.orbits
    tol = 1e-6 * max(1.0, abs(value))
    for a, b in zip(pts[:-1], pts[1:]):
        if a.regions != b.regions or (min(a.parameter, b.parameter) > value + tol
                                      or max(a.parameter, b.parameter) < value - tol):
            continue
        if not _rotations(a.regions, orbit.regions):
            continue
        candidate = _solve_between(family, a, b, value)
        if candidate is not None and _same(candidate, orbit, width):
            return True
    return False


def _solve_between(family: FinFamily, a: Orbit, b: Orbit, value: float) -> Orbit | None:
    """The orbit at ``value`` by Newton from the interpolation of two neighbouring points of a branch."""
    prob = ShootingProblem(family, a.regions)
    span = b.parameter - a.parameter
    w = 0.5 if span == 0 else (value - a.parameter) / span
    guesses = [(1 - w) * prob.pack(a.crossings, a.times) + w * prob.pack(b.crossings, b.times)]
    guesses += [prob.pack(a.crossings, a.times), prob.pack(b.crossings, b.times)]
    for y0 in guesses:
        try:
            y, residual, iterations = prob.solve(y0, value)
        except (OrbitNotConverged, OrbitError):
            continue
        orbit = prob.orbit(y, value, residual=residual, iterations=iterations)
        if orbit.valid:
            return orbit
    return None


def _curve_from(traces: Sequence[Trace], reverse_first: bool) -> tuple[list[Orbit], list[tuple[Event, int]]]:
    """The orbits of one or two traces in order along the curve, and each event with its index there."""
    orbits: list[Orbit] = []
    events: list[tuple[Event, int]] = []
    for n_trace, trace in enumerate(traces):
        flat: list[Orbit] = []
        offsets = []
        for piece in trace.pieces:
            offsets.append(len(flat))
            flat.extend(piece.orbits)
        placed = [(e, offsets[e.piece] + max(e.position, 0)) for e in trace.events]
        if n_trace == 0 and reverse_first:
            size = len(flat)
            flat = flat[::-1]
            placed = [(e, size - 1 - k) for e, k in placed]
            orbits = flat
            events = placed
        else:
            base = len(orbits)
            skip = 1 if orbits else 0  # the shared seed point
            orbits.extend(flat[skip:])
            events.extend((e, base + k - skip) for e, k in placed)
    return orbits, events


def _split(orbits: list[Orbit]) -> list[tuple[int, int]]:
    """(first, last) index ranges along which the parameter is monotonic (turning points shared)."""
    if len(orbits) < 2:
        return [(0, len(orbits) - 1)]
    params = np.array([o.parameter for o in orbits])
    ranges = []
    start = 0
    direction = 0.0
    for k in range(1, len(params)):
        step = params[k] - params[k - 1]
        if step == 0:
            continue
        s = math.copysign(1.0, step)
        if direction == 0:
            direction = s
        elif s != direction:
            ranges.append((start, k - 1))
            start = k - 1
            direction = s
    ranges.append((start, len(params) - 1))
    return ranges


def _boundary_equilibria(family: FinFamily, low: float, high: float) -> list[tuple[float, Region]]:
    """Parameter values where an outer region's equilibrium x* = −A⁻¹ b reaches the band edge."""
    grid = np.linspace(low, high, 97)
    out = []
    for region in (Region.ABOVE, Region.BELOW):
        def gap(v: float, region: Region = region) -> float:
            rs = family.at(v)
            flow = rs.flows[region]
            beta = float(-np.linalg.solve(flow.a, flow.b)[family.index])
            return beta - (rs.upper if region == Region.ABOVE else rs.lower)

        try:
            values = [gap(float(v)) for v in grid]
        except (np.linalg.LinAlgError, OrbitError):
            continue
        for k in range(len(grid) - 1):
            if values[k] == 0.0:
                out.append((float(grid[k]), region))
            elif values[k] * values[k + 1] < 0:
                out.append((float(brentq(gap, float(grid[k]), float(grid[k + 1]), xtol=1e-12)), region))
    return out


def bifurcation_diagram(config: FinConfig, values: Sequence[float] | np.ndarray, *, parameter: str = SPEED,
                        speed: float | None = None, settings: DiagramSettings | None = None,
                        progress: Callable[[str, int, int], None] | None = None,
                        threads: int | None = None) -> Diagram:
    """Every branch of periodic orbits over the interval of ``values``, with its bifurcations.

    Parameters
    ----------
    config : FinConfig
        The fin (validated: an invalid configuration is refused before anything is computed).
    values : sequence of float
        The requested parameter values (speeds V = U∞/(ω0 L), or the parameter in configuration units);
        the interval searched is [min, max] (for a speed continuation up to the linear flutter speed when
        it lies just above).
    parameter : str
        ``speed`` or a dotted numeric configuration field.
    speed : float, optional
        The fixed speed of a parameter continuation.
    settings : DiagramSettings
        Starts, budgets.
    progress : callable, optional
        ``progress(stage, done, total)`` as the work goes (stages ``simulate``, ``branches``, ``rows``).
    threads : int, optional
        Threads of the simulations.

    Raises
    ------
    OrbitError
        Invalid values, parameter or configuration.
    """
    clock = time.perf_counter()
    settings = settings or DiagramSettings()
    values_arr = np.asarray(values, dtype=float).ravel()
    if values_arr.size == 0 or not np.all(np.isfinite(values_arr)):
        raise OrbitError("the requested values must be a non-empty list of finite numbers")
    family = FinFamily(config, parameter, speed=speed)
    low, high = float(values_arr.min()), float(values_arr.max())
    if parameter == SPEED and low < 0:
        raise OrbitError(f"speeds must be >= 0, got {low}")
    for v in (low, high):
        family.at(v)
    notify = progress or (lambda stage, done, total: None)
    flutter_speed = math.nan
    trace_high = high
    if parameter == SPEED:
        try:
            flutter_speed = flutter_point(family.system).speed
        except FlutterError:
            flutter_speed = math.nan
        if math.isfinite(flutter_speed) and high < flutter_speed <= high + 0.05 * max(high - low, 1.0):
            trace_high = flutter_speed * (1 - 1e-9)
    span = max(high - low, 1e-12)
    scale = settings.parameter_scale or (1.0 if parameter == SPEED else span / 20.0)
    trace_settings = TraceSettings(low=low, high=trace_high, max_steps=settings.max_steps, parameter_scale=scale,
                                   max_segments=settings.max_segments, max_doublings=settings.max_doublings)
    width = 0.5 * (family.at(low).upper - family.at(low).lower) or 1e-3

    notify("simulate", 0, 1)
    seed_values = np.linspace(low, high, max(settings.starts.speeds, 1)) if high > low else np.array([low])
    starts = simulated_starts(family, seed_values, settings.starts, threads=threads) if parameter == SPEED else \
        _parameter_starts(family, seed_values, settings.starts, threads)
    notify("simulate", 1, 1)
    search = _Search(family, trace_settings, settings, width, _symmetric(family, [low, high]), notify)
    starts = [_limited(s, settings.max_segments) for s in starts]
    search.follow([_seed_of(s) for s in starts if s.outcome == "orbit"])
    if parameter == SPEED and settings.check_states:
        starts.extend(search.check(values_arr, threads))
    return _assemble(family, parameter, speed, values_arr, search, starts, flutter_speed, low, high, notify,
                     clock)


def _limited(start: Start, max_segments: int) -> Start:
    """A start whose orbit has more segments than are followed: kept (with its orbit), marked not followed."""
    if start.orbit is not None and len(start.orbit.regions) > max_segments:
        return replace(start, outcome="not_followed",
                       message=f"an orbit of {len(start.orbit.regions)} segments (more than {max_segments} are "
                       "not followed)")
    return start


def _seed_of(start: Start) -> Seed:
    assert start.orbit is not None
    o = start.orbit
    return Seed(o.regions, np.concatenate([o.crossings.ravel(), o.times]), o.parameter, None,
                f"simulation at {start.speed:g}")


class _Search:
    """The curves found so far, the queue of seeds, and the rows of each branch (computed once)."""

    def __init__(self, family: FinFamily, trace: TraceSettings, settings: DiagramSettings, width: float,
                 symmetric: bool, notify: Callable[[str, int, int], None]) -> None:
        self.family = family
        self.trace = trace
        self.settings = settings
        self.width = width
        self.symmetric = symmetric
        self.notify = notify
        self.curves: list[_Curve] = []
        #: period doublings already joined by a doubled branch: (parameter, sequence) of the orbit doubled
        self.joined: list[tuple[float, tuple[Region, ...]]] = []
        self._rows: dict[tuple[int, int, int], list[tuple[float, Orbit]]] = {}
        self._ranges: dict[int, list[tuple[int, int]]] = {}
        self.done = 0

    def known(self, orbit: Orbit) -> bool:
        """Whether the orbit (or its mirror image) lies on a curve already followed."""
        if any(_on_curve(self.family, c, orbit, self.width) for c in self.curves):
            return True
        return self.symmetric and any(_on_curve(self.family, c, mirror_orbit(orbit), self.width) for c in self.curves)

    def follow(self, queue: list[Seed]) -> None:
        """Follow every seed of ``queue`` not on a known curve, and the seeds their bifurcations give."""
        family, trace = self.family, self.trace
        while queue and len(self.curves) < self.settings.max_curves:
            seed = queue.pop(0)
            if seed.origin == "period doubling" and any(
                    abs(v - seed.value) <= 1e-6 * max(1.0, abs(v)) and _rotations(r, seed.regions)
                    for v, r in self.joined):
                continue
            probe = _probe(family, seed, trace)
            if probe is None or self.known(probe):
                continue
            forward = trace_branch(family, seed, trace, 1.0)
            if seed.direction is not None and seed.origin != "period doubling":
                # off a symmetry-breaking pitchfork: the other way is the mirror image
                orbits, events = _curve_from([forward], reverse_first=False)
                curve = _Curve(orbits, events, "pitchfork", forward.end)
            elif seed.origin == "period doubling":
                # both ways from a period doubling is one doubled orbit shifted by half its period
                self.joined.append((seed.value, seed.regions))
                if forward.end == "period_doubling":
                    last = forward.pieces[-1].orbits[-1]
                    self.joined.append((last.parameter, last.regions))
                orbits, events = _curve_from([forward], reverse_first=False)
                curve = _Curve(orbits, events, "period_doubling", forward.end)
            elif forward.end != "closed":
                backward = trace_branch(family, seed, trace, -1.0)
                orbits, events = _curve_from([backward, forward], reverse_first=True)
                curve = _Curve(orbits, events, backward.end, forward.end)
            else:
                orbits, events = _curve_from([forward], reverse_first=False)
                curve = _Curve(orbits, events, "closed", "closed")
            self.curves.append(curve)
            if self.symmetric:
                image = mirror_orbit(curve.orbits[len(curve.orbits) // 2])
                curve.symmetric = _on_curve(family, curve, image, self.width)
                if not curve.symmetric:
                    self.curves.append(_Curve([mirror_orbit(o) for o in curve.orbits],
                                              [(_mirror_event(e), k) for e, k in curve.events], curve.start,
                                              curve.end, mirror_of=len(self.curves) - 1))
            for event, _ in curve.events:
                queue.extend(event.seeds)
            self.done += 1
            self.notify("branches", self.done, self.done + len(queue))

    def rows(self, c: int, first: int, last: int, values: np.ndarray) -> list[tuple[float, Orbit]]:
        """The orbits of curve ``c`` between its points ``first`` and ``last`` at the requested values."""
        key = (c, first, last)
        if key not in self._rows:
            self._rows[key] = _rows_of(self.family, self.curves[c].orbits[first:last + 1], values)
        return self._rows[key]

    def stable_at(self, value: float, values: np.ndarray) -> list[Orbit]:
        """The stable orbits of every curve at a requested value."""
        out = []
        for c in range(len(self.curves)):
            for first, last in self.ranges(c):
                out += [o for v, o in self.rows(c, first, last, values) if v == value and o.stable]
        return out

    def ranges(self, c: int) -> list[tuple[int, int]]:
        """The branches of curve ``c``: its point ranges along which the parameter is monotonic (cached)."""
        if c not in self._ranges:
            self._ranges[c] = _split(self.curves[c].orbits)
        return self._ranges[c]

    def check(self, values: np.ndarray, threads: int | None) -> list[Start]:
        """Simulations at every requested speed from the check states: a final state on no stable orbit found
        so far starts a new branch (followed at once, so that later speeds see it)."""
        settings = replace(self.settings.starts, initial_states=self.settings.check_states)
        finals = final_states(self.family, values, settings, threads)
        out = []
        for n_done, (speed, x0, state) in enumerate(finals):
            self.notify("check", n_done, len(finals))
            if state is None:
                continue
            stable = self.stable_at(speed, values)
            if _on_orbits(self.family, speed, state, stable, self.width):
                continue
            start = _limited(start_from_state(self.family, speed, state, settings, initial_state=x0),
                             self.settings.max_segments)
            out.append(replace(start, message=(start.message + "; " if start.message else "") + "check run"))
            if start.outcome == "orbit" and start.orbit is not None and not self.known(start.orbit):
                self.follow([_seed_of(start)])
        self.notify("check", len(finals), len(finals))
        return out


def _on_orbits(family: FinFamily, speed: float, state: np.ndarray, orbits: list[Orbit], width: float) -> bool:
    """Whether a simulated state lies on one of ``orbits``: its next edge crossing (the exact stepper) against
    their crossings on the same edge in the same direction."""
    if not orbits:
        return False
    stepper = ExactStepper(family.config, speed, system=family.system)
    stepper.set_state(np.asarray(state, dtype=float), 0.0)
    crossing = None
    for _ in range(400):
        stepper.step(0.01)
        if stepper.diverged:
            return False
        dense = stepper.dense_output()
        if isinstance(dense, PiecewiseDenseOutput) and len(dense.pieces) > 1:
            crossing = np.asarray(dense.pieces[1](float(dense.breaks[1])), dtype=float)
            break
    if crossing is None:
        return False
    i, n = family.index, family.n_state // 2
    scale = np.concatenate([np.full(n, width), np.full(n, width * OMEGA_REF)])
    for o in orbits:
        same = (np.abs(o.crossings[:, i] - crossing[i]) <= 1e-12 * width) & \
            (np.sign(o.crossings[:, n + i]) == np.sign(crossing[n + i]))
        if np.any(same) and float(np.min(np.max(np.abs(o.crossings[same] - crossing) / scale, axis=1))) < 1e-3:
            return True
    return False


def _probe(family: FinFamily, seed: Seed, settings: TraceSettings) -> Orbit | None:
    """An orbit of the seed's branch off its start: the seed's own orbit, or for a branch switch the first
    point along its direction (at the bifurcation itself the old branch and the new one meet)."""
    if seed.direction is None:
        return ShootingProblem(family, seed.regions).orbit(seed.y, seed.value, alpha=False)
    trial = trace_branch(family, seed, replace(settings, max_steps=2), 1.0)
    orbits = [o for piece in trial.pieces for o in piece.orbits]
    return orbits[-1] if len(orbits) > 1 else None


def _mirror_event(event: Event) -> Event:
    return replace(event, orbit=None if event.orbit is None else mirror_orbit(event.orbit), seeds=())


def _parameter_starts(family: FinFamily, values: np.ndarray, settings: StartSettings,
                      threads: int | None) -> list[Start]:
    """Simulated starts of a parameter continuation: one speed, the configuration at each value."""
    out: list[Start] = []
    for v in values:
        sub = FinFamily(family.config.replace_dotted(**{family.parameter: float(v)}))
        speed = float(family.fixed_speed)  # type: ignore[arg-type]
        for start in simulated_starts(sub, np.array([speed]), settings, threads=threads):
            orbit = None if start.orbit is None else replace(start.orbit, parameter=float(v))
            out.append(replace(start, orbit=orbit))
    return out


def _assemble(family: FinFamily, parameter: str, speed: float | None, values: np.ndarray, search: _Search,
              starts: list[Start], flutter_speed: float, low: float, high: float,
              notify: Callable[[str, int, int], None], clock: float) -> Diagram:
    """Branches (split where the parameter turns), bifurcations on them, rows at the requested values."""
    curves = search.curves
    branches: list[Branch] = []
    bifurcations: list[Bifurcation] = []
    curve_branches: list[list[tuple[int, int, int]]] = []
    rows: list[Row] = []
    for c, curve in enumerate(curves):
        spans = []
        ranges = search.ranges(c)
        for r, (first, last) in enumerate(ranges):
            pts = curve.orbits[first:last + 1]
            start = curve.start if r == 0 else "fold"
            end = curve.end if r == len(ranges) - 1 else "fold"
            spans.append((len(branches), first, last))
            rows += [Row(len(branches), v, o) for v, o in search.rows(c, first, last, values)]
            branches.append(Branch(len(branches), tuple(BranchPoint(o, float(k)) for k, o in enumerate(pts)),
                                   start, end, curve=c))
        curve_branches.append(spans)
        notify("rows", c + 1, len(curves))
    # mirror partners, branch by branch
    for c, curve in enumerate(curves):
        if curve.mirror_of >= 0:
            for (image, _, _), (original, _, _) in zip(curve_branches[c], curve_branches[curve.mirror_of]):
                branches[image] = replace(branches[image], mirror=original)
                branches[original] = replace(branches[original], mirror=image)
    for c, curve in enumerate(curves):
        for event, k in curve.events:
            owner = [i for i, first, last in curve_branches[c] if first <= k <= last] or \
                [i for i, first, last in curve_branches[c] if first <= k <= last + 1]
            branch = owner[0] if owner else curve_branches[c][0][0]
            other = -1
            if turns(event) or event.kind is BifurcationKind.GRAZING and len(owner) > 1:
                other = owner[1] if len(owner) > 1 else -1
            if turns(event):
                ends = [i for i, first, last in curve_branches[c] if last == k or first == k]
                if len(ends) >= 2:
                    branch, other = ends[0], ends[1]
            if event.kind is BifurcationKind.FLUTTER:
                continue
            orbit = event.orbit
            bifurcations.append(Bifurcation(event.kind, orbit.speed if orbit is not None else math.nan,
                                            event.value, branch, other, orbit, event.detail))
    if parameter == SPEED and math.isfinite(flutter_speed):
        for br in branches:
            if br.end == "flutter" or br.start == "flutter":
                end_orbit = br.points[-1].orbit if br.end == "flutter" else br.points[0].orbit
                bifurcations.append(Bifurcation(BifurcationKind.FLUTTER, flutter_speed, flutter_speed, br.index, -1,
                                                end_orbit, "the amplitude grows without bound at the linear flutter "
                                                "speed"))
    for value, region in _boundary_equilibria(family, low, high):
        rs = family.at(value)
        bifurcations.append(Bifurcation(BifurcationKind.BOUNDARY_EQUILIBRIUM, rs.speed, value, -1, -1, None,
                                        f"the equilibrium of region {region.name} reaches its edge"))
    bifurcations.sort(key=lambda b: (b.parameter, b.branch))
    return Diagram(parameter=parameter, speed=math.nan if speed is None else float(speed), values=values,
                   branches=tuple(branches), bifurcations=tuple(bifurcations), rows=tuple(rows),
                   starts=tuple(starts), flutter_speed=flutter_speed, elapsed=time.perf_counter() - clock,
                   index=family.index)


def _rows_of(family: FinFamily, pts: list[Orbit], values: np.ndarray) -> list[tuple[float, Orbit]]:
    """A branch's orbit solved at each requested value it spans (an end located on a requested value to
    within the location tolerance counts as spanning it)."""
    if not pts:
        return []
    lo, hi = min(o.parameter for o in pts), max(o.parameter for o in pts)
    out: list[tuple[float, Orbit]] = []
    for value in values:
        tol = 1e-6 * max(1.0, abs(float(value)))
        if not lo - tol <= value <= hi + tol:
            continue
        found = None
        for a, c in zip(pts[:-1], pts[1:]):
            if a.regions == c.regions and a.parameter != c.parameter \
                    and min(a.parameter, c.parameter) - tol <= value <= max(a.parameter, c.parameter) + tol:
                found = _solve_between(family, a, c, float(value))
                if found is not None:
                    break
        if found is not None:
            out.append((float(value), found))
    return out
