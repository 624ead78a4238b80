"""The absolute imports of a Python source file, read with :mod:`ast` (top level and inside functions alike):
what the layering, test-tree and dependency checks inspect."""

from __future__ import annotations

import ast
from pathlib import Path


def absolute_imports(path: Path) -> list[str]:
    """Dotted module names imported by the file at ``path`` (``import a.b`` and ``from a.b import c`` give
    ``a.b``; relative imports are left out), in source order of the syntax tree walk."""
    names: list[str] = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.append(node.module)
    return names
