"""What the closed-loop harness (:mod:`flutter_ros.testing.harness`) is given: how the sim is started
(:class:`SimOptions`) and the controllers that run in their own node or process."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import rclpy
from rclpy.node import Node

__all__ = ["ClosedLoopError", "Controller", "ExternalController", "Launch", "Mode", "NodeController", "SimOptions"]

Mode = Literal["lockstep", "sim_time"]
Launch = Literal["in_process", "executable"]

class ClosedLoopError(RuntimeError):
    """The closed loop could not run (no discovery, a stalled loop, a sim that exited)."""


@dataclass(frozen=True)
class SimOptions:
    """How the sim is started.

    Attributes
    ----------
    mode : {"lockstep", "sim_time"}
        Lockstep: one ``period`` per command (deterministic). Sim time: the sim steps on its own at
        ``real_time_factor`` (0 = as fast as possible) and the controller keeps up or not.
    period : float
        Lockstep period, and the physics step in sim-time mode [s].
    launch : {"in_process", "executable"}
        :class:`~flutter_ros.ros.sim_node.FinSimNode` in this process, or the installed ``sim``
        executable (``$PATH``; else ``python -m flutter_ros.ros.sim_node``) as a child process.
    real_time_factor : float
        Sim-time mode only.
    record : bool
        Record the run's MCAP bag (kept when the test fails).
    parameters : mapping
        Any other sim parameter (``"freeplay.half_width": 0.002``, ...).
    """

    mode: Mode = "lockstep"
    period: float = 0.001
    launch: Launch = "in_process"
    real_time_factor: float = 1.0
    record: bool = True
    parameters: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class ExternalController:
    """A controller in its own OS process that only speaks the topics (any language).

    It must subscribe ``/fin/joint_states`` (JointState; reliable, as lockstep cannot lose a state) and
    publish ``std_msgs/Float64`` on ``/fin/offset_cmd``, one command per state. ``ROS_DOMAIN_ID`` and
    ``ROS_AUTOMATIC_DISCOVERY_RANGE`` are passed in its environment.
    """

    argv: Sequence[str]  #: the command line of the process
    env: Mapping[str, str] = field(default_factory=dict)  #: extra environment variables
    name: str = "external controller"  #: how errors name it


@dataclass(frozen=True)
class NodeController:
    """An rclpy node controller, built by ``make(context)`` in the run's own context and spun by the harness.

    Like an external process it subscribes ``/fin/joint_states`` and publishes ``/fin/offset_cmd``.
    """

    make: Callable[[rclpy.Context], Node]


Controller = Callable[[Any], float] | NodeController | ExternalController | None
