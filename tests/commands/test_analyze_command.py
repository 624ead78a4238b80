"""``flutter-ros analyze``: argument parsing and run() with a stand-in for the fin run reader."""

import argparse
import json
import sys
import types
from pathlib import Path

import numpy as np
import pytest

from flutter_ros.analysis.trajectory import Trajectory
from flutter_ros.bag.errors import BagReaderError
from flutter_ros.commands import analyze


def parse(argv):
    parser = argparse.ArgumentParser()
    analyze.add_arguments(parser)
    return parser.parse_args(argv)


def test_arguments_and_default_output_dir():
    args = parse(["bags/run1", "-o", "out", "--unit", "rad", "--window", "2.5"])
    assert args.bag == Path("bags/run1") and args.output_dir == Path("out")
    assert args.unit == "rad" and args.window == 2.5
    defaults = parse(["bags/run1.mcap"])
    assert defaults.unit == "deg" and defaults.output_dir is None and defaults.window is None
    assert analyze.default_output_dir(Path("bags/run1")) == Path("bags/run1_analysis")
    assert analyze.default_output_dir(Path("bags/run1/run1_0.mcap")) == Path("bags/run1/run1_0_analysis")
    with pytest.raises(SystemExit):
        parse(["bag", "--unit", "grad"])


def fin_run(n=8000, dt=0.002):
    """A 4 Hz limit cycle of 0.1° in β (α in phase at half of it) at a constant 200 m/s, in SI units."""
    t = np.arange(n) * dt
    omega = 2 * np.pi * 4.0
    beta, beta_rate = np.deg2rad(0.1) * np.sin(omega * t), np.deg2rad(0.1) * omega * np.cos(omega * t)
    return Trajectory.from_fin_arrays(t, 0.5 * beta, 0.5 * beta_rate, beta, beta_rate, np.cos(omega * t),
                                      airspeed_mps=np.full(n, 200.0))


def install_reader(monkeypatch, read):
    module = types.ModuleType("flutter_ros.runs.reader")
    module.read_fin_run = read
    monkeypatch.setitem(sys.modules, "flutter_ros.runs.reader", module)


@pytest.mark.slow
def test_run_writes_the_report(tmp_path, monkeypatch, capsys):
    seen = []
    install_reader(monkeypatch, lambda path: seen.append(path) or fin_run())
    bag = tmp_path / "run1"
    assert analyze.run(parse([str(bag)])) == 0
    assert seen == [bag]
    out = tmp_path / "run1_analysis"
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert summary["channels"]["beta"]["regime"] == "limit_cycle"
    assert summary["frequency_vs_speed"] is None  # constant speed: no Fig. 4 panel
    assert {"beta.png", "alpha.png", "hinge_moment.png", "series.csv"} <= {p.name for p in out.iterdir()}
    assert "beta: limit cycle (period-1)" in capsys.readouterr().out


def test_run_reports_unreadable_bag(tmp_path, monkeypatch, capsys):
    def fail(path):
        raise BagReaderError(f"{path}: no MCAP file")

    install_reader(monkeypatch, fail)
    assert analyze.run(parse([str(tmp_path / "missing")])) == 1
    assert "no MCAP file" in capsys.readouterr().err
