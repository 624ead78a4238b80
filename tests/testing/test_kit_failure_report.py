"""A failing closed-loop test keeps its bag and names it, with the analyze command, in the failure message."""

import os
from importlib.metadata import entry_points
from pathlib import Path

FAILING_TEST = '''
import pytest
from flutter_ros.controllers.laws import ZeroOffset

def test_fails(fin_sim):
    r = fin_sim.run(ZeroOffset(), speed=200.0, duration=0.2)
    assert r.lco_amplitude() < 0.0, "deliberately failing"

def test_passes(fin_sim):
    fin_sim.run(ZeroOffset(), speed=200.0, duration=0.1)
'''


def test_failed_test_keeps_its_bag(pytester, ros_domain):
    pytester.makepyfile(test_user=FAILING_TEST)
    root = Path(__file__).resolve().parents[2]
    os.environ["PYTHONPATH"] = os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")])
    installed = any(ep.value == "flutter_ros.testing.plugin" for ep in entry_points(group="pytest11"))
    plugin = [] if installed else ["-p", "flutter_ros.testing.plugin"]  # installed: the entry point loads it
    result = pytester.runpytest_subprocess(*plugin, "-p", "no:cacheprovider")
    result.assert_outcomes(failed=1, passed=1)
    kept = [line[line.index("kept bag: "):] for line in result.outlines if "kept bag: " in line]
    assert kept, result.stdout.str()
    bag = Path(kept[0].split()[2])
    assert f"flutter-ros analyze {bag}" in kept[0]
    assert (bag / "metadata.yaml").is_file() and (bag / f"{bag.name}_0.mcap").is_file()
    assert not list(bag.parents[1].glob("bags_test_passes*/run1"))  # a passing test's bag is deleted
