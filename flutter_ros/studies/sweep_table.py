"""The records of a sweep or map: each point (:class:`SweepPoint`, with the configuration it runs) and its
response (:class:`SweepResult`: regime, frequencies, amplitudes, Lyapunov exponent), the :class:`SweepTable`
of them with its CSV/JSON forms; :func:`parse_values` reads the command line's value lists, :func:`hold_start`
finds where a divergent record is held.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from flutter_ros.model.config import FinConfig

__all__ = ["COLUMNS", "SweepError", "SweepPoint", "SweepResult", "SweepTable", "parse_values", "hold_start",
           "finite_or_none"]

#: columns of the CSV table, in order (list-valued fields are ';'-joined in CSV, lists in JSON)
COLUMNS: tuple[str, ...] = (
    "index", "direction", "parameter", "value", "speed", "regime", "label", "period_multiple",
    "maxima_clusters", "dominant_frequency", "fundamental", "characteristic_frequencies",
    "beta_amplitude_deg", "beta_rms_deg", "beta_mean_deg", "beta_max_deg", "beta_min_deg",
    "alpha_amplitude_deg", "lyapunov", "k_01", "growth_rate", "switch_count", "diverged",
    "transient_time",
)
#: the result's fields the JSON table has beyond :data:`COLUMNS`
_JSON_ONLY = ("poincare_beta_deg", "initial_state", "final_state")
#: the units of a sweep's table (its JSON metadata)
UNITS = {"speed": "U/(omega0 L)", "frequency": "cycles per unit omega0 t", "angles": "deg",
         "lyapunov": "per unit omega0 t", "value": "configuration units (angles in rad)"}


class SweepError(ValueError):
    """An invalid sweep or map request (unknown parameter, bad values, bad settings)."""


@dataclass(frozen=True)
class SweepPoint:
    """One point to integrate: its speed, the parameter value and the configuration it implies.

    Attributes
    ----------
    index : int
        Position of the point in the sweep's table (rows come back in this order).
    direction : {"independent", "up", "down"}
        From the configuration's initial conditions, or continued from the previous point of its path.
    parameter : str or None
        Dotted configuration name swept besides the speed (None: speed only).
    value : float or None
        Its value at this point [configuration units, angles in rad]; None without a parameter.
    speed : float
        Non-dimensional speed V = U∞/(ω0 L), ≥ 0.
    config : FinConfig
        The base configuration with ``parameter`` set to ``value``.
    """

    index: int
    direction: str
    parameter: str | None
    value: float | None
    speed: float
    config: FinConfig


@dataclass(frozen=True)
class SweepResult:
    """One point of a sweep and its response, β in degrees; an empty cell (not defined for the regime, or not
    finite) is None.

    Attributes
    ----------
    point : SweepPoint
        The point: index, direction, parameter value, speed and the configuration it ran.
    regime : str
        ``damped``, ``limit_cycle``, ``chaotic`` or ``divergent`` (the stepper's divergence decides the last).
    label : str
        The regime in words, with the period multiple (``limit cycle (period-2)``).
    period_multiple : int or None
        Clusters of the mean-level section of a limit cycle.
    maxima_clusters : int or None
        Clusters of β's maxima (the branches of a bifurcation diagram).
    dominant_frequency, fundamental : float or None
        Of β's spectrum [cycles per unit ω0·t].
    characteristic_frequencies : tuple of float
        β's spectral peaks [cycles per unit ω0·t].
    beta_amplitude_deg, beta_rms_deg, beta_mean_deg, beta_max_deg, beta_min_deg : float or None
        β after the transient: half peak-to-peak, RMS about the mean, mean, extremes [deg].
    alpha_amplitude_deg : float or None
        α's half peak-to-peak after the transient [deg].
    lyapunov : float or None
        Largest Lyapunov exponent [per unit ω0·t].
    k_01 : float or None
        The 0-1 test's K.
    growth_rate : float or None
        Slope of log(envelope) [per unit ω0·t].
    switch_count : int
        Freeplay edge crossings.
    diverged : bool
        The stepper passed the divergence bound and held the state.
    transient_time : float or None
        Start of the analysed steady part [ω0·t].
    poincare_beta_deg : tuple of float
        The last maxima of β [deg] (JSON only).
    initial_state, final_state : tuple of float
        [α, β, α', β'] at the start and the end [rad, rad per unit ω0·t] (JSON only); on a continuation path a
        point's initial state is the previous point's final state.
    """

    point: SweepPoint
    regime: str
    label: str
    period_multiple: int | None
    maxima_clusters: int | None
    dominant_frequency: float | None
    fundamental: float | None
    characteristic_frequencies: tuple[float, ...]
    beta_amplitude_deg: float | None
    beta_rms_deg: float | None
    beta_mean_deg: float | None
    beta_max_deg: float | None
    beta_min_deg: float | None
    alpha_amplitude_deg: float | None
    lyapunov: float | None
    k_01: float | None
    growth_rate: float | None
    switch_count: int
    diverged: bool
    transient_time: float | None
    poincare_beta_deg: tuple[float, ...] = ()
    initial_state: tuple[float, ...] = ()
    final_state: tuple[float, ...] = ()

    @property
    def index(self) -> int:
        """The point's position in its table."""
        return self.point.index

    @property
    def direction(self) -> str:
        """``independent``, ``up`` or ``down``."""
        return self.point.direction

    @property
    def parameter(self) -> str | None:
        """The dotted configuration name swept besides the speed (None: speed only)."""
        return self.point.parameter

    @property
    def value(self) -> float | None:
        """The parameter's value [configuration units, angles in rad]; None without a parameter."""
        return self.point.value

    @property
    def speed(self) -> float:
        """Non-dimensional speed V = U∞/(ω0 L)."""
        return self.point.speed

    @property
    def config(self) -> FinConfig:
        """The configuration the point ran."""
        return self.point.config

    def as_row(self) -> dict[str, Any]:
        """The table's row: :data:`COLUMNS`, then the Poincaré points and the states (lists, None as null)."""
        row = {name: getattr(self, name) for name in (*COLUMNS, *_JSON_ONLY)}
        return {name: list(v) if isinstance(v, tuple) else v for name, v in row.items()}

    @classmethod
    def from_row(cls, row: Mapping[str, Any], config: FinConfig) -> SweepResult:
        """The result whose :meth:`as_row` is ``row`` (read back from JSON), of a point that ran ``config``."""
        value = None if row["value"] is None else float(row["value"])
        point = SweepPoint(int(row["index"]), row["direction"], row["parameter"], value, float(row["speed"]), config)
        data: dict[str, Any] = {f.name: tuple(row[f.name]) if isinstance(row[f.name], list) else row[f.name]
                                for f in fields(cls) if f.name != "point"}
        return cls(point, **data)


@dataclass(frozen=True, eq=False)
class SweepTable:
    """The results of a sweep in point order, with what it swept.

    Attributes
    ----------
    results : tuple of SweepResult
        One per point, in index order (iterate the table for them).
    config : FinConfig
        The base configuration; each point's is its :attr:`SweepResult.config`.
    speeds : tuple of float
        The speeds swept (V = U∞/(ω0 L)).
    parameter : str or None
        The configuration parameter swept besides the speed.
    values : tuple of float or None
        Its values [configuration units, angles in rad].
    directions : tuple of str
        ``independent``, ``up``, ``down``.
    settings : mapping
        The :class:`~flutter_ros.studies.sweep.SweepSettings` the points ran with, field by field (as written).
    """

    results: tuple[SweepResult, ...]
    config: FinConfig
    speeds: tuple[float, ...]
    parameter: str | None = None
    values: tuple[float, ...] | None = None
    directions: tuple[str, ...] = ("independent",)
    settings: Mapping[str, Any] = field(default_factory=dict)

    def __iter__(self) -> Iterator[SweepResult]:
        return iter(self.results)

    def __len__(self) -> int:
        return len(self.results)

    @property
    def json_metadata(self) -> dict[str, Any]:
        """What the JSON table says of the sweep: axes, directions, settings, configuration (flat), units."""
        return {
            "parameter": self.parameter,
            "values": None if self.values is None else list(self.values),
            "speeds": list(self.speeds),
            "directions": list(self.directions),
            "settings": dict(self.settings),
            "config": self.config.to_flat_dict(),
            "units": UNITS,
        }

    def as_rows(self) -> list[dict[str, Any]]:
        """Every result's :meth:`~SweepResult.as_row`."""
        return [r.as_row() for r in self.results]

    def column(self, name: str) -> np.ndarray:
        """One column (a :data:`COLUMNS` name or a JSON-only field) over the results, as an array (object dtype
        for list-valued and text columns, NaN for empty cells)."""
        values = [getattr(r, name) for r in self.results]
        if name in ("characteristic_frequencies", "poincare_beta_deg", "regime", "label", "direction", "parameter"):
            return np.array(values, dtype=object)
        return np.array([np.nan if v is None else v for v in values], dtype=float)

    def select(self, **equal: Any) -> SweepTable:
        """The results whose columns equal the given values, e.g. ``table.select(direction="down")``."""
        kept = tuple(r for r in self.results if all(getattr(r, k) == v for k, v in equal.items()))
        return SweepTable(kept, self.config, self.speeds, self.parameter, self.values, self.directions, self.settings)

    def to_csv(self, path: str | Path) -> None:
        """The table without the Poincaré points; lists ';'-joined, None as empty."""
        with Path(path).open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(COLUMNS)
            for r in self.results:
                w.writerow([_csv_cell(getattr(r, c)) for c in COLUMNS])

    def to_json(self, path: str | Path) -> None:
        """Metadata and every row, including the Poincaré points (NaN as null)."""
        Path(path).write_text(json.dumps({"metadata": self.json_metadata, "rows": self.as_rows()}, indent=1,
                                         default=_json_default, allow_nan=False))

    @classmethod
    def from_json(cls, path: str | Path) -> SweepTable:
        """The table :meth:`to_json` wrote to ``path``: each point's configuration rebuilt from the base one and
        its parameter value."""
        data = json.loads(Path(path).read_text())
        meta = data["metadata"]
        config = FinConfig.from_flat_dict(meta["config"])
        parameter = meta["parameter"]
        configs: dict[float, FinConfig] = {}

        def point_config(value: float | None) -> FinConfig:
            if parameter is None or value is None:
                return config
            if value not in configs:
                configs[value] = config.replace_dotted(**{parameter: value})
            return configs[value]

        results = tuple(SweepResult.from_row(row, point_config(row["value"])) for row in data["rows"])
        return cls(results, config, tuple(meta["speeds"]), parameter,
                   None if meta["values"] is None else tuple(meta["values"]), tuple(meta["directions"]),
                   meta["settings"])


def _csv_cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, (list, tuple)):
        return ";".join(repr(float(x)) for x in v)
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float):
        return repr(v)
    return str(v)


def _json_default(o: Any) -> Any:
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {o!r}")


def finite_or_none(v: float | None) -> float | None:
    """``v`` as a float, or None if it is None, NaN or infinite (the tables' empty cell / JSON null)."""
    return None if v is None or not math.isfinite(v) else float(v)


def parse_values(text: str) -> np.ndarray:
    """``"1:120:240"`` (start:stop:count, both ends included) or ``"2,13,14"`` or a mix ``"1:3:3,10"``."""
    out: list[float] = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        if ":" in part:
            bits = part.split(":")
            if len(bits) != 3:
                raise SweepError(f"range {part!r} must be start:stop:count")
            start, stop, count = float(bits[0]), float(bits[1]), int(bits[2])
            if count < 1:
                raise SweepError(f"range {part!r}: count must be >= 1")
            out.extend(np.linspace(start, stop, count).tolist())
        else:
            out.append(float(part))
    if not out or not all(math.isfinite(v) for v in out):
        raise SweepError(f"no finite values in {text!r}")
    return np.array(out)


def hold_start(alpha: np.ndarray, beta: np.ndarray) -> int:
    """Index from which a divergent record is held constant (its length if it never is).

    ``alpha`` and ``beta`` are the record's samples (same length, ≥ 1); the held sample is the first of
    the constant tail, the samples before it the motion (1 if the record never moves).
    """
    moving = np.flatnonzero((np.diff(alpha) != 0) | (np.diff(beta) != 0))
    return int(moving[-1]) + 2 if moving.size else 1
