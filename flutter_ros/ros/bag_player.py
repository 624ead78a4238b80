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

    def __post_init__(self) -> None:
        if self.rate <= 0 or self.clock_hz <= 0 or self.start_offset < 0 or self.delay < 0:
            raise ValueError("rate and clock_hz must be positive, start_offset and delay non-negative")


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
    """

    def __init__(
        self,
        options: ReplayOptions,
        topics: Sequence[str],
        publish: Callable[[str, bytes], None],
        stop: threading.Event,
        conditions: ParameterTimeline | None = None,
        apply: ApplyConditions | None = None,
    ) -> None:
        self._options = options
        self._topics = list(topics)
        self._publish = publish
        self._stop = stop
        self._apply = apply
        self._conditions = conditions if apply is not None else None
        self.applied = 0
        self._lock = threading.Lock()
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
        with self._lock:
            return self._played

    def _note_played(self, first_ns: int, log_ns: int) -> None:
        with self._lock:
            end = log_ns if self._played is None else max(self._played[1], log_ns)
            self._played = (first_ns, end)

    def bag_time_ns(self) -> int | None:
        """The bag's log time [ns] that corresponds to now in the current pass (None before the first pass);
        held at the bag's last log time at its end."""
        with self._lock:
            origin = self._origin
        if origin is None:
            return None
        bag_ns, wall_s, end_ns = origin
        return min(end_ns, bag_ns + int((time.monotonic() - wall_s) * self._options.rate * 1e9))

    def run(self) -> None:
        """Play once, or until ``stop`` is set when looping."""
        if self._options.delay and self._stop.wait(self._options.delay):
            return
        while not self._stop.is_set():
            self._play_once()
            self.loops += 1
            if not self._options.loop:
                return

    def _play_once(self) -> None:
        with BagReader(self._options.bag) as reader:
            info = reader.info()
            if info.start_ns is None:
                return
            first_ns = info.start_ns + int(self._options.start_offset * 1e9)
            wall_origin = time.monotonic()
            with self._lock:
                self._origin = (first_ns, wall_origin, info.end_ns if info.end_ns is not None else first_ns)
            changes = self._start_conditions(first_ns)
            for message in reader.raw_messages(self._topics):
                if message.log_time < first_ns:
                    continue
                if not self._wait_until(wall_origin, first_ns, message.log_time):
                    return
                while changes and changes[0][0] <= message.log_time:
                    self._apply_change(changes.pop(0))
                self._publish(message.topic, message.data)
                self.published += 1
                self._note_played(first_ns, message.log_time)
            for change in changes:  # changes after the last message, at their times
                if not self._wait_until(wall_origin, first_ns, change[0]):
                    return
                self._apply_change(change)
                self._note_played(first_ns, change[0])

    def _wait_until(self, wall_origin: float, first_ns: int, log_ns: int) -> bool:
        """Sleep until the bag time ``log_ns`` is due; False when stopped."""
        delay = wall_origin + (log_ns - first_ns) * 1e-9 / self._options.rate - time.monotonic()
        if delay > 0 and self._stop.wait(delay):
            return False
        return not self._stop.is_set()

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
