"""Hardware-free controller-in-the-loop testing: the pytest kit around the sim node (docs/controller-testing.md).

The ROS parts (:class:`FinSim`, the pytest plugin) import rclpy; :func:`run_core_loop` and the records
need only numpy.
"""

from flutter_ros.testing.core_loop import run_core_loop
from flutter_ros.testing.link import CommandLink
from flutter_ros.testing.profiles import BetaKick, PitchImpulse, Profile
from flutter_ros.testing.response import ClosedLoopResponse

__all__ = ["BetaKick", "ClosedLoopResponse", "CommandLink", "FinSim", "PitchImpulse", "Profile", "SimOptions",
           "run_core_loop"]


def __getattr__(name: str):
    if name in ("FinSim", "SimOptions", "ExternalController"):
        from flutter_ros.testing import harness

        return getattr(harness, name)
    raise AttributeError(name)
