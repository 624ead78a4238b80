"""The sweep's integration (studies/sweep.py) by stepper method: the exact steppers and the compiled batch give
the same table (the regimes, the switches, the Lyapunov exponents to the fit's round-off)."""

from __future__ import annotations

import numpy as np
import pytest

from flutter_ros.model.config import FinConfig
from flutter_ros.studies.sweep import SweepError, SweepSettings, sweep


def test_the_exact_method_gives_the_compiled_sweep() -> None:
    """Damped (V = 5), the limit cycles of Fig. 8 and 9 (V = 25, 60) and above flutter (V = 130)."""
    speeds = [5.0, 25.0, 60.0, 130.0]
    tables = {method: sweep(FinConfig(), speeds, workers=1,
                            settings=SweepSettings(duration=40.0, dt=0.025, method=method))
              for method in ("compiled", "exact")}
    for column in ("regime", "switch_count", "diverged"):
        np.testing.assert_array_equal(tables["exact"].column(column), tables["compiled"].column(column), column)
    lyapunov = [tables[m].column("lyapunov").astype(float) for m in ("exact", "compiled")]
    np.testing.assert_allclose(lyapunov[0], lyapunov[1], rtol=1e-6, atol=1e-9)


def test_an_unknown_method_is_refused() -> None:
    with pytest.raises(SweepError, match="method"):
        SweepSettings(method="rk4")
