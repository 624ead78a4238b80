"""The launch files, read without ``launch`` (not installable from PyPI): every Node names an executable
the package installs, every parameter it sets is one that executable declares, every LaunchConfiguration
is a declared argument, an included launch file exists and takes the arguments passed to it, and the
replay's command-line options exist. setup.py installs them all under share/flutter_ros/launch."""

from __future__ import annotations

import argparse
import ast
import re
from pathlib import Path

import pytest

from flutter_ros.controllers import lco_suppressor, pd_hold
from flutter_ros.ros import replay_node
from flutter_ros.ros.parameters import all_parameter_defaults

REPO = Path(__file__).resolve().parents[2]
LAUNCH = REPO / "launch"
LAUNCH_FILES = sorted(LAUNCH.glob("*.launch.py"))

#: What each executable declares (rclpy's use_sim_time is declared by every node).
_LAW_NODE = {"state_topic", "offset_topic", "state_reliability", "use_sim_time"}
DECLARED = {
    "sim": set(all_parameter_defaults()) | {"use_sim_time"},
    "pd_hold": set(pd_hold.GAINS) | _LAW_NODE,
    "lco_suppressor": set(lco_suppressor.GAINS) | _LAW_NODE,
    "replay": {"use_sim_time"},
    "response_monitor": {"state_topic", "response_topic", "window", "period", "divergence_bound", "use_sim_time"},
}


#: Nodes of other packages a launch file may start, with the parameters they take from it: ros2_control's
#: controller manager (ros2_control_node reads its controllers from a params file and, on Jazzy, the robot
#: description from the robot_description topic: never a robot_description parameter) and its spawner.
EXTERNAL = {("controller_manager", "ros2_control_node"): {"use_sim_time"}, ("controller_manager", "spawner"): set()}


def _console_scripts() -> set[str]:
    text = (REPO / "setup.py").read_text()
    block = text[text.index('"console_scripts"'):text.index("]", text.index('"console_scripts"'))]
    return set(re.findall(r'"([\w-]+) = ', block))


def _call_name(node: ast.AST) -> str:
    func = node.func if isinstance(node, ast.Call) else None
    if isinstance(func, ast.Name):
        return func.id
    if isinstance(func, ast.Attribute):
        return func.attr
    return ""


def _calls(tree: ast.AST, name: str) -> list[ast.Call]:
    return [n for n in ast.walk(tree) if isinstance(n, ast.Call) and _call_name(n) == name]


def _keyword(call: ast.Call, name: str) -> ast.AST | None:
    return next((k.value for k in call.keywords if k.arg == name), None)


def _arguments(tree: ast.AST) -> dict[str, list[str] | None]:
    """Declared launch arguments: name → choices (None when free)."""
    declared = {}
    for call in _calls(tree, "DeclareLaunchArgument"):
        choices = _keyword(call, "choices")
        declared[ast.literal_eval(call.args[0])] = None if choices is None else ast.literal_eval(choices)
    return declared


def _configurations(tree: ast.AST) -> set[str]:
    used = set()
    for call in _calls(tree, "LaunchConfiguration"):
        if isinstance(call.args[0], ast.Constant):
            used.add(call.args[0].value)
    return used


def _executables(call: ast.Call, declared: dict[str, list[str] | None]) -> list[str]:
    value = _keyword(call, "executable")
    if isinstance(value, ast.Constant):
        return [value.value]
    assert _call_name(value) == "LaunchConfiguration", ast.dump(value)
    choices = declared[ast.literal_eval(value.args[0])]
    assert choices, "an executable chosen by a launch argument needs choices"
    return choices


def _parameter_names(call: ast.Call) -> set[str]:
    parameters = _keyword(call, "parameters")
    if parameters is None:
        return set()
    names = set()
    for item in parameters.elts:
        if isinstance(item, ast.Dict):
            names |= {ast.literal_eval(k) for k in item.keys}
    return names


@pytest.mark.parametrize("path", LAUNCH_FILES, ids=[p.name for p in LAUNCH_FILES])
def test_nodes_name_installed_executables_and_declared_parameters(path: Path) -> None:
    tree = ast.parse(path.read_text())
    declared = _arguments(tree)
    nodes = _calls(tree, "Node")
    assert nodes, "a launch file of this package starts at least one node"
    for call in nodes:
        package = ast.literal_eval(_keyword(call, "package"))
        if package != "flutter_ros":
            executable = ast.literal_eval(_keyword(call, "executable"))
            assert (package, executable) in EXTERNAL, f"{path.name}: {package}/{executable}"
            assert _parameter_names(call) <= EXTERNAL[(package, executable)], f"{path.name}: {executable}"
            continue
        for executable in _executables(call, declared):
            assert executable in _console_scripts(), f"{path.name}: no executable {executable!r}"
            unknown = _parameter_names(call) - DECLARED[executable]
            assert not unknown, f"{path.name}: {executable} declares no parameter {sorted(unknown)}"


def test_sim_launch_arguments_set_declared_parameters_of_their_type() -> None:
    tree = ast.parse((LAUNCH / "sim.launch.py").read_text())
    table = next(n.value for n in ast.walk(tree)
                 if isinstance(n, ast.Assign) and getattr(n.targets[0], "id", "") == "PARAMETER_ARGUMENTS")
    defaults = all_parameter_defaults()
    declared = _arguments(tree)
    for key, value in zip(table.keys, table.values):
        argument = ast.literal_eval(key)
        parameter, type_name = ast.literal_eval(value.elts[0]), value.elts[1].id
        assert argument in declared, f"no launch argument {argument!r}"
        assert parameter in DECLARED["sim"], f"sim declares no parameter {parameter!r}"
        assert type(defaults[parameter]).__name__ == type_name, parameter


@pytest.mark.parametrize("path", LAUNCH_FILES, ids=[p.name for p in LAUNCH_FILES])
def test_every_launch_configuration_is_a_declared_argument(path: Path) -> None:
    tree = ast.parse(path.read_text())
    declared = set(_arguments(tree))
    assert _configurations(tree) <= declared, sorted(_configurations(tree) - declared)
    generate = [f for f in tree.body if isinstance(f, ast.FunctionDef) and f.name == "generate_launch_description"]
    assert len(generate) == 1


@pytest.mark.parametrize("name", ["sim_with_controller.launch.py", "sim_with_ros2_control.launch.py"])
def test_included_launch_file_exists_and_takes_the_arguments(name: str) -> None:
    path = LAUNCH / name
    tree = ast.parse(path.read_text())
    included = {c.value for c in ast.walk(tree) if isinstance(c, ast.Constant) and str(c.value).endswith(".launch.py")}
    assert included == {"sim.launch.py"}
    include = _calls(tree, "IncludeLaunchDescription")[0]
    passed = {ast.literal_eval(k) for k in _keyword(include, "launch_arguments").func.value.keys}
    sim_arguments = _arguments(ast.parse((LAUNCH / "sim.launch.py").read_text()))
    assert passed and passed <= set(sim_arguments)
    # an argument declared in both files offers the same choices
    for name, choices in _arguments(tree).items():
        if name in sim_arguments:
            assert choices == sim_arguments[name], name


def test_replay_launch_passes_only_options_replay_has() -> None:
    parser = argparse.ArgumentParser()
    replay_node.add_arguments(parser)
    options = {s for action in parser._actions for s in action.option_strings}
    tree = ast.parse((LAUNCH / "replay.launch.py").read_text())
    flags = {c.value for c in ast.walk(tree) if isinstance(c, ast.Constant) and str(c.value).startswith("--")}
    assert flags and flags <= options, sorted(flags - options)


def test_sim_launch_defaults_to_the_installed_params_file() -> None:
    text = (LAUNCH / "sim.launch.py").read_text()
    assert '"msg_config", "sim.yaml"' in text and (REPO / "msg_config" / "sim.yaml").is_file()


def test_setup_installs_the_launch_and_share_files() -> None:
    text = (REPO / "setup.py").read_text()
    for folder, pattern in (("launch", "launch/*.launch.py"), ("urdf", "urdf/*.xacro"), ("config", "config/*.yaml"),
                            ("layouts", "layouts/*.json")):
        assert f'(f"share/{{package_name}}/{folder}", sorted(glob("{pattern}")' in text, folder
        assert list(REPO.glob(pattern)), pattern
