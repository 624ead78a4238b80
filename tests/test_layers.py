"""The package's floors, read from its imports with :mod:`ast` (imports inside functions and under
``TYPE_CHECKING`` included): every room (a subpackage of flutter_ros, or one of its top-level modules) imports
only rooms of lower floors, no modules import each other in a circle, and the core imports no ROS package."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import pytest

from tests.source_imports import absolute_imports, imported_modules

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "flutter_ros"

#: The floors from the ground up. A room imports only rooms of lower floors, never one beside it.
FLOORS: tuple[tuple[str, ...], ...] = (
    ("__init__", "extras", "executables"),  # the version, the optional extras, the install's command lines
    ("model", "bag"),  # the fin model; beside it the generic MCAP recorder and reader, which knows no fin
    ("integrate",),  # the steppers on the model
    ("analysis",),  # studies and analysis make one floor of the core: studies classify with analysis,
    ("studies",),  # analysis knows nothing of studies
    ("fin",),  # the SI fin adapter for a live run
    ("runs",),  # a recorded fin run and its report
    ("ros",),  # the thin ROS 2 layer
    ("controllers",),  # example controllers (on the ROS layer)
    ("testing", "commands"),  # the pytest plugin; the sub-commands of flutter-ros
    ("cli",),  # flutter-ros: loads the sub-commands by name
    ("__main__",),
)
#: Rooms that import no ROS package: the core (bag/ may use rclpy when it is there, the ROS layer above does)
CORE = ("model", "integrate", "analysis", "studies", "fin", "runs")
#: The ROS client library and the message/launch packages the project uses
ROS_PACKAGES = {"rclpy", "rcl_interfaces", "std_msgs", "sensor_msgs", "geometry_msgs", "std_srvs", "diagnostic_msgs",
                "rosgraph_msgs", "builtin_interfaces", "ament_index_python", "launch", "launch_ros"}

Graph = Mapping[str, set[str]]


def _modules() -> dict[str, Path]:
    """Dotted module name → file, for every module of the package (a package by its ``__init__.py``)."""
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


def _graph() -> dict[str, set[str]]:
    """Module → the package's modules it imports (itself left out)."""
    modules = _modules()
    known = set(modules)
    return {name: imported_modules(path, known) - {name} for name, path in modules.items()}


def room(module: str) -> str:
    """The room of a dotted module name: ``flutter_ros.fin.topics`` → ``fin``, ``flutter_ros`` → ``__init__``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def back_arrows(graph: Graph, floors: tuple[tuple[str, ...], ...]) -> list[str]:
    """``"a -> b"`` for every import of a module of another room on the same or a higher floor."""
    floor = {name: level for level, rooms in enumerate(floors) for name in rooms}
    return sorted(f"{m} -> {n}" for m, imported in graph.items() for n in imported
                  if room(m) != room(n) and floor[room(n)] >= floor[room(m)])


def circles(graph: Graph) -> list[list[str]]:
    """The modules that import each other in a loop: the strongly connected components of more than one
    module (Tarjan's algorithm, iterative), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    found: list[list[str]] = []
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph.get(start, ()))))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on_stack.add(start)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is None:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    component = []
                    while True:
                        member = stack.pop()
                        on_stack.discard(member)
                        component.append(member)
                        if member == node:
                            break
                    if len(component) > 1:
                        found.append(sorted(component))
            elif child not in index:
                index[child] = low[child] = len(index)
                stack.append(child)
                on_stack.add(child)
                work.append((child, iter(sorted(graph.get(child, ())))))
            elif child in on_stack:
                low[node] = min(low[node], index[child])
    return sorted(found)


def test_every_room_has_a_floor() -> None:
    placed = {name for rooms in FLOORS for name in rooms}
    assert not {room(m) for m in _modules()} - placed


def test_no_import_runs_back_up_a_floor() -> None:
    assert back_arrows(_graph(), FLOORS) == []


def test_no_circle_among_the_modules() -> None:
    assert circles(_graph()) == []


@pytest.mark.parametrize("layer", CORE)
def test_the_core_imports_no_ros(layer: str) -> None:
    found = {str(p.relative_to(ROOT)): bad for p in sorted((PACKAGE / layer).rglob("*.py"))
             if (bad := [name for name in absolute_imports(p) if name.split(".")[0] in ROS_PACKAGES])}
    assert not found, found


def test_the_checks_see_a_back_arrow_and_a_circle() -> None:
    graph = {"flutter_ros.model.a": {"flutter_ros.fin.b"}, "flutter_ros.fin.b": {"flutter_ros.model.a"},
             "flutter_ros.fin.c": {"flutter_ros.model.a"}, "flutter_ros.model.d": set()}
    assert back_arrows(graph, (("model",), ("fin",))) == ["flutter_ros.model.a -> flutter_ros.fin.b"]
    assert back_arrows(graph, (("model", "fin"),)) == ["flutter_ros.fin.b -> flutter_ros.model.a",
                                                        "flutter_ros.fin.c -> flutter_ros.model.a",
                                                        "flutter_ros.model.a -> flutter_ros.fin.b"]
    assert circles(graph) == [["flutter_ros.fin.b", "flutter_ros.model.a"]]
    assert circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_the_import_reader_resolves_submodules(tmp_path: Path) -> None:
    module = tmp_path / "m.py"
    module.write_text("def f():\n    from flutter_ros.fin import topics, Topic\n    import rclpy.node\n"
                      "from flutter_ros.analysis import Trajectory\n")
    known = {"flutter_ros.fin", "flutter_ros.fin.topics", "flutter_ros.analysis", "flutter_ros.analysis.trajectory"}
    assert imported_modules(module, known) == {"flutter_ros.fin", "flutter_ros.fin.topics", "flutter_ros.analysis"}
    assert absolute_imports(module) == ["flutter_ros.analysis", "flutter_ros.fin", "rclpy.node"]
