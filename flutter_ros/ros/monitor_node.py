"""``ros2 run flutter_ros response_monitor``: what the fin is doing, live, about once a second.

A node of its own (its own process: never on the sim's physics thread). It keeps the last ``window``
seconds of /fin/joint_states (:class:`flutter_ros.analysis.window.ResponseWindow`) and every ``period``
publishes the classification as JSON (``std_msgs/String``) on /fin/response, transient local (a late
subscriber gets the latest at once), and as a ``DiagnosticStatus`` on /diagnostics. docs/node.md,
"Response monitor".
"""

# ruff: noqa: E402  (OPENBLAS_NUM_THREADS must be set before numpy is first imported)
from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import struct
import sys
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from flutter_ros.analysis.window import ResponseSummary, ResponseWindow
from flutter_ros.interface import topics
from flutter_ros.ros.qos import DIAGNOSTICS_QOS
from flutter_ros.ros.signals import spin_until_interrupted
from flutter_ros.runs import cdr

__all__ = ["RESPONSE_QOS", "ResponseMonitorNode", "main"]

#: Latched: reliable, transient local, keep last 1.
RESPONSE_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Keep-last depth of the state subscription: 10 s at the sim's 200 Hz.
STATE_DEPTH = 2000
_LEVELS = {"damped": DiagnosticStatus.OK, "limit_cycle": DiagnosticStatus.WARN, "chaotic": DiagnosticStatus.WARN,
           "divergent": DiagnosticStatus.ERROR}


def _range(description: str, low: float, high: float) -> ParameterDescriptor:
    return ParameterDescriptor(description=description, read_only=True,
                               floating_point_range=[FloatingPointRange(from_value=low, to_value=high)])


class ResponseMonitorNode(Node):
    """Parameters: ``state_topic``, ``response_topic``, ``window`` [s], ``period`` [s], ``divergence_bound`` [rad]."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("response_monitor", **kwargs)
        text = ParameterDescriptor(read_only=True)
        state_topic = self.declare_parameter("state_topic", topics.JOINT_STATES.name, text).value
        response_topic = self.declare_parameter("response_topic", topics.RESPONSE.name, text).value
        window = self.declare_parameter("window", 10.0, _range("analysed window of state [s]", 1.0, 600.0)).value
        period = self.declare_parameter("period", 1.0, _range("classification period [s]", 0.1, 60.0)).value
        bound = self.declare_parameter("divergence_bound", 0.35, _range(
            "|beta| past this is divergent [rad] (the sim's limits.divergence_bound)", 0.0, 10.0)).value
        self.window = ResponseWindow(window, divergence_bound=bound)
        self.latest: ResponseSummary | None = None
        self._beta: int | None = None
        self._alpha: int | None = None
        # best effort as the sim offers, but a deep reader cache: a classification that holds the executor
        # for tens of ms must not cost states (the sensor-data depth of 5 is 25 ms at 200 Hz)
        state_qos = QoSProfile(depth=STATE_DEPTH, reliability=qos_profile_sensor_data.reliability,
                               durability=qos_profile_sensor_data.durability)
        # raw: the numbers straight from the CDR bytes (flutter_ros.runs.cdr), no message object a state
        self.create_subscription(JointState, state_topic, self._on_state, state_qos, raw=True)
        self._response = self.create_publisher(String, response_topic, RESPONSE_QOS)
        self._diagnostics = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS.name, DIAGNOSTICS_QOS)
        self.create_timer(period, self._publish)

    def _on_state(self, data: bytes) -> None:
        """Append (stamp, α, β, β̇) of one JointState's CDR bytes; a message without both joints or with short
        arrays is skipped (and one that is not little-endian CDR is decoded the general way)."""
        try:
            stamp_ns, names, position, velocity, _ = cdr.joint_state(data)
        except (cdr.NotLittleEndianCdr, struct.error):
            msg = deserialize_message(data, JointState)
            stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            names, position, velocity = tuple(msg.name), tuple(msg.position), tuple(msg.velocity)
        if not len(names) == len(position) == len(velocity):
            return
        alpha_name, beta_name = topics.JOINT_NAMES
        if self._beta is None or self._beta >= len(names) or names[self._beta] != beta_name:
            if beta_name not in names or alpha_name not in names:
                return
            self._alpha, self._beta = names.index(alpha_name), names.index(beta_name)
        self.window.add(stamp_ns * 1e-9, position[self._alpha], position[self._beta], velocity[self._beta])

    def _publish(self) -> None:
        summary = self.window.classify()
        if summary is None:
            return
        self.latest = summary
        self._response.publish(String(data=summary.to_json()))
        status = DiagnosticStatus(
            level=_LEVELS[summary.regime], name=f"{self.get_fully_qualified_name()}: fin response",
            message=summary.label, hardware_id=self.get_fully_qualified_name(),
            values=[KeyValue(key="regime", value=summary.regime),
                    KeyValue(key="dominant frequency [Hz]", value=f"{summary.dominant_frequency_hz:.4g}"),
                    KeyValue(key="frequency resolution [Hz]", value=f"{summary.frequency_resolution_hz:.3g}"),
                    KeyValue(key="beta amplitude [rad]", value=f"{summary.beta_amplitude_rad:.4g}"),
                    KeyValue(key="growth rate [1/s]", value=f"{summary.growth_rate_per_s:.4g}"),
                    KeyValue(key="window [s]", value=f"{summary.window_end_s - summary.window_start_s:.3g}"),
                    KeyValue(key="samples", value=str(summary.samples)),
                    KeyValue(key="longest gap [s]", value=f"{summary.max_gap_s:.3g}")])
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self._diagnostics.publish(array)


def main(args: list[str] | None = None) -> int:
    """Run until SIGINT/SIGTERM (exit code 0)."""
    return spin_until_interrupted(ResponseMonitorNode, args)


if __name__ == "__main__":
    sys.exit(main())
