"""flutter_ros: a nonlinear aeroelastic missile-fin model (slender wing/body, hinge freeplay) and its ROS 2 node.

The physics core (``config``, ``geometry``, ``crossflow``, ``aero``, ``structure``, ``freeplay``,
``system``, ``stepper``, ``henon``, ``batch``, ``flutter``, ``analysis``) imports numpy/scipy only;
``flutter_ros.ros`` is the thin ROS 2 layer and ``flutter_ros.bag`` the MCAP recorder/reader.
"""

__version__ = "0.1.0"
