"""``flutter-ros map``: the files it writes, and the requests it refuses before writing anything."""

from __future__ import annotations

import json

import pytest

from flutter_ros.cli import main


def test_command_writes_tables_and_picture(tmp_path, capsys) -> None:
    out = tmp_path / "map"
    assert main(["map", "--speeds", "20,60,100", "--param", "freeplay.half_width", "--values", "0.05,0.1,0.2",
                 "--values-deg", "--duration", "40", "--workers", "1", "--no-progress", "-o", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["map.csv", "map.json", "map.png"]
    data = json.loads((out / "map.json").read_text())
    assert len(data["rows"]) == 9 and data["metadata"]["parameter"] == "freeplay.half_width"
    lines = (out / "map.csv").read_text().splitlines()
    assert lines[0].startswith("value_index,speed_index,value,speed,regime") and len(lines) == 10
    assert "3 x 3 points" in capsys.readouterr().err


def test_command_refuses_invalid_values_and_writes_nothing(tmp_path) -> None:
    out = tmp_path / "map"
    with pytest.raises(SystemExit) as info:
        main(["map", "--speeds", "20,60", "--param", "wing.hinge_fraction", "--values", "0.5,2.0",
              "--duration", "40", "--no-progress", "-o", str(out)])
    assert "2.0" in str(info.value)
    assert not out.exists()
    # a folder that was there before is left as it was
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    with pytest.raises(SystemExit):
        main(["map", "--speeds", "20,60", "--param", "wing.hinge_fraction", "--values", "0.5,2.0",
              "--duration", "40", "--no-progress", "-o", str(out)])
    assert [p.name for p in out.iterdir()] == ["notes.txt"]


def test_command_refuses_an_unwritable_output_directory(tmp_path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(SystemExit) as info:
        main(["map", "--speeds", "20,60", "--param", "initial.alpha", "--values", "0,0.01", "--duration", "40",
              "--no-progress", "-o", str(blocker / "map")])
    assert "cannot write to the output directory" in str(info.value)
