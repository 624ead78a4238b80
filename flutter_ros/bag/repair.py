"""Salvage bags whose recorder died before closing them (no MCAP summary/footer, no metadata.yaml).

:func:`repair_bag` reads every complete record of such a file in order (a truncated tail ends the
read), writes a new, indexed MCAP file beside it, keeps the unfinished original as
``<file>.mcap.orig`` (a hard link, or a copy), swaps the new file in under the original name with an
atomic rename and writes ``metadata.yaml``. :func:`find_unfinished_bags` lists what needs it.
"""

from __future__ import annotations

import contextlib
import fcntl
import io
import json
import os
import shutil
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from mcap.exceptions import EndOfFile, InvalidMagic, McapError
from mcap.reader import SeekingReader
from mcap.records import Attachment, Channel, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, IndexType
from mcap.writer import Writer as McapWriter

from flutter_ros.bag.errors import BagError, BagRepairError
from flutter_ros.bag.metadata import (
    METADATA_FILE,
    ROS2_PROFILE,
    BagMetadata,
    FileRecord,
    TopicRecord,
    write_metadata_yaml,
)
from flutter_ros.bag.qos import QosProfile, parse_qos_profiles
from flutter_ros.bag.writer import LIBRARY

__all__ = ["BACKUP_SUFFIX", "RepairReport", "find_unfinished_bags", "is_unfinished", "repair_bag"]

#: Suffix of the kept unfinished original, ``<bag>_0.mcap.orig``.
BACKUP_SUFFIX = ".orig"
_MAGIC = b"\x89MCAP0\r\n"
_REPAIRED_KEY = "flutter_ros/repaired"


@dataclass(frozen=True)
class RepairReport:
    """What :func:`repair_bag` did.

    Attributes:
        bag: the bag directory (or bare file) repaired.
        messages: messages in the repaired bag (all of them: recovered and already complete).
        per_topic: the same, per topic.
        outputs: the MCAP files of the repaired bag.
        originals: the kept unfinished originals (``*.mcap.orig``); empty if nothing was rewritten.
        metadata_yaml: the metadata.yaml written, or ``None`` for a bare ``.mcap`` file.
    """

    bag: Path
    messages: int
    per_topic: Mapping[str, int]
    outputs: tuple[Path, ...]
    originals: tuple[Path, ...] = ()
    metadata_yaml: Path | None = None

    @property
    def rewritten(self) -> bool:
        return bool(self.originals)


@dataclass
class _TopicTotals:
    type: str
    profiles: tuple[QosProfile, ...]
    type_hash: str
    message_count: int = 0


@dataclass
class _FileResult:
    path: Path
    message_count: int = 0
    start: int | None = None
    end: int | None = None
    rosbag2_record: str | None = None
    topics: dict[str, _TopicTotals] = field(default_factory=dict)

    def add_channel(self, channel: Channel, schema: Schema | None) -> None:
        if channel.topic not in self.topics:
            try:
                profiles = parse_qos_profiles(channel.metadata.get("offered_qos_profiles", ""))
            except BagError:
                profiles = ()
            self.topics[channel.topic] = _TopicTotals(
                schema.name if schema else "", profiles, channel.metadata.get("topic_type_hash", "")
            )

    def add_messages(self, topic: str, count: int, first: int, last: int) -> None:
        self.topics[topic].message_count += count
        self.message_count += count
        self.start = first if self.start is None else min(self.start, first)
        self.end = last if self.end is None else max(self.end, last)


def _is_locked(path: Path) -> bool:
    """Whether a live writer holds the file's lock (BagWriter keeps an exclusive flock)."""
    fd = os.open(path, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    finally:
        os.close(fd)  # also releases a lock taken here
    return False


def _is_complete(path: Path) -> bool:
    with open(path, "rb") as stream:
        size = stream.seek(0, io.SEEK_END)
        if size < 2 * len(_MAGIC):
            return False
        stream.seek(-len(_MAGIC), io.SEEK_END)
        if stream.read(len(_MAGIC)) != _MAGIC:
            return False
        stream.seek(0)
        try:
            SeekingReader(stream).get_summary()
        except McapError:
            return False
    return True


def _mcap_files(bag_dir: Path) -> list[Path]:
    def split_index(path: Path) -> tuple[int, str]:
        stem = path.stem.rpartition("_")[2]
        return (int(stem) if stem.isdigit() else -1, path.name)

    return sorted((p for p in bag_dir.glob("*.mcap") if p.is_file()), key=split_index)


def is_unfinished(bag_dir: str | os.PathLike[str]) -> bool:
    """A bag directory with MCAP files but no metadata.yaml, or with an MCAP file lacking its footer."""
    bag_dir = Path(bag_dir)
    files = _mcap_files(bag_dir)
    if not files:
        return False
    return not (bag_dir / METADATA_FILE).is_file() or not all(_is_complete(p) for p in files)


def find_unfinished_bags(folder: str | os.PathLike[str]) -> list[Path]:
    """The bag directories directly in ``folder`` that need :func:`repair_bag`, oldest name first.

    Bags still being written (their MCAP file locked by a live :class:`BagWriter`) are left out.
    A missing folder has none.
    """
    folder = Path(folder)
    if not folder.is_dir():
        return []
    return [
        child
        for child in sorted(folder.iterdir())
        if child.is_dir() and is_unfinished(child) and not any(_is_locked(p) for p in _mcap_files(child))
    ]


def _records(path: Path) -> Iterator[Any]:
    """Every complete record of the file, in order; a truncated tail ends the iteration."""
    with open(path, "rb") as stream:
        records = StreamReader(stream, record_size_limit=None).records
        while True:
            try:
                yield next(records)
            except (StopIteration, EndOfFile):
                return
            except InvalidMagic:
                raise BagRepairError(f"{path} is not an MCAP file (bad magic)") from None
            except McapError as err:
                raise BagRepairError(f"{path}: unreadable record at byte {stream.tell()}: {err}") from err


def _backup_path(path: Path) -> Path:
    candidate = path.with_name(path.name + BACKUP_SUFFIX)
    number = 1
    while candidate.exists():
        number += 1
        candidate = path.with_name(f"{path.name}{BACKUP_SUFFIX}.{number}")
    return candidate


def _rewrite(path: Path) -> tuple[_FileResult, Path]:
    """Copy the complete records of ``path`` into a new indexed file; return it (not yet swapped in)."""
    result = _FileResult(path)
    temporary = path.with_name(f".{path.name}.repairing")
    try:
        _copy_records(path, temporary, result)
    except BaseException:
        temporary.unlink(missing_ok=True)  # also when closing the output fails again (a full disk)
        raise
    return result, temporary


def _copy_records(path: Path, temporary: Path, result: _FileResult) -> None:
    """The complete records of ``path`` into the new indexed file ``temporary``, totals into ``result``."""
    schemas: dict[int, tuple[int, Schema]] = {}
    channels: dict[int, tuple[int, Channel]] = {}
    writer: McapWriter | None = None
    with open(temporary, "wb") as output:
        for record in _records(path):
            if isinstance(record, Header):
                writer = McapWriter(output, chunk_size=1024 * 1024, compression=CompressionType.ZSTD,
                                    index_types=IndexType.ALL)
                writer.start(profile=record.profile or ROS2_PROFILE, library=f"{LIBRARY}; repaired")
                continue
            if writer is None:
                raise BagRepairError(f"{path} does not start with an MCAP header")
            if isinstance(record, Schema) and record.id not in schemas:
                schemas[record.id] = (writer.register_schema(record.name, record.encoding, record.data), record)
            elif isinstance(record, Channel) and record.id not in channels:
                new_schema, schema = schemas.get(record.schema_id, (0, None))
                new_id = writer.register_channel(record.topic, record.message_encoding, new_schema,
                                                 dict(record.metadata))
                channels[record.id] = (new_id, record)
                result.add_channel(record, schema)
            elif isinstance(record, Message) and record.channel_id in channels:
                new_id, channel = channels[record.channel_id]
                writer.add_message(new_id, record.log_time, record.data, record.publish_time, record.sequence)
                result.add_messages(channel.topic, 1, record.log_time, record.log_time)
            elif isinstance(record, Metadata):
                if record.name == "rosbag2":
                    result.rosbag2_record = record.metadata.get("serialized_metadata")
                else:
                    writer.add_metadata(record.name, dict(record.metadata))
            elif isinstance(record, Attachment):
                writer.add_attachment(record.create_time, record.log_time, record.name, record.media_type,
                                      record.data)
        if writer is None:
            raise BagRepairError(f"{path} holds no complete MCAP header: nothing to recover")
        # rosbag2's own record, now describing what this file holds (custom_data and ros_distro kept)
        fresh = _bag_metadata([result], {path.name: result.message_count})
        writer.add_metadata("rosbag2", {"serialized_metadata": fresh.serialized_metadata()})
        writer.finish()
        output.flush()
        os.fsync(output.fileno())


def _summarize(path: Path) -> _FileResult:
    """Totals of a complete file, from its summary."""
    result = _FileResult(path)
    with open(path, "rb") as stream:
        reader = SeekingReader(stream)
        summary = reader.get_summary()
        if summary is None:
            raise BagRepairError(f"{path} has a footer but no summary; cannot count its messages")
        for channel in summary.channels.values():
            result.add_channel(channel, summary.schemas.get(channel.schema_id))
        stats = summary.statistics
        if stats is not None:
            for channel_id, count in stats.channel_message_counts.items():
                if count:
                    result.add_messages(summary.channels[channel_id].topic, count,
                                        stats.message_start_time, stats.message_end_time)
        for record in reader.iter_metadata():
            if record.name == "rosbag2":
                result.rosbag2_record = record.metadata.get("serialized_metadata")
    return result


def _previous_metadata(results: list[_FileResult]) -> dict[str, Any]:
    for result in reversed(results):
        if result.rosbag2_record:
            with contextlib.suppress(yaml.YAMLError):
                loaded = yaml.safe_load(result.rosbag2_record)
                if isinstance(loaded, dict):
                    return loaded
    return {}


def _bag_metadata(results: list[_FileResult], repaired: Mapping[str, int]) -> BagMetadata:
    totals: dict[str, _TopicTotals] = {}
    for result in results:
        for name, topic in result.topics.items():
            merged = totals.setdefault(name, _TopicTotals(topic.type, topic.profiles, topic.type_hash))
            merged.message_count += topic.message_count
    starts = [r.start for r in results if r.start is not None]
    ends = [r.end for r in results if r.end is not None]
    start = min(starts) if starts else 2**63 - 1
    duration = max(ends) - start if starts else 0
    previous = _previous_metadata(results)
    custom = {str(k): str(v) for k, v in (previous.get("custom_data") or {}).items()}
    custom[_REPAIRED_KEY] = json.dumps(dict(repaired), sort_keys=True)
    return BagMetadata(
        topics=tuple(
            TopicRecord(name, t.type, t.profiles, t.type_hash, t.message_count) for name, t in totals.items()
        ),
        files=tuple(
            FileRecord(r.path.name, r.start if r.start is not None else 2**63 - 1,
                       (r.end - r.start) if r.start is not None and r.end is not None else 0, r.message_count)
            for r in results
        ),
        starting_time_ns=start,
        duration_ns=duration,
        custom_data=custom,
        ros_distro=str(previous.get("ros_distro") or os.environ.get("ROS_DISTRO") or "jazzy"),
    )


def repair_bag(path: str | os.PathLike[str]) -> RepairReport:
    """Make an unfinished bag readable again, in place.

    Args:
        path: a bag directory, or a bare ``.mcap`` file (then no metadata.yaml is written).

    Every MCAP file without a valid footer is rewritten from its complete records (the chunk that
    was being written when the recorder died is lost); the unfinished original is kept as
    ``<file>.mcap.orig``. ``metadata.yaml`` is then (re)written for the whole bag, with a
    ``flutter_ros/repaired`` custom_data entry (messages recovered per rewritten file). A bag that
    is already complete is left as it is.

    Raises:
        BagRepairError: no MCAP file, a file still being recorded (locked), no MCAP header, or a disk
            that cannot take the repaired copy (full, read-only): the original is then untouched.
    """
    try:
        return _repair(Path(path))
    except OSError as err:
        where = f" ({err.filename})" if err.filename else ""
        raise BagRepairError(f"cannot repair {path}: {err.strerror or err}{where}; the original is untouched"
                             ) from None


def _repair(bag: Path) -> RepairReport:
    if bag.is_file():
        files, bag_dir = [bag], None
    elif bag.is_dir():
        files, bag_dir = _mcap_files(bag), bag
    else:
        raise BagRepairError(f"no bag at {bag}")
    if not files:
        raise BagRepairError(f"no .mcap file in {bag}")
    if locked := [str(p) for p in files if _is_locked(p)]:
        raise BagRepairError(f"{', '.join(locked)} is still being recorded (locked by a live writer)")
    if bag_dir is not None and (bag_dir / METADATA_FILE).is_file() and all(_is_complete(p) for p in files):
        results = [_summarize(p) for p in files]
        return RepairReport(bag, sum(r.message_count for r in results), _per_topic(results), tuple(files))

    results: list[_FileResult] = []
    originals: list[Path] = []
    repaired: dict[str, int] = {}
    for file in files:
        if _is_complete(file):
            results.append(_summarize(file))
            continue
        result, temporary = _rewrite(file)
        backup = _backup_path(file)
        try:
            try:
                os.link(file, backup)
            except OSError:
                shutil.copy2(file, backup)
            os.replace(temporary, file)
        except OSError:
            temporary.unlink(missing_ok=True)
            if backup.exists() and file.exists():
                backup.unlink()
            raise
        originals.append(backup)
        repaired[file.name] = result.message_count
        results.append(result)
    metadata_path = None
    if bag_dir is not None:
        metadata_path = write_metadata_yaml(bag_dir, _bag_metadata(results, repaired))
    return RepairReport(
        bag, sum(r.message_count for r in results), _per_topic(results), tuple(files), tuple(originals), metadata_path
    )


def _per_topic(results: list[_FileResult]) -> dict[str, int]:
    counts: dict[str, int] = {}
    for result in results:
        for name, topic in result.topics.items():
            counts[name] = counts.get(name, 0) + topic.message_count
    return counts
