"""Periodic orbits of the piecewise-linear fin computed exactly: multi-segment shooting on the band edges,
Floquet multipliers from the monodromy of the region exponentials, pseudo-arclength continuation with
bifurcation detection, and the search for every branch over a speed (or parameter) interval."""

from flutter_ros.studies.orbits.continuation import ContinuationSettings
from flutter_ros.studies.orbits.diagram import Diagram, DiagramSettings, Row, bifurcation_diagram, mirror_orbit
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
from flutter_ros.studies.orbits.starts import Start, StartSettings

__all__ = [
    "SPEED",
    "Bifurcation",
    "BifurcationKind",
    "Branch",
    "BranchPoint",
    "ContinuationSettings",
    "Diagram",
    "DiagramSettings",
    "FinFamily",
    "Orbit",
    "OrbitError",
    "OrbitNotConverged",
    "Row",
    "ShootingProblem",
    "Start",
    "StartSettings",
    "bifurcation_diagram",
    "mirror_orbit",
]
