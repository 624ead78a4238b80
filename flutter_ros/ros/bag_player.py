"""The replay's pacing, ROS-free so that its timing is testable on its own: :class:`ReplayOptions` (what to
replay and how) and :class:`BagPlayer`, which hands a bag's raw messages to a ``publish`` function at their
recorded log times (divided by the rate) and applies the recorded conditions; the node around it is
:mod:`flutter_ros.ros.replay_node`."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from flutter_ros.bag.parameters import ParameterTimeline
from flutter_ros.bag.reader import BagReader

__all__ = ["ApplyConditions", "BagPlayer", "ReplayOptions"]

#: sets live parameters to recorded values: ``apply({name: value, ...})``
ApplyConditions = Callable[[Mapping[str, Any]], None]


@dataclass(frozen=True)
class ReplayOptions:
    """What to replay and how.

    Attributes:
        bag: bag directory or ``.mcap`` file.
        rate: playback speed factor (2.0 = twice as fast).
        start_offset: skip this much of the bag's beginning [s of log time].
        loop: start again at the end, until interrupted.
        clock: publish ``/clock`` from the bag's time.
        clock_hz: ``/clock`` rate [Hz of wall time].
        delay: wait this long before the first message [s], e.g. for discovery.
        topics: replay only these topics (all when empty).
        apply_conditions: fully qualified name of a node whose live parameters are set to the recorded
            conditions of the node of that name, at their recorded times (None: not applied).
        foxglove: also serve the bag's topics over Foxglove's WebSocket protocol, with its playback controls
            (play, pause, seek, speed); the replay then waits at the end for a seek instead of ending.
        foxglove_port: the Foxglove server's port (0: any free port).
        foxglove_address: the address it binds to (127.0.0.1: this machine only).
    """

    bag: Path
    rate: float = 1.0
    start_offset: float = 0.0
    loop: bool = False
    clock: bool = False
    clock_hz: float = 100.0
    delay: float = 0.0
    topics: tuple[str, ...] = ()
    apply_conditions: str | None = None
    foxglove: bool = False
    foxglove_port: int = 8765
    foxglove_address: str = "127.0.0.1"

    def __post_init__(self) -> None:
        if self.rate <= 0 or self.clock_hz <= 0 or self.start_offset < 0 or self.delay < 0:
            raise ValueError("rate and clock_hz must be positive, start_offset and delay non-negative")
        if not 0 <= self.foxglove_port <= 65535:
            raise ValueError(f"foxglove_port must be in [0, 65535], not {self.foxglove_port}")


class BagPlayer:
    """Paces a bag's raw messages in wall time; ROS-free, so the timing is testable on its own.

    ``publish(topic, data)`` is called for each message; ``bag_time_ns()`` is the bag's log time
    that corresponds to now (what ``/clock`` shows), held at the last message's time at the end.

    With ``conditions`` (the recorded parameter timeline) and ``apply(values)``, the parameters that change
    in the timeline are applied: ``apply`` gets their values in force at the start of each pass, then each
    change ``{name: value}`` when the replay reaches its recorded time.

    What was played is :attr:`played_span_ns`; ``published`` counts the messages handed to ``publish``,
    ``loops`` the passes and ``applied`` the condition changes applied.

    Parameters
    ----------
    options : ReplayOptions
        The bag, rate, start offset, loop and delay.
    topics : sequence of str
        Topics to play (their raw messages go to ``publish``).
    publish : callable
        ``publish(topic, data)`` for each message, CDR bytes.
    stop : threading.Event
        Set to end the playback.
    conditions : ParameterTimeline, optional
        The recorded parameters to apply.
    apply : callable, optional
        ``apply({name: value, ...})``; without it nothing is applied.
    tap : callable, optional
        ``tap(topic, data, log_time_ns)`` after each ``publish``: the same message with its recorded log time
        (the replay's Foxglove server).
    """

    def __init__(
        self,
        options: ReplayOptions,
        topics: Sequence[str],
        publish: Callable[[str, bytes], None],
        stop: threading.Event,
        conditions: ParameterTimeline | None = None,
        apply: ApplyConditions | None = None,
        tap: Callable[[str, bytes, int], None] | None = None,
    ) -> None:
        self._options = options
        self._tap = tap
        self._topics = list(topics)
        self._publish = publish
        self._stop = stop
        self._apply = apply
        self._conditions = conditions if apply is not None else None
        self.applied = 0
        # pacing, changed by the playback controls under this condition (which also wakes the waiting player)
        self._changed = threading.Condition()
        self._rate = options.rate
        self._paused = False
        self._seek_ns: int | None = None  # a seek asked for, not yet taken
        self._ended = False  # holding at the end for a seek (options.foxglove)
        # (bag log time [ns], wall monotonic [s] at that bag time, last log time [ns]) of the current pass
        self._origin: tuple[int, float, int] | None = None
        self.published = 0
        self.loops = 0
        # (log time of the passes' start, latest log time published or applied in any pass) [ns]
        self._played: tuple[int, int] | None = None

    @property
    def played_span_ns(self) -> tuple[int, int] | None:
        """``(start, end)`` log times [ns] of what was played: from the start offset's log time to the latest
        message published (or recorded condition applied) in any pass; None while nothing has been. Every
        pass starts at the same log time, so with ``loop`` this is the part of the bag the passes covered."""
        with self._changed:
            return self._played

    def _note_played(self, first_ns: int, log_ns: int) -> None:
        with self._changed:
            end = log_ns if self._played is None else max(self._played[1], log_ns)
            self._played = (first_ns, end)

    def bag_time_ns(self) -> int | None:
        """The bag's log time [ns] that corresponds to now in the current pass (None before the first pass);
        held at the bag's last log time at its end, and where it was while paused."""
        with self._changed:
            return self._bag_time_locked(time.monotonic())

    def _bag_time_locked(self, now_s: float) -> int | None:
        if self._origin is None:
            return None
        bag_ns, wall_s, end_ns = self._origin
        if self._paused or self._ended:
            return min(end_ns, bag_ns)
        return min(end_ns, bag_ns + int((now_s - wall_s) * self._rate * 1e9))

    # ---- playback controls (any thread) ----
    @property
    def rate(self) -> float:
        """The playback speed factor now."""
        return self._rate

    @property
    def paused(self) -> bool:
        """Paused by :meth:`pause`."""
        return self._paused

    @property
    def ended(self) -> bool:
        """Holding at the end of the bag for a seek (with ``options.foxglove``)."""
        return self._ended

    def _rebase(self, now_s: float) -> None:
        """The pacing from now on starts at the bag time of now (before a change of rate or a pause)."""
        if self._origin is not None:
            now_ns = self._bag_time_locked(now_s)
            self._origin = (now_ns if now_ns is not None else self._origin[0], now_s, self._origin[2])

    def pause(self) -> None:
        """Hold the playback at the current bag time."""
        with self._changed:
            self._rebase(time.monotonic())
            self._paused = True
            self._changed.notify_all()

    def play(self) -> None:
        """Resume from where it was paused (at the end of the bag: from the start offset)."""
        with self._changed:
            if self._ended and self._seek_ns is None and self._origin is not None:
                self._seek_ns = -1  # the start of the pass
            self._rebase(time.monotonic())
            self._paused = False
            self._changed.notify_all()

    def set_rate(self, rate: float) -> None:
        """Play ``rate`` times as fast as recorded from now on (> 0)."""
        if not rate > 0:
            raise ValueError(f"a playback rate must be positive, not {rate}")
        with self._changed:
            self._rebase(time.monotonic())
            self._rate = rate
            self._changed.notify_all()

    def seek(self, log_ns: int) -> None:
        """Go on from the bag's log time ``log_ns`` [ns] (clipped to the played span of the bag)."""
        with self._changed:
            self._seek_ns = log_ns
            self._changed.notify_all()

    def run(self) -> None:
        """Play once, or until ``stop`` is set when looping (or, with ``options.foxglove``, holding at the end
        for a seek until ``stop``)."""
        if self._options.delay and self._stop.wait(self._options.delay):
            return
        while not self._stop.is_set():
            self._play_once()
            self.loops += 1
            if self._options.loop:
                continue
            if not self._options.foxglove or not self._hold_at_end():
                return

    def _hold_at_end(self) -> bool:
        """Wait at the end for a seek (or play); False when stopped."""
        with self._changed:
            self._ended = True
            while self._seek_ns is None and not self._stop.is_set():
                self._changed.wait(0.1)
            self._ended = False
            return not self._stop.is_set()

    def _take_seek(self) -> int | None:
        with self._changed:
            seek, self._seek_ns = self._seek_ns, None
            return seek

    def _play_once(self) -> None:
        with BagReader(self._options.bag) as reader:
            info = reader.info()
            if info.start_ns is None:
                return
            first_ns = info.start_ns + int(self._options.start_offset * 1e9)
            end_ns = info.end_ns if info.end_ns is not None else first_ns
            start_ns = first_ns
            seek = self._take_seek()  # a seek while holding at the end: this pass starts there
            if seek is not None and seek >= first_ns:
                start_ns = min(seek, end_ns)
            while True:
                restart = self._play_from(reader, first_ns, start_ns, end_ns)
                if restart is None:
                    return
                start_ns = min(max(first_ns, restart), end_ns)

    def _play_from(self, reader: BagReader, first_ns: int, start_ns: int, end_ns: int) -> int | None:
        """Play the pass from ``start_ns``; the log time to start again from after a seek, None at the end or
        when stopped."""
        with self._changed:
            self._origin = (start_ns, time.monotonic(), end_ns)
        changes = self._start_conditions(start_ns)
        for message in reader.raw_messages(self._topics):
            if message.log_time < start_ns:
                continue
            waited = self._wait_until(message.log_time)
            if waited is not True:
                return None if waited is False else waited
            while changes and changes[0][0] <= message.log_time:
                self._apply_change(changes.pop(0))
            self._publish(message.topic, message.data)
            if self._tap is not None:
                self._tap(message.topic, message.data, message.log_time)
            self.published += 1
            self._note_played(first_ns, message.log_time)
        for change in changes:  # changes after the last message, at their times
            waited = self._wait_until(change[0])
            if waited is not True:
                return None if waited is False else waited
            self._apply_change(change)
            self._note_played(first_ns, change[0])
        return None

    def _wait_until(self, log_ns: int) -> bool | int:
        """Sleep until the bag time ``log_ns`` is due (not while paused): True when it is, False when stopped,
        the log time asked for when a seek came (-1: the start of the pass)."""
        with self._changed:
            while True:
                if self._stop.is_set():
                    return False
                if self._seek_ns is not None:
                    seek, self._seek_ns = self._seek_ns, None
                    return seek if seek >= 0 else -1
                assert self._origin is not None
                bag_ns, wall_s, _end = self._origin
                if self._paused:
                    self._changed.wait(0.1)
                    continue
                delay = wall_s + (log_ns - bag_ns) * 1e-9 / self._rate - time.monotonic()
                if delay <= 0:
                    return True
                self._changed.wait(min(delay, 0.1))  # woken by a control; the stop event checked every 0.1 s

    def _start_conditions(self, first_ns: int) -> list[tuple[int, str, Any]]:
        """Apply the conditions in force at ``first_ns``; the later changes, in time order."""
        if self._conditions is None or self._apply is None or not self._conditions.changes:
            return []
        timeline = self._conditions
        start = {name: timeline.value_at(name, first_ns) for name in timeline.changes}
        self._apply(start)
        self.applied += 1
        later = [(t, name, value) for name, history in timeline.changes.items() for t, value in history if t > first_ns]
        return sorted(later, key=lambda change: change[0])

    def _apply_change(self, change: tuple[int, str, Any]) -> None:
        assert self._apply is not None
        self._apply({change[1]: change[2]})
        self.applied += 1
