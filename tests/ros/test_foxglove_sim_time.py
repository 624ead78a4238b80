"""The sim's Foxglove server in sim time: the protocol's time broadcast is the sim time, from 0, as the stamps are
(the protocol's own client, tests/ros/foxglove_js/client.js). Its own module: a second sim named flutter_sim
beside another one would take the other's /rosout publisher with it when it goes."""

from __future__ import annotations

from tests.ros.foxglove_helpers import FoxgloveClient, client_fixture
from tests.ros.rosharness import RosHarness, harness_fixture

ros = harness_fixture()
fox = client_fixture()


def _url(node) -> str:
    assert node.foxglove is not None, "the server did not start"
    return f"ws://127.0.0.1:{node.foxglove.server.port}"


def test_time_broadcast_is_the_sim_time_in_sim_time_mode(ros: RosHarness, fox: FoxgloveClient) -> None:
    node = ros.sim(**{"foxglove.enabled": True, "foxglove.port": 0, "time.mode": "sim_time"})
    try:
        got = fox(_url(node), "states", count=10, topics=["/fin/joint_states"])
    finally:
        ros.stop_sim(node)
    times = [int(t) for t in got["times"]]
    state = got["topics"]["/fin/joint_states"]["last"]["header"]["stamp"]
    # sim time starts at 0: the broadcast time is seconds since the start, as the states' stamps are
    assert times == sorted(times) and 0 < times[0] < 120e9
    assert abs(times[-1] - (state["sec"] * 10**9 + state["nanosec"])) < 1e9
