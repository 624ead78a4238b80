"""The nodes' console scripts (``ros2 run flutter_ros sim`` ...): signal handling from the first line.

Importing a node's modules (rclpy, numpy, scipy, the model) takes a second or more on a loaded machine;
a Ctrl-C in that time would end in a KeyboardInterrupt traceback from some import. These entry points
install :func:`~flutter_ros.ros.signals.leave_quietly_until_running` before importing the node, whose
``main`` then installs its own handlers (flutter_ros.ros.signals).
"""

from __future__ import annotations

import importlib

from flutter_ros.ros.signals import leave_quietly_until_running

__all__ = ["lco_suppressor", "pd_hold", "replay", "response_monitor", "sim"]


def _run(module: str) -> int:
    leave_quietly_until_running()
    return importlib.import_module(module).main()


def sim() -> int:
    """``ros2 run flutter_ros sim``: the fin simulation node (:mod:`flutter_ros.ros.sim_node`); its exit code."""
    return _run("flutter_ros.ros.sim_node")


def replay() -> int:
    """``ros2 run flutter_ros replay``: republish a recorded bag (:mod:`flutter_ros.ros.replay_node`); its exit code."""
    return _run("flutter_ros.ros.replay_node")


def response_monitor() -> int:
    """``ros2 run flutter_ros response_monitor``: the live regime monitor
    (:mod:`flutter_ros.ros.monitor_node`); its exit code."""
    return _run("flutter_ros.ros.monitor_node")


def pd_hold() -> int:
    """``ros2 run flutter_ros pd_hold``: the PD fin-position hold
    (:mod:`flutter_ros.controllers.pd_hold`); its exit code."""
    return _run("flutter_ros.controllers.pd_hold")


def lco_suppressor() -> int:
    """``ros2 run flutter_ros lco_suppressor``: the freeplay compensation
    (:mod:`flutter_ros.controllers.lco_suppressor`); its exit code."""
    return _run("flutter_ros.controllers.lco_suppressor")


def freeplay_preload() -> int:
    """``ros2 run flutter_ros freeplay_preload``: the freeplay preload trim
    (:mod:`flutter_ros.controllers.freeplay_preload`); its exit code."""
    return _run("flutter_ros.controllers.freeplay_preload")
