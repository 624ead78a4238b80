"""The command path between a controller and the fin, with injected delay and drops."""

from __future__ import annotations

import random
from collections import deque

__all__ = ["CommandLink"]


class CommandLink:
    """Delays commands by ``delay`` [s] of sim time and drops a share ``drop_rate`` of them (seeded).

    :meth:`send` queues a command issued at sim time t; :meth:`output` gives the command the fin
    sees at t: the newest one whose issue time + delay ≤ t, or the previous value (the actuator holds
    its last command) when nothing new has arrived or the newest was dropped.

    ``delay`` ≥ 0 [s], ``drop_rate`` in [0, 1) (ValueError otherwise); ``initial`` is the command in
    force before any arrives [rad]; ``seed`` seeds the drops (the same seed drops the same commands).
    :attr:`sent` and :attr:`dropped` count the commands.
    """

    def __init__(self, delay: float = 0.0, drop_rate: float = 0.0, *, initial: float = 0.0, seed: int = 0) -> None:
        if not delay >= 0.0:
            raise ValueError(f"delay must be >= 0 s, got {delay!r}")
        if not 0.0 <= drop_rate < 1.0:
            raise ValueError(f"drop_rate must be in [0, 1), got {drop_rate!r}")
        self.delay = float(delay)
        self.drop_rate = float(drop_rate)
        self._rng = random.Random(seed)
        self._queue: deque[tuple[float, float]] = deque()
        self._held = float(initial)
        self.sent = 0
        self.dropped = 0

    def send(self, t: float, value: float) -> None:
        """Issue ``value`` at sim time ``t`` [s] (times non-decreasing)."""
        self.sent += 1
        if self.drop_rate and self._rng.random() < self.drop_rate:
            self.dropped += 1
            return
        self._queue.append((t + self.delay, float(value)))

    def output(self, t: float) -> float:
        """The command in force at sim time ``t`` [s]."""
        eps = 1e-9  # 1 ns: sim stamps are integer nanoseconds
        while self._queue and self._queue[0][0] <= t + eps:
            self._held = self._queue.popleft()[1]
        return self._held
