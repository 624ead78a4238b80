"""The absolute imports of a Python source file, read with :mod:`ast` (top level and inside functions alike):
what the layering, test-tree and dependency checks inspect."""

from __future__ import annotations

import ast
from pathlib import Path


def _walk_imports(path: Path) -> list[tuple[str, tuple[str, ...]]]:
    """``(module, names)`` of every absolute import in the file at ``path``: ``import a.b`` gives ``("a.b", ())``,
    ``from a.b import c, d`` gives ``("a.b", ("c", "d"))``; relative imports are left out."""
    found: list[tuple[str, tuple[str, ...]]] = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found += [(alias.name, ()) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.append((node.module, tuple(alias.name for alias in node.names)))
    return found


def absolute_imports(path: Path) -> list[str]:
    """Dotted module names imported by the file at ``path`` (``import a.b`` and ``from a.b import c`` give
    ``a.b``; relative imports are left out), in source order of the syntax tree walk."""
    return [module for module, _ in _walk_imports(path)]


def imported_modules(path: Path, known: set[str]) -> set[str]:
    """The modules among ``known`` (dotted names) that the file at ``path`` imports: ``from a import b``
    counts as importing the module ``a.b`` when that is one of ``known``, else ``a``."""
    out: set[str] = set()
    for module, names in _walk_imports(path):
        submodules = {f"{module}.{name}" for name in names} & known
        out |= submodules
        if module in known and (not names or len(submodules) < len(names)):
            out.add(module)  # a name that is not a submodule comes from the module itself
    return out
