"""The Foxglove WebSocket server of a node (foxglove-sdk): ROS topics as CDR channels with their ros2msg schemas,
client-published messages and parameter requests checked and handed to the node's executor, refusals logged.

The SDK runs the sockets on threads of its own. What the node must decide (a command, a parameter set) goes to
the node's executor as one of its tasks (:class:`ExecutorHandoff`), so it runs where every ROS callback
runs. What the hot path does is :meth:`FoxgloveServer.log`: a deque append. A pump thread hands the queued bytes
to the SDK every few milliseconds: the SDK's log call holds the GIL and wakes the SDK's sender thread, which on
a busy machine can take the core from the caller for a millisecond, so the physics thread never makes it (a
slow client loses its oldest messages in the SDK's backlog, never the sim's time).
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import foxglove
from foxglove import Parameter as FoxgloveParameter
from foxglove import ParameterType, Schema, StatusLevel
from foxglove.websocket import Capability, ChannelView, Client, ClientChannel, PlaybackControlRequest, PlaybackState

from flutter_ros.bag.schema import message_definition, normalize_type_name
from flutter_ros.fin.commands import WarningThrottle

__all__ = ["ClientTopic", "ExecutorHandoff", "FoxgloveServer", "SUBPROTOCOL", "TokenBucket", "to_foxglove",
           "from_foxglove"]

#: The WebSocket subprotocol the SDK speaks (it refuses the older ``foxglove.websocket.v1``).
SUBPROTOCOL = "foxglove.sdk.v1"
#: A client's commands beyond this rate are refused before they reach the executor [messages/s], with bursts of
#: the same size: a person at a Publish panel sends a few a second, while each speed command costs the node a
#: parameter change and a check of the sampling against the model's modes (about a millisecond).
CLIENT_MESSAGE_RATE = 20.0
#: Commands waiting for the executor; more are refused (the executor is behind).
QUEUE_LIMIT = 256
#: The SDK's own refusals of a client's message, by the words of its log (foxglove-sdk 0.30,
#: rust/foxglove/src/websocket/connected_client.rs): an unparsable message, a channel it does not know.
_SDK_REFUSALS = ("Invalid message", "unknown channel", "Failed to parse advertised channel")
#: How often the pump hands the queued messages to the SDK [s]: what it adds to a message's latency.
PUMP_PERIOD_S = 0.005
#: Messages the pump may hold (a second of the sim's states at 2 kHz); more are dropped, and counted.
PUMP_LIMIT = 8192
#: How long a parameter request waits for the executor [s].
PARAMETER_TIMEOUT_S = 2.0


@dataclass(frozen=True)
class ClientTopic:
    """A topic the clients may publish on: its ROS type and the node's handler of its raw CDR bytes."""

    type: str
    handler: Callable[[bytes], Any]


class TokenBucket:
    """``rate`` events per second with bursts of ``burst``; :meth:`take` is False once they are used up."""

    def __init__(self, rate: float, burst: float) -> None:
        self.rate, self.burst = rate, burst
        self._tokens, self._last = burst, time.monotonic()

    def take(self, now_s: float) -> bool:
        """One token at ``now_s`` (monotonic [s]); False when none is left."""
        self._tokens = min(self.burst, self._tokens + (now_s - self._last) * self.rate)
        self._last = now_s
        if self._tokens < 1.0:
            return False
        self._tokens -= 1.0
        return True


class ExecutorHandoff:
    """Runs functions on a node's executor thread: queued from any thread, drained by a task of the executor.

    The drain is scheduled with the executor's ``create_task`` (thread-safe in rclpy's Python executors and in
    its C++ events executor, which has no guard conditions), once per empty-to-waiting transition of the
    queue. Until the node is added to an executor the functions wait in the queue.

    Parameters
    ----------
    node : rclpy.node.Node
        The node whose executor runs them (it must spin).
    limit : int
        At most this many waiting; :meth:`submit` refuses more.
    """

    def __init__(self, node: Any, limit: int = QUEUE_LIMIT) -> None:
        self._node = node
        self._queue: deque[Callable[[], None]] = deque()
        self._limit = limit
        self._lock = threading.Lock()
        self._scheduled = False  # a drain task is on the executor and has not yet emptied the queue

    def submit(self, function: Callable[[], None]) -> bool:
        """Queue ``function`` for the executor; False (not queued) when :attr:`limit` are waiting."""
        with self._lock:
            if len(self._queue) >= self._limit:
                return False
            self._queue.append(function)
            schedule = not self._scheduled
            executor = self._node.executor
            if schedule and executor is not None:
                self._scheduled = True
        if schedule and executor is not None:
            executor.create_task(self._drain)
        return True

    def call(self, function: Callable[[], Any], timeout_s: float = PARAMETER_TIMEOUT_S) -> Any:
        """``function()`` on the executor thread, waited for; raises :class:`TimeoutError` past ``timeout_s``."""
        done = threading.Event()
        result: list[Any] = []
        errors: list[BaseException] = []

        def run() -> None:
            try:
                result.append(function())
            except Exception as err:  # handed back to the waiting thread, which raises it
                errors.append(err)
            finally:
                done.set()

        if not self.submit(run) or not done.wait(timeout_s):
            raise TimeoutError(f"the node's executor did not answer within {timeout_s} s")
        if errors:
            raise errors[0]
        return result[0]

    def _drain(self) -> None:
        while True:
            with self._lock:
                if not self._queue:
                    self._scheduled = False
                    return
                function = self._queue.popleft()
            try:
                function()
            except Exception:  # one failed delivery must not stall the queue; the functions log their own refusals
                logging.getLogger(__name__).exception("foxglove: a handed-off call failed")


def to_foxglove(name: str, value: Any) -> FoxgloveParameter:
    """A ROS parameter ``value`` as the Foxglove parameter ``name``; doubles carry the float64 type hint (a whole-valued
    double would otherwise reach the client as an integer, and come back as one)."""
    if isinstance(value, float):
        return FoxgloveParameter(name, value=value, type=ParameterType.Float64)
    if isinstance(value, (list, tuple)) and value and all(isinstance(v, float) for v in value):
        return FoxgloveParameter(name, value=list(value), type=ParameterType.Float64Array)
    return FoxgloveParameter(name, value=list(value) if isinstance(value, tuple) else value)


def from_foxglove(parameter: FoxgloveParameter, current: Any) -> Any:
    """The value a client sent, in the type of the ``current`` ROS value where JSON cannot tell them apart: a
    whole number for a double parameter is that double (JSON has one number type). Nothing else is converted:
    a string for a number, a number for a bool reach the node's checks as they are, and are refused there."""
    value = parameter.get_value()
    if isinstance(current, float) and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


@dataclass
class _Refusals:
    """What the server refused, by kind (the node's diagnostics and tests read it)."""

    counts: dict[str, int] = field(default_factory=dict)

    def add(self, kind: str) -> None:
        self.counts[kind] = self.counts.get(kind, 0) + 1


class _SdkLogHandler(logging.Handler):
    """The SDK's own log (the Rust side, through Python logging): its refusals (a message for an unknown
    channel, an invalid message) reach the node's log, throttled, and are counted."""

    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.servers: list[FoxgloveServer] = []

    def emit(self, record: logging.LogRecord) -> None:
        for server in list(self.servers):
            server._sdk_log(record.levelno, record.getMessage())


_SDK_LOG = _SdkLogHandler()


def _install_sdk_log() -> None:
    # the Rust crates' log targets become these loggers: the SDK's (foxglove::...) and its Python binding's
    # (foxglove_py::..., a callback that raised)
    for name in ("foxglove", "foxglove_py"):
        logger = logging.getLogger(name)
        if _SDK_LOG not in logger.handlers:
            logger.addHandler(_SDK_LOG)
            logger.propagate = False  # the node's log has them; not a second copy on stderr
    foxglove.set_log_level(logging.WARNING)  # once per process (the SDK ignores later calls)


class FoxgloveServer:
    """A Foxglove WebSocket server for one node.

    Parameters
    ----------
    node : rclpy.node.Node
        The node: its logger, and its executor runs the client's commands and parameter requests.
    address, port : str, int
        Where to listen (port 0: any free port, :attr:`port` tells which).
    topics : sequence of (str, str)
        The channels it serves, (topic, ROS type): CDR messages with the type's ros2msg schema.
    client_topics : mapping of str to ClientTopic
        What clients may publish: topic → its type and the node's raw-CDR handler. Any other topic, an
        encoding other than ``cdr`` or another type is refused at advertisement.
    get_parameters : callable, optional
        ``get_parameters(names)`` → {name: ROS value} of the names asked (all when empty); with
        ``set_parameters``, the server offers the Parameters capability.
    set_parameters : callable, optional
        ``set_parameters({name: value})`` → {name: reason refused or None}: through the node's own checks.
    playback : callable, optional
        ``playback(request)`` → PlaybackState: the replay's playback controls (with ``playback_range``).
    playback_range : (int, int), optional
        The bag's log-time span [ns].
    name : str
        The server's name in Foxglove's connection dialog.
    on_refused : callable, optional
        ``on_refused(kind)`` for every refusal (the node counts them in its diagnostics).
    """

    def __init__(self, node: Any, address: str, port: int, topics: Sequence[tuple[str, str]],
                 client_topics: Mapping[str, ClientTopic] | None = None,
                 get_parameters: Callable[[Sequence[str]], dict[str, Any]] | None = None,
                 set_parameters: Callable[[dict[str, Any]], dict[str, str | None]] | None = None,
                 playback: Callable[[PlaybackControlRequest], PlaybackState] | None = None,
                 playback_range: tuple[int, int] | None = None, name: str = "flutter_ros",
                 on_refused: Callable[[str], None] | None = None) -> None:
        self._logger = node.get_logger()
        self._handoff = ExecutorHandoff(node)
        self._client_topics = dict(client_topics or {})
        self._get_parameters, self._set_parameters = get_parameters, set_parameters
        self._playback = playback
        self._on_refused = on_refused
        self._latched: dict[str, tuple[bytes, int]] = {}
        self._throttle = WarningThrottle(1.0)
        self._lock = threading.Lock()
        self._accepted: dict[tuple[int, int], str] = {}  # (client id, client channel id) -> topic
        self._buckets: dict[int, TokenBucket] = {}
        self.refused = _Refusals()
        #: commands handed to the node, by topic
        self.received: dict[str, int] = {}
        self._context = foxglove.Context()
        self._queue: deque[tuple[Any, bytes, int]] = deque()
        #: messages the pump dropped because :data:`PUMP_LIMIT` were waiting
        self.dropped = 0
        self._pump_stop = threading.Event()
        self._channels: dict[str, Any] = {}
        for topic, type_name in dict.fromkeys(topics):
            definition = message_definition(type_name)
            schema = Schema(name=definition.name, encoding=definition.encoding, data=definition.data)
            channel = foxglove.Channel(topic, schema=schema, message_encoding="cdr", context=self._context)
            self._channels[topic] = channel.base  # the SDK's channel itself: no Python wrapper on the hot path
        capabilities = [Capability.Time]
        if self._client_topics:
            capabilities.append(Capability.ClientPublish)
        if get_parameters is not None and set_parameters is not None:
            capabilities.append(Capability.Parameters)
        _install_sdk_log()
        _SDK_LOG.servers.append(self)
        try:
            self._server = foxglove.start_server(
                name=name, host=address, port=port, capabilities=capabilities, server_listener=_Listener(self),
                supported_encodings=["cdr"], context=self._context, playback_time_range=playback_range)
        except BaseException:
            _SDK_LOG.servers.remove(self)
            raise
        self.port: int = self._server.port
        self._pump = threading.Thread(target=self._run_pump, name="foxglove pump", daemon=True)
        self._pump.start()

    # ---- the hot path ----
    def log(self, topic: str, data: bytes, stamp_ns: int) -> None:
        """Send ``data`` (CDR) on ``topic``'s channel, log time ``stamp_ns``: queued for the pump, which hands it to
        the SDK within :data:`PUMP_PERIOD_S` (the SDK sends it to each subscribed client). Never blocks; topics it
        does not serve are ignored."""
        channel = self._channels.get(topic)
        if channel is not None:
            if len(self._queue) < PUMP_LIMIT:
                self._queue.append((channel, data, stamp_ns))  # atomic under the GIL: no lock on the hot path
            else:
                self.dropped += 1

    def _run_pump(self) -> None:
        while not self._pump_stop.wait(PUMP_PERIOD_S):
            self._drain()
        self._drain()

    def _drain(self) -> None:
        queue = self._queue
        while queue:
            channel, data, stamp_ns = queue.popleft()
            if channel.has_sinks():  # no client subscribed: nothing to encode
                channel.log(data, stamp_ns)

    def latch(self, topic: str, data: bytes, stamp_ns: int) -> None:
        """:meth:`log` ``data`` on ``topic`` at ``stamp_ns``, and again for each client that subscribes later: the SDK
        keeps no message for late subscribers, as a transient-local ROS publisher would (the robot description,
        the monitor's verdict)."""
        self._latched[topic] = (data, stamp_ns)
        self.log(topic, data, stamp_ns)

    def broadcast_time(self, stamp_ns: int) -> None:
        """The server's time (the sim time) for every client: what Foxglove's clock shows."""
        self._server.broadcast_time(stamp_ns)

    def broadcast_playback_state(self, state: PlaybackState) -> None:
        """The replay's state (playing, paused, ended, the time) for every client's playback bar."""
        self._server.broadcast_playback_state(state)

    def publish_parameters(self, values: Mapping[str, Any]) -> None:
        """Parameter changes ``values`` ({name: ROS value}) for the clients that subscribed to them (Foxglove's
        parameter panel)."""
        if self._get_parameters is not None:
            self._server.publish_parameter_values([to_foxglove(name, value) for name, value in values.items()])

    def close(self) -> None:
        """Stop the server (idempotent); clients are disconnected."""
        if self._pump_stop.is_set():
            return
        if self in _SDK_LOG.servers:
            _SDK_LOG.servers.remove(self)
        self._pump_stop.set()
        self._pump.join()
        self._server.stop()

    # ---- refusals ----
    def refuse(self, kind: str, detail: str, tell: str = "always") -> None:
        """Count under ``kind`` and log with ``detail`` (one line per second per kind) a refused client request, and
        tell the clients why:
        ``tell`` ``"always"`` (an answer to a request: an advertisement, a parameter set), ``"throttled"`` (with
        the log line: per message, where a stream of them must not flood the clients) or ``"never"``."""
        self.refused.add(kind)
        if self._on_refused is not None:
            self._on_refused(kind)
        held = self._throttle.take(kind, time.monotonic())
        if held is not None:
            more = f" ({held} more like it since the last warning)" if held else ""
            self._logger.warning(f"foxglove: refused: {kind}: {detail[:300]}{more}")
        if tell == "always" or (tell == "throttled" and held is not None):
            self._server.publish_status(f"refused: {kind}: {detail[:300]}", StatusLevel.Warning)

    def _sdk_log(self, level: int, text: str) -> None:
        """A warning or error of the SDK itself (``text``, at logging ``level``): a message it refused before the
        node saw it (an invalid message, an unknown channel: it has told the client) is counted as a refusal;
        anything else (a client gone) is logged only."""
        if any(sign in text for sign in _SDK_REFUSALS):
            self.refuse("protocol", text, tell="never")  # the SDK has told the client
        elif self._throttle.take("sdk", time.monotonic()) is not None:
            self._logger.warning(f"foxglove: {text[:300]}")

    # ---- the listener's decisions (called on the SDK's threads) ----
    def _on_advertise(self, client: Client, channel: ClientChannel) -> None:
        topic = self._client_topics.get(channel.topic)
        if topic is None:
            accepted = ", ".join(sorted(self._client_topics)) or "none"
            self.refuse("client topic", f"{channel.topic!r} is not a topic the node takes commands on ({accepted})")
            return
        if channel.encoding != "cdr":
            self.refuse("client encoding", f"{channel.topic}: encoding {channel.encoding!r}; the node takes cdr")
            return
        if _normalized(channel.schema_name) != topic.type:
            self.refuse("client type", f"{channel.topic}: type {channel.schema_name!r}; the node takes {topic.type}")
            return
        with self._lock:
            self._accepted[(client.id, channel.id)] = channel.topic

    def _on_unadvertise(self, client: Client, channel_id: int) -> None:
        with self._lock:
            self._accepted.pop((client.id, channel_id), None)

    def _on_message(self, client: Client, channel_id: int, data: bytes) -> None:
        # the rate first and no lock: a flood costs one dict lookup and a token per message on the SDK's thread,
        # the GIL the physics thread waits for (dict operations are atomic under it)
        bucket = self._buckets.get(client.id)
        if bucket is None:
            bucket = self._buckets[client.id] = TokenBucket(CLIENT_MESSAGE_RATE, CLIENT_MESSAGE_RATE)
        if not bucket.take(time.monotonic()):
            self.refuse("client flood", f"client {client.id}: more than {CLIENT_MESSAGE_RATE:g} messages/s",
                        tell="never")
            return
        topic = self._accepted.get((client.id, channel_id))
        if topic is None:
            self.refuse("client channel", f"client {client.id} channel {channel_id} was refused or never advertised",
                        tell="throttled")
            return
        handler = self._client_topics[topic]
        if not self._handoff.submit(lambda: self._deliver(topic, handler, bytes(data))):
            self.refuse("client flood", f"{topic}: {QUEUE_LIMIT} messages wait for the node", tell="never")

    def _deliver(self, topic: str, client_topic: ClientTopic, data: bytes) -> None:
        """On the executor: a message that is not a whole CDR message of the topic's type is refused here,
        before the node's handler (whose refusals are the ROS commands')."""
        from rclpy.serialization import deserialize_message

        try:
            deserialize_message(data, _message_class(client_topic.type))
        except RuntimeError as err:  # rclpy's RMWError: Fast CDR could not read the buffer (truncated, malformed)
            self.refuse("client message", f"{topic}: {len(data)} bytes are not a CDR {client_topic.type}: "
                        f"{type(err).__name__}: {str(err)[:120]}", tell="throttled")
            return
        self.received[topic] = self.received.get(topic, 0) + 1
        client_topic.handler(data)

    def _on_subscribe(self, topic: str) -> None:
        if topic in self._latched:
            self._handoff.submit(lambda: self.log(topic, *self._latched[topic]))

    def _on_get_parameters(self, names: Sequence[str]) -> list[FoxgloveParameter]:
        if self._get_parameters is None:
            return []
        get = self._get_parameters
        try:
            values = self._handoff.call(lambda: get(list(names)))
        except TimeoutError as err:
            self.refuse("parameters", str(err))
            return []
        return [to_foxglove(name, value) for name, value in values.items()]

    def _on_set_parameters(self, parameters: Iterable[FoxgloveParameter]) -> list[FoxgloveParameter]:
        if self._set_parameters is None or self._get_parameters is None:
            return []
        asked = {p.name: p for p in parameters}
        get, set_ = self._get_parameters, self._set_parameters

        def apply() -> tuple[dict[str, str | None], dict[str, Any]]:
            current = get([])
            values = {name: from_foxglove(p, current.get(name)) for name, p in asked.items()}
            reasons = set_(values)
            return reasons, get(list(asked))

        try:
            reasons, now = self._handoff.call(apply)
        except TimeoutError as err:
            self.refuse("parameters", str(err))
            return []
        for name, reason in reasons.items():
            if reason is not None:
                self.refuse("parameter", f"{name} = {asked[name].get_value()!r}: {reason}")
        return [to_foxglove(name, value) for name, value in now.items()]

    def _on_playback(self, request: PlaybackControlRequest) -> PlaybackState | None:
        if self._playback is None:
            return None
        playback = self._playback
        try:
            state: PlaybackState = self._handoff.call(lambda: playback(request))
        except TimeoutError as err:
            self.refuse("playback", str(err))
            return None
        return state


def _normalized(type_name: str) -> str:
    try:
        return normalize_type_name(type_name)
    except ValueError:
        return type_name


def _message_class(type_name: str) -> type:
    import importlib

    package, namespace, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.{namespace}"), name)  # type: ignore[no-any-return]


class _Listener:
    """The SDK's ServerListener: every callback hands over to :class:`FoxgloveServer` (names as the SDK calls
    them). The SDK calls them on its own threads."""

    def __init__(self, server: FoxgloveServer) -> None:
        self._server = server

    def on_client_advertise(self, client: Client, channel: ClientChannel) -> None:
        self._server._on_advertise(client, channel)

    def on_client_unadvertise(self, client: Client, client_channel_id: int) -> None:
        self._server._on_unadvertise(client, client_channel_id)

    def on_message_data(self, client: Client, client_channel_id: int, data: bytes) -> None:
        self._server._on_message(client, client_channel_id, data)

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        self._server._on_subscribe(channel.topic)

    def on_unsubscribe(self, client: Client, channel: ChannelView) -> None:
        """Nothing to do: the SDK stops sending."""

    def on_parameters_subscribe(self, param_names: list[str]) -> None:
        """Nothing to do: every change is offered (:meth:`FoxgloveServer.publish_parameters`), the SDK filters."""

    def on_parameters_unsubscribe(self, param_names: list[str]) -> None:
        """Nothing to do, as for a subscription."""

    def on_connection_graph_subscribe(self) -> None:
        """Not offered (no ConnectionGraph capability)."""

    def on_connection_graph_unsubscribe(self) -> None:
        """Not offered."""

    def on_get_parameters(self, client: Client, param_names: list[str],
                          request_id: str | None = None) -> list[FoxgloveParameter]:
        return self._server._on_get_parameters(param_names)

    def on_set_parameters(self, client: Client, parameters: list[FoxgloveParameter],
                          request_id: str | None = None) -> list[FoxgloveParameter]:
        return self._server._on_set_parameters(parameters)

    def on_playback_control_request(self, playback_control_request: PlaybackControlRequest) -> PlaybackState | None:
        return self._server._on_playback(playback_control_request)
