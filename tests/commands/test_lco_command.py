"""``flutter-ros lco``: the files it writes, the requests it refuses before computing, and the runs that
leave no partial files."""

from __future__ import annotations

import csv
import math

import pytest

from flutter_ros.cli import main
from flutter_ros.studies.orbits.tables import BIFURCATION_COLUMNS, ORBIT_COLUMNS

#: a short interval of LCO₁ (stable at 20-30 from every start tried)
ARGS = ["lco", "--speeds", "20:30:3", "--seed-speeds", "2", "--no-progress"]


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    out = tmp_path_factory.mktemp("lco") / "run"
    assert main([*ARGS, "-o", str(out)]) == 0
    return out


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_command_writes_the_tables_and_the_diagram(written) -> None:
    assert sorted(p.name for p in written.iterdir()) == ["bifurcations.csv", "branches.csv", "diagram.png",
                                                         "points.csv", "starts.csv"]
    assert (written / "diagram.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with open(written / "branches.csv") as fh:
        header = fh.readline().strip().split(",")
    assert header == ["branch", *ORBIT_COLUMNS]
    assert header[:13] == ["branch", "speed", "period", "frequency", "amplitude_beta_deg", "amplitude_alpha_deg",
                           "stable", "regions", "alpha", "beta", "alpha_rate", "beta_rate", "multiplier_1_re"]
    with open(written / "bifurcations.csv") as fh:
        assert fh.readline().strip().split(",") == list(BIFURCATION_COLUMNS)


def test_rows_are_the_requested_speeds_and_physical(written) -> None:
    rows = _rows(written / "branches.csv")
    assert rows and {float(r["speed"]) for r in rows} <= {20.0, 25.0, 30.0}
    delta = 0.1
    for r in rows:
        # the reported state is an upward crossing of β = +δ (rad), the multipliers sorted by modulus
        assert float(r["beta"]) == pytest.approx(math.radians(delta), rel=1e-12)
        assert float(r["beta_rate"]) > 0
        moduli = [math.hypot(float(r[f"multiplier_{k}_re"]), float(r[f"multiplier_{k}_im"])) for k in range(1, 5)]
        assert moduli == sorted(moduli, reverse=True)
        assert float(r["amplitude_beta_deg"]) >= delta
        assert float(r["frequency"]) == pytest.approx(1.0 / float(r["period"]), rel=1e-12)
    stable = [r for r in rows if r["stable"] == "true" and float(r["speed"]) == 25.0]
    # LCO₁ at V = 25: the paper's 1.300 (Fig. 8), the model's sweep 1.304
    assert any(abs(float(r["frequency"]) - 1.304) < 0.005 for r in stable)


def test_starts_are_all_reported(written) -> None:
    starts = _rows(written / "starts.csv")
    assert len(starts) == 2 * 3  # two speeds × three initial states
    assert {s["outcome"] for s in starts} <= {"orbit", "not_followed", "not_converged", "no_return", "equilibrium",
                                              "diverged"}
    for s in starts:
        if s["outcome"] == "not_converged":
            assert s["residual"] != "" or s["message"]


def test_an_invalid_configuration_is_refused_before_computing(tmp_path, capsys) -> None:
    out = tmp_path / "bad"
    assert main([*ARGS, "--set", "mass.flutter_speed=400", "-o", str(out)]) == 2
    assert "mass.flutter_speed" in capsys.readouterr().err
    assert not out.exists()
    with pytest.raises(SystemExit) as info:
        main([*ARGS, "--set", "freeplay.enabled=false", "-o", str(out)])
    assert "freeplay" in str(info.value)
    assert not out.exists()
    with pytest.raises(SystemExit):
        main([*ARGS, "--set", "wing.hinge_fraction=2", "-o", str(out)])
    assert not out.exists()


def test_bad_arguments_are_refused(tmp_path) -> None:
    out = tmp_path / "bad"
    for extra in (["--param", "freeplay.half_width", "--values", "0.001,0.002"],  # no --speed
                  ["--values", "1,2"],  # --values without --param
                  ["--param", "wing.sweep_reference", "--values", "1,2", "--speed", "30"],
                  ["--speeds", "-5,10"]):
        with pytest.raises(SystemExit):
            main([*ARGS, *extra, "-o", str(out)])
        assert not out.exists()


def test_an_interrupted_run_leaves_no_files(tmp_path, monkeypatch) -> None:
    import flutter_ros.studies.orbits as orbits

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(orbits, "bifurcation_diagram", interrupted)
    out = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        main([*ARGS, "-o", str(out)])
    assert not out.exists()
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    with pytest.raises(KeyboardInterrupt):
        main([*ARGS, "-o", str(out)])
    assert [p.name for p in out.iterdir()] == ["notes.txt"]


def test_an_interrupted_write_leaves_the_previous_files(written, tmp_path, monkeypatch) -> None:
    """The files are written under temporary names, then renamed: a write interrupted between two renames
    leaves every file whole (the previous run's or the new one) and no temporary file behind."""
    import shutil

    import flutter_ros.commands.lco as command

    out = tmp_path / "copy"
    shutil.copytree(written, out)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    calls = []
    real = command.os.replace

    def replace_then_stop(src, dst):
        calls.append(dst)
        if len(calls) == 2:
            raise KeyboardInterrupt
        real(src, dst)

    monkeypatch.setattr(command.os, "replace", replace_then_stop)
    with pytest.raises(KeyboardInterrupt):
        main([*ARGS, "-o", str(out)])
    after = {p.name: p.read_bytes() for p in out.iterdir()}
    assert set(after) == set(before)
    assert all(not name.startswith(".") for name in after)
