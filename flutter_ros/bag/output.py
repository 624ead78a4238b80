"""What the bag writer (:class:`flutter_ros.bag.writer.BagWriter`) keeps besides its queue: the schema and
channel registrations queued with the messages, each file's and topic's counts, and the unbuffered output file
(one ``write`` per record batch, locked while recording)."""

from __future__ import annotations

import fcntl
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from flutter_ros.bag.metadata import FileRecord
from flutter_ros.bag.qos import QosProfile

__all__ = ["FileState", "Registration", "TopicState", "UnbufferedFile"]


@dataclass(frozen=True)
class Registration:
    """A schema or channel to register, queued in order with the messages."""

    kind: Literal["schema", "channel"]  #: what to register
    expected_id: int  #: the id the writer assigned when it was queued
    args: tuple[Any, ...]  #: the arguments of mcap's ``register_schema`` / ``register_channel``


@dataclass
class FileState:
    """One MCAP file of the bag: its log-time span and message count."""

    path: Path  #: the file
    first_log_time: int | None = None  #: [ns]; None before its first message
    last_log_time: int = 0  #: [ns]
    message_count: int = 0  #: messages written to it

    def record(self) -> FileRecord:
        """This file's entry of metadata.yaml."""
        if self.first_log_time is None:
            return FileRecord(self.path.name, 2**63 - 1, 0, 0)
        return FileRecord(self.path.name, self.first_log_time, self.last_log_time - self.first_log_time,
                          self.message_count)


@dataclass
class TopicState:
    """One recorded topic: its type, offered QoS, type hash, channel and message count."""

    name: str  #: topic name
    type: str  #: message type
    profiles: tuple[QosProfile, ...]  #: offered QoS
    type_hash: str  #: RIHS01 hash ("" when unknown)
    channel_id: int  #: its MCAP channel in the current file
    message_count: int = 0  #: messages written


class UnbufferedFile:
    """The MCAP output: each record batch goes to the OS in one ``write`` (no user-space buffer)."""

    def __init__(self, path: Path) -> None:
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        self._offset = 0
        try:
            # Held while recording; repair and find_unfinished_bags skip a locked (live) bag.
            fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(self._fd)
            raise

    def write(self, data: bytes | bytearray | memoryview) -> int:
        view = memoryview(data)
        while view:
            written = os.write(self._fd, view)
            view = view[written:]
        self._offset += len(data)
        return len(data)

    def tell(self) -> int:
        return self._offset

    def flush(self) -> None:
        """Nothing is buffered here."""

    def close(self) -> None:
        """fsync and close; the descriptor (and its lock) is released even when fsync fails (a full disk)."""
        try:
            os.fsync(self._fd)
        finally:
            os.close(self._fd)
