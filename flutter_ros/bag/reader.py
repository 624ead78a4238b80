"""Read rosbag2 MCAP bags (ours or ``ros2 bag record``'s): bag summaries, decoded messages and the run's
recorded parameters (generic: the fin's series are read by :mod:`flutter_ros.fin.run_reader`).

Messages are decoded with rclpy when the type is installed with the same RIHS01 hash as recorded,
otherwise with ``mcap_ros2``'s public :class:`mcap_ros2.decoder.DecoderFactory` from the schema
embedded in the file. Channels that neither can decode (e.g. service-event schemas made of ``.srv``
text) are skipped with a warning.
"""

from __future__ import annotations

import io
import json
import re
import warnings
from collections.abc import Collection, Iterator, Mapping
from contextlib import ExitStack
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import yaml
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, Message, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.summary import Summary
from mcap_ros2.decoder import DecoderFactory

from flutter_ros.bag.decoding import Decoder
from flutter_ros.bag.errors import BagError, BagReaderError
from flutter_ros.bag.metadata import METADATA_FILE
from flutter_ros.bag.qos import QosProfile, parse_qos_profiles
from flutter_ros.bag.writer import CUSTOM_PARAMETERS_KEY, PARAMETERS_RECORD
from flutter_ros.executables import command_hint

__all__ = [
    "BagInfo",
    "BagMessage",
    "BagReader",
    "RawMessage",
    "TopicInfo",
    "bag_info",
    "iter_messages",
]

_MAGIC = b"\x89MCAP0\r\n"
_SPLIT_FILE = re.compile(r".+_(\d+)\.mcap$")
@dataclass(frozen=True)
class TopicInfo:
    """One recorded topic (an MCAP channel; topics split over several files are merged)."""

    name: str  #: topic name
    type: str  #: message type, e.g. ``sensor_msgs/msg/JointState``
    message_count: int  #: messages over all files
    offered_qos_profiles: tuple[QosProfile, ...]  #: the publisher's offered QoS as recorded
    type_hash: str  #: RIHS01 type hash recorded with the channel ("" when absent)
    schema_encoding: str  #: ``ros2msg``, ``ros2idl``, ...


@dataclass(frozen=True)
class BagInfo:
    """What :func:`bag_info` reports; times are MCAP log times [ns since the epoch]."""

    path: Path  #: the bag directory or ``.mcap`` file
    files: tuple[Path, ...]  #: its MCAP files, in order
    profile: str  #: the MCAP header's profile (``ros2``)
    library: str  #: the writer named in the MCAP header
    message_count: int  #: messages over all files
    start_ns: int | None  #: first log time (None: no message)
    end_ns: int | None  #: last log time (None: no message)
    topics: tuple[TopicInfo, ...]  #: one entry per topic
    metadata_records: tuple[str, ...]  #: names of the MCAP metadata records
    custom_data: Mapping[str, str] = field(default_factory=dict)  #: metadata.yaml ``custom_data``

    @property
    def duration_s(self) -> float:
        """Last minus first log time [s]; 0 for an empty bag."""
        return 0.0 if self.start_ns is None or self.end_ns is None else (self.end_ns - self.start_ns) * 1e-9

    def format(self) -> str:
        """A ``ros2 bag info``-like text block."""
        lines = [
            f"Bag:          {self.path}",
            f"Files:        {', '.join(p.name for p in self.files)}",
            f"Writer:       {self.library} (profile {self.profile})",
            f"Messages:     {self.message_count}",
            f"Duration:     {self.duration_s:.6f} s",
        ]
        if self.start_ns is not None and self.end_ns is not None:
            lines.append(f"Log time:     {_ns_text(self.start_ns)} .. {_ns_text(self.end_ns)} s")
        lines.append(f"Topics ({len(self.topics)}):")
        width = max((len(t.name) for t in self.topics), default=0)
        for topic in self.topics:
            qos = topic.offered_qos_profiles[0] if topic.offered_qos_profiles else None
            qos_text = f" | {qos.reliability}/{qos.durability}/depth {qos.depth}" if qos else ""
            lines.append(f"  {topic.name:<{width}} | {topic.type} | {topic.message_count} msgs{qos_text}")
        if self.metadata_records:
            lines.append(f"Metadata:     {', '.join(self.metadata_records)}")
        return "\n".join(lines)


def _ns_text(ns: int) -> str:
    seconds, fraction = divmod(ns, 1_000_000_000)
    return f"{seconds}.{fraction:09d}"


class RawMessage(NamedTuple):
    """A message as stored: CDR bytes and its two timestamps [ns]."""

    topic: str
    type: str
    log_time: int
    publish_time: int
    data: bytes


class BagMessage(NamedTuple):
    """A decoded message (an rclpy message object, or an ``mcap_ros2`` dynamic one)."""

    topic: str
    type: str
    log_time: int
    publish_time: int
    msg: Any


def _truncated_error(path: Path, bag: Path, detail: str) -> BagReaderError:
    return BagReaderError(
        f"{path} is unfinished or truncated ({detail}): the recorder probably died before closing it. "
        f"Run `{command_hint(f'bag repair {bag}')}` to recover its complete chunks."
    )


def _split_index(path: Path) -> tuple[int, str]:
    match = _SPLIT_FILE.match(path.name)
    return (int(match.group(1)) if match else -1, path.name)


def _bag_files(path: Path) -> list[Path]:
    if path.is_file():
        return [path]
    if not path.is_dir():
        raise BagReaderError(f"no bag at {path}")
    metadata = path / METADATA_FILE
    if metadata.is_file():
        info = _load_metadata_yaml(metadata)
        files = [path / Path(name).name for name in info.get("relative_file_paths", [])]
        if missing := [str(p) for p in files if not p.exists()]:
            raise BagReaderError(f"{metadata} names files that are missing: {missing}")
        if files:
            return files
    files = sorted(path.glob("*.mcap"), key=_split_index)
    if not files:
        raise BagReaderError(f"no .mcap file in {path}")
    return files


def _load_metadata_yaml(path: Path) -> dict[str, Any]:
    try:
        document = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as err:
        raise BagReaderError(f"{path} is not valid YAML: {err}") from None
    if not isinstance(document, dict) or not isinstance(document.get("rosbag2_bagfile_information"), dict):
        raise BagReaderError(f"{path} has no rosbag2_bagfile_information mapping")
    return document["rosbag2_bagfile_information"]


def _has_end_magic(path: Path) -> bool:
    with open(path, "rb") as stream:
        size = stream.seek(0, io.SEEK_END)
        if size < 2 * len(_MAGIC):
            return False
        stream.seek(-len(_MAGIC), io.SEEK_END)
        return stream.read(len(_MAGIC)) == _MAGIC


def _scan_summary(stream: io.BufferedReader) -> Summary:
    """A summary for a complete file that has no summary section, by reading it through."""
    summary = Summary()
    stream.seek(0)
    for record in StreamReader(stream).records:
        if isinstance(record, Schema):
            summary.schemas[record.id] = record
        elif isinstance(record, Channel):
            summary.channels[record.id] = record
    return summary


class BagReader:
    """An open bag: a bag directory (metadata.yaml + .mcap files) or a bare ``.mcap`` file.

    Raises :class:`BagReaderError` on open when a file is unfinished (no footer), suggesting
    ``flutter-ros bag repair``.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.files = tuple(_bag_files(self.path))
        self._stack = ExitStack()
        self._readers: list[tuple[SeekingReader, Summary]] = []
        self._factories: list[DecoderFactory] = []
        self._decoders: dict[tuple[int, int], Decoder] = {}
        self._warned: set[tuple[str, str]] = set()
        self.metadata_yaml: dict[str, Any] = {}
        if self.path.is_dir() and (self.path / METADATA_FILE).is_file():
            self.metadata_yaml = _load_metadata_yaml(self.path / METADATA_FILE)
        try:
            for file in self.files:
                self._readers.append(self._open(file))
                self._factories.append(DecoderFactory())  # caches by schema id, which is per file
        except BaseException:
            self._stack.close()
            raise

    def _open(self, file: Path) -> tuple[SeekingReader, Summary]:
        if not _has_end_magic(file):
            raise _truncated_error(file, self.path, "no MCAP footer magic at the end")
        stream = self._stack.enter_context(open(file, "rb"))
        try:
            reader = SeekingReader(stream)
            summary = reader.get_summary()
            if summary is None:
                summary = _scan_summary(stream)
        except McapError as err:
            raise _truncated_error(file, self.path, str(err)) from None
        return reader, summary

    def __enter__(self) -> BagReader:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def close(self) -> None:
        self._stack.close()

    def info(self) -> BagInfo:
        """Topics, counts and the log-time range of the whole bag."""
        topics: dict[str, dict[str, Any]] = {}
        start: int | None = None
        end: int | None = None
        total = 0
        records: list[str] = []
        header = self._readers[0][0].get_header()
        for _reader, summary in self._readers:
            counts = summary.statistics.channel_message_counts if summary.statistics else {}
            for channel_id, channel in sorted(summary.channels.items()):
                schema = summary.schemas.get(channel.schema_id)
                entry = topics.setdefault(channel.topic, {
                    "type": schema.name if schema else "",
                    "count": 0,
                    "qos": self._qos(channel),
                    "hash": channel.metadata.get("topic_type_hash", ""),
                    "encoding": schema.encoding if schema else "",
                })
                entry["count"] += counts.get(channel_id, 0)
            if summary.statistics and summary.statistics.message_count:
                total += summary.statistics.message_count
                first, last = summary.statistics.message_start_time, summary.statistics.message_end_time
                start = first if start is None else min(start, first)
                end = last if end is None else max(end, last)
            records.extend(index.name for index in summary.metadata_indexes)
        return BagInfo(
            path=self.path,
            files=self.files,
            profile=header.profile,
            library=header.library,
            message_count=total,
            start_ns=start,
            end_ns=end,
            topics=tuple(
                TopicInfo(name, e["type"], e["count"], e["qos"], e["hash"], e["encoding"]) for name, e in topics.items()
            ),
            metadata_records=tuple(dict.fromkeys(records)),
            custom_data=dict(self.metadata_yaml.get("custom_data") or {}),
        )

    def _qos(self, channel: Channel) -> tuple[QosProfile, ...]:
        try:
            return parse_qos_profiles(channel.metadata.get("offered_qos_profiles", ""))
        except BagError as err:
            self._warn(channel.topic, f"unreadable offered_qos_profiles ({err}); QoS ignored")
            return ()

    def metadata(self, name: str) -> dict[str, str] | None:
        """The last MCAP metadata record called ``name``, or ``None``."""
        found = None
        for reader, _ in self._readers:
            for record in reader.iter_metadata():
                if record.name == name:
                    found = dict(record.metadata)
        return found

    def parameters(self) -> dict[str, Any]:
        """The run's parameters: the ``flutter_ros/parameters`` record, else metadata.yaml custom_data."""
        record = self.metadata(PARAMETERS_RECORD)
        if record is not None:
            return {key: _json_or_text(value) for key, value in record.items()}
        text = (self.metadata_yaml.get("custom_data") or {}).get(CUSTOM_PARAMETERS_KEY)
        value = _json_or_text(text) if text else {}
        return dict(value) if isinstance(value, dict) else {}

    def raw_messages(self, topics: Collection[str] | None = None) -> Iterator[RawMessage]:
        """Messages as stored, in log-time order (file after file, as rosbag2 splits them)."""
        for reader, _summary in self._readers:
            for schema, channel, message in in_log_time_order(reader, topics):
                yield RawMessage(
                    channel.topic, schema.name if schema else "", message.log_time, message.publish_time, message.data
                )

    def messages(self, topics: Collection[str] | None = None) -> Iterator[BagMessage]:
        """Decoded messages in log-time order; undecodable channels are skipped with a warning."""
        for index, (reader, _summary) in enumerate(self._readers):
            for schema, channel, message in in_log_time_order(reader, topics):
                decoder = self._decoders.get((index, channel.id))
                if decoder is None:
                    decoder = self._decoders[(index, channel.id)] = Decoder(schema, channel, self._factories[index])
                if decoder.function is None:
                    self._warn(channel.topic, f"cannot decode ({decoder.reason}); skipping its messages")
                    continue
                yield BagMessage(
                    channel.topic,
                    schema.name if schema else "",
                    message.log_time,
                    message.publish_time,
                    decoder.function(message.data),
                )

    def _warn(self, topic: str, text: str) -> None:
        if (topic, text) not in self._warned:
            self._warned.add((topic, text))
            warnings.warn(f"{self.path}: topic {topic}: {text}", stacklevel=3)


def in_log_time_order(reader: SeekingReader, topics: Collection[str] | None = None
                      ) -> Iterator[tuple[Schema | None, Channel, Message]]:
    """``reader.iter_messages(topics, log_time_order=True)``, message for message, read chunk after chunk
    when the file's chunks do not overlap in log time (each chunk's last message no later than the next
    chunk's first, in file order: how a recorder writes them).

    mcap orders by (log time, chunk offset, position in the chunk) through one heap of every message, most
    of the reading time of a long bag; with non-overlapping chunks that order is the chunks' file order
    with each chunk's messages sorted stably by log time. Files with overlapping chunks, or without a
    summary (a recovered file), go through mcap's own heap."""
    if isinstance(topics, str):
        topics = [topics]
    summary = reader.get_summary()
    chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset) if summary is not None else []
    if summary is None or not chunks or any(
            earlier.message_end_time > later.message_start_time for earlier, later in zip(chunks, chunks[1:])):
        yield from reader.iter_messages(topics=topics, log_time_order=True)
        return
    names = None if topics is None else set(topics)
    wanted = {channel_id for channel_id, channel in summary.channels.items() if names is None or channel.topic in names}
    stream = reader._stream  # the reader's own file (mcap reads its chunks the same way)
    for chunk_index in chunks:
        if chunk_index.message_index_offsets and not wanted.intersection(chunk_index.message_index_offsets):
            continue
        stream.seek(chunk_index.chunk_start_offset + 1 + 8, io.SEEK_SET)
        chunk = Chunk.read(ReadDataStream(stream))
        records = [record for record in breakup_chunk(chunk, validate_crc=reader._validate_crcs)
                   if isinstance(record, Message) and record.channel_id in wanted]
        if any(earlier.log_time > later.log_time for earlier, later in zip(records, records[1:])):
            records.sort(key=lambda record: record.log_time)
        for record in records:
            channel = summary.channels[record.channel_id]
            yield summary.schemas.get(channel.schema_id), channel, record


def _json_or_text(text: str) -> Any:
    try:
        return json.loads(text)
    except (json.JSONDecodeError, TypeError):
        return text


def bag_info(path: str | Path) -> BagInfo:
    """Summary of a bag directory or ``.mcap`` file: topics, counts, time range."""
    with BagReader(path) as reader:
        return reader.info()


def iter_messages(path: str | Path, topics: Collection[str] | None = None) -> Iterator[BagMessage]:
    """Yield ``(topic, type, log_time, publish_time, msg)`` for every decodable message of the bag at
    ``path`` (of ``topics`` only, when given)."""
    with BagReader(path) as reader:
        yield from reader.messages(topics)
