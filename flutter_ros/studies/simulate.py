"""Time histories of the nonlinear model with the exact stepper, as a response record."""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

import numpy as np

from flutter_ros.model.config import FinConfig
from flutter_ros.integrate.exact import ExactStepper

__all__ = ["Response", "simulate"]


@dataclass(frozen=True)
class Response:
    """Uniformly sampled response: ``t`` (ω0 t), ``state`` (n, 2·n_dof), moments in m0 L³ ω0².

    For the paper's modes the state columns are α, β [rad] and α', β' [rad per unit ω0 t].
    """

    t: np.ndarray
    state: np.ndarray
    hinge_moment: np.ndarray
    region: np.ndarray
    speed: float
    mode_names: tuple[str, ...]
    diverged: bool
    switch_count: int

    def coordinate(self, name: str) -> np.ndarray:
        return self.state[:, self.mode_names.index(name)]

    def rate(self, name: str) -> np.ndarray:
        return self.state[:, len(self.mode_names) + self.mode_names.index(name)]

    @property
    def alpha(self) -> np.ndarray:
        return self.coordinate("alpha")

    @property
    def beta(self) -> np.ndarray:
        return self.coordinate("beta")

    def to_csv(self, path: str | Path) -> None:
        """Write :meth:`write_csv` to a file."""
        with Path(path).open("w", newline="") as fh:
            self.write_csv(fh)

    def write_csv(self, fh: TextIO) -> None:
        """t, α, α̇, β, β̇ (rad, rad per unit ω0 t), hinge moment (m0 L³ ω0²), region."""
        w = csv.writer(fh)
        w.writerow(["t_hat", "alpha_rad", "alpha_dot_rad", "beta_rad", "beta_dot_rad",
                        "hinge_moment_nondim", "region"])
        cols = np.column_stack([self.t, self.alpha, self.rate("alpha"), self.beta, self.rate("beta"),
                                self.hinge_moment, self.region])
        for row in cols:
            w.writerow([repr(float(v)) for v in row[:-1]] + [int(row[-1])])


def simulate(config: FinConfig, speed: float, duration: float, dt: float = 0.01, *,
             divergence_bound: float = math.radians(20.0)) -> Response:
    """Integrate for ``duration`` (ω0 t) at non-dimensional speed V, sampled every ``dt``."""
    stepper = ExactStepper(config, speed, divergence_bound=divergence_bound)
    n = int(round(duration / dt))
    t = np.empty(n + 1)
    x = np.empty((n + 1, 2 * stepper.system.n_dof))
    m = np.empty(n + 1)
    r = np.empty(n + 1, dtype=int)
    for k in range(n + 1):
        if k:
            stepper.step(dt)
        t[k] = k * dt
        x[k] = stepper.state
        m[k] = stepper.hinge_moment()
        r[k] = stepper.region
    return Response(t, x, m, r, speed, stepper.system.mode_names, stepper.diverged, stepper.switch_count)
