"""The processes a closed-loop test starts: the sim executable's command line, and stopping a process."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

__all__ = ["sim_command", "stop_process"]


def sim_command() -> list[str]:
    """argv of the installed ``sim`` executable (or the module fallback), without ``--ros-args``."""
    exe = shutil.which("sim", path=os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")]))
    return [exe] if exe else [sys.executable, "-m", "flutter_ros.ros.sim_node"]


def stop_process(p: subprocess.Popen[bytes]) -> None:
    """SIGINT ``p`` and wait up to 10 s for it, then kill it."""
    if p.poll() is None:
        p.send_signal(signal.SIGINT)
        try:
            p.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
