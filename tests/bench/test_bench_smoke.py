"""Every benchmark in bench/ runs in its ``--smoke`` setting (seconds), so that none can rot unnoticed.

The smoke figures mean nothing (tiny sizes on a shared machine); what is checked is that each bench
runs to the end, prints its summary and writes its JSON (or markdown) result. Each test names the
bench files it covers; the first test fails when a bench is added without a smoke test here.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
BENCH = REPO / "bench"
#: bench script -> (extra arguments, result file under bench/results, text its summary prints)
SMOKE = {
    "bench_stepper.py": ([], "bench_stepper.json", "best compiled batch"),
    "bench_sweep.py": ([], "bench_sweep.json", "Fig. 4 sweep"),
    "bench_map.py": ([], "bench_map.json", "response map"),
    "bench_recorder.py": ([], None, "on/off"),
    "bench_node.py": ([], "bench_node.json", "sim node benchmark"),
    "bench_flush.py": ([], None, "flush 0.1 s"),
    "bench_kill.py": ([], None, "kills: states lost"),
    "soak_node.py": ([], None, "exit code"),
}
#: benches without a smoke setting yet, listed so that a new bench without one still fails the first test:
#: validate_paper.py (restructured meanwhile; regenerates docs/validation.md), bench_monitor.py and
#: bench_analysis.py (new on main meanwhile)
NO_SMOKE_YET = {"validate_paper.py", "bench_monitor.py", "bench_analysis.py"}
NEEDS_ROS = {"bench_node.py", "bench_kill.py", "soak_node.py"}


def test_every_bench_has_a_smoke_run() -> None:
    assert sorted(p.name for p in BENCH.glob("*.py")) == sorted(set(SMOKE) | NO_SMOKE_YET)


def _run(script: str, tmp_path: Path) -> str:
    extra, _, _ = SMOKE[script]
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    args = [a.format(tmp=tmp_path) for a in extra]
    out = subprocess.run([sys.executable, str(BENCH / script), "--smoke", *args], cwd=REPO, env=env,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, f"{script} --smoke failed:\n{out.stdout[-3000:]}\n{out.stderr[-3000:]}"
    return out.stdout


@pytest.mark.parametrize("script", sorted(set(SMOKE) - NEEDS_ROS))
def test_bench_smoke(script: str, tmp_path: Path) -> None:
    stdout = _run(script, tmp_path)
    _, result, summary = SMOKE[script]
    assert summary in stdout
    if result is not None:
        data = json.loads((BENCH / "results" / result).read_text())
        assert data


@pytest.mark.ros
@pytest.mark.slow
def test_node_bench_smoke(tmp_path: Path) -> None:
    stdout = _run("bench_node.py", tmp_path)
    assert "sim node benchmark" in stdout and "target CPU" in stdout


@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.parametrize("script", ["bench_kill.py", "soak_node.py"])
def test_node_fault_bench_smoke(script: str, tmp_path: Path) -> None:
    assert SMOKE[script][2] in _run(script, tmp_path)
