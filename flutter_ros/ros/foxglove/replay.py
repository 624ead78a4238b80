"""The replay's Foxglove server (``replay --foxglove``): the bag's topics with their ros2msg schemas at their
recorded log times, the bag's time as the server's, and Foxglove's playback controls (play, pause, seek, speed)
driving the :class:`~flutter_ros.ros.bag_player.BagPlayer`."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from foxglove.websocket import PlaybackCommand, PlaybackControlRequest, PlaybackState, PlaybackStatus

from flutter_ros.bag.reader import BagReader
from flutter_ros.ros.bag_player import BagPlayer, ReplayOptions
from flutter_ros.ros.foxglove.server import FoxgloveServer

__all__ = ["ReplayFoxglove", "TIME_HZ", "start_replay_server"]

#: How often the bag's time goes to the clients [Hz] (Foxglove's clock and playback bar).
TIME_HZ = 30.0


class ReplayFoxglove:
    """The server of one replay; :meth:`attach` connects it to the player once that exists.

    Parameters
    ----------
    node : rclpy.node.Node
        The replay node (its executor runs the playback requests; its timer sends the time).
    options : ReplayOptions
        The bag and ``foxglove_address`` / ``foxglove_port``.
    topics : sequence of (str, str)
        The topics replayed, (name, ROS type).
    """

    def __init__(self, node: Any, options: ReplayOptions, topics: Sequence[tuple[str, str]]) -> None:
        self._node = node
        with BagReader(options.bag) as reader:
            info = reader.info()
        start = info.start_ns or 0
        self._range = (start + int(options.start_offset * 1e9), info.end_ns or start)
        self._player: BagPlayer | None = None
        self._ended = False
        self.server = FoxgloveServer(node, options.foxglove_address, options.foxglove_port, topics,
                                     playback=self._playback, playback_range=self._range, name="flutter_ros replay")

    def attach(self, player: BagPlayer) -> None:
        """Drive ``player`` from the clients' controls; send its time at :data:`TIME_HZ`."""
        self._player = player
        self._node.create_timer(1.0 / TIME_HZ, self._tick)

    def log(self, topic: str, data: bytes, log_ns: int) -> None:
        """A replayed message ``data`` on ``topic``, at its recorded log time ``log_ns`` [ns] (the player's thread)."""
        self.server.log(topic, data, log_ns)

    def _status(self) -> PlaybackStatus:
        player = self._player
        if player is None or player.ended:
            return PlaybackStatus.Ended if player is not None else PlaybackStatus.Paused
        return PlaybackStatus.Paused if player.paused else PlaybackStatus.Playing

    def _tick(self) -> None:
        player = self._player
        assert player is not None
        now = player.bag_time_ns()
        if now is not None:
            self.server.broadcast_time(now)
        if player.ended != self._ended:  # the bar shows the end (and a play from there starts again)
            self._ended = player.ended
            self.server.broadcast_playback_state(PlaybackState(
                status=self._status(), current_time=now or self._range[0], playback_speed=player.rate,
                did_seek=False, request_id=None))

    def _playback(self, request: PlaybackControlRequest) -> PlaybackState:
        """A client's play / pause / seek / speed, on the executor; the state it leads to."""
        player = self._player
        assert player is not None
        if request.playback_speed > 0:
            player.set_rate(float(request.playback_speed))
        seek = request.seek_time
        if seek is not None:
            player.seek(min(max(seek, self._range[0]), self._range[1]))
        if request.playback_command == PlaybackCommand.Pause:
            player.pause()
        else:
            player.play()
        now = player.bag_time_ns() if seek is None else min(max(seek, self._range[0]), self._range[1])
        status = PlaybackStatus.Paused if player.paused else PlaybackStatus.Playing
        return PlaybackState(status=status, current_time=now or self._range[0], playback_speed=player.rate,
                             did_seek=seek is not None, request_id=request.request_id)

    def close(self) -> None:
        """Stop the server."""
        self.server.close()


def start_replay_server(node: Any, options: ReplayOptions, topics: Sequence[tuple[str, str]]) -> ReplayFoxglove | None:
    """The Foxglove server of the replay ``node`` for ``options`` serving ``topics`` ((name, ROS type)), or None when
    it cannot listen (one error line; the replay goes on)."""
    try:
        served = ReplayFoxglove(node, options, topics)
    except RuntimeError as err:  # the SDK's bind error
        node.get_logger().error(f"foxglove: no server for this replay: {err}")
        return None
    node.get_logger().info(f"foxglove: ws://{options.foxglove_address}:{served.server.port} "
                           "(subprotocol foxglove.sdk.v1, playback controls)")
    return served
