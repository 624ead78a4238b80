"""Every benchmark in bench/ runs in its ``--smoke`` setting (seconds), so that none can rot unnoticed.

The smoke figures mean nothing (tiny sizes on a shared machine); what is checked is that each bench
runs to the end, prints its summary and writes its JSON (or markdown) result; the benches whose smoke
checks its own results (validate_paper, bench_analysis) print ``smoke: ok`` only when those hold. Each
test names the bench files it covers; the first test fails when a bench is added without a smoke test here.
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
#: bench script -> (extra arguments, result file under bench/results or {tmp}, text its summary prints)
SMOKE = {
    "bench_stepper.py": ([], "bench_stepper.json", "best compiled batch"),
    "bench_commands.py": ([], "bench_commands.json", "closed-loop tick / tick"),
    "bench_sweep.py": ([], "bench_sweep.json", "Fig. 4 sweep"),
    "bench_map.py": ([], "bench_map.json", "response map"),
    "bench_lco.py": ([], "bench_lco.json", "periodic-orbit diagram"),
    "bench_recorder.py": ([], None, "on/off"),
    "bench_node.py": ([], "bench_node.json", "sim node benchmark"),
    "bench_flush.py": ([], None, "flush 0.1 s"),
    "bench_kill.py": ([], None, "kills: states lost"),
    "soak_node.py": ([], None, "exit code"),
    "validate_paper.py": (["--output", "{tmp}/validation.md"], None, "validate_paper smoke: ok"),
    "bench_analysis.py": (["--out", "{tmp}"], "{tmp}/bench_analysis.json", "bench_analysis smoke: ok"),
    "bench_monitor.py": (["--out", "{tmp}"], "{tmp}/bench_monitor.json", "classification of a 10 s window"),
    "bench_foxglove.py": ([], "bench_foxglove.json", "sim display outputs"),
    "bench_controller_realtime.py": ([], None, "| 25 (250) |"),
}
NEEDS_ROS = {"bench_node.py", "bench_kill.py", "soak_node.py", "bench_monitor.py", "bench_foxglove.py",
             "bench_controller_realtime.py"}
#: benches with their own smoke test below (more to check than the summary line)
OWN_TEST = {"validate_paper.py"}


def test_every_bench_has_a_smoke_run() -> None:
    assert sorted(p.name for p in BENCH.glob("*.py")) == sorted(SMOKE)


def _run(script: str, tmp_path: Path) -> str:
    extra, _, _ = SMOKE[script]
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    args = [a.format(tmp=tmp_path) for a in extra]
    out = subprocess.run([sys.executable, str(BENCH / script), "--smoke", *args], cwd=REPO, env=env,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, f"{script} --smoke failed:\n{out.stdout[-3000:]}\n{out.stderr[-3000:]}"
    return out.stdout


@pytest.mark.parametrize("script", sorted(set(SMOKE) - NEEDS_ROS - OWN_TEST))
def test_bench_smoke(script: str, tmp_path: Path) -> None:
    stdout = _run(script, tmp_path)
    _, result, summary = SMOKE[script]
    assert summary in stdout
    if result is not None:
        data = json.loads(_result_path(result, tmp_path).read_text())
        assert data


def _result_path(result: str, tmp_path: Path) -> Path:
    return Path(result.format(tmp=tmp_path)) if "{tmp}" in result else BENCH / "results" / result


def test_validate_paper_smoke_writes_outside_docs(tmp_path: Path) -> None:
    """The smoke regenerates every section and figure into tmp, and leaves docs/ as it was."""
    docs = REPO / "docs"
    before = {p: p.stat().st_mtime_ns for p in [docs / "validation.md", *(docs / "figures").glob("*.png")]}
    stdout = _run("validate_paper.py", tmp_path)
    assert "validate_paper smoke: ok" in stdout
    text = (tmp_path / "validation.md").read_text()
    assert "## 9. Response maps" in text and "## 10. Periodic orbits" in text and "## Appendix" in text
    assert {p.name for p in (tmp_path / "figures").glob("*.png")} == {
        "fig4_frequency_speed.png", "fig4_forward_wing.png", "map_alpha0_rear_wing.png",
        "map_alpha0_forward_wing.png", "lco_diagram.png", "lco_low_speed.png"}
    assert {p: p.stat().st_mtime_ns for p in before} == before


def test_maps_section_splices_in_place(monkeypatch: pytest.MonkeyPatch) -> None:
    """--maps-only replaces section 9 between its markers, or inserts it before the appendix once."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("validate_paper", BENCH / "validate_paper.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, "validate_paper", module)  # its dataclasses look their module up there
    spec.loader.exec_module(module)
    section = f"{module.MAPS_BEGIN}\n## 9. maps\nnew\n{module.MAPS_END}\n"
    doc = "# t\n## 8. x\ntext\n## Appendix: rows\n| 1 |\n"
    once = module.splice_maps_section(doc, section)
    assert once.index("## 8. x") < once.index("## 9. maps") < once.index("## Appendix")
    replaced = module.splice_maps_section(once, section.replace("new", "newer"))
    assert replaced.count(module.MAPS_BEGIN) == 1 and "newer" in replaced and "\nnew\n" not in replaced
    assert replaced.endswith("## Appendix: rows\n| 1 |\n")


@pytest.mark.ros
@pytest.mark.slow
def test_node_bench_smoke(tmp_path: Path) -> None:
    stdout = _run("bench_node.py", tmp_path)
    assert "sim node benchmark" in stdout and "target CPU" in stdout


@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.parametrize("script", ["bench_kill.py", "soak_node.py", "bench_controller_realtime.py"])
def test_node_fault_bench_smoke(script: str, tmp_path: Path) -> None:
    assert SMOKE[script][2] in _run(script, tmp_path)


@pytest.mark.ros
@pytest.mark.slow
def test_monitor_bench_smoke(tmp_path: Path) -> None:
    """The sim alone and with the monitor: both ran (tick windows), and the monitor reported its classification."""
    assert SMOKE["bench_monitor.py"][2] in _run("bench_monitor.py", tmp_path)
    data = json.loads((tmp_path / "bench_monitor.json").read_text())
    assert data["alone"]["windows"] > 0 and data["with_monitor"]["windows"] > 0
    assert data["with_monitor"]["monitor reports"] > 0 and data["alone"]["monitor reports"] == 0


@pytest.mark.ros
@pytest.mark.slow
def test_foxglove_bench_smoke(tmp_path: Path) -> None:
    """The three configurations ran in one run, and the protocol client received the sim's states."""
    assert SMOKE["bench_foxglove.py"][2] in _run("bench_foxglove.py", tmp_path)
    data = json.loads((BENCH / "results" / "bench_foxglove.json").read_text())
    assert len(data["medians"]) == 3 and all(len(runs) == 1 for runs in data["runs"].values())
    (served,) = data["runs"]["markers + Foxglove, 1 client"]
    assert served["client_counts"]["/fin/joint_states"] > 0 and served["client_counts"]["/robot_description"] == 1
