"""Two small pieces of the sim node's wiring: the fault boundary around every callback, and the
``rcl_interfaces/ParameterEvent`` that records a live parameter change in the bag.

Live conditions have one owner, the node's parameters: a speed or offset command sets ``flight.speed`` /
``freeplay.offset`` like ``ros2 param set`` does, so every change of a condition is a parameter change.
rclpy publishes it on ``/parameter_events`` (stamped by the node clock); the node writes the same event,
stamped by the sim clock, into its bag, so a bag alone gives every condition as a function of time
(:func:`flutter_ros.bag.parameters.parameter_timeline`).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

from rcl_interfaces.msg import ParameterEvent
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_parameter_events

from flutter_ros.bag.parameters import PARAMETER_EVENTS_TOPIC
from flutter_ros.fin.commands import WarningThrottle
from flutter_ros.ros.messages import stamp
from flutter_ros.ros.runner import describe_exception

__all__ = ["PARAMETER_EVENTS_QOS", "PARAMETER_EVENTS_TOPIC", "Boundary", "parameter_event"]

PARAMETER_EVENTS_QOS = qos_profile_parameter_events

_R = TypeVar("_R")


def parameter_event(node_fqn: str, changed: Sequence[Parameter], stamp_ns: int) -> ParameterEvent:
    """The event rclpy publishes for ``changed``, stamped ``stamp_ns`` (the sim clock), from the node
    whose fully qualified name is ``node_fqn`` (``/flutter_sim``)."""
    event = ParameterEvent(node=node_fqn, changed_parameters=[p.to_parameter_msg() for p in changed])
    event.stamp = stamp(stamp_ns)
    return event


class Boundary:
    """Wraps callbacks so that an exception ends there: logged (once per second per callback, with the
    reason), counted through ``on_fault(where, reason)``, and answered by ``refused(*args)`` if given.

    ``logger`` is the node's (its ``error`` is called), ``period_s`` the shortest interval between two
    reports of one callback [s] (the faults in between are counted in the next report).
    """

    def __init__(self, logger: Any, on_fault: Callable[[str, str], None], period_s: float = 1.0) -> None:
        self._logger = logger
        self._on_fault = on_fault
        self._throttle = WarningThrottle(period_s)

    def wrap(self, where: str, callback: Callable[..., _R],
             refused: Callable[..., _R] | None = None) -> Callable[..., _R | None]:
        """``callback`` behind the boundary.

        Parameters
        ----------
        where : str
            Name of the callback in the log and in ``on_fault`` (e.g. ``"offset command"``).
        callback : callable
            The callback; called with the wrapper's arguments, its result returned.
        refused : callable, optional
            Called with the same arguments when ``callback`` raised; its result is returned instead (a
            service's refusal response). Without it the wrapper returns None.
        """
        def guarded(*args: Any) -> _R | None:
            try:
                return callback(*args)
            except Exception as err:  # the boundary: logged with its reason, counted, answered
                reason = describe_exception(err)
                self._on_fault(where, reason)
                held = self._throttle.take(where, time.monotonic())
                if held is not None:
                    more = f" ({held} more since the last report)" if held else ""
                    self._logger.error(f"{where} failed: {reason}; the node goes on{more}")
                return refused(*args) if refused is not None else None
        return guarded
