"""Every package that flutter_ros imports at run time is declared: ROS packages as package.xml
``exec_depend``, Python distributions in setup.py (``install_requires`` or an extra) and, unless only
an optional extra needs them, as a ``python3-*`` key of package.xml."""

from __future__ import annotations

import ast
import re
import sys
from importlib.metadata import packages_distributions
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: imported only inside the pytest plugin (pytest loads it, so pytest is there) and by what an extra brings
NOT_RUN_TIME = {"pytest"}
OPTIONAL = {"tqdm", "dask"}  # the "sweep" extra (flutter_ros.extras)
#: rosdep keys that are not python3-<distribution>
ROSDEP_KEYS = {"pyyaml": "python3-yaml"}


def _imported_top_level() -> set[str]:
    names: set[str] = set()
    for path in (ROOT / "flutter_ros").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names.update(alias.name.split(".")[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    return names - set(sys.stdlib_module_names) - {"flutter_ros", "__future__"}


def _normalized(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def test_run_time_imports_are_declared() -> None:
    package_xml = (ROOT / "package.xml").read_text(encoding="utf-8")
    exec_depends = set(re.findall(r"<exec_depend>([^<]+)</exec_depend>", package_xml))
    setup_text = (ROOT / "setup.py").read_text(encoding="utf-8")
    requirements = {_normalized(re.split(r"[<>=\[;]", r)[0]) for r in re.findall(r'"([A-Za-z][\w.\-]*(?:\[[\w,]+\])?'
                                                                                   r'(?:[<>=!][^"]*)?)"', setup_text)}
    distributions = packages_distributions()
    missing = []
    for module in sorted(_imported_top_level() - NOT_RUN_TIME):
        if module in exec_depends:
            continue  # a ROS package
        dists = {_normalized(d) for d in distributions.get(module, [module])}
        if not dists & requirements:
            missing.append(f"{module}: not in setup.py ({sorted(dists)})")
        elif module not in OPTIONAL and not {ROSDEP_KEYS.get(d, f"python3-{d}") for d in dists} & exec_depends:
            missing.append(f"{module}: no python3-* exec_depend in package.xml ({sorted(dists)})")
    assert not missing, missing
