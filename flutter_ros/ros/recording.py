"""The run's bag: the CDR bytes the node already serialized for publishing (or received) go to a
:class:`~flutter_ros.bag.writer.BagWriter`, whose ``write`` only queues, so recording stays off the
real-time path. A recorder that fails says why once and stops; the simulation goes on.
"""

from __future__ import annotations

import datetime as dt
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from rclpy.qos import QoSProfile

from flutter_ros.bag.errors import BagWriterError
from flutter_ros.bag.writer import BagWriter

__all__ = ["Recorder", "default_run_name"]


def default_run_name(now: dt.datetime | None = None) -> str:
    """``sim_<UTC date>_<time>``."""
    now = now or dt.datetime.now(dt.timezone.utc)
    return f"sim_{now:%Y%m%d_%H%M%S}"


class Recorder:
    """Records every topic of the node into ``<folder>/<run_name>/``; never raises once open."""

    def __init__(self, writer: BagWriter) -> None:
        self._writer: BagWriter | None = writer
        self._dropped_at_close = 0
        self.path = writer.path
        self.failure: str | None = None  #: why recording stopped early, if it did

    @classmethod
    def open(cls, folder: str, run_name: str, topics: Iterable[tuple[str, str, QoSProfile]], *,
             parameters: Mapping[str, Any], compression: str, queue_size: int) -> Recorder:
        """Create the bag with its topics (name, ``pkg/msg/Type``, offered QoS) and the run's parameters.

        An empty ``run_name`` takes :func:`default_run_name` (with ``-2``, ``-3``... if taken).
        Raises :class:`BagWriterError` for an existing bag directory or an unwritable folder.
        """
        name = run_name or default_run_name()
        path = Path(folder) / name
        if not run_name:
            n = 2
            while path.exists():
                path = Path(folder) / f"{name}-{n}"
                n += 1
        writer = BagWriter(path, compression=compression, queue_size=queue_size, parameters=dict(parameters))
        try:
            for topic, type_name, qos in topics:
                writer.add_topic(topic, type_name, qos)
        except BagWriterError:
            writer.close()
            raise
        return cls(writer)

    def write(self, topic: str, data: bytes, log_ns: int, publish_ns: int | None = None) -> None:
        writer = self._writer
        if writer is None:
            return
        try:
            writer.write(topic, data, log_ns, publish_ns)
        except BagWriterError as err:
            self._stop(str(err))

    @property
    def dropped(self) -> int:
        """Messages dropped because the writer fell behind (the bag is then incomplete)."""
        writer = self._writer
        return sum(writer.dropped.values()) if writer is not None else self._dropped_at_close

    def close(self) -> None:
        """Finish the bag (idempotent)."""
        writer, self._writer = self._writer, None
        if writer is not None:
            self._dropped_at_close = sum(writer.dropped.values())
            try:
                writer.close()
            except BagWriterError as err:
                self.failure = str(err)

    def _stop(self, reason: str) -> None:
        self.failure = reason
        self.close()
