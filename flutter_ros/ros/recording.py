"""The run's bag, written by a process of its own: the CDR bytes the node already serialized for publishing
(or received) go through a pipe to a child process that runs the :class:`~flutter_ros.bag.writer.BagWriter`
(MCAP records and chunk compression, pure Python for the most part), so that recording holds neither the
node's interpreter nor its cores' time between two physics ticks. In the node, ``write`` only appends to a
queue, which a small thread hands to the pipe every few milliseconds.

A recorder that fails says why once (``on_failure``) and stops; the simulation goes on. A node that dies
(even by ``kill -9``) closes the pipe: the child writes what it got and finishes the bag. The child ignores
SIGINT and SIGTERM (a terminal's Ctrl-C reaches the whole process group): it ends when the node closes it.

A run name is one path component: it cannot name a bag outside ``record.folder``.
"""

from __future__ import annotations

import contextlib
import datetime as dt
import json
import os
import select
import signal
import struct
import subprocess
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

from flutter_ros.bag.errors import BagWriterError
from flutter_ros.bag.qos import QosLike, QosProfile, qos_sequence

if TYPE_CHECKING:
    from flutter_ros.bag.writer import BagWriter

__all__ = ["FLUSH_INTERVAL_S", "SPLIT_INTERVAL_S", "Recorder", "default_run_name", "run_name_problem"]

#: The chunk in progress goes to the OS at least this often [s]: what a kill -9 of both processes loses
#: (docs/recording.md).
FLUSH_INTERVAL_S = 0.1
#: A new MCAP file every this many seconds of log time: the chunk index of the file in progress (0.8 kB per
#: chunk, 10 chunks per second at the flush interval) is what the recorder holds in memory.
SPLIT_INTERVAL_S = 300.0
#: The node's queue goes into the pipe at least this often [s].
HAND_OFF_INTERVAL_S = 0.01
_NAME_MAX = 255  # bytes in one file name (Linux, macOS)
_MCAP_SUFFIX = "_0.mcap.orig.99"  # the longest name a bag directory's files take (after repairs)
_FRAME = struct.Struct("<HIqq")  # topic index, CDR length, log time [ns], publish time [ns]
_PIPE_BYTES = 1 << 20  # the pipe's capacity where the host allows it (Linux: /proc/sys/fs/pipe-max-size)
_START_TIMEOUT_S = 60.0
_CLOSE_TIMEOUT_S = 120.0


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

    Made by :meth:`open`, which starts the writer process and hands it here.

    Parameters
    ----------
    process : subprocess.Popen
        The writer process (``python -m flutter_ros.ros.recording``), its bag open.
    status : _Lines
        Its reports (stdout).
    path : Path
        The bag directory.
    topics : iterable of str
        The bag's topics, in the order the process added them.
    queue_size : int
        Messages that may wait here for the pipe before ``write`` drops (counted).
    on_failure : callable, optional
        Called once with the reason if recording stops early (:attr:`failure` keeps it).
    """

    def __init__(self, process: subprocess.Popen[bytes], status: _Lines, path: Path, topics: Iterable[str],
                 queue_size: int, on_failure: Callable[[str], None] | None = None) -> None:
        self._process = process
        assert process.stdin is not None
        self._pipe = process.stdin.fileno()
        self._status = status
        self._index = {name: k for k, name in enumerate(topics)}
        self._queue: deque[tuple[int, bytes, int, int]] = deque()
        self._queue_size = queue_size
        self._dropped = dict.fromkeys(self._index, 0)  # here: the queue was full
        self._child_dropped = 0  # in the child (its writer fell behind)
        self._pending = b""  # taken from the queue, not yet in the pipe (it was full)
        self._closing = False
        self._closed = False
        self._on_failure = on_failure
        self.path = path
        self.failure: str | None = None  #: why recording stopped early, if it did
        with contextlib.suppress(OSError):
            _enlarge_pipe(self._pipe)
        os.set_blocking(self._pipe, False)
        self._thread = threading.Thread(target=self._hand_off, name=f"Recorder({path.name})", daemon=True)
        self._thread.start()

    @classmethod
    def open(cls, folder: str, run_name: str, topics: Iterable[tuple[str, str, QosLike | None]], *,
             parameters: Mapping[str, Any], compression: str, queue_size: int,
             on_failure: Callable[[str], None] | None = None) -> Recorder:
        """Start the writer process: it creates the bag with its topics (name, ``pkg/msg/Type``, offered QoS)
        and the run's parameters.

        An empty ``run_name`` takes :func:`default_run_name` (with ``-2``, ``-3``... if taken).
        Raises :class:`BagWriterError` for a run name that is not one path component, an existing bag
        directory, an unwritable folder or a full disk (the writer's own reason). ``on_failure(reason)`` is
        called once if recording stops later (the disk fills, the writer process fails).

        Parameters
        ----------
        folder : str
            The record folder (``record.folder``); the bag is the directory ``<folder>/<run name>``.
        run_name : str
            One path component, or empty for :func:`default_run_name`.
        topics : iterable of (str, str, QoS)
            Topic name, message type (``pkg/msg/Type``) and the QoS it is published (or received) with
            (None: rosbag2's default, reliable, volatile, keep last 10).
        parameters : Mapping[str, Any]
            The run's parameters, stored in the bag's metadata.
        compression : str
            Chunk compression: ``"zstd"``, ``"lz4"`` or ``"none"``.
        queue_size : int
            Messages the writer process may lag behind (> 0); beyond it messages are dropped and counted.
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
        topics = list(topics)
        setup = {"path": str(path), "compression": compression, "parameters": dict(parameters),
                 "topics": [(topic, type_name, qos_sequence(qos if qos is not None else QosProfile()))
                            for topic, type_name, qos in topics]}
        # the child imports this module as the node does (a test's or a bench's sys.path included), and not
        # from the working directory (-P), where any file named like a module of the standard library would win
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
        process = subprocess.Popen([sys.executable, "-P", "-m", __name__], stdin=subprocess.PIPE,
                                   stdout=subprocess.PIPE, env=env)
        assert process.stdin is not None and process.stdout is not None
        status = _Lines(process.stdout)
        try:
            process.stdin.write(json.dumps(setup).encode() + b"\n")
            process.stdin.flush()
            answer = status.read(_START_TIMEOUT_S)
        except (OSError, ValueError) as err:
            answer = {"error": f"the recorder process did not start: {err}"}
        if "opened" not in answer:
            process.kill()
            process.wait()
            status.close()
            raise BagWriterError(answer.get("error", "the recorder process did not start"))
        return cls(process, status, path, (topic for topic, _, _ in topics), queue_size, on_failure)

    def write(self, topic: str, data: bytes, log_ns: int, publish_ns: int | None = None) -> None:
        """Queue one message (never blocks; nothing once recording stopped).

        ``topic`` is one given to :meth:`open`, ``data`` its CDR bytes, ``log_ns`` the node-clock time it
        was published or received [ns] and ``publish_ns`` its own stamp [ns] (None: ``log_ns``). A topic
        that was not given stops the recording (``on_failure`` hears why).
        """
        if self._closing:
            return
        index = self._index.get(topic)
        if index is None:
            self._fail(f"topic {topic} was not added to the bag")
            self.close()
            return
        if len(self._queue) >= self._queue_size:
            self._dropped[topic] += 1
            return
        self._queue.append((index, data, log_ns, publish_ns or log_ns))

    @property
    def backlog(self) -> int:
        """Messages queued for the writer process and not yet handed to it (0 once closed)."""
        return len(self._queue)

    @property
    def dropped(self) -> int:
        """Messages dropped because the writer fell behind (the bag is then incomplete)."""
        return sum(self._dropped.values()) + self._child_dropped

    def close(self) -> None:
        """Hand the queue over, let the writer process finish the bag and wait for it (idempotent)."""
        if self._closing:
            if threading.current_thread() is not self._thread:
                self._thread.join()
            return
        self._closing = True
        if threading.current_thread() is not self._thread:
            self._thread.join()

    # ---- the hand-off thread ----
    def _hand_off(self) -> None:
        try:
            while not self._closing:
                self._send()
                self._read_child(block=False)
                time.sleep(HAND_OFF_INTERVAL_S)
            if self.failure is None:
                os.set_blocking(self._pipe, True)
                self._send()
        except OSError as err:  # the child went away (a broken pipe): its reason, else this one
            self._read_child(block=True)
            self._fail(f"the recorder process stopped: {err.strerror or err}")
        finally:
            with contextlib.suppress(OSError):
                assert self._process.stdin is not None
                self._process.stdin.close()  # the child's end of input: it finishes the bag
            self._finish_child()

    def _send(self) -> None:
        """What fits of the queue into the pipe (all of it when the pipe blocks)."""
        queue = self._queue
        while self._pending or queue:
            if not self._pending:
                parts = []
                for _ in range(min(len(queue), 1024)):
                    index, data, log_ns, publish_ns = queue.popleft()
                    parts.append(_FRAME.pack(index, len(data), log_ns, publish_ns))
                    parts.append(data)
                self._pending = b"".join(parts)
            try:
                written = os.write(self._pipe, self._pending)
            except BlockingIOError:
                return
            self._pending = self._pending[written:]

    def _read_child(self, block: bool) -> None:
        """The writer process's reports (drops, a failure), without waiting unless ``block`` (then up to its
        last report)."""
        while True:
            answer = self._status.read(_CLOSE_TIMEOUT_S if block else 0.0)
            if not answer:
                return
            if "dropped" in answer:
                self._child_dropped = int(answer["dropped"])
            if "error" in answer:
                self._fail(str(answer["error"]))
                self._closing = True
            if "finished" in answer:
                return

    def _finish_child(self) -> None:
        self._read_child(block=True)
        try:
            self._process.wait(_CLOSE_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            self._process.kill()
            self._process.wait()
            self._fail("the recorder process did not finish the bag in time (killed; repair the bag)")
        self._status.close()

    def _fail(self, reason: str) -> None:
        if self.failure is None:
            self.failure = reason
            if self._on_failure is not None:
                self._on_failure(reason)


class _Lines:
    """JSON lines from a pipe, read without blocking beyond a timeout."""

    def __init__(self, stream: IO[bytes]) -> None:
        self._stream = stream
        self._fd = stream.fileno()
        self._buffer = b""
        self._ended = False

    def read(self, timeout: float) -> dict[str, Any]:
        """The next line, waiting up to ``timeout`` [s] for it ({} if none came, or at the end)."""
        deadline = time.monotonic() + timeout
        while b"\n" not in self._buffer and not self._ended:
            ready, _, _ = select.select([self._fd], [], [], max(0.0, deadline - time.monotonic()))
            if not ready:
                return {}
            chunk = os.read(self._fd, 4096)
            self._ended = not chunk
            self._buffer += chunk
        if b"\n" not in self._buffer:
            return {}
        line, self._buffer = self._buffer.split(b"\n", 1)
        return dict(json.loads(line))

    def close(self) -> None:
        self._stream.close()


# ---- the writer process ----
def _report(message: Mapping[str, Any]) -> None:
    sys.stdout.buffer.write(json.dumps(message).encode() + b"\n")
    sys.stdout.buffer.flush()


def _open_writer(setup: Mapping[str, Any]) -> tuple[BagWriter, list[str]]:
    from flutter_ros.bag.writer import BagWriter

    writer = BagWriter(Path(setup["path"]), compression=setup["compression"], queue_size=10_000_000,
                       parameters=setup["parameters"], flush_interval=FLUSH_INTERVAL_S,
                       split_interval=SPLIT_INTERVAL_S)
    topics = []
    try:
        for topic, type_name, qos in setup["topics"]:
            writer.add_topic(topic, type_name, qos)
            topics.append(topic)
    except BagWriterError:
        writer.close()
        raise
    return writer, topics


def _child() -> int:
    """The writer process: setup line, then frames on stdin until EOF; reports on stdout."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    fd = sys.stdin.fileno()
    buffer = b""
    while b"\n" not in buffer:
        chunk = os.read(fd, 1 << 16)
        if not chunk:
            return 1
        buffer += chunk
    line, buffer = buffer.split(b"\n", 1)
    setup = json.loads(line)
    try:
        writer, topics = _open_writer(setup)
    except BagWriterError as err:
        _report({"error": str(err)})
        return 1
    _report({"opened": setup["path"]})
    dropped = 0
    try:
        while chunk := os.read(fd, 1 << 16):
            buffer += chunk
            offset = 0
            while len(buffer) - offset >= _FRAME.size:
                index, length, log_ns, publish_ns = _FRAME.unpack_from(buffer, offset)
                end = offset + _FRAME.size + length
                if end > len(buffer):
                    break
                if not writer.write(topics[index], buffer[offset + _FRAME.size:end], log_ns, publish_ns):
                    dropped += 1
                offset = end
            buffer = buffer[offset:]
            if dropped and dropped % 100 == 1:
                _report({"dropped": dropped})
        writer.close()
    except BagWriterError as err:
        _report({"dropped": dropped, "error": str(err)})
        with contextlib.suppress(BagWriterError):
            writer.close()
        return 1
    _report({"dropped": dropped, "finished": True})
    return 0


def _enlarge_pipe(fd: int) -> None:
    """Make the pipe hold :data:`_PIPE_BYTES` where the host allows it (Linux), so that a slow moment of the
    writer does not make the node drop."""
    import fcntl

    set_size = getattr(fcntl, "F_SETPIPE_SZ", None)
    if set_size is not None:
        fcntl.fcntl(fd, set_size, _PIPE_BYTES)


if __name__ == "__main__":
    sys.exit(_child())
