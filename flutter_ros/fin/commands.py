"""Checks on what controllers and operators send (speed, offset, ros2_control arrays, disturbances) and the
throttle of the warnings about what was refused. A refused command changes nothing.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

__all__ = ["CommandGate", "CommandRejected", "WarningThrottle", "preview"]

_PREVIEW_VALUES = 4  # values of a refused array shown in its warning
_PREVIEW_CHARS = 80  # characters of one value's repr shown


def preview(data: Sequence[float] | float) -> str:
    """A refused value for a log line: at most a few values, each cut short, and the array's length."""
    if isinstance(data, (int, float)):
        text = repr(data)
        return text if len(text) <= _PREVIEW_CHARS else text[:_PREVIEW_CHARS] + "..."
    values = [preview(float(v)) for v in data[:_PREVIEW_VALUES]]
    more = f", ... ({len(data)} values)" if len(data) > _PREVIEW_VALUES else ""
    return "[" + ", ".join(values) + more + "]"


class CommandRejected(ValueError):
    """A command that is not applied; ``kind`` groups the warnings, the message names the value."""

    def __init__(self, kind: str, message: str) -> None:
        super().__init__(message)
        self.kind = kind


@dataclass
class CommandGate:
    """Limits for commands [m/s, rad, rad/s]; updated live from the ``limits.*`` parameters.

    ``max_speed`` bounds the flight speed U∞ [m/s], ``max_offset`` the actuator offset |offset| [rad] and
    ``max_disturbance`` each rate jump |Δα̇|, |Δβ̇| [rad/s] of a disturbance.
    """

    max_speed: float
    max_offset: float
    max_disturbance: float

    def speed(self, value: float) -> float:
        """A flight speed U∞ [m/s]: finite, ≥ 0, ≤ ``max_speed``."""
        if not math.isfinite(value):
            raise CommandRejected("speed not finite", f"speed command {value!r} m/s is not finite")
        if value < 0:
            raise CommandRejected("speed negative", f"speed command {value!r} m/s is negative")
        if value > self.max_speed:
            raise CommandRejected("speed above limit",
                                  f"speed command {value!r} m/s is above limits.max_speed = {self.max_speed} m/s")
        return value

    def offset(self, value: float) -> float:
        """An actuator offset [rad]: finite and |value| ≤ ``max_offset``."""
        if not math.isfinite(value):
            raise CommandRejected("offset not finite", f"offset command {value!r} rad is not finite")
        if abs(value) > self.max_offset:
            raise CommandRejected("offset beyond limit",
                                  f"offset command {value!r} rad is beyond limits.max_offset = ±{self.max_offset} rad")
        return value

    def forward_command(self, data: Sequence[float]) -> float:
        """forward_command_controller's ``data`` for our one joint: ``[offset rad]``."""
        if len(data) != 1:
            raise CommandRejected("commands wrong length",
                                  f"commands array {preview(data)} has {len(data)} values; expected 1: [offset rad]")
        return self.offset(float(data[0]))

    def joint_command(self, names: Sequence[str], position: Sequence[float], velocity: Sequence[float],
                      effort: Sequence[float], actuated_joint: str) -> float:
        """A JointState command (ros2_control's joint_state_topic_hardware_interface): the position of
        ``actuated_joint`` [rad] is the offset. Refused: any other joint, a repeated name, a position array
        not one per name, velocity or effort commands (the actuator is position-controlled).

        Parameters
        ----------
        names : sequence of str
            The message's joint names: exactly ``[actuated_joint]``.
        position : sequence of float
            One position [rad] per name: the offset command, checked as :meth:`offset`.
        velocity, effort : sequence of float
            Must be empty.
        actuated_joint : str
            Name of the joint whose position is the offset (the node passes
            :data:`~flutter_ros.interface.topics.ACTUATED_JOINT`, "beta").

        Raises
        ------
        CommandRejected
            For any of the refusals above, or an offset beyond ``max_offset``.
        """
        names = list(names)
        if names != [actuated_joint]:
            raise CommandRejected("joint command wrong joints",
                                  f"joint command for joints {names!r}; expected exactly [{actuated_joint!r}] "
                                  "(the actuated joint)")
        if len(position) != len(names):
            raise CommandRejected("joint command wrong length",
                                  f"joint command has {len(position)} positions for {len(names)} joint name(s); "
                                  "expected one position per name")
        if len(velocity) or len(effort):
            raise CommandRejected("joint command not position",
                                  f"joint command carries velocity {list(velocity)!r} / effort {list(effort)!r}; "
                                  f"joint {actuated_joint!r} takes position commands only")
        return self.offset(float(position[0]))

    def disturbance(self, data: Sequence[float]) -> tuple[float, float]:
        """A disturbance ``[Δα̇, Δβ̇]`` [rad/s]: two finite rate jumps."""
        if len(data) != 2:
            raise CommandRejected("disturbance wrong length",
                                  f"disturbance {preview(data)} has {len(data)} values; expected 2: "
                                  "[delta alpha_dot, delta beta_dot] rad/s")
        alpha_rate, beta_rate = (float(v) for v in data)
        if not (math.isfinite(alpha_rate) and math.isfinite(beta_rate)):
            raise CommandRejected("disturbance not finite", f"disturbance {preview(data)} rad/s is not finite")
        if max(abs(alpha_rate), abs(beta_rate)) > self.max_disturbance:
            raise CommandRejected("disturbance beyond limit", f"disturbance {preview(data)} rad/s is beyond "
                                  f"limits.max_disturbance = ±{self.max_disturbance} rad/s")
        return alpha_rate, beta_rate


class WarningThrottle:
    """At most one warning per ``period_s`` for each kind; counts the ones held back."""

    def __init__(self, period_s: float) -> None:
        self.period_s = period_s
        self._last: dict[str, float] = {}
        self._held: dict[str, int] = {}

    def take(self, kind: str, now_s: float) -> int | None:
        """``None`` to stay silent, else how many of this kind were held back since the last warning.

        ``kind`` groups the warnings (:attr:`CommandRejected.kind`); ``now_s`` is the caller's clock [s]
        (any monotonic one). A warning is let through when none of its kind was in the last ``period_s``.
        """
        last = self._last.get(kind)
        if last is not None and now_s - last < self.period_s:
            self._held[kind] = self._held.get(kind, 0) + 1
            return None
        self._last[kind] = now_s
        return self._held.pop(kind, 0)
