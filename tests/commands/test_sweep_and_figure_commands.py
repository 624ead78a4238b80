"""``flutter-ros sweep`` and ``flutter-ros figure`` smoke runs: the files they promise are written."""

import json

import pytest

from flutter_ros.cli import main


def test_sweep_command_writes_tables_and_figures(tmp_path, capsys):
    out = tmp_path / "sw"
    rc = main(["sweep", "--speeds", "5:45:3", "--down", "--duration", "30", "--dt", "0.05", "--workers", "1",
               "--no-progress", "-o", str(out)])
    assert rc == 0
    for name in ("sweep.csv", "sweep.json", "frequency_speed.png", "bifurcation.png"):
        assert (out / name).stat().st_size > 0
    rows = json.loads((out / "sweep.json").read_text())["rows"]
    assert [r["direction"] for r in rows] == ["up"] * 3 + ["down"] * 3
    assert "wrote" in capsys.readouterr().out


def test_sweep_command_parameter_values_in_degrees(tmp_path):
    out = tmp_path / "p"
    assert main(["sweep", "--speeds", "50", "--param", "initial.alpha", "--values", "0.1,0.2", "--values-deg",
                 "--duration", "30", "--dt", "0.05", "--workers", "1", "--no-progress", "-o", str(out)]) == 0
    rows = json.loads((out / "sweep.json").read_text())["rows"]
    assert [round(r["value"], 6) for r in rows] == [0.001745, 0.003491]


@pytest.mark.slow
def test_figure_command_writes_the_three_panel_png(tmp_path):
    out = tmp_path / "fig"
    assert main(["figure", "--speed", "25", "--duration", "60", "--dt", "0.02", "-o", str(out)]) == 0
    assert (out / "response_V25.png").stat().st_size > 10_000
    summary = json.loads((out / "response_V25.json").read_text())
    assert summary["regime"] == "limit_cycle"
    assert summary["characteristic_frequencies"]["frequencies"]
