"""The sim node's parameters (:class:`SimNodeParameters`, a part of
:class:`~flutter_ros.ros.sim_node.FinSimNode`): the start-up checks of the declared parameters, topic
names and ``--ros-args``, the read-only derived quantities, and the live changes: checked, logged when
refused, applied to the model and recorded as a ParameterEvent with the sim clock's time.
"""

from __future__ import annotations

import time
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor, ParameterType, SetParametersResult
from rclpy.exceptions import InvalidTopicNameException, ParameterException
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from rclpy.validate_topic_name import validate_topic_name

from flutter_ros.fin.derived import derived_quantities
from flutter_ros.fin.sampling import check_rates, model_modes
from flutter_ros.model.config import ConfigError, FinConfig
from flutter_ros.ros.live import PARAMETER_EVENTS_TOPIC, parameter_event
from flutter_ros.ros.parameters import (
    LIVE_PARAMETERS,
    SPEED_PARAMETERS,
    USE_SIM_TIME,
    descriptor,
    validate_change,
)
from flutter_ros.ros.startup import RosArguments, unknown_parameters

__all__ = ["SimNodeParameters"]


class SimNodeParameters:
    """The parameter methods of :class:`~flutter_ros.ros.sim_node.FinSimNode` (a mixin over its attributes:
    ``_values``, ``settings``, ``envelope``, ``sim``, ``gate``, ``runner``, ``recorder``, ``mode``)."""

    _values: dict[str, Any]
    _sampling_problems: tuple[str, ...]
    _sampling_speed: float | None  #: the speed V the last sampling check was made at (None: not yet)
    _change_recorded: bool  #: the parameter being set is a command's, its ParameterEvent already in the bag

    def _declare_derived(self, config: FinConfig) -> None:
        """The identified / derived model quantities as read-only parameters, recorded with the others."""
        for name, q in derived_quantities(config, self.sim.system).items():
            text = f"{q.description} [{q.units}]; read-only (derived from the model parameters)"
            self.declare_parameter(name, q.value, ParameterDescriptor(
                name=name, type=ParameterType.PARAMETER_DOUBLE, description=text, read_only=True))
            self._values[name] = q.value

    def _check_arguments(self, args: RosArguments) -> None:
        """Undeclared parameters addressed to this node end the start-up; what it ignores is one warning."""
        declared = set(self._values) | set(self.list_parameters([], 0).names)
        errors, ignored = unknown_parameters(args, self.get_fully_qualified_name(), declared)
        if errors:
            raise ConfigError(f"unknown parameter(s) of {self.get_fully_qualified_name()}: {'; '.join(errors)} "
                              "('ros2 param list' or docs/node.md name the declared ones)")
        if ignored:
            self.get_logger().warning(f"ignored: {'; '.join(ignored)}")

    def _declare_bounded(self, name: str, default: Any) -> None:
        try:
            self.declare_parameter(name, default, descriptor(name, default, self.envelope))
        except ParameterException as err:
            if name not in SPEED_PARAMETERS:
                raise
            raise ConfigError(f"{name} is out of range: must be in [0, {self.envelope.describe_speed()}]"
                              ) from err

    def _check_topic_names(self) -> None:
        for name in self.settings.values:
            if name.startswith("topics."):
                try:
                    validate_topic_name(self.settings[name])
                except InvalidTopicNameException as err:
                    reason = str(err).splitlines()[0]
                    raise ConfigError(f"{name} = {self.settings[name][:80]!r} is not a valid topic name: "
                                      f"{reason}") from None

    # ---- parameters ----
    def _check_parameters(self, params: list[Parameter]) -> SetParametersResult:
        current = {**self._values, USE_SIM_TIME: self._use_sim_time}
        current.update({p.name: p.value for p in params if p.name != USE_SIM_TIME})
        for p in params:
            if p.name in current:
                reason = validate_change(p.name, p.value, current, self.envelope)
                if reason is not None:
                    return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _log_refusals(self, params: list[Parameter]) -> list[Parameter]:
        """Before rclpy's own checks (type, range, read-only), which answer the caller but log nothing: one
        line per refused parameter, throttled per name. The list goes on unchanged."""
        current = {**self._values, USE_SIM_TIME: self._use_sim_time}
        for p in params:
            if p.name not in current:
                reason: str | None = "not a parameter of this node"
            elif p.name not in LIVE_PARAMETERS and p.name != USE_SIM_TIME:
                reason = "read-only (restart the node to change it)"
            elif p.type_ != Parameter.Type.from_parameter_value(current[p.name]):
                reason = f"a {p.type_.name.lower()} for a {type(current[p.name]).__name__} parameter"
            else:
                reason = validate_change(p.name, p.value, current, self.envelope)
            if reason is not None and self._throttle.take(f"parameter {p.name}", time.monotonic()) is not None:
                self.get_logger().info(f"parameter {p.name[:80]} refused: {reason[:300]}")
        return params

    def _record_change(self, changed: list[Parameter]) -> None:
        """The change as a ParameterEvent in the bag, stamped now on the sim clock (before any state shows it)."""
        if self.recorder is not None:
            stamp = self.runner.clock_ns()
            event = parameter_event(self.get_fully_qualified_name(), changed, stamp)
            self.recorder.write(PARAMETER_EVENTS_TOPIC, serialize_message(event), stamp,
                                stamp if self.mode == "real_time" else time.time_ns())

    def _apply_parameters(self, params: list[Parameter]) -> None:
        changed = [p for p in params if p.name in self._values]
        if changed and not self._change_recorded:  # a command's change was recorded when it was applied
            self._record_change(changed)
        for p in changed:
            self._values[p.name] = p.value
            self._apply_condition(p.name, p.value)
        self.runner.publish_next()

    def _apply_condition(self, name: str, value: Any) -> None:
        """A live parameter's value into the model or the command gate (the others need a restart)."""
        if name == "flight.speed":
            self.sim.set_airspeed(value)  # its sampling check waits for the diagnostics timer
        elif name == "freeplay.offset":
            self.sim.set_offset(value)
        elif name == "freeplay.half_width":
            self.sim.set_half_width(value)
        elif name == "limits.max_speed":
            self.gate.max_speed = value
        elif name == "limits.max_offset":
            self.gate.max_offset = value
        elif name == "limits.max_disturbance":
            self.gate.max_disturbance = value
        elif name == "limits.divergence_bound":
            self.sim.set_divergence_bound(value)

    def _check_sampling(self, log_ok: bool = False) -> None:
        """The rates against the model's modes at the current speed (flutter_ros.fin.sampling): warn with the
        numbers when they do not resolve them (again only when that changes).

        Called at start-up and from the diagnostics timer when the speed changed since the last check, not
        from the command that changed it: the check (eigenvalues of every region at two speeds, about 0.5 ms
        of Python) would hold the interpreter between the command and the physics tick that shows it.
        """
        speed_nd = self.sim.sample(0).speed_nd
        if speed_nd == self._sampling_speed:
            return
        self._sampling_speed = speed_nd
        physics, publish = self.settings.sampling_rates()
        modes = model_modes(self.sim.config, speed_nd, self.sim.system)
        check = check_rates(modes, physics, publish)
        if log_ok:
            self.get_logger().info(f"sampling: {check.summary()}")
        if check.problems != self._sampling_problems:
            for problem in check.problems:
                self.get_logger().warning(f"sampling: {problem}")
        self._sampling_problems = check.problems
