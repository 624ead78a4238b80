"""The Foxglove and PlotJuggler layouts of share/flutter_ros/layouts, generated from the topic names of
:mod:`flutter_ros.fin.topics`: β, α and the hinge moment against time, the β phase portrait (β̇ against
β) and the flight condition (U, V, offset), and in Foxglove the fin in 3-D. One layout serves a live sim and a
bag; tests/ros/test_layouts.py checks them against their consumers' own rules.

Regenerate after a change of the interface: ``python -m flutter_ros.ros.layouts layouts/`` (a test
checks the committed files are what this writes).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from xml.etree import ElementTree

from flutter_ros.fin import topics
from flutter_ros.fin.topics import Topic

__all__ = ["FOXGLOVE_FILE", "PANELS", "PANEL_TITLE_KEYS", "PLOTJUGGLER_FILE", "PLOTJUGGLER_STREAMER", "THREE_D_TITLE",
           "foxglove_layout", "foxglove_path", "main", "plotjuggler_curves", "plotjuggler_layout", "plotjuggler_path"]

FOXGLOVE_FILE = "flutter_ros.foxglove.json"
PLOTJUGGLER_FILE = "flutter_ros.plotjuggler.xml"

#: (title, series against time as (topic, field), phase portrait x/y or None).
PANELS: tuple[tuple[str, tuple[tuple[Topic, str], ...], tuple[tuple[Topic, str], tuple[Topic, str]] | None], ...] = (
    ("fin rotation beta [rad]", ((topics.JOINT_STATES, "position[beta]"),), None),
    ("body pitch alpha [rad]", ((topics.JOINT_STATES, "position[alpha]"),), None),
    ("hinge moment [N m]", ((topics.HINGE_MOMENT, "wrench.torque.y"),), None),
    ("beta phase portrait: beta rate [rad/s] vs beta [rad]", (),
     ((topics.JOINT_STATES, "position[beta]"), (topics.JOINT_STATES, "velocity[beta]"))),
    ("flight speed U [m/s]", ((topics.FLIGHT_CONDITION, "vector.x"),), None),
    ("V = U/(omega0 L) [-], actuator offset [rad]",
     ((topics.FLIGHT_CONDITION, "vector.y"), (topics.FLIGHT_CONDITION, "vector.z")), None),
)


def _split_joint(field: str) -> tuple[str, str] | None:
    """``position[beta]`` → (``position``, ``beta``); None for a plain path."""
    if field.endswith("]") and "[" in field:
        array, joint = field[:-1].split("[")
        if joint in topics.JOINT_NAMES:
            return array, joint
    return None


def foxglove_path(topic: Topic, field: str) -> str:
    """Foxglove's message path: ``/fin/joint_states.position[1]`` (JointState arrays by index).

    ``field`` is a dotted path in the message of ``topic`` (``wrench.torque.y``), or a JointState array
    with a joint name (``position[beta]``), which becomes the joint's index in
    :data:`~flutter_ros.fin.topics.JOINT_NAMES`.
    """
    joint = _split_joint(field)
    if joint is not None:
        return f"{topic.name}.{joint[0]}[{topics.JOINT_NAMES.index(joint[1])}]"
    return f"{topic.name}.{field}"


def plotjuggler_path(topic: Topic, field: str) -> str:
    """PlotJuggler's series name: ``/fin/joint_states/beta/position`` (its JointState parser names joints).

    ``field`` as in :func:`foxglove_path`, in the message of ``topic``; dots become slashes.
    """
    joint = _split_joint(field)
    if joint is not None:
        return f"{topic.name}/{joint[1]}/{joint[0]}"
    return f"{topic.name}/{field.replace('.', '/')}"


#: Where Foxglove and Lichtblick read a panel's title (Foxglove: @foxglove/studio-base util/layout.ts
#: PANEL_TITLE_CONFIG_KEY; Lichtblick 1.28: packages/suite-base/src/util/layout.ts). A ``title`` key is read by
#: neither.
PANEL_TITLE_KEYS = ("foxglovePanelTitle", "lichtblickPanelTitle")
#: The 3D panel: the markers and the robot description, in frame world.
THREE_D_TITLE = "the fin in 3-D: body pitch alpha, fin rotation beta (display.angle_scale)"
#: PlotJuggler's ROS 2 streamer (plotjuggler-ros-plugins, DataStreamROS2::name()).
PLOTJUGGLER_STREAMER = "ROS2 Topic Subscriber"


def _titled(title: str, config: dict) -> dict:
    return {**{key: title for key in PANEL_TITLE_KEYS}, **config}


def _plot_panel(title: str, series: tuple[tuple[Topic, str], ...],
                phase: tuple[tuple[Topic, str], tuple[Topic, str]] | None) -> dict:
    """A Plot panel with every key of Lichtblick's ``PlotConfig`` that is not optional."""
    panel: dict = {"showLegend": True, "legendDisplay": "floating", "showPlotValuesInLegend": False,
                   "showXAxisLabels": True, "showYAxisLabels": True, "isSynced": True, "sidebarDimension": 240}
    if phase is None:
        panel["paths"] = [{"value": foxglove_path(t, f), "enabled": True, "timestampMethod": "headerStamp"}
                          for t, f in series]
        panel["xAxisVal"] = "timestamp"
    else:
        (tx, fx), (ty, fy) = phase
        panel["paths"] = [{"value": foxglove_path(ty, fy), "enabled": True, "timestampMethod": "headerStamp"}]
        panel["xAxisVal"] = "custom"
        panel["xAxisPath"] = {"value": foxglove_path(tx, fx), "enabled": True}
    return _titled(title, panel)


def _three_d_panel() -> dict:
    """A 3D panel (Lichtblick's ``RendererConfig``): world followed, seen from the side (the pitch plane), the
    markers and the URDF shown."""
    camera = {"distance": 2.5, "perspective": True, "phi": 80.0, "thetaOffset": 90.0, "target": [0.0, 0.0, 0.0],
              "targetOffset": [0.0, 0.0, 0.0], "targetOrientation": [0.0, 0.0, 0.0, 1.0], "fovy": 45.0, "near": 0.01,
              "far": 5000.0}
    publish = {"type": "point", "poseTopic": "/move_base_simple/goal", "pointTopic": "/clicked_point",
               "poseEstimateTopic": "/initialpose", "poseEstimateXDeviation": 0.5, "poseEstimateYDeviation": 0.5,
               "poseEstimateThetaDeviation": 0.26179939}
    return _titled(THREE_D_TITLE, {
        "cameraState": camera, "followMode": "follow-pose", "followTf": "world", "scene": {}, "transforms": {},
        "topics": {topics.MARKERS.name: {"visible": True}, topics.ROBOT_DESCRIPTION.name: {"visible": True}},
        "layers": {"grid": {"layerId": "foxglove.Grid", "visible": True, "frameId": "world", "size": 2,
                            "divisions": 20, "lineWidth": 1, "color": "#248eff80", "position": [0, 0, 0],
                            "rotation": [0, 0, 0]}},
        "publish": publish, "imageMode": {}})


def foxglove_layout() -> dict:
    """A Foxglove / Lichtblick layout: the Plot panels (header stamps as time: the sim time of each state, live or
    in a bag) and a 3D panel, with the fields the layout import requires (``playbackConfig``)."""
    config = {f"Plot!flutter{i}": _plot_panel(*panel) for i, panel in enumerate(PANELS)}
    config["3D!flutter"] = _three_d_panel()
    ids = list(config)
    left = {"first": ids[0], "second": {"first": ids[1], "second": ids[2], "direction": "column"},
            "direction": "column", "splitPercentage": 33}
    right = {"first": ids[3], "second": {"first": ids[4], "second": ids[5], "direction": "column"},
             "direction": "column", "splitPercentage": 50}
    plots = {"first": left, "second": right, "direction": "row"}
    return {"configById": config, "globalVariables": {}, "userNodes": {}, "playbackConfig": {"speed": 1.0},
            "layout": {"first": plots, "second": ids[6], "direction": "row", "splitPercentage": 70}}


def plotjuggler_curves() -> list[str]:
    """Every series the PlotJuggler layout plots, in its order (the phase portrait's x, then its y)."""
    names = []
    for _title, series, phase in PANELS:
        names += [plotjuggler_path(t, f) for t, f in series]
        if phase is not None:
            names += [plotjuggler_path(t, f) for t, f in phase]
    return names


def plotjuggler_layout() -> str:
    """A PlotJuggler layout (one tab, a plot per panel; the phase portrait as an XY plot) that names the ROS 2
    streamer and its topics, so that loading it before any data arrives starts the subscriber with the curves
    kept (PlotJuggler makes a placeholder for each curve ``name`` when it starts the layout's streamer, and
    drops the curves it has no data for otherwise)."""
    root = ElementTree.Element("root")
    tabbed = ElementTree.SubElement(root, "tabbed_widget", name="Main Window", parent="main_window")
    tab = ElementTree.SubElement(tabbed, "Tab", containers="1", tab_name="flutter_ros")
    container = ElementTree.SubElement(tab, "Container")
    splitter = ElementTree.SubElement(container, "DockSplitter", orientation="-", count=str(len(PANELS)),
                                      sizes=";".join([f"{1 / len(PANELS):.6f}"] * len(PANELS)))
    colors = ("#1f77b4", "#d62728", "#2ca02c")
    for title, series, phase in PANELS:
        area = ElementTree.SubElement(splitter, "DockArea", name=title)
        if phase is None:
            plot = ElementTree.SubElement(area, "plot", mode="TimeSeries", style="Lines", flip_x="false",
                                          flip_y="false")
            for (topic, field), color in zip(series, colors):
                ElementTree.SubElement(plot, "curve", name=plotjuggler_path(topic, field), color=color)
        else:
            plot = ElementTree.SubElement(area, "plot", mode="XYPlot", style="Lines", flip_x="false", flip_y="false")
            (tx, fx), (ty, fy) = phase
            # named after its y series: the placeholders PlotJuggler makes from curve names then hold both of
            # its series (x is the beta plot's), so the streamer path keeps it
            ElementTree.SubElement(plot, "curve", name=plotjuggler_path(ty, fy), color=colors[0],
                                   curve_x=plotjuggler_path(tx, fx), curve_y=plotjuggler_path(ty, fy))
    ElementTree.SubElement(tabbed, "currentTabIndex", index="0")
    ElementTree.SubElement(root, "use_relative_time_offset", enabled="1")
    plugins = ElementTree.SubElement(root, "Plugins")
    streamer = ElementTree.SubElement(plugins, "plugin", ID=PLOTJUGGLER_STREAMER)
    for name, value in (("use_header_stamp", "true"), ("discard_large_arrays", "true"), ("max_array_size", "100"),
                        ("boolean_strings_to_number", "true"), ("remove_suffix_from_strings", "true")):
        ElementTree.SubElement(streamer, name, value=value)
    used = dict.fromkeys(t.name for _title, series, phase in PANELS for t, _f in (*series, *(phase or ())))
    ElementTree.SubElement(streamer, "selected_topics", value=";".join(used))
    ElementTree.SubElement(root, "previouslyLoaded_Streamer", name=PLOTJUGGLER_STREAMER)
    ElementTree.indent(root)
    return ElementTree.tostring(root, encoding="unicode", xml_declaration=True) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Write both layouts into the folder given (default ``layouts``)."""
    folder = Path((argv if argv is not None else sys.argv[1:] or ["layouts"])[0])
    folder.mkdir(parents=True, exist_ok=True)
    (folder / FOXGLOVE_FILE).write_text(json.dumps(foxglove_layout(), indent=2) + "\n")
    (folder / PLOTJUGGLER_FILE).write_text(plotjuggler_layout())
    return 0


if __name__ == "__main__":
    sys.exit(main())
