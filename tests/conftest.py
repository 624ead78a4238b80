"""Session-wide test environment: one BLAS thread (tiny matrices oversubscribe the cores otherwise) and
ROS 2 discovery kept on the loopback interface. Set before anything imports numpy or rclpy.

The controller-testing kit's pytest plugin comes from the installed ``pytest11`` entry point; in a source
tree without the install it is registered here (pytest allows ``pytest_plugins`` only in this file).
"""

import os
from importlib.metadata import entry_points

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

_installed = any(ep.value == "flutter_ros.testing.plugin" for ep in entry_points(group="pytest11"))
pytest_plugins = ["pytester"] if _installed else ["pytester", "flutter_ros.testing.plugin"]
