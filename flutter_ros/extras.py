"""Optional dependencies (setup.py ``extras_require``): a clear error naming the extra when one is missing."""

from __future__ import annotations

import importlib.util

__all__ = ["EXTRAS", "require"]

#: the package's extras and the distributions each brings (see setup.py)
EXTRAS = {"plot": ("matplotlib",), "sweep": ("tqdm", "dask")}


def require(module: str, *, extra: str, purpose: str) -> None:
    """Raise ModuleNotFoundError, naming the extra to install, if top-level ``module`` is not installed.

    Parameters
    ----------
    module : str
        Top-level module name, e.g. "matplotlib".
    extra : str
        The extra of setup.py that provides it, e.g. "plot".
    purpose : str
        What needs it, for the message (e.g. "drawing a figure").
    """
    if importlib.util.find_spec(module) is None:
        raise ModuleNotFoundError(f"{purpose} needs {module}, which is not installed: "
                                  f"pip install 'flutter_ros[{extra}]' (or pip install {module})", name=module)
