"""The table of a response map: :class:`ResponseMap` (per-point arrays over values × speeds, the
flutter boundary) with its CSV and JSON forms, written atomically."""

from __future__ import annotations

import json
import math
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["ResponseMap", "REGIMES", "MAP_COLUMNS", "DAMPED", "LIMIT_CYCLE", "CHAOTIC", "DIVERGENT",
           "write_atomically"]

#: regime codes of :attr:`ResponseMap.regime`
REGIMES: tuple[str, ...] = ("damped", "limit_cycle", "chaotic", "divergent")
DAMPED, LIMIT_CYCLE, CHAOTIC, DIVERGENT = range(4)
#: columns of the CSV table (one row per grid point, speed fastest)
MAP_COLUMNS: tuple[str, ...] = ("value_index", "speed_index", "value", "speed", "regime", "lyapunov",
                                "beta_amplitude_deg", "beta_mean_deg", "period_multiple", "frequency",
                                "switch_count", "diverged")


@dataclass
class ResponseMap:
    """A computed map: axes, per-point arrays of shape (values, speeds), the flutter boundary.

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
    metadata : dict
        Axes, settings, configuration and units, as written to the JSON file.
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
    metadata: dict[str, Any] = field(default_factory=dict)

    def rows(self) -> list[dict[str, Any]]:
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

    def csv_text(self) -> str:
        lines = [",".join(MAP_COLUMNS)]
        for row in self.rows():
            lines.append(",".join("" if row[c] is None else (repr(row[c]) if isinstance(row[c], float)
                                                              else str(row[c]).lower() if isinstance(row[c], bool)
                                                              else str(row[c])) for c in MAP_COLUMNS))
        return "\n".join(lines) + "\n"

    def json_text(self) -> str:
        meta = dict(self.metadata, flutter_speed=[_finite(v) for v in self.flutter_speed.tolist()])
        return json.dumps({"metadata": meta, "rows": self.rows()}, indent=1, allow_nan=False)

    def to_csv(self, path: str | Path) -> None:
        write_atomically(Path(path), self.csv_text())

    def to_json(self, path: str | Path) -> None:
        write_atomically(Path(path), self.json_text())

    def counts(self) -> dict[str, int]:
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
