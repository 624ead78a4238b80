"""The run's bag: the CDR bytes the node already serialized for publishing (or received) go to a
:class:`~flutter_ros.bag.writer.BagWriter`, whose ``write`` only queues, so recording stays off the
real-time path. A recorder that fails says why once (``on_failure``) and stops; the simulation goes on.

A run name is one path component: it cannot name a bag outside ``record.folder``.
"""

from __future__ import annotations

import datetime as dt
import os
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

from rclpy.qos import QoSProfile

from flutter_ros.bag.errors import BagWriterError
from flutter_ros.bag.writer import BagWriter

__all__ = ["FLUSH_INTERVAL_S", "SPLIT_INTERVAL_S", "Recorder", "default_run_name", "run_name_problem"]

#: The chunk in progress goes to the OS at least this often [s]: what a kill -9 loses (docs/recording.md).
FLUSH_INTERVAL_S = 0.1
#: A new MCAP file every this many seconds of log time: the chunk index of the file in progress (0.8 kB per
#: chunk, 10 chunks per second at the flush interval) is what the recorder holds in memory.
SPLIT_INTERVAL_S = 300.0
_NAME_MAX = 255  # bytes in one file name (Linux, macOS)
_MCAP_SUFFIX = "_0.mcap.orig.99"  # the longest name a bag directory's files take (after repairs)


def run_name_problem(run_name: str) -> str | None:
    """Why ``run_name`` cannot be a bag directory inside the record folder (``None``: it can)."""
    if run_name in (".", ".."):
        return f"record.run_name {run_name!r} is not a directory name"
    if "/" in run_name or os.sep in run_name or "\0" in run_name:
        return (f"record.run_name {run_name[:60]!r} must be one path component (no '/'): the bag goes into "
                "record.folder")
    if len((run_name + _MCAP_SUFFIX).encode()) > _NAME_MAX:
        return (f"record.run_name {run_name[:40]!r}... is {len(run_name.encode())} bytes; at most "
                f"{_NAME_MAX - len(_MCAP_SUFFIX)} fit a file name")
    return None


def default_run_name(now: dt.datetime | None = None) -> str:
    """``sim_<UTC date>_<time>``."""
    now = now or dt.datetime.now(dt.timezone.utc)
    return f"sim_{now:%Y%m%d_%H%M%S}"


class Recorder:
    """Records every topic of the node into ``<folder>/<run_name>/``; never raises once open.

    Made by :meth:`open`. ``writer`` is the open bag, its topics added; ``on_failure(reason)`` is called
    once if recording stops early (:attr:`failure` keeps the reason).
    """

    def __init__(self, writer: BagWriter, on_failure: Callable[[str], None] | None = None) -> None:
        self._writer: BagWriter | None = writer
        self._dropped_at_close = 0
        self._on_failure = on_failure
        self.path = writer.path
        self.failure: str | None = None  #: why recording stopped early, if it did

    @classmethod
    def open(cls, folder: str, run_name: str, topics: Iterable[tuple[str, str, QoSProfile]], *,
             parameters: Mapping[str, Any], compression: str, queue_size: int,
             on_failure: Callable[[str], None] | None = None) -> Recorder:
        """Create the bag with its topics (name, ``pkg/msg/Type``, offered QoS) and the run's parameters.

        An empty ``run_name`` takes :func:`default_run_name` (with ``-2``, ``-3``... if taken).
        Raises :class:`BagWriterError` for a run name that is not one path component, an existing bag
        directory, an unwritable folder or a full disk. ``on_failure(reason)`` is called once if
        recording stops later (the disk fills, the writer fails).

        Parameters
        ----------
        folder : str
            The record folder (``record.folder``); the bag is the directory ``<folder>/<run name>``.
        run_name : str
            One path component, or empty for :func:`default_run_name`.
        topics : iterable of (str, str, QoSProfile)
            Topic name, message type (``pkg/msg/Type``) and the QoS it is published (or received) with.
        parameters : Mapping[str, Any]
            The run's parameters, stored in the bag's metadata.
        compression : str
            Chunk compression: ``"zstd"``, ``"lz4"`` or ``"none"``.
        queue_size : int
            Messages the writer thread may lag behind (> 0); beyond it messages are dropped and counted.
        on_failure : callable, optional
            Told the reason once if recording stops later.
        """
        if run_name and (problem := run_name_problem(run_name)) is not None:
            raise BagWriterError(problem)
        name = run_name or default_run_name()
        path = Path(folder) / name
        if not run_name:
            n = 2
            while path.exists():
                path = Path(folder) / f"{name}-{n}"
                n += 1
        writer = BagWriter(path, compression=compression, queue_size=queue_size, parameters=dict(parameters),
                           flush_interval=FLUSH_INTERVAL_S, split_interval=SPLIT_INTERVAL_S)
        try:
            for topic, type_name, qos in topics:
                writer.add_topic(topic, type_name, qos)
        except BagWriterError:
            writer.close()
            raise
        return cls(writer, on_failure)

    def write(self, topic: str, data: bytes, log_ns: int, publish_ns: int | None = None) -> None:
        """Queue one message (never blocks; nothing once recording stopped).

        ``topic`` is one given to :meth:`open`, ``data`` its CDR bytes, ``log_ns`` the node-clock time it
        was published or received [ns] and ``publish_ns`` its own stamp [ns] (None: ``log_ns``). A writer
        error stops the recording (``on_failure`` hears why).
        """
        writer = self._writer
        if writer is None:
            return
        try:
            writer.write(topic, data, log_ns, publish_ns)
        except BagWriterError as err:
            self._stop(str(err))

    @property
    def backlog(self) -> int:
        """Messages queued for the writer thread and not yet written (0 once closed)."""
        writer = self._writer
        return writer.backlog if writer is not None else 0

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
                self._fail(str(err))

    def _fail(self, reason: str) -> None:
        if self.failure is None:
            self.failure = reason
            if self._on_failure is not None:
                self._on_failure(reason)

    def _stop(self, reason: str) -> None:
        self._fail(reason)
        self.close()
