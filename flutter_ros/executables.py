"""The package's command lines as this install names them: what the node, the bag tools and the test kit tell
a user to run."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

__all__ = ["command_hint"]


def command_hint(arguments: str) -> str:
    """The ``flutter-ros <arguments>`` command line that works in this install.

    pip puts ``flutter-ros`` in the environment's ``bin/`` (on PATH when it is activated; else named in
    full); colcon installs it in ``lib/flutter_ros`` only, where ``ros2 run flutter_ros flutter-ros`` finds it.
    """
    if shutil.which("flutter-ros"):
        return f"flutter-ros {arguments}"
    script = Path(sys.prefix) / "bin" / "flutter-ros"
    if script.is_file():
        return f"{script} {arguments}"
    return f"ros2 run flutter_ros flutter-ros {arguments}"
