"""``ros2 run flutter_ros freeplay_preload``: trims the fin off the band centre, by an angle chosen from the
default model's static hinge stiffness at the live flight speed (``/fin/flight_condition``), so that its
aerodynamic hinge moment preloads the freeplay; removes the limit cycle over the real-time loop, with the
actuator preset.

Law and tuning: :class:`flutter_ros.controllers.preload.FreeplayPreload`, docs/controller-testing.md.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping
from typing import Any

from flutter_ros.controllers.node import GainSpec, LawNode, run_law_node
from flutter_ros.controllers.preload import FreeplayPreload

__all__ = ["GAINS", "make_node", "main"]

GAINS: dict[str, GainSpec] = {
    "integral_gain": (15.0, "integral gain of the trim [1/s]", 0.0, 100.0),
    "min_trim": (math.radians(1.0), "smallest trim angle [rad]", 0.0, 0.1),
    "max_trim": (0.095, "largest trim angle; beyond it the law holds zero offset [rad]", 0.0, 0.1),
    "preload": (0.06, "contact moment wanted at the stop, fraction of K_beta * half width [-]", 0.0, 1.0),
    "min_preload": (0.021, "least contact moment a trim must give, fraction of K_beta * half width [-]", 0.0, 1.0),
    "capture_ratio": (3.5, "the trim is at least this many open-loop amplitudes [-]", 0.0, 100.0),
    "offset_limit": (0.1, "actuator saturation |offset| [rad]", 0.0, 0.5),
}


def make_node(**kwargs: Any) -> LawNode:
    """The ``freeplay_preload`` node (``kwargs`` go to rclpy's Node); the model is the default FinConfig."""
    def law(v: Mapping[str, float]) -> FreeplayPreload:
        return FreeplayPreload(integral_gain=v["integral_gain"], min_trim=v["min_trim"], max_trim=v["max_trim"],
                               preload=v["preload"], min_preload=v["min_preload"], capture_ratio=v["capture_ratio"],
                               offset_limit=v["offset_limit"])
    return LawNode("freeplay_preload", law, GAINS, **kwargs)


def main(args: list[str] | None = None) -> int:
    """Run the ``freeplay_preload`` node until SIGINT/SIGTERM (exit code 0); ``args`` are rclpy's
    (default ``sys.argv``)."""
    return run_law_node(make_node, args)


if __name__ == "__main__":
    sys.exit(main())
