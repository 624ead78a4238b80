"""The table of a sweep or map: rows of regime, frequencies, amplitudes and Lyapunov exponent, CSV/JSON.

:class:`SweepTable` holds the rows (keys :data:`COLUMNS`) and the run's metadata; :func:`parse_values`
reads the command line's value lists; :func:`hold_start` finds where a divergent record is held.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["COLUMNS", "SweepError", "SweepTable", "parse_values", "hold_start", "finite_or_none"]

#: columns of the CSV table, in order (list-valued fields are ';'-joined in CSV, lists in JSON)
COLUMNS: tuple[str, ...] = (
    "index", "direction", "parameter", "value", "speed", "regime", "label", "period_multiple",
    "maxima_clusters", "dominant_frequency", "fundamental", "characteristic_frequencies",
    "beta_amplitude_deg", "beta_rms_deg", "beta_mean_deg", "beta_max_deg", "beta_min_deg",
    "alpha_amplitude_deg", "lyapunov", "k_01", "growth_rate", "switch_count", "diverged",
    "transient_time",
)


class SweepError(ValueError):
    """An invalid sweep or map request (unknown parameter, bad values, bad settings)."""


@dataclass
class SweepTable:
    """``rows`` and the sweep's ``metadata`` (parameter, values, speeds, settings, configuration, units).

    Each row has the keys :data:`COLUMNS` plus, in JSON only, ``poincare_beta_deg`` (maxima of β,
    deg) and ``initial_state`` / ``final_state`` ([α, β, α', β'] in rad and rad per unit ω0·t: on a
    continuation path a point's initial state is the previous point's final state).
    """

    rows: list[dict[str, Any]]
    metadata: dict[str, Any] = field(default_factory=dict)

    def column(self, name: str) -> np.ndarray:
        """One column as an array (object dtype for list-valued columns)."""
        values = [r[name] for r in self.rows]
        if name in ("characteristic_frequencies", "poincare_beta_deg", "regime", "label", "direction", "parameter"):
            return np.array(values, dtype=object)
        return np.array([np.nan if v is None else v for v in values], dtype=float)

    def select(self, **equal: Any) -> SweepTable:
        """Rows whose columns equal the given values, e.g. ``table.select(direction="down")``."""
        return SweepTable([r for r in self.rows if all(r[k] == v for k, v in equal.items())], self.metadata)

    def to_csv(self, path: str | Path) -> None:
        """The table without the Poincaré points; lists ';'-joined, None as empty."""
        with Path(path).open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(COLUMNS)
            for r in self.rows:
                w.writerow([_csv_cell(r[c]) for c in COLUMNS])

    def to_json(self, path: str | Path) -> None:
        """Metadata and every row, including the Poincaré points (NaN as null)."""
        Path(path).write_text(json.dumps({"metadata": self.metadata, "rows": self.rows}, indent=1,
                                         default=_json_default, allow_nan=False))

    @classmethod
    def from_json(cls, path: str | Path) -> SweepTable:
        """The table :meth:`to_json` wrote to ``path`` (JSON nulls as ``None``)."""
        data = json.loads(Path(path).read_text())
        return cls(rows=data["rows"], metadata=data["metadata"])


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
