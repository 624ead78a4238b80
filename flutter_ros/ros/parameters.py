"""The sim node's parameters as ROS sees them: the descriptor (type, description with units, range, read-only) of
each parameter declared in :mod:`flutter_ros.interface.settings` (the node's own) and
:mod:`flutter_ros.model.config` (the model's).
"""

from __future__ import annotations

from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType

from flutter_ros.fin.envelope import Envelope
from flutter_ros.interface.settings import LIVE_PARAMETERS, parameter_spec

__all__ = ["descriptor"]

_ROS_TYPES = ((bool, ParameterType.PARAMETER_BOOL), (int, ParameterType.PARAMETER_INTEGER),
              (float, ParameterType.PARAMETER_DOUBLE), (str, ParameterType.PARAMETER_STRING))


def descriptor(name: str, default: Any, env: Envelope | None = None) -> ParameterDescriptor:
    """The ROS descriptor of parameter ``name``: type, description with units and range, read-only flag
    (the speeds bounded by ``env``'s ceiling when given). ``default`` is the value declared: its Python
    type (bool, int, float, str) fixes the ROS parameter type."""
    spec = parameter_spec(name, env)
    ros_type = next(t for py_type, t in _ROS_TYPES if isinstance(default, py_type))
    live = name in LIVE_PARAMETERS
    text = spec.description if spec.units == "-" else f"{spec.description} [{spec.units}]"
    constrained = not isinstance(default, bool) and not (isinstance(default, str) and spec.choices is None)
    allowed = spec.range_text() if constrained else ""
    if allowed:
        text += f"; allowed: {allowed}"
    text += "; live (from the next step)" if live else "; read-only (restart the node to change)"
    d = ParameterDescriptor(name=name, type=ros_type, description=text, read_only=not live,
                            additional_constraints=allowed)
    bounded = spec.minimum is not None and spec.maximum is not None and not spec.min_exclusive
    if bounded and ros_type == ParameterType.PARAMETER_DOUBLE:
        d.floating_point_range = [FloatingPointRange(from_value=float(spec.minimum), to_value=float(spec.maximum))]
    elif bounded and ros_type == ParameterType.PARAMETER_INTEGER:
        d.integer_range = [IntegerRange(from_value=int(spec.minimum), to_value=int(spec.maximum), step=1)]
    return d
