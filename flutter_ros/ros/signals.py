"""SIGINT/SIGTERM for the package's nodes: the first signal ends the spin loop, later ones are ignored.

``ros2 launch`` forwards Ctrl-C as its own SIGINT to every process, which also get the terminal's: two
signals within milliseconds, the second often while the node is closing (``destroy_node``). rclpy's
handler would also shut the context down at the first one, under a node that still logs and publishes
(its /rosout publisher then fails: "publisher's context is invalid"). With these handlers the node's
loop (``while not interrupt.received: executor.spin_once(timeout_sec=0.1)``) ends within 0.1 s and the
node closes everything on a valid context, then calls ``rclpy.try_shutdown()``. Nothing is raised
inside rclpy: an exception there (a KeyboardInterrupt) can leave a Task half-built or the executor's
locks held, so that ``rclpy.spin``'s own ``remove_node`` then blocks for ever.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Callable
from types import FrameType
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from rclpy.node import Node

__all__ = ["InterruptOnce", "install_interrupt_handlers", "leave_quietly_until_running", "spin_until_interrupted"]


class InterruptOnce:
    """The first SIGINT/SIGTERM: from then on both are ignored by the kernel (``SIG_IGN``, which Python
    keeps through its own finalization, where a Python handler would be reset to the default and a late
    signal would kill the process with -2), and ``received`` is set for the node's loop to end; with
    ``before_start`` (a signal while the modules are imported: nothing to close yet), exit 0 at once."""

    def __init__(self, before_start: bool = False) -> None:
        self.received = False
        self.before_start = before_start

    def __call__(self, signum: int, frame: FrameType | None) -> None:
        if self.received:  # a signal that was already pending when the handler changed
            return
        self.received = True
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        if self.before_start:
            os._exit(0)


def _install(handler: InterruptOnce) -> InterruptOnce:
    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)
    return handler


def leave_quietly_until_running() -> InterruptOnce:
    """For a console script's first line: a SIGINT/SIGTERM while the node's modules are still being
    imported (a second or more under load) ends the process with 0 and no traceback."""
    return _install(InterruptOnce(before_start=True))


def install_interrupt_handlers() -> InterruptOnce:
    """Handle SIGINT and SIGTERM with one :class:`InterruptOnce` (call after ``rclpy.init`` with
    ``signal_handler_options=SignalHandlerOptions.NO``). A signal already taken before (by
    :func:`leave_quietly_until_running`) has ended the process."""
    return _install(InterruptOnce())


def spin_until_interrupted(make_node: Callable[[], Node], args: list[str] | None = None) -> int:
    """``rclpy.init`` (without rclpy's signal handler), the node from ``make_node``, a spin loop that ends
    within 0.1 s of the first SIGINT/SIGTERM, then a clean shutdown; exit code 0, also on a second signal.

    Parameters
    ----------
    make_node : callable
        Builds the node once rclpy is initialised.
    args : list of str, optional
        Command-line arguments for ``rclpy.init`` (default ``sys.argv``).
    """
    # rclpy imported here: this module is imported by the console scripts before anything heavy
    # (leave_quietly_until_running must be in place while rclpy, numpy and the model load)
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    interrupt = install_interrupt_handlers()  # a second signal (ros2 launch sends its own) is ignored
    node = None
    try:
        node = make_node()
        # C++ wait and dispatch: these nodes take the sim's states at 500 Hz, on the sim's cores; rclpy's
        # Python executor rebuilds its wait set at every one (a quarter of a core for the response monitor)
        executor = EventsExecutor()
        executor.add_node(node)
        while rclpy.ok() and not interrupt.received:
            executor.spin_once(timeout_sec=0.1)  # returns at least every 0.1 s, so a signal is seen
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
