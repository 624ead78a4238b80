"""A small rclpy test harness for the sim node's integration tests: real rclpy nodes over Fast DDS,
loopback only, each test module on a ROS domain of its own (leased host-wide and checked empty), the sim
in-process on an executor thread; helpers to collect messages, call services and set parameters over DDS.

A test module takes its harness with ``ros = harness_fixture()`` (no conftest.py: the other
test folders' ``from conftest import ...`` must not find this folder's).
"""

from __future__ import annotations

import os

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["OPENBLAS_NUM_THREADS"] = "1"

import threading  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable, Iterator  # noqa: E402
from contextlib import contextmanager  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import pytest  # noqa: E402
import rclpy  # noqa: E402
from rcl_interfaces.msg import Log, ParameterDescriptor, SetParametersResult  # noqa: E402
from rcl_interfaces.srv import DescribeParameters, SetParameters  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from rclpy.signals import SignalHandlerOptions  # noqa: E402

from flutter_ros.ros.sim_node import FinSimNode  # noqa: E402
from flutter_ros.testing.domains import lease_domain  # noqa: E402

RELIABLE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
BEST_EFFORT = QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT)


def wait_until(predicate: Callable[[], bool], timeout: float, what: str = "condition") -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.01)


class RosHarness:
    """Everything on one context, spun by one executor thread.

    Nodes and publishers are destroyed only while that thread is held between two ``spin_once`` calls
    (:meth:`_held`): rclpy's executor fails for good (``InvalidHandle``) when an entity with QoS event
    handlers is destroyed while it builds its wait set, and every later test of the module would starve.
    """

    def __init__(self, domain_id: int) -> None:
        self.domain_id = domain_id
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.probe = Node("probe", context=self.context)
        self.executor.add_node(self.probe)
        self._stop = threading.Event()
        self._hold = threading.Event()
        self._spinning = threading.Lock()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()
        self._sims: list[FinSimNode] = []

    def _spin(self) -> None:
        while not self._stop.is_set():
            if self._hold.is_set():
                time.sleep(0.001)
                continue
            with self._spinning:
                self.executor.spin_once(timeout_sec=0.02)

    @contextmanager
    def _held(self) -> Iterator[None]:
        """The executor thread parked between two ``spin_once`` calls."""
        self._hold.set()
        try:
            with self._spinning:
                yield
        finally:
            self._hold.clear()

    # ---- the sim ----
    def sim(self, **params: Any) -> FinSimNode:
        """A new sim node (recording off unless ``record.enabled`` is given), spun by the executor."""
        params.setdefault("record.enabled", False)
        overrides = [Parameter(name, value=value) for name, value in params.items()]
        node = FinSimNode(context=self.context, parameter_overrides=overrides)
        self._sims.append(node)
        self.executor.add_node(node)
        return node

    def stop_sim(self, node: FinSimNode) -> None:
        with self._held():
            node.close()
            self.executor.remove_node(node)
            node.destroy_node()
        self._sims.remove(node)

    # ---- probes ----
    def collect(self, msg_type: type, topic: str, qos: QoSProfile = RELIABLE) -> list[Any]:
        """Every message on ``topic`` from now on, appended as it arrives."""
        received: list[Any] = []
        self.probe.create_subscription(msg_type, topic, received.append, qos)
        return received

    def publisher(self, msg_type: type, topic: str, qos: QoSProfile = RELIABLE, subscribers: int = 1) -> Any:
        """A publisher that has matched ``subscribers`` subscriptions."""
        pub = self.probe.create_publisher(msg_type, topic, qos)
        wait_until(lambda: pub.get_subscription_count() >= subscribers, 10.0, f"a subscriber on {topic}")
        return pub

    def destroy_publisher(self, pub: Any) -> None:
        with self._held():
            self.probe.destroy_publisher(pub)

    def call(self, srv_type: type, name: str, request: Any, timeout: float = 10.0) -> Any:
        client = self.probe.create_client(srv_type, name)
        try:
            assert client.wait_for_service(timeout_sec=timeout), f"service {name} not available"
            future = client.call_async(request)
            wait_until(future.done, timeout, f"the response of {name}")
            return future.result()
        finally:
            with self._held():
                self.probe.destroy_client(client)

    def set_parameters(self, node_name: str, **values: Any) -> list[SetParametersResult]:
        request = SetParameters.Request(
            parameters=[Parameter(name, value=value).to_parameter_msg() for name, value in values.items()])
        return list(self.call(SetParameters, f"/{node_name}/set_parameters", request).results)

    def describe(self, node_name: str, *names: str) -> list[ParameterDescriptor]:
        response = self.call(DescribeParameters, f"/{node_name}/describe_parameters",
                             DescribeParameters.Request(names=list(names)))
        return list(response.descriptors)

    def record_speed_change(self, folder: Path, run_name: str, start_speed: float, commanded_speed: float,
                            states: int) -> Path:
        """Record a run of the sim at ``start_speed`` [m/s] with a command to ``commanded_speed`` once it has
        published ``states`` states, then ``states`` more; return the bag's folder."""
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64

        from flutter_ros.interface.topics import JOINT_STATES, SPEED_CMD

        joints = self.collect(JointState, JOINT_STATES.name, BEST_EFFORT)
        node = self.sim(**{"flight.speed": start_speed, "record.enabled": True, "record.folder": str(folder),
                           "record.run_name": run_name})
        speed = self.publisher(Float64, SPEED_CMD.name)
        try:
            wait_until(lambda: len(joints) >= states, 20.0, f"{states} states")
            speed.publish(Float64(data=commanded_speed))
            wait_until(lambda: node.sim.airspeed_mps == commanded_speed, 5.0, "the speed command applied")
            n = len(joints)
            wait_until(lambda: len(joints) >= n + states, 20.0, f"{states} states after the change")
        finally:
            self.destroy_publisher(speed)
            self.stop_sim(node)
        return folder / run_name

    def rosout(self) -> list[Log]:
        return self.collect(Log, "/rosout", QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))

    def close(self) -> None:
        self._stop.set()
        self._thread.join()
        for node in list(self._sims):
            node.close()
            node.destroy_node()
        self.probe.destroy_node()
        self.executor.shutdown()
        self.context.try_shutdown()


def harness_fixture() -> Callable[[], Iterator[RosHarness]]:
    """A module-scoped ``ros`` fixture on a domain leased host-wide for the module."""

    @pytest.fixture(scope="module")
    def ros() -> Iterator[RosHarness]:
        with lease_domain(check_empty=True) as lease:
            harness = RosHarness(lease.domain_id)
            yield harness
            harness.close()

    return ros
