"""SIGINT/SIGTERM for the package's nodes: the first signal interrupts the spin, later ones are ignored.

``ros2 launch`` forwards Ctrl-C as its own SIGINT to every process, which also get the terminal's: two
signals within milliseconds, the second often while the node is closing (``destroy_node``). rclpy's
handler would also shut the context down at the first one, under a node that still logs and publishes
(its /rosout publisher then fails: "publisher's context is invalid"). With these handlers the node's
``finally`` closes everything on a valid context, then calls ``rclpy.try_shutdown()``.
"""

from __future__ import annotations

import signal
from typing import Any

__all__ = ["InterruptOnce", "install_interrupt_handlers"]


class InterruptOnce:
    """Raises KeyboardInterrupt at the first call, ignores the later ones."""

    def __init__(self) -> None:
        self.received = False

    def __call__(self, signum: int, frame: Any) -> None:
        if self.received:
            return
        self.received = True
        raise KeyboardInterrupt


def install_interrupt_handlers() -> InterruptOnce:
    """Handle SIGINT and SIGTERM with one :class:`InterruptOnce` (call after ``rclpy.init`` with
    ``signal_handler_options=SignalHandlerOptions.NO``)."""
    handler = InterruptOnce()
    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)
    return handler
