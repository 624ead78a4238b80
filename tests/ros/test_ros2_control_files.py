"""The shipped ros2_control files agree with the node: the <ros2_control> macro uses the plugin with the
sim's topics and the actuated joint only, the robot description has that joint, and the controllers YAML
drives it by position without taking the name of the sim's own forward-command topic."""

from __future__ import annotations

import re
from pathlib import Path
from xml.etree import ElementTree

import yaml

from flutter_ros.fin import topics
from flutter_ros.ros.parameters import all_parameter_defaults

REPO = Path(__file__).resolve().parents[2]
XACRO = "{http://www.ros.org/wiki/xacro}"


def _macro_defaults(macro: ElementTree.Element) -> dict[str, str]:
    return dict(re.findall(r"(\w+):=(\S+)", macro.get("params")))


def test_ros2_control_macro_is_the_topic_plugin_on_the_sims_topics() -> None:
    root = ElementTree.parse(REPO / "urdf" / "flutter_fin.ros2_control.xacro").getroot()
    macro = root.find(f"{XACRO}macro")
    defaults = _macro_defaults(macro)
    assert defaults["joint_commands_topic"] == topics.JOINT_COMMANDS.name
    assert defaults["joint_states_topic"] == topics.JOINT_STATES.name
    assert float(defaults["max_offset"]) == all_parameter_defaults()["limits.max_offset"]
    control = macro.find("ros2_control")
    hardware = control.find("hardware")
    assert hardware.find("plugin").text == "joint_state_topic_hardware_interface/JointStateTopicSystem"
    params = {p.get("name"): p.text for p in hardware.findall("param")}
    assert params["joint_commands_topic"] == "${joint_commands_topic}"
    assert params["joint_states_topic"] == "${joint_states_topic}"
    joints = control.findall("joint")
    assert [j.get("name") for j in joints] == [topics.ACTUATED_JOINT]  # alpha would unpair names and positions
    assert [c.get("name") for c in joints[0].findall("command_interface")] == ["position"]
    assert {s.get("name") for s in joints[0].findall("state_interface")} == {"position", "velocity", "effort"}


def test_robot_description_has_the_sims_joints() -> None:
    root = ElementTree.parse(REPO / "urdf" / "flutter_fin.urdf.xacro").getroot()
    moving = [j.get("name") for j in root.findall("joint") if j.get("type") != "fixed"]
    assert moving == list(topics.JOINT_NAMES)
    args = {a.get("name"): a.get("default") for a in root.findall(f"{XACRO}arg")}
    assert args == {"joint_commands_topic": topics.JOINT_COMMANDS.name, "joint_states_topic": topics.JOINT_STATES.name,
                    "max_offset": str(all_parameter_defaults()["limits.max_offset"])}
    # beside it, no package lookup: the pip install's sim expands it without an ament index
    assert root.find(f"{XACRO}include").get("filename") == "flutter_fin.ros2_control.xacro"


def test_controllers_drive_the_actuated_joint_by_position() -> None:
    config = yaml.safe_load((REPO / "config" / "fin_controllers.yaml").read_text())
    manager = config["controller_manager"]["ros__parameters"]
    controllers = {name for name, value in manager.items() if isinstance(value, dict)}
    own_topic_controller = topics.COMMANDS.name.split("/")[1]  # /fin_controller/commands
    assert own_topic_controller not in controllers
    assert manager["update_rate"] == all_parameter_defaults()["time.publish_rate"]
    for name in controllers - {"joint_state_broadcaster"}:
        params = config[name]["ros__parameters"]
        assert params["joints"] == [topics.ACTUATED_JOINT]
        assert params.get("interface_name", "position") == "position"


def test_the_controller_manager_gets_the_description_from_the_sims_topic() -> None:
    """Jazzy's controller_manager (ros2_control 4.14, controller_manager/src/controller_manager.cpp,
    init_controller_manager) reads no robot_description parameter: it subscribes to ``robot_description`` with
    ``rclcpp::QoS(1).transient_local()`` and waits. The launch file passes none and remaps nothing, and starts
    the sim, which publishes there (display.robot_description; its QoS: tests/ros/test_markers.py)."""
    import ast

    tree = ast.parse((REPO / "launch" / "sim_with_ros2_control.launch.py").read_text())
    calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, "id", "") == "Node"]
    keywords = [{k.arg: k.value for k in call.keywords} for call in calls]
    (manager,) = [k for k in keywords if ast.literal_eval(k["executable"]) == "ros2_control_node"]
    assert "remappings" not in manager
    names = {ast.literal_eval(key) for item in manager["parameters"].elts if isinstance(item, ast.Dict)
             for key in item.keys}
    assert "robot_description" not in names
    assert "sim.launch.py" in {c.value for c in ast.walk(tree) if isinstance(c, ast.Constant)}
    assert all_parameter_defaults()["display.robot_description"] is True
    assert "robot_description:=" not in (REPO / "docs" / "node.md").read_text()
