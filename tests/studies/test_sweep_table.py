"""Sweep tables: columns, CSV/JSON round trip, up/down continuation bookkeeping, parameter sweeps."""

import csv
import json
import math

import numpy as np
import pytest

from flutter_ros.model.config import FinConfig
from flutter_ros.studies.sweep import COLUMNS, SweepError, SweepSettings, SweepTable, parse_values, sweep

QUICK = SweepSettings(duration=40.0, dt=0.05)


def test_parse_values():
    np.testing.assert_allclose(parse_values("1:3:3,10"), [1.0, 2.0, 3.0, 10.0])
    with pytest.raises(SweepError):
        parse_values("1:2")


def test_table_has_every_column_and_round_trips(tmp_path):
    table = sweep(FinConfig(), [2.0, 25.0, 130.0], settings=QUICK, workers=1)
    assert [r.speed for r in table.results] == [2.0, 25.0, 130.0]
    for r in table.results:
        assert set(COLUMNS) <= set(r.as_row())
        assert r.direction == "independent"
    assert table.results[0].regime == "damped"
    assert table.results[1].regime == "limit_cycle"
    assert table.results[1].lyapunov is not None and abs(table.results[1].lyapunov) < 0.05
    assert table.results[2].regime == "divergent" and table.results[2].diverged
    table.to_csv(tmp_path / "t.csv")
    table.to_json(tmp_path / "t.json")
    with (tmp_path / "t.csv").open() as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == COLUMNS and len(rows) == 4
    back = SweepTable.from_json(tmp_path / "t.json")
    assert back.results == table.results  # every point with its configuration, exactly
    assert back.config == table.config and back.speeds == table.speeds and back.settings == table.settings
    assert back.json_metadata == json.loads(json.dumps(table.json_metadata))
    assert back.json_metadata["units"]["frequency"] == "cycles per unit omega0 t"


def test_up_and_down_paths_carry_the_state_over():
    speeds = [10.0, 20.0, 30.0]
    table = sweep(FinConfig(), speeds, directions=("up", "down"), settings=QUICK, workers=1)
    up, down = table.select(direction="up").results, table.select(direction="down").results
    assert [r.speed for r in up] == speeds
    assert [r.speed for r in down] == speeds[::-1]
    assert sorted(r.index for r in table.results) == list(range(6))
    for path in (up, down):
        for prev, nxt in zip(path, path[1:]):
            assert nxt.initial_state == prev.final_state
    x0 = [0.0, math.radians(0.1), 0.0, 0.0]
    assert up[0].initial_state == pytest.approx(x0) and down[0].initial_state == pytest.approx(x0)
    # the top speed is reached from below on the up path and started fresh on the down path
    assert up[-1].final_state != down[0].final_state


def test_divergent_point_restarts_the_path_from_the_initial_conditions():
    table = sweep(FinConfig(), [130.0, 30.0], directions=("down",), settings=QUICK, workers=1)
    first, second = table.results
    assert first.speed == 130.0 and first.diverged
    assert second.initial_state == pytest.approx([0.0, math.radians(0.1), 0.0, 0.0])


def test_parameter_sweep_over_initial_alpha_and_band():
    values = [0.0, math.radians(0.3)]
    table = sweep(FinConfig(), [50.0], parameter="initial.alpha", values=values, settings=QUICK, workers=1)
    assert [r.value for r in table.results] == values
    assert table.results[1].initial_state[0] == pytest.approx(values[1])
    t2 = sweep(FinConfig(), [20.0, 30.0], parameter="freeplay.half_width", values=[0.001, 0.002],
               settings=QUICK, workers=1)
    assert [(r.value, r.speed) for r in t2.results] == [(0.001, 20.0), (0.001, 30.0), (0.002, 20.0), (0.002, 30.0)]
    amp = {r.value: r.beta_amplitude_deg for r in t2.results if r.speed == 30.0}
    assert amp[0.002] > amp[0.001]
    # each result carries the configuration it ran, the table the base one
    assert [r.config.freeplay.half_width for r in t2] == [0.001, 0.001, 0.002, 0.002]
    assert t2.config == FinConfig() and t2.parameter == "freeplay.half_width" and t2.values == (0.001, 0.002)


def test_parameter_sweep_changing_the_matrices():
    table = sweep(FinConfig(), [30.0], parameter="wing.hinge_fraction", values=[0.6, 0.75], settings=QUICK, workers=1)
    assert len(table.results) == 2 and table.results[0].dominant_frequency != table.results[1].dominant_frequency


@pytest.mark.parametrize("bad", [dict(parameter="wing.nope", values=[1.0]), dict(parameter="speed", values=[1.0]),
                                 dict(parameter="initial.alpha"), dict(values=[1.0]),
                                 dict(directions=("sideways",)), dict(parameter="wing.hinge_fraction", values=[2.0])])
def test_invalid_requests_are_refused(bad):
    with pytest.raises(SweepError):
        sweep(FinConfig(), [10.0], settings=QUICK, workers=1, **bad)
