"""``ros2 run flutter_ros lco_suppressor``: freeplay compensation that removes the fin's limit cycle.

Law and tuning: :class:`flutter_ros.controllers.laws.LcoSuppressor`, docs/controller-testing.md.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping
from typing import Any

from flutter_ros.controllers.laws import LcoSuppressor
from flutter_ros.controllers.node import GainSpec, LawNode, run_law_node

__all__ = ["GAINS", "make_node", "main"]

GAINS: dict[str, GainSpec] = {
    "half_width": (math.radians(0.1), "freeplay half width delta compensated [rad]; must match the sim's "
                   "freeplay.half_width", 0.0, 0.1),
    "lead_time": (0.004, "prediction horizon of the switch [s]", 0.0, 0.1),
    "switch_width": (2.5e-5, "width of the smoothed switch, in predicted beta [rad]", 1e-9, 0.01),
    "target": (0.0, "fin angle held [rad]", -0.1, 0.1),
    "offset_limit": (math.radians(1.0), "actuator saturation |offset| [rad]", 0.0, 0.5),
}


def make_node(**kwargs: Any) -> LawNode:
    """The ``lco_suppressor`` node (``kwargs`` go to rclpy's Node, e.g. ``context``, ``parameter_overrides``)."""
    def law(v: Mapping[str, float]) -> LcoSuppressor:
        return LcoSuppressor(v["half_width"], v["lead_time"], v["switch_width"], v["target"], v["offset_limit"])
    return LawNode("lco_suppressor", law, GAINS, **kwargs)


def main(args: list[str] | None = None) -> int:
    """Run the ``lco_suppressor`` node until SIGINT/SIGTERM (exit code 0); ``args`` are rclpy's
    (default ``sys.argv``)."""
    return run_law_node(make_node, args)


if __name__ == "__main__":
    sys.exit(main())
