"""A rosbag2-compatible MCAP recorder that never blocks its caller.

:class:`BagWriter` takes already-serialized CDR messages. ``write()`` only appends to a bounded
in-memory queue; a writer thread moves the messages into chunked MCAP and hands every finished
chunk to the OS at once, so a ``kill -9`` loses at most the chunk in progress (``chunk_size``
bytes or ``flush_interval`` seconds). The layout and records follow shared/formats/rosbag2_mcap.md:
``<bag>/<bag>_0.mcap`` plus ``metadata.yaml`` (version 9) written at close.
"""

from __future__ import annotations

import atexit
import contextlib
import json
import os
import threading
import time
from collections import deque
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, Literal

from mcap.writer import CompressionType, IndexType
from mcap.writer import Writer as McapWriter
from mcap.writer import __version__ as mcap_version

from flutter_ros import __version__
from flutter_ros.bag.errors import BagError, BagWriterError
from flutter_ros.bag.metadata import ROS2_PROFILE, BagMetadata, FileRecord, TopicRecord, write_metadata_yaml
from flutter_ros.bag.output import FileState, Registration, TopicState, UnbufferedFile
from flutter_ros.bag.qos import QosLike, QosProfile, parse_qos_profiles, qos_sequence, qos_yaml
from flutter_ros.bag.schema import message_definition

__all__ = ["BagWriter", "Compression", "LIBRARY", "PARAMETERS_RECORD", "ParameterValue"]

#: MCAP header ``library`` of the files this module writes.
LIBRARY = f"flutter_ros {__version__} (mcap-python {mcap_version})"
#: Name of the MCAP metadata record that holds the run's parameters (values JSON-encoded).
PARAMETERS_RECORD = "flutter_ros/parameters"
#: custom_data keys written into metadata.yaml (values are strings, as rosbag2 requires).
CUSTOM_PARAMETERS_KEY = "flutter_ros/parameters"
CUSTOM_DROPPED_KEY = "flutter_ros/dropped"

Compression = Literal["zstd", "lz4", "none"]
ParameterValue = bool | int | float | str | list[Any] | None

_COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
_POLL_S = 0.002  # writer-thread sleep when the queue is empty
_YIELD_EVERY = 64  # messages between voluntary GIL releases, so the caller's loop keeps its tick


def _custom_string(value: object) -> str:
    return value if isinstance(value, str) else json.dumps(value, sort_keys=True)


class BagWriter:
    """Record serialized messages into a new rosbag2 MCAP bag directory.

    Args:
        bag_dir: the bag directory to create; it must not exist (its parents are created).
        chunk_size: uncompressed MCAP chunk size [bytes]; a crash loses at most one chunk.
        compression: chunk compression, ``"zstd"``, ``"lz4"`` or ``"none"`` (rosbag2's default).
        queue_size: messages the writer thread may lag behind; beyond that ``write()`` drops.
        custom_data: extra metadata.yaml ``custom_data`` entries (non-strings are JSON-encoded).
        parameters: the run's parameters, written at open as the MCAP metadata record
            ``"flutter_ros/parameters"`` (values JSON-encoded) and into ``custom_data``.
        flush_interval: finish the chunk in progress after this long [s] even if not full,
            bounding what a crash loses at low message rates; ``None`` to only flush full chunks.
        split_interval: start a new file ``<bag>_<k>.mcap`` after this much log time [s] (rosbag2's
            ``max_bag_duration``); each file's chunk index is held in memory until that file is finished,
            so this bounds the writer's memory on long runs. ``None``: one file.
        ros_distro: written into the metadata; default ``$ROS_DISTRO`` or ``"jazzy"``.

    Raises:
        BagWriterError: the directory exists or cannot be created, or an option is invalid.

    ``close()`` (or leaving the ``with`` block) drains the queue, writes the summary, indexes and
    statistics, the final ``"rosbag2"`` record and ``metadata.yaml``. It is idempotent and takes no
    lock that ``write()`` holds, so a signal handler may call it.
    """

    def __init__(
        self,
        bag_dir: str | os.PathLike[str],
        *,
        chunk_size: int = 64 * 1024,
        compression: Compression = "zstd",
        queue_size: int = 10_000,
        custom_data: Mapping[str, object] | None = None,
        parameters: Mapping[str, ParameterValue] | None = None,
        flush_interval: float | None = 1.0,
        ros_distro: str | None = None,
        split_interval: float | None = None,
    ) -> None:
        if compression not in _COMPRESSION:
            raise BagWriterError(f"compression must be one of {sorted(_COMPRESSION)}, not {compression!r}")
        if chunk_size <= 0 or queue_size <= 0:
            raise BagWriterError("chunk_size and queue_size must be positive")
        if flush_interval is not None and flush_interval <= 0:
            raise BagWriterError("flush_interval must be positive or None")
        if split_interval is not None and split_interval <= 0:
            raise BagWriterError("split_interval must be positive or None")
        self.path = Path(bag_dir)
        self.mcap_path = self.path / f"{self.path.name}_0.mcap"  #: the first file
        self._split_ns = None if split_interval is None else round(split_interval * 1e9)
        self._files = [FileState(self.mcap_path)]
        self._chunk_size = chunk_size
        self._compression = _COMPRESSION[compression]
        self._registered: list[Registration] = []  # replayed into every new file
        self._queue_size = queue_size
        self._flush_interval = flush_interval
        self._ros_distro = ros_distro or os.environ.get("ROS_DISTRO") or "jazzy"
        self._parameters = dict(parameters or {})
        self._custom_data = {str(key): _custom_string(value) for key, value in (custom_data or {}).items()}
        if self._parameters:
            self._custom_data[CUSTOM_PARAMETERS_KEY] = json.dumps(self._parameters, sort_keys=True)

        self._topics: dict[str, TopicState] = {}
        self._by_channel: list[TopicState] = []  # index = channel id - 1
        self._schema_ids: dict[str, int] = {}
        self._dropped: dict[str, int] = {}
        self._drop_lock = threading.Lock()  # taken by producers only, never by close()
        self._queue: deque[tuple[int, bytes, int, int] | Registration] = deque()
        self._stopping = False
        self._error: BaseException | None = None
        self._error_reported = False
        self._first_log_time: int | None = None
        self._last_log_time = 0

        self._stream = self._create()
        try:
            self._mcap = self._start_file(self._stream)
        except OSError as err:  # a full disk or a quota: nothing of the bag is left behind
            with contextlib.suppress(OSError):
                self._stream.close()
            self.mcap_path.unlink(missing_ok=True)
            with contextlib.suppress(OSError):
                self.path.rmdir()
            raise BagWriterError(f"cannot write {self.mcap_path}: {err.strerror or err}") from None
        self._thread = threading.Thread(target=self._run, name=f"BagWriter({self.path.name})", daemon=True)
        self._thread.start()
        atexit.register(self.close)

    def _start_file(self, stream: UnbufferedFile) -> McapWriter:
        """A new MCAP writer on ``stream``: header, the open-time ``rosbag2`` record, the parameters."""
        mcap = McapWriter(
            stream,  # type: ignore[arg-type]
            chunk_size=self._chunk_size,
            compression=self._compression,
            index_types=IndexType.ALL,
            use_chunking=True,
            use_statistics=True,
            use_summary_offsets=True,
        )
        mcap.start(profile=ROS2_PROFILE, library=LIBRARY)
        mcap.add_metadata("rosbag2", {"serialized_metadata": self._metadata(final=False).serialized_metadata()})
        if self._parameters:
            mcap.add_metadata(
                PARAMETERS_RECORD, {key: json.dumps(value) for key, value in sorted(self._parameters.items())}
            )
        return mcap

    def _next_file(self) -> None:
        """Finish the current file (summary, indexes: its memory is freed) and go on in ``<bag>_<k+1>.mcap``."""
        self._finish_file()
        path = self.path / f"{self.path.name}_{len(self._files)}.mcap"
        self._stream = UnbufferedFile(path)
        self._files.append(FileState(path))
        self._mcap = self._start_file(self._stream)
        for item in self._registered:
            self._register(item, replay=True)

    def _create(self) -> UnbufferedFile:
        parent = self.path.parent
        try:
            parent.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise BagWriterError(f"cannot create the bag folder {parent}: {err.strerror or err}") from None
        if not os.access(parent, os.W_OK | os.X_OK):
            raise BagWriterError(f"the bag folder {parent} is not writable")
        try:
            self.path.mkdir()
        except FileExistsError:
            raise BagWriterError(f"the bag directory {self.path} already exists; choose a new name") from None
        except OSError as err:
            raise BagWriterError(f"cannot create the bag directory {self.path}: {err.strerror or err}") from None
        try:
            return UnbufferedFile(self.mcap_path)
        except OSError as err:
            raise BagWriterError(f"cannot create {self.mcap_path}: {err.strerror or err}") from None

    # -- caller side -----------------------------------------------------------------------

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    @property
    def closed(self) -> bool:
        return self._stopping

    @property
    def topics(self) -> tuple[str, ...]:
        """The topics added so far, in order."""
        return tuple(self._topics)

    @property
    def backlog(self) -> int:
        """Messages (and registrations) queued and not yet written by the writer thread."""
        return len(self._queue)

    @property
    def dropped(self) -> dict[str, int]:
        """Messages dropped per topic because the queue was full."""
        return dict(self._dropped)

    def add_topic(
        self, name: str, type_name: str, qos: QosLike | Iterable[QosLike] | None = None
    ) -> None:
        """Declare a topic: its schema (from the installed ``.msg`` files), channel and offered QoS.

        Args:
            name: full topic name, starting with ``/``.
            type_name: ``pkg/msg/Type`` (``pkg/Type`` is accepted).
            qos: the publisher's offered QoS (an rclpy ``QoSProfile``, a mapping, a
                :class:`~flutter_ros.bag.qos.QosProfile`, or several); default reliable/volatile/depth 10.
        """
        self._check_open()
        if not name.startswith("/"):
            raise BagWriterError(f"topic names must be absolute (start with '/'): {name!r}")
        if name in self._topics:
            raise BagWriterError(f"topic {name} was already added")
        try:
            definition = message_definition(type_name)
            profiles = tuple(parse_qos_profiles(qos_sequence(qos if qos is not None else QosProfile())))
        except BagError as err:
            raise BagWriterError(f"cannot add topic {name}: {err}") from err
        schema_id = self._schema_ids.get(definition.name)
        if schema_id is None:
            schema_id = len(self._schema_ids) + 1
            self._schema_ids[definition.name] = schema_id
            self._queue.append(
                Registration("schema", schema_id, (definition.name, definition.encoding, definition.data))
            )
        channel_id = len(self._topics) + 1
        metadata = {"offered_qos_profiles": qos_yaml(profiles), "topic_type_hash": definition.type_hash}
        self._queue.append(Registration("channel", channel_id, (name, "cdr", schema_id, metadata)))
        # published to write() only now, so no message of this topic can precede its channel record
        self._dropped[name] = 0
        state = TopicState(name, definition.name, profiles, definition.type_hash, channel_id)
        self._by_channel.append(state)
        self._topics[name] = state

    def write(self, topic: str, cdr_bytes: bytes, log_time_ns: int, publish_time_ns: int | None = None) -> bool:
        """Queue one serialized message; never blocks.

        Args:
            topic: a topic declared with :meth:`add_topic`.
            cdr_bytes: the CDR serialization (e.g. ``rclpy.serialization.serialize_message``).
            log_time_ns: receive/record time on the node's clock [ns]; clamped so it never goes
                backwards in the file.
            publish_time_ns: the message's own stamp [ns]; ``None`` or 0 means ``log_time_ns``.

        Returns:
            ``False`` if the queue was full and the message was dropped (counted in :attr:`dropped`).

        Raises:
            BagWriterError: unknown topic, the bag is closed, or the writer thread failed.
        """
        state = self._topics.get(topic)
        if state is None or self._stopping or self._error is not None:
            self._check_open()
            raise BagWriterError(f"topic {topic} was not added to the bag (add_topic first)")
        queue = self._queue
        if len(queue) >= self._queue_size:
            with self._drop_lock:
                self._dropped[topic] += 1
            return False
        queue.append((state.channel_id, cdr_bytes, log_time_ns, publish_time_ns or log_time_ns))
        return True

    def close(self) -> None:
        """Finish the bag (summary, final ``"rosbag2"`` record, metadata.yaml); safe to call twice.

        Raises:
            BagWriterError: once, if the writer thread failed; the MCAP file is then left unfinished
                and :func:`flutter_ros.bag.repair.repair_bag` can salvage it.
        """
        self._stopping = True
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join()
        atexit.unregister(self.close)
        if self._error is not None and not self._error_reported:
            self._error_reported = True
            raise BagWriterError(f"recording {self.path} failed: {self._error}") from self._error

    def _check_open(self) -> None:
        if self._error is not None:
            raise BagWriterError(f"the writer thread of {self.path} failed: {self._error}") from self._error
        if self._stopping:
            raise BagWriterError(f"the bag {self.path} is closed")

    # -- writer thread ---------------------------------------------------------------------

    def _run(self) -> None:
        try:
            self._drain()
            self._finish()
        except Exception as err:  # kept and raised by close() and write(), not hidden
            self._error = err
            with contextlib.suppress(OSError):
                self._stream.close()  # releases the lock: the unfinished file is repairable

    def _drain(self) -> None:
        queue, by_channel, split = self._queue, self._by_channel, self._split_ns
        mcap, file = self._mcap, self._files[-1]
        last_flush = time.monotonic()
        pending = 0  # messages in the chunk in progress, for the time-based flush
        since_yield = 0
        while True:
            try:
                item = queue.popleft()
            except IndexError:
                if self._stopping:
                    return
                if pending and self._flush_interval is not None and (
                    time.monotonic() - last_flush >= self._flush_interval
                ):
                    mcap.flush()
                    pending = 0
                    last_flush = time.monotonic()
                time.sleep(_POLL_S)
                continue
            if isinstance(item, Registration):
                self._register(item)
                continue
            channel_id, data, log_time, publish_time = item
            if log_time < self._last_log_time:
                log_time = self._last_log_time
            if self._first_log_time is None:
                self._first_log_time = log_time
            self._last_log_time = log_time
            if split is not None and file.first_log_time is not None and log_time - file.first_log_time >= split:
                self._next_file()
                mcap, file = self._mcap, self._files[-1]
                pending = 0
            if file.first_log_time is None:
                file.first_log_time = log_time
            file.last_log_time = log_time
            file.message_count += 1
            mcap.add_message(channel_id, log_time, data, publish_time)
            by_channel[channel_id - 1].message_count += 1
            pending += 1
            since_yield += 1
            if since_yield >= _YIELD_EVERY:
                since_yield = 0
                # a backlog that never empties the queue still hands a chunk to the OS every flush_interval
                if self._flush_interval is not None and time.monotonic() - last_flush >= self._flush_interval:
                    mcap.flush()
                    pending = 0
                    last_flush = time.monotonic()
                time.sleep(0)

    def _register(self, item: Registration, *, replay: bool = False) -> None:
        if not replay:
            self._registered.append(item)
        if item.kind == "schema":
            assigned = self._mcap.register_schema(*item.args)
        else:
            name, encoding, schema_id, metadata = item.args
            assigned = self._mcap.register_channel(name, encoding, schema_id, metadata)
        if assigned != item.expected_id:
            raise BagWriterError(f"MCAP {item.kind} id {assigned}, expected {item.expected_id}")

    def _metadata(self, *, final: bool) -> BagMetadata:
        if not final:
            return BagMetadata(
                files=(FileRecord(self._files[-1].path.name, 2**63 - 1, 0, 0),),
                custom_data=self._custom_data,
                ros_distro=self._ros_distro,
            )
        topics = tuple(
            TopicRecord(t.name, t.type, t.profiles, t.type_hash, t.message_count) for t in self._topics.values()
        )
        count = sum(t.message_count for t in topics)
        start = self._first_log_time if count else 2**63 - 1
        duration = self._last_log_time - start if count else 0
        custom = {**self._custom_data, CUSTOM_DROPPED_KEY: json.dumps(self.dropped, sort_keys=True)}
        return BagMetadata(
            topics=topics,
            files=tuple(f.record() for f in self._files),
            starting_time_ns=start,
            duration_ns=duration,
            custom_data=custom,
            ros_distro=self._ros_distro,
        )

    def _finish_file(self) -> BagMetadata:
        metadata = self._metadata(final=True)
        self._mcap.add_metadata("rosbag2", {"serialized_metadata": metadata.serialized_metadata()})
        self._mcap.finish()
        self._stream.close()
        return metadata

    def _finish(self) -> None:
        write_metadata_yaml(self.path, self._finish_file())
