"""The periodic-orbit diagram as CSV tables: the branches at the requested values, the continuation's own
points, the bifurcations and the simulated starts, each written atomically."""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from flutter_ros.model.config import DEG_PER_RAD
from flutter_ros.model.freeplay import Region
from flutter_ros.studies.map_table import write_atomically
from flutter_ros.studies.orbits.diagram import Diagram
from flutter_ros.studies.orbits.problem import SPEED
from flutter_ros.studies.orbits.records import Orbit

__all__ = ["ORBIT_COLUMNS", "BIFURCATION_COLUMNS", "START_COLUMNS", "canonical_crossing", "branches_csv",
           "points_csv", "bifurcations_csv", "starts_csv", "write_tables", "TABLE_FILES"]

#: the orbit columns of branches.csv and points.csv (after ``branch`` and the parameter)
ORBIT_COLUMNS: tuple[str, ...] = (
    "speed", "period", "frequency", "amplitude_beta_deg", "amplitude_alpha_deg", "stable", "regions",
    "alpha", "beta", "alpha_rate", "beta_rate",
    *[f"multiplier_{k}_{part}" for k in range(1, 5) for part in ("re", "im")],
)
#: columns of bifurcations.csv
BIFURCATION_COLUMNS: tuple[str, ...] = ("kind", "speed", "branch", "other_branch", "parameter", "period",
                                        "amplitude_beta_deg", "regions", "largest_multiplier_re",
                                        "largest_multiplier_im", "detail")
#: columns of starts.csv
START_COLUMNS: tuple[str, ...] = ("speed", "alpha0_deg", "beta0_deg", "outcome", "return_distance", "residual",
                                  "branch", "regions", "message")
#: the files :func:`write_tables` writes
TABLE_FILES: tuple[str, ...] = ("branches.csv", "points.csv", "bifurcations.csv", "starts.csv")


def canonical_crossing(orbit: Orbit) -> int:
    """The crossing a table reports: the upward crossing of the upper edge (into the region above the band)
    followed by the largest excursion; without one, the upward crossing of the lower edge, likewise."""
    regions = orbit.regions
    m = len(regions)
    for before, after in ((Region.INSIDE, Region.ABOVE), (Region.BELOW, Region.INSIDE), (Region.BELOW, Region.ABOVE)):
        ks = [k for k in range(m) if regions[k - 1] == before and regions[k] == after]
        if ks:
            return max(ks, key=lambda k: (float(orbit.times[k]), -k))
    return 0


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v)).lower()
    if isinstance(v, (float, np.floating)):
        return repr(float(v)) if math.isfinite(v) else ""
    return str(v)


def _csv(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for r in rows:
        w.writerow([_cell(v) for v in r])
    return buf.getvalue()


def _orbit_cells(orbit: Orbit, index: int, n_multipliers: int = 4) -> list[Any]:
    """The :data:`ORBIT_COLUMNS` of one orbit (state at the canonical crossing, angles in rad)."""
    k = canonical_crossing(orbit)
    x = orbit.crossings[k]
    n = x.size // 2
    alpha_index = 0 if index != 0 else 1
    missing = n_multipliers - orbit.multipliers.size
    mu = list(orbit.multipliers[:n_multipliers]) + [complex(math.nan, math.nan)] * missing
    shift = list(orbit.regions[k:]) + list(orbit.regions[:k])
    return [orbit.speed, orbit.period, orbit.frequency, orbit.amplitude_beta * DEG_PER_RAD,
            orbit.amplitude_alpha * DEG_PER_RAD, orbit.stable, "".join(_LETTERS[r] for r in shift),
            float(x[alpha_index]), float(x[index]), float(x[n + alpha_index]), float(x[n + index]),
            *[v for z in mu for v in (float(z.real), float(z.imag))]]


_LETTERS = {Region.ABOVE: "A", Region.INSIDE: "I", Region.BELOW: "B", Region.LINEAR: "L"}


def _parameter_columns(diagram: Diagram) -> list[str]:
    return [] if diagram.parameter == SPEED else [diagram.parameter]


def branches_csv(diagram: Diagram) -> str:
    """branches.csv: one row per branch and requested value it spans, the orbit solved at that value."""
    index = diagram.index
    header = ["branch", *_parameter_columns(diagram), *ORBIT_COLUMNS]
    extra = diagram.parameter != SPEED
    rows = sorted(diagram.rows, key=lambda r: (r.branch, r.value))
    return _csv(header, ([r.branch, *([r.value] if extra else []), *_orbit_cells(r.orbit, index)] for r in rows))


def points_csv(diagram: Diagram) -> str:
    """points.csv: the continuation's own points, in order along each branch (``point`` numbers them;
    ``amplitude_alpha_deg`` empty: computed for the rows only)."""
    index = diagram.index
    header = ["branch", "point", *_parameter_columns(diagram), *ORBIT_COLUMNS]
    extra = diagram.parameter != SPEED
    return _csv(header, ([b.index, k, *([p.orbit.parameter] if extra else []), *_orbit_cells(p.orbit, index)]
                         for b in diagram.branches for k, p in enumerate(b.points)))


def bifurcations_csv(diagram: Diagram) -> str:
    """bifurcations.csv: ``kind, speed, branch, other_branch, …`` (kind one of the
    :class:`~flutter_ros.studies.orbits.records.BifurcationKind` values)."""
    rows = []
    for b in diagram.bifurcations:
        o = b.orbit
        mu = o.largest_multiplier() if o is not None else complex(math.nan, math.nan)
        rows.append([b.kind.value, b.speed, b.branch, b.other_branch, b.parameter,
                     None if o is None else o.period, None if o is None else o.amplitude_beta * DEG_PER_RAD,
                     "" if o is None else o.sequence, mu.real, mu.imag, b.detail])
    return _csv(BIFURCATION_COLUMNS, rows)


def starts_csv(diagram: Diagram) -> str:
    """starts.csv: every simulated start and what it gave (a start that did not converge keeps its residual)."""
    rows = []
    for s in diagram.starts:
        branch = _branch_of(diagram, s.orbit) if s.orbit is not None else None
        n = s.initial_state.size // 2
        rows.append([s.speed, float(s.initial_state[0]) * DEG_PER_RAD, float(s.initial_state[n // 2 if n > 2 else 1])
                     * DEG_PER_RAD, s.outcome, s.return_distance, s.residual, branch,
                     "" if s.orbit is None else s.orbit.sequence, s.message])
    return _csv(START_COLUMNS, rows)


def _branch_of(diagram: Diagram, orbit: Orbit) -> int | None:
    """The branch whose row or point nearest in parameter has the same period and amplitude."""
    best, best_gap = None, math.inf
    for b in diagram.branches:
        for p in b.points:
            o = p.orbit
            if len(o.regions) != len(orbit.regions):
                continue
            gap = abs(o.parameter - orbit.parameter) + abs(o.period - orbit.period) \
                + abs(o.amplitude_beta - orbit.amplitude_beta) / max(orbit.amplitude_beta, 1e-300)
            if gap < best_gap:
                best, best_gap = b.index, gap
    return best if best_gap < 0.5 else None


def write_tables(diagram: Diagram, folder: Path) -> list[Path]:
    """Write the ``diagram``'s :data:`TABLE_FILES` into ``folder`` (each through a temporary file and a rename)."""
    texts = {"branches.csv": branches_csv(diagram), "points.csv": points_csv(diagram),
             "bifurcations.csv": bifurcations_csv(diagram), "starts.csv": starts_csv(diagram)}
    out = []
    for name in TABLE_FILES:
        path = folder / name
        write_atomically(path, texts[name])
        out.append(path)
    return out
