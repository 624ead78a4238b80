"""Where the compiled kernels' machine code is cached, decided once before they are defined.

numba's ``cache=True`` writes the compiled code beside the source (``__pycache__``), else under
``NUMBA_CACHE_DIR``, else in the user's cache directory; when none can be written, defining a
cached function raises. Here the choice is made up front, with a clear warning instead:

1. ``NUMBA_CACHE_DIR`` if set and writable (a set but unwritable one is reported, then skipped);
2. the package's own ``__pycache__`` (an editable or user install);
3. ``$XDG_CACHE_HOME/flutter_ros/numba`` (default ``~/.cache/flutter_ros/numba``), for a read-only
   install (a system or ROS install tree);
4. none: the kernels are compiled in memory at the first call of every process (a few seconds,
   see the README), with a warning naming the directories tried.

:data:`CACHE` is True when a directory was found; :data:`CACHE_DIR` is it (None for 2. and 4.).
"""

from __future__ import annotations

import os
import tempfile
import warnings
from pathlib import Path

import numba

__all__ = ["CACHE", "CACHE_DIR", "JitCacheWarning", "writable"]


class JitCacheWarning(UserWarning):
    """The compiled kernels' cache directory is not writable (they still work, only compile again)."""


def writable(path: Path) -> bool:
    """Whether files can be created in ``path`` (made if missing)."""
    try:
        path.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=path).close()
    except OSError:
        return False
    return True


def _choose() -> tuple[bool, Path | None]:
    tried: list[str] = []
    env = os.environ.get("NUMBA_CACHE_DIR")
    if env:
        if writable(Path(env)):
            return True, Path(env)
        tried.append(f"NUMBA_CACHE_DIR={env}")
        # numba itself would try it again for every function; from here on it is out of the way
        numba.config.CACHE_DIR = ""
    here = Path(__file__).resolve().parent / "__pycache__"
    if writable(here):
        if env:
            warnings.warn(f"{tried[0]} is not writable: the compiled kernels are cached in {here}",
                          JitCacheWarning, stacklevel=3)
        return True, None
    tried.append(str(here))
    user = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "flutter_ros" / "numba"
    if writable(user):
        numba.config.CACHE_DIR = str(user)
        if env:
            warnings.warn(f"{tried[0]} is not writable: the compiled kernels are cached in {user}",
                          JitCacheWarning, stacklevel=3)
        return True, user
    tried.append(str(user))
    warnings.warn("no writable cache directory for the compiled kernels (tried " + ", ".join(tried)
                  + "): they are compiled again in every process (a few seconds at the first call); "
                  "set NUMBA_CACHE_DIR to a writable directory to keep them", JitCacheWarning, stacklevel=3)
    return False, None


CACHE, CACHE_DIR = _choose()
