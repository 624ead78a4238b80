"""``ros2 run flutter_ros pd_hold``: PD fin-position hold through the actuator offset.

Law and tuning: :class:`flutter_ros.controllers.laws.PdHold`, docs/controller-testing.md.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping
from typing import Any

from flutter_ros.controllers.laws import PdHold
from flutter_ros.controllers.node import GainSpec, LawNode, run_law_node

__all__ = ["GAINS", "make_node", "main"]

GAINS: dict[str, GainSpec] = {
    "target": (0.0, "fin angle to hold [rad]", -0.1, 0.1),
    "kp": (0.1, "proportional gain [-]", 0.0, 100.0),
    "kd": (0.0, "derivative gain [s]", 0.0, 1.0),
    "offset_limit": (math.radians(5.0), "actuator saturation |offset| [rad]", 0.0, 0.5),
    "filter_bandwidth": (3.0, "corner of the output's first-order filter [Hz] (0: none)", 0.0, 1000.0),
}


def make_node(**kwargs: Any) -> LawNode:
    """The ``pd_hold`` node (``kwargs`` go to rclpy's Node)."""
    def law(v: Mapping[str, float]) -> PdHold:
        return PdHold(v["target"], v["kp"], v["kd"], v["offset_limit"], v["filter_bandwidth"])
    return LawNode("pd_hold", law, GAINS, **kwargs)


def main(args: list[str] | None = None) -> int:
    """Run the ``pd_hold`` node until SIGINT/SIGTERM (exit code 0); ``args`` are rclpy's
    (default ``sys.argv``)."""
    return run_law_node(make_node, args)


if __name__ == "__main__":
    sys.exit(main())
