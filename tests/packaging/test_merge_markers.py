"""No tracked text file keeps a merge-conflict marker (ruff catches them in Python; this covers docs and data)."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
MARKER = re.compile(rb"^(<{7} |>{7} |={7}$)", re.MULTILINE)
TEXT_SUFFIXES = {".md", ".py", ".txt", ".yaml", ".yml", ".xml", ".cfg", ".ini", ".toml", ".json", ".sh", ".launch"}


def _tracked() -> list[Path]:
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=REPO, capture_output=True, check=True, timeout=60).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    return [REPO / p for p in out.decode().split("\0") if p and Path(p).suffix in TEXT_SUFFIXES]


def test_no_conflict_markers_in_tracked_text_files() -> None:
    hits = [str(p.relative_to(REPO)) for p in _tracked() if p.is_file() and MARKER.search(p.read_bytes())]
    assert not hits, f"merge-conflict markers left in {hits}"
