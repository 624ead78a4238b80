"""Where the compiled kernels' machine code is cached, decided once before they are defined.

numba's ``cache=True`` keys a cached function on its own source file only: a kernel that calls into
another file (``compiled_dense`` replays ``compiled_step.exact_step``, which inlines
``compiled_segment``) would load stale machine code after that other file changed. So every kernel is
cached in one directory named after a hash of all the kernel sources (:data:`KERNEL_SOURCES`), and a
change to any of them starts a fresh directory. The base directory is chosen up front, with a clear
warning instead of numba's error when none can be written:

1. ``NUMBA_CACHE_DIR`` if set and writable (a set but unwritable one is reported, then skipped);
2. the package's own ``__pycache__`` (an editable or user install);
3. ``$XDG_CACHE_HOME/flutter_ros/numba`` (default ``~/.cache/flutter_ros/numba``), for a read-only
   install (a system or ROS install tree);
4. none: the kernels are compiled in memory at the first call of every process (see the README for
   what that costs), with a warning naming the directories tried.

:data:`CACHE` is True when a directory was found; :data:`CACHE_DIR` is the directory used
(``<base>/kernels-<hash>``; None in case 4). Directories of older sources are left in place (another
install of another version may still use them); deleting them is always safe.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import warnings
from pathlib import Path

import numba

__all__ = ["CACHE", "CACHE_DIR", "KERNEL_SOURCES", "JitCacheWarning", "writable", "sources_digest"]

#: the modules whose numba functions are cached (every file of this package that defines one), and the modules
#: whose functions, constants and records they compile in (the Lyapunov fit's accumulator and status codes, the
#: Hermite root, the table records)
KERNEL_SOURCES: tuple[str, ...] = ("compiled_kernels.py", "compiled_step.py", "compiled_segment.py",
                                   "compiled_dense.py", "jit_cache.py", "batch_base.py", "hermite.py",
                                   "region_tables.py")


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


def sources_digest(paths: list[Path] | tuple[Path, ...]) -> str:
    """First 16 hex digits of the SHA-256 of the files at ``paths``, in order (name and bytes of each).

    Parameters
    ----------
    paths : sequence of Path
        Source files; a missing one counts as empty.

    Returns
    -------
    str
        The digest naming a cache directory: it changes when any file's name or content changes.
    """
    digest = hashlib.sha256()
    for path in paths:
        digest.update(path.name.encode() + b"\0")
        digest.update(path.read_bytes() if path.is_file() else b"")
        digest.update(b"\0")
    return digest.hexdigest()[:16]


def _choose() -> tuple[bool, Path | None]:
    package = Path(__file__).resolve().parent
    leaf = "kernels-" + sources_digest(tuple(package / name for name in KERNEL_SOURCES))
    tried: list[str] = []
    env = os.environ.get("NUMBA_CACHE_DIR")
    bases: list[tuple[str, Path]] = []
    if env:
        bases.append((f"NUMBA_CACHE_DIR={env}", Path(env)))
    bases.append((str(package / "__pycache__"), package / "__pycache__"))
    bases.append((str(Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "flutter_ros" / "numba"),
                  Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "flutter_ros" / "numba"))
    for label, base in bases:
        chosen = base / leaf
        if writable(chosen):
            numba.config.CACHE_DIR = str(chosen)
            if tried:
                warnings.warn(f"{tried[0]} is not writable: the compiled kernels are cached in {chosen}",
                              JitCacheWarning, stacklevel=3)
            return True, chosen
        tried.append(label)
    # numba itself would try NUMBA_CACHE_DIR again for every function: from here on it is out of the way
    numba.config.CACHE_DIR = ""
    warnings.warn("no writable cache directory for the compiled kernels (tried " + ", ".join(tried)
                  + "): they are compiled again in every process (see the README for the cost); "
                  "set NUMBA_CACHE_DIR to a writable directory to keep them", JitCacheWarning, stacklevel=3)
    return False, None


CACHE, CACHE_DIR = _choose()
