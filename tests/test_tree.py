"""The test tree mirrors the package: each subpackage of flutter_ros has its tests in a package of the same
name under tests/ (with ``__init__.py``), and tests import their helpers by their full ``tests.`` name, never
by a bare module name that works only when pytest happens to put that folder on ``sys.path``."""

from __future__ import annotations

from pathlib import Path

from tests.source_imports import absolute_imports

ROOT = Path(__file__).resolve().parents[1]


def _helper_modules() -> set[str]:
    """Names of the modules under tests/ that are not test modules (helpers, conftest)."""
    return {p.stem for p in (ROOT / "tests").rglob("*.py") if not p.stem.startswith("test_") and p.stem != "__init__"}


def test_every_subpackage_has_a_test_package() -> None:
    subpackages = sorted(p.parent.name for p in (ROOT / "flutter_ros").glob("*/__init__.py"))
    assert subpackages, "no subpackages found"
    missing = [name for name in subpackages if not (ROOT / "tests" / name / "__init__.py").is_file()]
    assert not missing, f"flutter_ros subpackages without tests/<name>/__init__.py: {missing}"


def test_test_folders_are_packages() -> None:
    folders = {p.parent for p in (ROOT / "tests").rglob("test_*.py")}
    assert not [str(f.relative_to(ROOT)) for f in folders if not (f / "__init__.py").is_file()]


def test_helpers_are_imported_by_their_full_name() -> None:
    helpers = _helper_modules()
    bare = []
    for path in sorted((ROOT / "tests").rglob("*.py")):
        names = absolute_imports(path)
        bare += [f"{path.relative_to(ROOT)}: {name}" for name in names if name.split(".")[0] in helpers]
    assert not bare, bare
