"""The response monitor node beside a running sim: a classification about once a second on the latched
/fin/response (a late subscriber gets it at once) and in /diagnostics; its own node, not the physics thread."""

from __future__ import annotations

import json
import math

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.parameter import Parameter
from std_msgs.msg import String

from flutter_ros.analysis.window import ResponseSummary
from flutter_ros.interface import topics
from flutter_ros.ros.monitor_node import RESPONSE_QOS, ResponseMonitorNode
from tests.ros.rosharness import RELIABLE, RosHarness, harness_fixture, wait_until

ros = harness_fixture()


def test_monitor_publishes_a_latched_classification_and_diagnostics(ros: RosHarness) -> None:
    diagnostics = ros.collect(DiagnosticArray, topics.DIAGNOSTICS.name, RELIABLE)
    sim = ros.sim()
    monitor = ResponseMonitorNode(context=ros.context, parameter_overrides=[
        Parameter("window", value=3.0), Parameter("period", value=0.5)])
    ros.executor.add_node(monitor)
    try:
        wait_until(lambda: monitor.latest is not None, 30.0, "a first classification")
        late = ros.collect(String, topics.RESPONSE.name, RESPONSE_QOS)  # subscribes after it was published
        wait_until(lambda: len(late) >= 1, 10.0, "the latched response")
        summary = ResponseSummary.from_json(late[0].data)
        assert set(json.loads(late[0].data)) == set(ResponseSummary.__dataclass_fields__)
        assert summary.regime in ("damped", "limit_cycle", "chaotic", "divergent")
        assert summary.samples > 100 and summary.window_end_s - summary.window_start_s <= 3.0 + 1e-9
        assert math.isfinite(summary.dominant_frequency_hz) and summary.frequency_resolution_hz > 0
        wait_until(lambda: any(s.name.endswith("fin response") for d in list(diagnostics) for s in d.status), 10.0,
                   "the monitor's status in /diagnostics")
        status = next(s for d in list(diagnostics) for s in d.status if s.name.endswith("fin response"))
        assert {kv.key for kv in status.values} >= {"regime", "dominant frequency [Hz]", "beta amplitude [rad]",
                                                   "growth rate [1/s]"}
    finally:
        ros.executor.remove_node(monitor)
        monitor.destroy_node()
        ros.stop_sim(sim)
