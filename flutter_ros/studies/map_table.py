"""The records of a response map: :class:`ResponseMap` (per-point arrays over values × speeds, the flutter
boundary, the configuration they came from) with its CSV and JSON forms, written atomically, and the
:class:`MapCell` each grid point's run gives."""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from flutter_ros.model.config import FinConfig
from flutter_ros.studies.sweep_table import UNITS

__all__ = ["ResponseMap", "MapCell", "REGIMES", "MAP_COLUMNS", "DAMPED", "LIMIT_CYCLE", "CHAOTIC", "DIVERGENT",
           "write_atomically"]

#: regime codes of :attr:`ResponseMap.regime`
REGIMES: tuple[str, ...] = ("damped", "limit_cycle", "chaotic", "divergent")
DAMPED, LIMIT_CYCLE, CHAOTIC, DIVERGENT = range(4)
#: columns of the CSV table (one row per grid point, speed fastest)
MAP_COLUMNS: tuple[str, ...] = ("value_index", "speed_index", "value", "speed", "regime", "lyapunov",
                                "beta_amplitude_deg", "beta_mean_deg", "period_multiple", "frequency",
                                "switch_count", "diverged")
#: the per-point arrays of a map, with their types
CELL_ARRAYS: tuple[tuple[str, type], ...] = (
    ("regime", np.int64), ("lyapunov", float), ("beta_amplitude_deg", float), ("beta_mean_deg", float),
    ("period_multiple", np.int64), ("frequency", float), ("switch_count", np.int64), ("diverged", bool))


@dataclass(frozen=True)
class MapCell:
    """One grid point of a map as its run classified it (the :class:`ResponseMap` arrays at one cell).

    Attributes
    ----------
    value_index, speed_index : int
        The cell's row (parameter value) and column (speed).
    regime : int
        Code into :data:`REGIMES`.
    lyapunov : float
        Largest Lyapunov exponent [per unit ω0·t].
    beta_amplitude_deg, beta_mean_deg : float
        β's half peak-to-peak over the last quarter and its mean over the last half [deg]; NaN if divergent.
    period_multiple : int
        Clusters of β's maxima of a limit cycle; 0 otherwise.
    frequency : float
        Upward mean-level crossings of β per unit ω0·t over the last half; NaN where damped.
    switch_count : int
        Freeplay edge crossings.
    diverged : bool
        The stepper passed the divergence bound.
    """

    value_index: int
    speed_index: int
    regime: int
    lyapunov: float
    beta_amplitude_deg: float
    beta_mean_deg: float
    period_multiple: int
    frequency: float
    switch_count: int
    diverged: bool


@dataclass
class ResponseMap:
    """A computed map: axes, per-point arrays of shape (values, speeds), the flutter boundary, and the
    configuration and settings it came from.

    ``regime`` holds codes into :data:`REGIMES`; ``period_multiple`` is 0 where not a finite set (or
    not a limit cycle); ``frequency`` is the rate of upward mean-level crossings of β over the last
    half [cycles per unit ω0·t]; ``flutter_speed`` (values,) is NaN where the linear system has no
    flutter up to V = 1000.

    Attributes
    ----------
    parameter : str
        Dotted configuration name of the second axis (e.g. ``initial.alpha``).
    values : ndarray, shape (n_values,)
        Its values, in configuration units (angles in rad).
    speeds : ndarray, shape (n_speeds,)
        Non-dimensional speeds V = U∞/(ω0 L).
    regime : ndarray of int, shape (n_values, n_speeds)
        Codes into :data:`REGIMES` (damped, limit_cycle, chaotic, divergent).
    lyapunov : ndarray, shape (n_values, n_speeds)
        Largest Lyapunov exponent [per unit ω0·t]; NaN where the point diverged.
    beta_amplitude_deg, beta_mean_deg : ndarray, shape (n_values, n_speeds)
        Half peak-to-peak of β over the last quarter and its mean over the last half [deg]; NaN if divergent.
    period_multiple : ndarray of int, shape (n_values, n_speeds)
        Clusters of β's maxima over the last half of a limit cycle (1 to 16); 0 otherwise.
    frequency : ndarray, shape (n_values, n_speeds)
        Upward mean-level crossings of β per unit ω0·t over the last half; NaN where damped.
    switch_count : ndarray of int, shape (n_values, n_speeds)
        Freeplay edge crossings over the whole run.
    diverged : ndarray of bool, shape (n_values, n_speeds)
        The stepper passed the divergence bound and held the state.
    flutter_speed : ndarray, shape (n_values,)
        Linear flutter speed V_F at each value (no freeplay); NaN where none up to V = 1000.
    config : FinConfig
        The base configuration; a row's is it with ``parameter`` set to that row's value.
    settings : mapping
        The :class:`~flutter_ros.studies.maps.MapSettings` the points ran with, field by field (as written).
    parameter_units : str
        Units of :attr:`values` (the parameter's configuration units).
    metadata : dict
        Anything else about the map (e.g. timings), written with the JSON's metadata.
    """

    parameter: str
    values: np.ndarray
    speeds: np.ndarray
    regime: np.ndarray
    lyapunov: np.ndarray
    beta_amplitude_deg: np.ndarray
    beta_mean_deg: np.ndarray
    period_multiple: np.ndarray
    frequency: np.ndarray
    switch_count: np.ndarray
    diverged: np.ndarray
    flutter_speed: np.ndarray
    config: FinConfig
    settings: Mapping[str, Any]
    parameter_units: str
    metadata: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def from_cells(cls, cells: list[MapCell], *, parameter: str, values: np.ndarray, speeds: np.ndarray,
                   flutter_speed: np.ndarray, config: FinConfig, settings: Mapping[str, Any],
                   parameter_units: str) -> ResponseMap:
        """The map of ``cells``, every grid point's :class:`MapCell`.

        Parameters
        ----------
        cells : list of MapCell
            One per grid point, in any order.
        parameter, values, speeds, flutter_speed, config, settings, parameter_units
            The map's fields of those names (see the class).

        Returns
        -------
        ResponseMap
        """
        shape = (values.size, speeds.size)
        arrays: dict[str, Any] = {name: np.zeros(shape, dtype=dtype) for name, dtype in CELL_ARRAYS}
        for cell in cells:
            for name, arr in arrays.items():
                arr[cell.value_index, cell.speed_index] = getattr(cell, name)
        return cls(parameter=parameter, values=values, speeds=speeds, flutter_speed=flutter_speed, config=config,
                   settings=settings, parameter_units=parameter_units, **arrays)

    def as_rows(self) -> list[dict[str, Any]]:
        """One JSON-ready row per grid point (speed fastest): :data:`MAP_COLUMNS`, regimes by name, None for
        an empty cell."""
        out = []
        for i, value in enumerate(self.values.tolist()):
            for k, speed in enumerate(self.speeds.tolist()):
                out.append({
                    "value_index": i, "speed_index": k, "value": value, "speed": speed,
                    "regime": REGIMES[int(self.regime[i, k])], "lyapunov": _finite(self.lyapunov[i, k]),
                    "beta_amplitude_deg": _finite(self.beta_amplitude_deg[i, k]),
                    "beta_mean_deg": _finite(self.beta_mean_deg[i, k]),
                    "period_multiple": int(self.period_multiple[i, k]) or None,
                    "frequency": _finite(self.frequency[i, k]),
                    "switch_count": int(self.switch_count[i, k]), "diverged": bool(self.diverged[i, k]),
                })
        return out

    @property
    def json_metadata(self) -> dict[str, Any]:
        """What the JSON table says of the map: axes, settings, regimes, configuration (flat), units, and
        :attr:`metadata`."""
        return {"parameter": self.parameter, "parameter_units": self.parameter_units,
                "values": self.values.tolist(), "speeds": self.speeds.tolist(), "settings": dict(self.settings),
                "regimes": list(REGIMES), "config": self.config.to_flat_dict(), "units": UNITS, **self.metadata}

    def csv_text(self) -> str:
        """The CSV table: :data:`MAP_COLUMNS`, one row per grid point (speed fastest), empty for None."""
        lines = [",".join(MAP_COLUMNS)]
        for row in self.as_rows():
            lines.append(",".join("" if row[c] is None else (repr(row[c]) if isinstance(row[c], float)
                                                              else str(row[c]).lower() if isinstance(row[c], bool)
                                                              else str(row[c])) for c in MAP_COLUMNS))
        return "\n".join(lines) + "\n"

    def json_text(self) -> str:
        """The JSON table: :attr:`json_metadata` with the flutter boundary, and :meth:`as_rows`."""
        meta = dict(self.json_metadata, flutter_speed=[_finite(v) for v in self.flutter_speed.tolist()])
        return json.dumps({"metadata": meta, "rows": self.as_rows()}, indent=1, allow_nan=False)

    def to_csv(self, path: str | Path) -> None:
        """Write :meth:`csv_text` to ``path`` (atomically)."""
        write_atomically(Path(path), self.csv_text())

    def to_json(self, path: str | Path) -> None:
        """Write :meth:`json_text` to ``path`` (atomically)."""
        write_atomically(Path(path), self.json_text())

    @classmethod
    def from_json(cls, path: str | Path) -> ResponseMap:
        """The map :meth:`to_json` wrote to ``path`` (empty cells as NaN, or 0 for the period multiple)."""
        data = json.loads(Path(path).read_text())
        meta = dict(data["metadata"])
        values, speeds = np.asarray(meta.pop("values"), float), np.asarray(meta.pop("speeds"), float)
        shape = (values.size, speeds.size)
        arrays: dict[str, Any] = {name: np.zeros(shape, dtype) if dtype is not float else np.full(shape, np.nan)
                                  for name, dtype in CELL_ARRAYS}
        for row in data["rows"]:
            i, k = row["value_index"], row["speed_index"]
            arrays["regime"][i, k] = REGIMES.index(row["regime"])
            for name in arrays:
                if name != "regime" and row[name] is not None:
                    arrays[name][i, k] = row[name]
        flutter = np.array([math.nan if v is None else v for v in meta.pop("flutter_speed")])
        known: dict[str, Any] = {"parameter": meta.pop("parameter"), "parameter_units": meta.pop("parameter_units"),
                 "settings": meta.pop("settings"), "config": FinConfig.from_flat_dict(meta.pop("config"))}
        for derived in ("regimes", "units"):
            meta.pop(derived)
        return cls(values=values, speeds=speeds, flutter_speed=flutter, metadata=meta, **known, **arrays)

    def counts(self) -> dict[str, int]:
        """How many grid points each regime has."""
        return {name: int(np.count_nonzero(self.regime == code)) for code, name in enumerate(REGIMES)}


def _finite(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def write_atomically(path: Path, text: str | bytes) -> None:
    """Write ``path`` through a temporary file in its folder and a rename: never half-written.

    Parameters
    ----------
    path : Path
        Destination; its folder is created if missing. An existing file is replaced only once the new
        content is complete (``os.replace``), so a reader sees the old file or the new one, never a part.
    text : str or bytes
        Content (a str is written as UTF-8).

    Raises
    ------
    OSError
        The folder cannot be created or written; the temporary file is removed and ``path`` is untouched.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(text.encode() if isinstance(text, str) else text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
