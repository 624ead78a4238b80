"""ROS_DOMAIN_IDs leased host-wide, so that test runs side by side on a shared machine never see each other.

A lease is an exclusive ``flock`` on ``<lock dir>/<id>.lock``: held while the lease lives, dropped by the
kernel when the process dies (no stale locks after a crash or ``kill -9``). Every flutter_ros test run on
the host takes its domains through here; a process that does not (a user's own node) is not seen by the
locks, which is why :func:`lease_domain` may also be asked to check the domain's graph is empty first.
"""

from __future__ import annotations

import fcntl
import os
import tempfile
import time
from collections.abc import Iterable
from pathlib import Path

__all__ = ["GRAPH_CHECK_S", "DomainLease", "DomainsExhausted", "USABLE_DOMAINS", "graph_is_empty", "lease_domain"]

#: Domain ids Fast DDS can map to UDP ports on Linux (0-101, 215-232), less 0, the default every
#: un-configured ROS process on the host joins.
USABLE_DOMAINS: tuple[int, ...] = tuple(range(1, 102)) + tuple(range(215, 233))


class DomainsExhausted(RuntimeError):
    """Every usable domain id is leased by another process on this host."""


def _lock_dir() -> Path:
    path = Path(os.environ.get("FLUTTER_ROS_DOMAIN_LOCK_DIR", Path(tempfile.gettempdir()) / "flutter_ros-domains"))
    path.mkdir(mode=0o1777, parents=True, exist_ok=True)
    return path


class DomainLease:
    """One leased domain id; release it (or leave the ``with`` block) when done.

    Made by :func:`lease_domain`: ``domain_id`` is the leased ROS_DOMAIN_ID, ``fd`` the open descriptor
    of its lock file holding the ``flock`` (closed on release, which drops the lock).
    """

    def __init__(self, domain_id: int, fd: int) -> None:
        self.domain_id = domain_id
        self._fd: int | None = fd

    def release(self) -> None:
        """Drop the lease (idempotent); another process may then take the domain."""
        if self._fd is not None:
            os.close(self._fd)  # closing the descriptor drops the flock
            self._fd = None

    def __enter__(self) -> DomainLease:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()

    def __repr__(self) -> str:
        return f"DomainLease({self.domain_id}, {'held' if self._fd is not None else 'released'})"


#: How long :func:`graph_is_empty` listens for other nodes [s]: a node shows in the graph once its
#: ``ros_discovery_info`` endpoints have matched, 0.2-2.4 s after the probe starts on a loaded loopback here.
GRAPH_CHECK_S = 3.0


def graph_is_empty(domain_id: int, listen_s: float = GRAPH_CHECK_S) -> bool:
    """No ROS node on ``domain_id`` (loopback discovery) other than the probe this call makes.

    The probe listens for ``listen_s`` seconds (a node takes that long to show on a loaded machine)
    and returns False as soon as it sees another node.
    """
    import rclpy  # a ROS import only for the check: leasing itself is plain file locking

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        node = rclpy.create_node("flutter_ros_domain_probe", context=context, start_parameter_services=False)
        try:
            deadline = time.monotonic() + listen_s
            while time.monotonic() < deadline:
                others = [n for n, _ns in node.get_node_names_and_namespaces() if n != node.get_name()]
                if others:
                    return False
                time.sleep(0.02)
            return True
        finally:
            node.destroy_node()
    finally:
        context.try_shutdown()


def lease_domain(candidates: Iterable[int] = USABLE_DOMAINS, *, start: int | None = None,
                 check_empty: bool = False) -> DomainLease:
    """Lease the first free domain id, trying ``candidates`` from a per-process offset (spreads runs).

    ``check_empty``: also skip a domain on which :func:`graph_is_empty` sees a node (a process that took
    its domain without a lease: a user's own node, a test run of another checkout without this module).
    ``start`` fixes the offset into ``candidates`` (default the process id), for a reproducible choice.

    Raises
    ------
    ValueError
        If ``candidates`` is empty.
    DomainsExhausted
        If every candidate is leased (or, with ``check_empty``, in use).
    """
    ids = list(candidates)
    if not ids:
        raise ValueError("no candidate domain ids")
    offset = (os.getpid() if start is None else start) % len(ids)
    folder = _lock_dir()
    for k in range(len(ids)):
        domain_id = ids[(offset + k) % len(ids)]
        fd = os.open(folder / f"{domain_id}.lock", os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue
        if check_empty and not graph_is_empty(domain_id):
            os.close(fd)
            continue
        return DomainLease(domain_id, fd)
    raise DomainsExhausted(f"all {len(ids)} ROS domain ids are leased by other processes on this host "
                           f"(lock files in {folder})")
