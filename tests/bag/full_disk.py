"""A small tmpfs for full-disk and read-only tests; the test is skipped where mounting is not permitted."""

from __future__ import annotations

import errno
import os
import subprocess
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest


@contextmanager
def small_tmpfs(mount_point: Path, size: str = "64k") -> Iterator[Path]:
    """``mount -t tmpfs -o size=SIZE`` at ``mount_point`` for the block; ``pytest.skip`` if not permitted."""
    mount_point.mkdir(parents=True, exist_ok=True)
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(mount_point)],
                          capture_output=True, text=True)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({done.stderr.strip() or done.returncode})")
    try:
        yield mount_point
    finally:
        subprocess.run(["umount", "-l", str(mount_point)], check=False)


def remount_read_only(mount_point: Path) -> None:
    subprocess.run(["mount", "-o", "remount,ro", str(mount_point)], check=True)


def fill(folder: Path) -> None:
    """Write a filler file until the file system says ENOSPC."""
    block = b"\0" * 4096
    with open(folder / "filler", "wb", buffering=0) as out:
        while True:
            try:
                out.write(block)
            except OSError as err:
                if err.errno != errno.ENOSPC:
                    raise
                break
    os.sync()
