"""Fixtures for the sim node's integration tests: real rclpy nodes over Fast DDS, loopback only, on a
domain of their own (60-79 for these tests), the sim in-process on an executor thread.
"""

from __future__ import annotations

import os

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["OPENBLAS_NUM_THREADS"] = "1"

from collections.abc import Iterator  # noqa: E402

import pytest  # noqa: E402
from rosharness import RosHarness  # noqa: E402

#: One domain per test module (a test module's nodes never see another's leftovers).
_DOMAINS = {
    "test_node_topics": 61, "test_node_physics": 62, "test_node_parameters": 63, "test_node_services": 64,
    "test_node_time_modes": 65, "test_node_bad_input": 66, "test_node_recording": 67, "test_node_process": 68,
}


@pytest.fixture(scope="module")
def ros(request: pytest.FixtureRequest) -> Iterator[RosHarness]:
    name = request.module.__name__.rpartition(".")[2]
    harness = RosHarness(_DOMAINS.get(name, 79))
    yield harness
    harness.close()


@pytest.fixture
def domain_id(request: pytest.FixtureRequest) -> int:
    return _DOMAINS.get(request.module.__name__.rpartition(".")[2], 79)
