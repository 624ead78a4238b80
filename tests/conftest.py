"""Session-wide test environment: one BLAS thread (tiny matrices oversubscribe the cores otherwise) and
ROS 2 discovery kept on the loopback interface, and a ROS_DOMAIN_ID leased host-wide for the whole
session (flutter_ros.testing.domains), so that two test runs on one machine never share a domain. Set
before anything imports numpy or rclpy.

The controller-testing kit's pytest plugin comes from the installed ``pytest11`` entry point; in a source
tree without the install it is registered here (pytest allows ``pytest_plugins`` only in this file).
"""

import os
from importlib.metadata import entry_points

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

from flutter_ros.testing.domains import lease_domain  # noqa: E402

_SESSION_DOMAIN = lease_domain()  # held until the test process exits
os.environ["ROS_DOMAIN_ID"] = str(_SESSION_DOMAIN.domain_id)

_installed = any(ep.value == "flutter_ros.testing.plugin" for ep in entry_points(group="pytest11"))
pytest_plugins = ["pytester"] if _installed else ["pytester", "flutter_ros.testing.plugin"]


# Folder markers, so a contributor can pick a part of the suite: ``pytest -m "not slow"`` runs the fast
# core in seconds, ``-m ros`` only what starts real rclpy nodes, ``-m packaging`` the colcon/pip builds.
_FOLDER_MARKERS = {
    "ros": ("ros",),
    "testing": ("ros",),
    "packaging": ("packaging", "slow"),
    # each bench's --smoke run is a subprocess of its own (imports, JIT cache, often ROS): seconds to a minute
    "bench": ("slow",),
}


def pytest_collection_modifyitems(config, items):  # noqa: ARG001  (pytest hook signature)
    import pytest

    for item in items:
        parts = item.path.relative_to(config.rootpath).parts
        folder = parts[1] if len(parts) > 2 and parts[0] == "tests" else ""
        for name in _FOLDER_MARKERS.get(folder, ()):
            item.add_marker(getattr(pytest.mark, name))
        if item.get_closest_marker("ros") and "slow" not in _FOLDER_MARKERS.get(folder, ()):
            item.add_marker(pytest.mark.slow)
