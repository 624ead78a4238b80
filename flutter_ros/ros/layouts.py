"""The Foxglove and PlotJuggler layouts of share/flutter_ros/layouts, generated from the topic names of
:mod:`flutter_ros.fin.topics`: β, α and the hinge moment against time, the β phase portrait (β̇ against
β) and the flight condition (U, V, offset). One layout serves a live sim and a bag.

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

__all__ = ["FOXGLOVE_FILE", "PANELS", "PLOTJUGGLER_FILE", "foxglove_layout", "foxglove_path", "main",
           "plotjuggler_layout", "plotjuggler_path"]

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


def foxglove_layout() -> dict:
    """A Foxglove layout (Plot panels, header stamps as time: the sim time of each state, live or in a bag)."""
    config = {}
    for i, (title, series, phase) in enumerate(PANELS):
        panel: dict = {"title": title, "showLegend": True, "isSynced": True}
        if phase is None:
            panel["paths"] = [{"value": foxglove_path(t, f), "enabled": True, "timestampMethod": "headerStamp"}
                              for t, f in series]
            panel["xAxisVal"] = "timestamp"
        else:
            (tx, fx), (ty, fy) = phase
            panel["paths"] = [{"value": foxglove_path(ty, fy), "enabled": True, "timestampMethod": "headerStamp"}]
            panel["xAxisVal"] = "custom"
            panel["xAxisPath"] = {"value": foxglove_path(tx, fx), "enabled": True}
        config[f"Plot!flutter{i}"] = panel
    ids = list(config)
    left = {"first": ids[0], "second": {"first": ids[1], "second": ids[2], "direction": "column"},
            "direction": "column", "splitPercentage": 33}
    right = {"first": ids[3], "second": {"first": ids[4], "second": ids[5], "direction": "column"},
             "direction": "column", "splitPercentage": 50}
    return {"configById": config, "globalVariables": {}, "userNodes": {},
            "layout": {"first": left, "second": right, "direction": "row"}}


def plotjuggler_layout() -> str:
    """A PlotJuggler layout (one tab, a plot per panel; the phase portrait as an XY plot)."""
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
            ElementTree.SubElement(plot, "curve", name="beta phase portrait", color=colors[0],
                                   curve_x=plotjuggler_path(tx, fx), curve_y=plotjuggler_path(ty, fy))
    ElementTree.SubElement(tabbed, "currentTabIndex", index="0")
    ElementTree.SubElement(root, "use_relative_time_offset", enabled="1")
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
