"""``flutter-ros flutter`` and ``flutter-ros simulate``: what they print and write."""

from __future__ import annotations

import json
import math

import pytest

from flutter_ros.cli import main as cli_main


def test_flutter_command_prints_both_methods(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli_main(["flutter", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["eigenvalue"]["flutter_speed"] == pytest.approx(out["vg"]["flutter_speed"], rel=1e-9)
    assert out["in_vacuo_frequencies"] == pytest.approx([0.42, 13.25], rel=1e-10)


def test_simulate_command_writes_the_time_history(tmp_path) -> None:
    path = tmp_path / "v13.csv"
    assert cli_main(["simulate", "--speed", "13", "--duration", "2", "--dt", "0.01", "--csv", str(path)]) == 0
    rows = path.read_text().splitlines()
    assert rows[0].split(",") == ["t_hat", "alpha_rad", "alpha_dot_rad", "beta_rad", "beta_dot_rad",
                                  "hinge_moment_nondim", "region"]
    assert len(rows) == 1 + 201
    first = rows[1].split(",")
    assert float(first[3]) == pytest.approx(math.radians(0.1), rel=1e-15)  # Table 1: beta(0) = 0.1 deg


def test_simulate_command_takes_a_method(tmp_path) -> None:
    """``--method compiled`` gives the exact stepper's time history (to 1e-10 of its largest value), ``--method
    henon`` the paper's RK4 to its accuracy (2e-5 at h = 1e-3: tests/fin/test_simulation); both start from
    Table 1's β(0) = 0.1° and cross the band as often."""
    histories = {}
    for method in ("exact", "compiled", "henon"):
        path = tmp_path / f"{method}.csv"
        assert cli_main(["simulate", "--speed", "25", "--duration", "1", "--method", method, "--csv", str(path)]) == 0
        rows = path.read_text().splitlines()[1:]
        histories[method] = [[float(v) for v in row.split(",")[:5]] for row in rows]
    exact = histories["exact"]
    scale = max(abs(v) for row in exact for v in row[1:])
    for method, tolerance in (("compiled", 1e-10), ("henon", 2e-5)):
        assert len(histories[method]) == len(exact) == 101
        worst = max(abs(a - b) for ra, rb in zip(histories[method], exact) for a, b in zip(ra[1:], rb[1:]))
        assert worst < tolerance * scale, method
    with pytest.raises(SystemExit):
        cli_main(["simulate", "--speed", "25", "--duration", "1", "--method", "rk4"])
