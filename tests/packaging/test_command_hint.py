"""The hints the node and tools print name a flutter-ros command that works in the running install."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from flutter_ros import executables


def test_on_path_the_plain_command(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(executables.shutil, "which", lambda name: f"/venv/bin/{name}")
    assert executables.command_hint("bag repair b") == "flutter-ros bag repair b"


def test_pip_venv_not_activated_the_full_path(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    (tmp_path / "bin").mkdir()
    (tmp_path / "bin" / "flutter-ros").write_text("#!/bin/sh\n")
    monkeypatch.setattr(executables.shutil, "which", lambda name: None)
    monkeypatch.setattr(sys, "prefix", str(tmp_path))
    assert executables.command_hint("analyze b") == f"{tmp_path / 'bin' / 'flutter-ros'} analyze b"


def test_colcon_install_ros2_run(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setattr(executables.shutil, "which", lambda name: None)
    monkeypatch.setattr(sys, "prefix", str(tmp_path))  # the system Python's prefix: no flutter-ros there
    assert executables.command_hint("bag repair b") == "ros2 run flutter_ros flutter-ros bag repair b"


def test_the_truncated_bag_error_carries_the_hint(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    from flutter_ros.bag import reader

    monkeypatch.setattr(executables.shutil, "which", lambda name: None)
    monkeypatch.setattr(sys, "prefix", str(tmp_path))
    err = reader._truncated_error(tmp_path / "x.mcap", tmp_path, "no footer")
    assert f"ros2 run flutter_ros flutter-ros bag repair {tmp_path}" in str(err)
