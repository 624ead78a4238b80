"""A thin rclpy node around a control law: /fin/joint_states in, one /fin/offset_cmd per state out."""

from __future__ import annotations

import sys
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import rclpy
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from flutter_ros.controllers.laws import FinMeasurement
from flutter_ros.ros import topics
from flutter_ros.ros.signals import install_interrupt_handlers

__all__ = ["LawNode", "GainSpec", "measurement_from_joint_state", "run_law_node"]

#: (default, description with units, minimum, maximum) of one gain parameter.
GainSpec = tuple[float, str, float, float]


def measurement_from_joint_state(msg: JointState) -> FinMeasurement:
    """A :class:`FinMeasurement` from the sim's JointState (joints ``alpha``, ``beta``; beta effort: hinge moment)."""
    ia, ib = msg.name.index("alpha"), msg.name.index("beta")
    t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
    return FinMeasurement(t, msg.position[ia], msg.position[ib], msg.velocity[ia], msg.velocity[ib], msg.effort[ib])


class LawNode(Node):
    """Subscribes the state, calls ``law``, publishes the offset; gains are live parameters.

    Parameters (besides the gains): ``state_topic``, ``offset_topic``, ``state_reliability``
    (``best_effort``, the sim's default, or ``reliable``).
    """

    def __init__(self, name: str, make_law: Callable[[Mapping[str, float]], Callable[[FinMeasurement], float]],
                 gains: Mapping[str, GainSpec], **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self._make_law = make_law
        self._gains = dict(gains)
        for key, (default, description, lo, hi) in gains.items():
            rng = FloatingPointRange(from_value=lo, to_value=hi, step=0.0)
            self.declare_parameter(key, float(default), ParameterDescriptor(description=description,
                                                                           floating_point_range=[rng]))
        text = ParameterDescriptor(read_only=True)
        state_topic = self.declare_parameter("state_topic", topics.JOINT_STATES.name, text).value
        offset_topic = self.declare_parameter("offset_topic", topics.OFFSET_CMD.name, text).value
        reliability = self.declare_parameter("state_reliability", "best_effort", ParameterDescriptor(
            read_only=True, description="reliability requested for the state: best_effort or reliable")).value
        state_qos = QoSProfile(depth=qos_profile_sensor_data.depth, history=qos_profile_sensor_data.history,
                               reliability=ReliabilityPolicy[reliability.upper()])
        self.law = make_law(self._values())
        self.add_on_set_parameters_callback(self._on_set)
        self._pub = self.create_publisher(Float64, offset_topic, 10)
        self.create_subscription(JointState, state_topic, self._on_state, state_qos)
        self._out = Float64()

    def _values(self, override: Sequence[Parameter] = ()) -> dict[str, float]:
        values = {k: self.get_parameter(k).value for k in self._gains}
        values.update({p.name: p.value for p in override if p.name in self._gains})
        return values

    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        try:
            self.law = self._make_law(self._values(params))
        except ValueError as err:
            return SetParametersResult(successful=False, reason=str(err))
        return SetParametersResult(successful=True)

    def _on_state(self, msg: JointState) -> None:
        self._out.data = float(self.law(measurement_from_joint_state(msg)))
        self._pub.publish(self._out)


def run_law_node(make_node: Callable[[], Node], args: list[str] | None = None) -> int:
    """``rclpy.init`` / spin / clean shutdown; exit code 0 on SIGINT or SIGTERM, also on a second one
    (flutter_ros.ros.signals: ``ros2 launch`` sends its own SIGINT after the terminal's)."""
    rclpy.init(args=args if args is not None else sys.argv, signal_handler_options=SignalHandlerOptions.NO)
    interrupt = install_interrupt_handlers()  # a second signal (ros2 launch sends its own) is ignored
    node = None
    try:
        node = make_node()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while rclpy.ok() and not interrupt.received:
            executor.spin_once(timeout_sec=0.1)  # returns at least every 0.1 s, so a signal is seen
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
