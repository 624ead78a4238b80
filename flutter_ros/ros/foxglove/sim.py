"""The sim's Foxglove server (``foxglove.enabled``): its topics under their ROS names, its command topics open to
the client's Publish panel through the node's own raw-CDR handlers, its parameters through its own
``set_parameters``, and the response monitor's verdict."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from flutter_ros.fin.topics import MARKERS, RESPONSE, ROBOT_DESCRIPTION
from flutter_ros.ros.foxglove.server import ClientTopic, FoxgloveServer

__all__ = ["SimFoxglove", "ros_type_name", "start_sim_server"]

#: The monitor publishes its verdict reliable and transient local (flutter_ros.ros.monitor_node).
_RESPONSE_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def ros_type_name(message_class: type) -> str:
    """``sensor_msgs/msg/JointState`` of an rclpy message class."""
    return f"{message_class.__module__.split('.')[0]}/msg/{message_class.__name__}"


class SimFoxglove:
    """The server and what connects it to the sim node.

    Parameters
    ----------
    node : FinSimNode
        The sim: its settings (``foxglove.*``, ``topics.markers``), parameters, diagnostics and clock.
    publishers : iterable
        The node's publishers (states, diagnostics, /clock): served under their topic names.
    subscriptions : iterable
        The node's raw command subscriptions: each topic is open to clients, whose CDR goes to the
        subscription's own callback, and served too (the node echoes what it receives).
    """

    def __init__(self, node: Any, publishers: Iterable[Any], subscriptions: Iterable[Any]) -> None:
        self._node = node
        settings = node.settings
        subscriptions = list(subscriptions)
        topics = [(p.topic_name, ros_type_name(p.msg_type)) for p in publishers]
        topics += [(sub.topic_name, ros_type_name(sub.msg_type)) for sub in subscriptions]
        topics += [(node.resolve_topic_name(settings["topics.markers"]), MARKERS.type),
                   (ROBOT_DESCRIPTION.name, ROBOT_DESCRIPTION.type), (RESPONSE.name, RESPONSE.type)]
        client_topics = {sub.topic_name: ClientTopic(ros_type_name(sub.msg_type), sub.callback)
                         for sub in subscriptions}
        self.server = FoxgloveServer(
            node, settings["foxglove.address"], settings["foxglove.port"], topics, client_topics,
            get_parameters=self._get, set_parameters=self._set, name=node.get_fully_qualified_name(),
            on_refused=self._count)
        node.add_post_set_parameters_callback(self._changed)
        node.create_subscription(String, RESPONSE.name, self._response, _RESPONSE_QOS, raw=True)

    def _count(self, kind: str) -> None:
        rejected = self._node.diagnostics.stats.rejected
        rejected[f"foxglove {kind}"] = rejected.get(f"foxglove {kind}", 0) + 1

    def _response(self, data: bytes) -> None:
        self.server.latch(RESPONSE.name, data, self._node.runner.clock_ns())

    # ---- parameters: the node decides ----
    def _get(self, names: Sequence[str]) -> dict[str, Any]:
        node = self._node
        names = list(names) or sorted(node.list_parameters([], 0).names)
        return {name: node.get_parameter(name).value for name in names if node.has_parameter(name)}

    def _set(self, values: dict[str, Any]) -> dict[str, str | None]:
        """Each value through the node's ``set_parameters``: rclpy's type, range and read-only checks and the
        node's own callbacks answer, exactly as for ``ros2 param set``."""
        reasons: dict[str, str | None] = {}
        for name, value in values.items():
            if not self._node.has_parameter(name):
                reasons[name] = "not a parameter of this node"
                continue
            try:
                parameter = Parameter(name, value=value)
            except TypeError as err:  # a value no ROS parameter type holds (a mixed list, a dict)
                reasons[name] = f"not a ROS parameter value: {err}"
                continue
            result = self._node.set_parameters([parameter])[0]
            reasons[name] = None if result.successful else result.reason
        return reasons

    def _changed(self, parameters: list[Parameter]) -> None:
        """Every accepted change (a set from anywhere, a command) to the clients that subscribed to it."""
        self.server.publish_parameters({p.name: p.value for p in parameters})

    # ---- output ----
    def log(self, topic: str, data: bytes, stamp_ns: int) -> None:
        """The hot path (the physics thread's states): ``data``, the CDR bytes published on ``topic`` stamped
        ``stamp_ns``, queued for the clients."""
        self.server.log(topic, data, stamp_ns)

    def close(self) -> None:
        """Stop the server."""
        self.server.close()


def start_sim_server(node: Any, publishers: Iterable[Any], subscriptions: Iterable[Any]) -> SimFoxglove | None:
    """The Foxglove server of the sim ``node`` (:class:`SimFoxglove` with its ``publishers`` and ``subscriptions``),
    or None when it cannot listen (a port in use, a bad address): one error line, and the sim runs without it, as
    it does without a recorder."""
    try:
        served = SimFoxglove(node, publishers, subscriptions)
    except RuntimeError as err:  # the SDK's bind error (address in use, cannot assign the address)
        node.get_logger().error(f"foxglove: no server for this run: {err}")
        return None
    settings = node.settings
    node.get_logger().info(f"foxglove: ws://{settings['foxglove.address']}:{served.server.port} "
                           f"(subprotocol foxglove.sdk.v1)")
    return served
