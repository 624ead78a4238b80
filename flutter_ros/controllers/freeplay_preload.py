"""``ros2 run flutter_ros freeplay_preload``: trims the fin off the band centre so that its aerodynamic hinge
moment preloads the freeplay; removes the limit cycle over the real-time loop, with the actuator preset.

Law and tuning: :class:`flutter_ros.controllers.laws.FreeplayPreload`, docs/controller-testing.md.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping
from typing import Any

from flutter_ros.controllers.laws import FreeplayPreload
from flutter_ros.controllers.node import GainSpec, LawNode, run_law_node

__all__ = ["GAINS", "make_node", "main"]

GAINS: dict[str, GainSpec] = {
    "target": (math.radians(1.0), "trim angle the fin is held at, off the band centre [rad]", -0.1, 0.1),
    "integral_gain": (6.0, "integral gain of the trim [1/s]", 0.0, 100.0),
    "offset_limit": (math.radians(5.0), "actuator saturation |offset| [rad]", 0.0, 0.5),
}


def make_node(**kwargs: Any) -> LawNode:
    """The ``freeplay_preload`` node (``kwargs`` go to rclpy's Node)."""
    def law(v: Mapping[str, float]) -> FreeplayPreload:
        return FreeplayPreload(v["target"], v["integral_gain"], v["offset_limit"])
    return LawNode("freeplay_preload", law, GAINS, **kwargs)


def main(args: list[str] | None = None) -> int:
    return run_law_node(make_node, args)


if __name__ == "__main__":
    sys.exit(main())
