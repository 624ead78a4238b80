"""A recorded node's parameters as functions of time: the values at start (the ``flutter_ros/parameters``
record) and every change after it (the ``rcl_interfaces/msg/ParameterEvent`` messages on
``/parameter_events``, on their log time). Generic: nothing here knows the fin.
"""

from __future__ import annotations

import bisect
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from flutter_ros.bag.reader import BagReader

__all__ = ["PARAMETER_EVENTS_TOPIC", "ParameterEventLog", "ParameterTimeline", "parameter_timeline"]

PARAMETER_EVENTS_TOPIC = "/parameter_events"

# rcl_interfaces/msg/ParameterType → the ParameterValue field that holds it
_VALUE_FIELDS = {1: "bool_value", 2: "integer_value", 3: "double_value", 4: "string_value", 5: "byte_array_value",
                 6: "bool_array_value", 7: "integer_array_value", 8: "double_array_value", 9: "string_array_value"}


def _value(parameter_value: Any) -> Any:
    name = _VALUE_FIELDS.get(int(parameter_value.type))
    if name is None:
        return None
    value = getattr(parameter_value, name)
    return value if isinstance(value, (bool, int, float, str)) else list(value)


@dataclass(frozen=True)
class ParameterTimeline:
    """Start values and changes of one node's parameters; times are log times [ns] on the node's clock.

    Attributes
    ----------
    initial : mapping
        Parameter name → value at the start (the ``flutter_ros/parameters`` record).
    changes : mapping
        Parameter name → ``((t_ns, value), ...)`` of its changes, in time order.
    """

    initial: Mapping[str, Any]
    changes: Mapping[str, tuple[tuple[int, Any], ...]] = field(default_factory=dict)

    def value_at(self, name: str, t_ns: int) -> Any:
        """The value of parameter ``name`` in force at ``t_ns`` [ns] (a change at exactly ``t_ns`` counts)."""
        history = self.changes.get(name, ())
        k = bisect.bisect_right([t for t, _ in history], t_ns)
        if k:
            return history[k - 1][1]
        if name not in self.initial:
            raise KeyError(f"{name} is not a recorded parameter")
        return self.initial[name]

    def steps(self, name: str) -> tuple[list[int | None], list[Any]]:
        """``(times, values)`` of a piecewise-constant condition; the first time is ``None`` (from the start)."""
        history = self.changes.get(name, ())
        return [None, *(t for t, _ in history)], [self.initial.get(name), *(v for _, v in history)]


class ParameterEventLog:
    """Collects the changes of ``rcl_interfaces/msg/ParameterEvent`` messages as they are read (in log-time
    order), for readers that stream a bag once.

    Parameters
    ----------
    node : str, optional
        Keep only this node's events (fully qualified name); ``None``: every node's.
    """

    def __init__(self, node: str | None = None) -> None:
        self._node = node
        self._changes: dict[str, list[tuple[int, Any]]] = {}

    def add(self, log_time_ns: int, event: Any) -> None:
        """One event, logged at ``log_time_ns`` [ns]."""
        if self._node is not None and event.node != self._node:
            return
        for parameter in (*event.new_parameters, *event.changed_parameters):
            self._changes.setdefault(parameter.name, []).append((log_time_ns, _value(parameter.value)))

    def extend(self, messages: Iterable[Any]) -> None:
        """Every event of ``messages`` (:class:`~flutter_ros.bag.reader.BagMessage` of ParameterEvent)."""
        for message in messages:
            self.add(message.log_time, message.msg)

    def timeline(self, initial: Mapping[str, Any]) -> ParameterTimeline:
        """The timeline from the start values ``initial`` and the events added so far."""
        return ParameterTimeline(dict(initial), {name: tuple(history) for name, history in self._changes.items()})


def parameter_timeline(path: str | Path, node: str | None = None) -> ParameterTimeline:
    """The timeline of ``node``'s parameters (fully qualified name; ``None``: every node) in the bag at ``path``."""
    log = ParameterEventLog(node)
    with BagReader(path) as reader:
        initial = reader.parameters()
        if PARAMETER_EVENTS_TOPIC in {t.name for t in reader.info().topics}:
            log.extend(reader.messages([PARAMETER_EVENTS_TOPIC]))
    return log.timeline(initial)
