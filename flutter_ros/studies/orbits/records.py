"""Typed records of the periodic-orbit study: an orbit, a special point, a branch (frozen dataclasses)."""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np

from flutter_ros.model.freeplay import Region

__all__ = ["Orbit", "BifurcationKind", "Bifurcation", "Branch", "BranchPoint", "OrbitNotConverged"]


class OrbitNotConverged(RuntimeError):
    """Newton's method did not reach the tolerance: the residual it reached is kept.

    Parameters
    ----------
    message : str
        Why.
    residual : float
        Max-norm of the orbit equations at the last iterate (scaled: states by the band half width).
    iterations : int
        Newton iterations taken.
    """

    def __init__(self, message: str, residual: float, iterations: int) -> None:
        super().__init__(message)
        self.residual = residual
        self.iterations = iterations


@dataclass(frozen=True, eq=False)
class Orbit:
    """A periodic orbit of the piecewise-linear fin as m segments between crossings of the band edges.

    Segment k starts on an edge at ``crossings[k]``, stays ``times[k]`` in ``regions[k]`` and ends on the
    next edge at ``crossings[k + 1]`` (cyclically).

    Attributes
    ----------
    parameter : float
        Value of the continuation parameter (the speed, or a dotted field in configuration units).
    speed : float
        Non-dimensional speed V = U∞/(ω0 L).
    regions : tuple of Region
        Region of each segment.
    crossings : ndarray, shape (m, n)
        State at the start of each segment [rad, rad per unit ω0·t].
    times : ndarray, shape (m,)
        Flight time of each segment [units of ω0·t].
    residual : float
        Max-norm of the orbit equations after Newton (states scaled by the band half width).
    iterations : int
        Newton iterations taken.
    monodromy : ndarray, shape (n, n)
        ∏ S_k e^{A_k t_k} from the first crossing (saltation matrices S_k at the crossings).
    multipliers : ndarray of complex, shape (n,)
        Eigenvalues of the monodromy, largest modulus first (the trivial one included).
    section_multipliers : ndarray of complex, shape (n − 1,)
        The non-trivial multipliers: eigenvalues of the Poincaré map on the edge at the first crossing.
    margins : ndarray, shape (m,)
        Least distance of each segment's interior from the edges that end its region [rad] (> 0: the
        segment stays in its region; 0 at a grazing).
    crossing_rates : ndarray, shape (m,)
        β' at each crossing, signed so that > 0 is the crossing direction the sequence needs.
    amplitude_beta, amplitude_alpha : float
        max |β| and max |α| over the orbit [rad] (β about 0, not about the band centre); max |α| is NaN on
        the continuation's own points (it is computed for the orbits solved at the requested values).
    extrema_beta : ndarray, shape (k, 2)
        Interior extrema of β: (time from the first crossing [ω0·t], β [rad]).
    """

    parameter: float
    speed: float
    regions: tuple[Region, ...]
    crossings: np.ndarray
    times: np.ndarray
    residual: float
    iterations: int
    monodromy: np.ndarray
    multipliers: np.ndarray
    section_multipliers: np.ndarray
    margins: np.ndarray
    crossing_rates: np.ndarray
    amplitude_beta: float
    amplitude_alpha: float
    extrema_beta: np.ndarray = field(repr=False)

    @property
    def period(self) -> float:
        """T = Σ t_k [units of ω0·t]."""
        return float(np.sum(self.times))

    @property
    def frequency(self) -> float:
        """1/T [cycles per unit ω0·t]."""
        return 1.0 / self.period

    @property
    def stable(self) -> bool:
        """Every non-trivial multiplier inside the unit circle."""
        return bool(np.all(np.abs(self.section_multipliers) < 1.0))

    @property
    def valid(self) -> bool:
        """Every segment stays in its region and every crossing goes the way the sequence says."""
        return bool(np.all(self.margins > 0) and np.all(self.crossing_rates > 0) and np.all(self.times > 0))

    @property
    def trivial_multiplier(self) -> complex:
        """The multiplier of the flow direction: the eigenvalue of the monodromy nearest 1 (accuracy
        indicator: 1 exactly in exact arithmetic)."""
        k = int(np.argmin(np.abs(self.multipliers - 1.0)))
        return complex(self.multipliers[k])

    @property
    def unstable_dimension(self) -> int:
        """Non-trivial multipliers outside the unit circle."""
        return int(np.sum(np.abs(self.section_multipliers) > 1.0))

    @property
    def sequence(self) -> str:
        """The region sequence as text: ``A`` above the band, ``I`` inside, ``B`` below (``AIBI``)."""
        return "".join(_LETTER[r] for r in self.regions)

    def largest_multiplier(self) -> complex:
        """The non-trivial multiplier of largest modulus."""
        k = int(np.argmax(np.abs(self.section_multipliers)))
        return complex(self.section_multipliers[k])


_LETTER = {Region.ABOVE: "A", Region.INSIDE: "I", Region.BELOW: "B", Region.LINEAR: "L"}


class BifurcationKind(str, enum.Enum):
    """What happens at a special point of a branch."""

    FOLD = "fold"
    PERIOD_DOUBLING = "period_doubling"
    NEIMARK_SACKER = "neimark_sacker"
    PITCHFORK = "pitchfork"
    GRAZING = "grazing"
    BOUNDARY_EQUILIBRIUM = "boundary_equilibrium"
    FLUTTER = "flutter"
    SHRINK = "shrink"


@dataclass(frozen=True, eq=False)
class Bifurcation:
    """A special point located on a branch.

    Attributes
    ----------
    kind : BifurcationKind
        Fold, period doubling, Neimark–Sacker, pitchfork (symmetry breaking), grazing, boundary
        equilibrium, flutter (the branch's end at the linear flutter speed) or shrink (its end where the
        orbit shrinks onto the band edge).
    speed : float
        Speed V of the point.
    parameter : float
        Parameter value of the point.
    branch : int
        Branch it lies on.
    other_branch : int
        The branch it connects to (−1: none).
    orbit : Orbit or None
        The orbit at the point (None for a boundary equilibrium or an end).
    detail : str
        What changes (the multiplier that crossed, the segment that grazes, the sequences).
    """

    kind: BifurcationKind
    speed: float
    parameter: float
    branch: int
    other_branch: int
    orbit: Orbit | None
    detail: str


@dataclass(frozen=True, eq=False)
class BranchPoint:
    """One point of the continuation: the orbit and the pseudo-arclength tangent there.

    Attributes
    ----------
    orbit : Orbit
        The orbit.
    arclength : float
        Pseudo-arclength from the branch's start (scaled units).
    """

    orbit: Orbit
    arclength: float


@dataclass(frozen=True, eq=False)
class Branch:
    """A branch: continuation points along which the speed is monotonic (split at folds).

    Attributes
    ----------
    index : int
        Branch number.
    points : tuple of BranchPoint
        The continuation's own points, in order along the branch.
    start, end : str
        How each end was reached (a bifurcation kind, ``range`` for the end of the requested speeds,
        ``steps`` for the step budget).
    mirror : int
        The branch that is this one's image under β → −β (−1: symmetric or none found).
    curve : int
        The solution curve it is a piece of (the branches of one curve meet at its turning points).
    """

    index: int
    points: tuple[BranchPoint, ...]
    start: str
    end: str
    mirror: int = -1
    curve: int = -1

    @property
    def speeds(self) -> np.ndarray:
        """Speed of each point."""
        return np.array([p.orbit.speed for p in self.points])

    @property
    def speed_range(self) -> tuple[float, float]:
        """(lowest, highest) speed on the branch."""
        s = self.speeds
        return (float(s.min()), float(s.max())) if s.size else (math.nan, math.nan)
