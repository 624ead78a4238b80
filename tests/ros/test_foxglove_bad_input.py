"""Bad input from a Foxglove client (tests/ros/foxglove_js/client.js, @foxglove/ws-protocol): a client that floods
the speed command is refused beyond the server's rate while the sim keeps its physics rate and records every
state it publishes and every command it took. Its own module: one sim in the process, timed against itself."""

from __future__ import annotations

import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from flutter_ros.bag.reader import BagReader
from tests.ros.foxglove_helpers import FoxgloveClient, client_fixture
from tests.ros.rosharness import RosHarness, harness_fixture, wait_until

ros = harness_fixture()
fox = client_fixture()


@pytest.fixture
def switch_interval() -> Iterator[None]:
    """The GIL switch interval the sim's own process runs with (sim_node.main: 0.2 ms, not Python's 5 ms): how
    long a waiting physics tick lets a thread that keeps taking the GIL (the SDK's, once per client message)
    run before it asks for the GIL back."""
    previous = sys.getswitchinterval()
    sys.setswitchinterval(2e-4)
    yield
    sys.setswitchinterval(previous)


def test_a_flooding_client_is_refused_while_the_sim_keeps_time_and_records_everything(
        ros: RosHarness, fox: FoxgloveClient, tmp_path: Path, switch_interval: None) -> None:
    node = ros.sim(**{"foxglove.enabled": True, "foxglove.port": 0, "record.enabled": True,
                      "record.folder": str(tmp_path), "record.run_name": "flood", "time.publish_rate": 200.0})
    wait_until(lambda: node.runner.publishes > 50, 10.0, "states")

    url = f"ws://127.0.0.1:{node.foxglove.server.port}"

    def physics_rate(count: int) -> tuple[float, dict]:
        """Physics steps per second while the client runs (its process's start-up in both runs)."""
        steps, start = node.sim.steps, time.monotonic()
        result = fox(url, "flood", count=count)
        return (node.sim.steps - steps) / (time.monotonic() - start), result

    quiet, _ = physics_rate(0)
    flooded, result = physics_rate(20000)
    server = node.foxglove.server
    accepted = server.received.get("/fin/speed_cmd", 0)
    assert server.refused.counts["client flood"] > 0 and accepted < result["sent"]
    # its timing: the physics rate during the flood above 0.5 of the same client's quiet run in the same run (the
    # watchdog's ERROR line is 0.5 of the requested rate). A local flooder shares the machine's cores: on 2 cores
    # it costs the sim about 20 % even when the SDK refuses every message in Rust, without the node's Python
    # (docs/node.md, "Foxglove"), so the node's own share is what this bounds
    assert flooded >= 0.5 * quiet, (flooded, quiet)
    # and sim time stays the node clock (each tick simulates the time elapsed: a slow tick is not a slow clock)
    assert abs(node.runner.drift_s()) < 1e-3
    ros.stop_sim(node)  # the physics thread stopped and the bag finished: the counts are final
    publishes, dropped = node.runner.publishes, node.recorder.dropped
    assert dropped == 0
    with BagReader(tmp_path / "flood") as reader:
        counts = {t.name: t.message_count for t in reader.info().topics}
    assert counts["/fin/joint_states"] == publishes  # every state published was recorded
    assert counts["/fin/speed_cmd"] == accepted  # every command the node took, and none it refused
