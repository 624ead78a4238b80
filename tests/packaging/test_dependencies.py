"""Every package that flutter_ros imports at run time is declared: a PyPI distribution in setup.py's
install_requires (or, when only an optional feature imports it, in extras_require) and in package.xml
as an ``exec_depend`` (rosdep key ``python3-<name>``); a ROS package in package.xml under its own name.
No module imports a private (underscore) module of a dependency.

The imports are read from the source with :mod:`ast` (top level and inside functions alike), and each
import name is mapped to the distribution that installed it (``importlib.metadata``), so a new import
of an undeclared package fails here rather than on a user's machine.
"""

from __future__ import annotations

import ast
import importlib.metadata
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from tests.source_imports import absolute_imports

REPO = Path(__file__).resolve().parents[2]
PACKAGE = REPO / "flutter_ros"

#: Imports that need no declaration, with the reason.
PROVIDED = {
    # flutter_ros/testing/plugin.py is loaded only by pytest itself (the pytest11 entry point)
    ("pytest", "flutter_ros/testing/plugin.py"),
}
#: rosdep keys that are not ``python3-<distribution name>``.
ROSDEP_KEYS = {"pyyaml": "python3-yaml", "xacro": "xacro"}  # xacro: a ROS package, also on PyPI


def _normalized(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def _imports() -> dict[str, set[str]]:
    """Top-level third-party import names -> the package files that import them."""
    found: dict[str, set[str]] = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        relative = path.relative_to(REPO).as_posix()
        for name in absolute_imports(path):
            top = name.split(".")[0]
            if top != "flutter_ros" and top not in sys.stdlib_module_names:
                found.setdefault(name, set()).add(relative)
    return found


def _setup_requirements() -> tuple[set[str], set[str]]:
    """(install_requires, the union of extras_require) as normalized distribution names."""
    tree = ast.parse((REPO / "setup.py").read_text(encoding="utf-8"))
    call = next(n for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, "id", "") == "setup")
    keywords = {k.arg: k.value for k in call.keywords}

    def names(specs: list[str]) -> set[str]:
        return {_normalized(re.split(r"[<>=!~\[; ]", spec, maxsplit=1)[0]) for spec in specs}

    required = names(ast.literal_eval(keywords["install_requires"]))
    extras = ast.literal_eval(keywords["extras_require"])
    return required, names([spec for specs in extras.values() for spec in specs])


def _exec_depends() -> set[str]:
    root = ET.parse(REPO / "package.xml").getroot()
    return {element.text.strip() for element in root.iter("exec_depend") if element.text}


def _distributions(import_name: str) -> list[str]:
    top = import_name.split(".")[0]
    return importlib.metadata.packages_distributions().get(top, [])


IMPORTS = _imports()
REQUIRED, EXTRAS = _setup_requirements()
EXEC_DEPENDS = _exec_depends()


def _third_party() -> list[tuple[str, str]]:
    """(top-level import name, one importing file) for each undeclared-by-default import."""
    tops: dict[str, set[str]] = {}
    for name, files in IMPORTS.items():
        tops.setdefault(name.split(".")[0], set()).update(files)
    return [
        (top, sorted(files)[0])
        for top, files in sorted(tops.items())
        if not all((top, file) in PROVIDED for file in files)
    ]


def test_the_scan_sees_the_known_imports() -> None:
    tops = {name.split(".")[0] for name in IMPORTS}
    assert {"numpy", "scipy", "yaml", "mcap", "mcap_ros2", "rclpy", "std_msgs"} <= tops


@pytest.mark.parametrize(("top", "example"), _third_party(), ids=[t for t, _ in _third_party()])
def test_every_run_time_import_is_declared(top: str, example: str) -> None:
    distributions = _distributions(top)
    assert distributions, f"{top} (imported by {example}) is not installed by any distribution"
    ros_package = any(d.startswith("ros-") for d in distributions)
    if ros_package:
        # a ROS package from the Jazzy wheels: rosdep resolves it by its package name
        assert top in EXEC_DEPENDS, f"{top} (imported by {example}) is missing from package.xml <exec_depend>"
        return
    names = {_normalized(d) for d in distributions}
    declared = names & (REQUIRED | EXTRAS)
    assert declared, f"{top} (imported by {example}) is in neither install_requires nor extras_require of setup.py"
    if names & REQUIRED:
        distribution = min(names & REQUIRED)
        key = ROSDEP_KEYS.get(distribution, f"python3-{distribution}")
        assert key in EXEC_DEPENDS, f"{top} ({distribution}, imported by {example}) is missing: <exec_depend>{key}"


def test_every_install_requirement_is_a_package_xml_exec_depend() -> None:
    missing = {
        name for name in REQUIRED - {"setuptools"} if ROSDEP_KEYS.get(name, f"python3-{name}") not in EXEC_DEPENDS
    }
    assert not missing, f"install_requires without a package.xml exec_depend: {sorted(missing)}"


def test_no_private_module_of_a_dependency_is_imported() -> None:
    private = {
        f"{name} in {file}"
        for name, files in IMPORTS.items()
        for file in files
        if any(part.startswith("_") and not part.startswith("__") for part in name.split(".")[1:])
    }
    assert not private, f"private modules of dependencies imported: {sorted(private)}"
