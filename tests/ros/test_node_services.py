"""~/reset, ~/pause and ~/step over DDS."""

from __future__ import annotations

import time

import numpy as np
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool, Trigger

from tests.ros.rosharness import RELIABLE, RosHarness, harness_fixture, wait_until

ros = harness_fixture()

LOCKSTEP = {"time.mode": "lockstep", "qos.state.reliability": "reliable"}


def stamp_ns(m: JointState) -> int:
    return m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec


def state(m: JointState) -> tuple[float, ...]:
    return (*m.position, *m.velocity, *m.effort)


def test_step_and_reset_in_lockstep(ros: RosHarness) -> None:
    """~/step advances one period; after ~/reset the initial state is published at once (at the reset's
    sim time) and the first period after it is the first period after start, bit for bit."""
    joints = ros.collect(JointState, "/fin/joint_states", RELIABLE)
    node = ros.sim(**LOCKSTEP)
    wait_until(lambda: len(joints) == 1, 5.0, "the t = 0 state")
    initial = joints[0]

    def step() -> JointState:
        n = len(joints)
        assert ros.call(Trigger, "/flutter_sim/step", Trigger.Request()).success
        wait_until(lambda: len(joints) > n, 5.0, "the state of the step")
        return joints[-1]

    first = step()
    assert stamp_ns(first) == stamp_ns(initial) + 10_000_000
    for _ in range(20):
        later = step()
    assert state(later) != state(first)
    n = len(joints)
    assert ros.call(Trigger, "/flutter_sim/reset", Trigger.Request()).success
    wait_until(lambda: len(joints) > n, 5.0, "the state after the reset")
    assert state(joints[-1]) == state(initial) and stamp_ns(joints[-1]) == stamp_ns(later)
    again = step()
    assert state(again) == state(first)
    assert stamp_ns(again) > stamp_ns(later)  # sim time goes on: stamps never go back

    # paused: ~/step is refused and nothing moves; a reset while paused is published on resume
    assert ros.call(SetBool, "/flutter_sim/pause", SetBool.Request(data=True)).success
    response = ros.call(Trigger, "/flutter_sim/step", Trigger.Request())
    assert not response.success and response.message == "paused"
    n, published = len(joints), node.runner.publishes
    assert ros.call(Trigger, "/flutter_sim/reset", Trigger.Request()).success
    assert node.runner.publishes == published  # the reset was handled before its response: nothing sent
    assert ros.call(SetBool, "/flutter_sim/pause", SetBool.Request(data=False)).success
    wait_until(lambda: len(joints) > n, 5.0, "the reset state on resume")
    assert state(joints[-1]) == state(initial) and len(joints) == n + 1
    ros.stop_sim(node)


def test_pause_in_real_time_skips_the_paused_time(ros: RosHarness) -> None:
    joints = ros.collect(JointState, "/fin/joint_states", RELIABLE)
    node = ros.sim(**{"qos.state.reliability": "reliable"})
    wait_until(lambda: len(joints) > 20, 10.0, "states")
    assert ros.call(SetBool, "/flutter_sim/pause", SetBool.Request(data=True)).success
    time.sleep(0.1)
    n = len(joints)
    paused_model_time = node.sim.model_elapsed
    time.sleep(0.5)
    assert len(joints) == n
    assert node.sim.model_elapsed == paused_model_time
    paused_at = stamp_ns(joints[-1])
    assert ros.call(SetBool, "/flutter_sim/pause", SetBool.Request(data=False)).success
    wait_until(lambda: len(joints) > n + 10, 5.0, "states after resume")
    resumed = [stamp_ns(m) for m in joints[n:]]
    # stamps are the node clock again (the pause shows as a gap) while the model did not advance over it
    assert resumed[0] - paused_at > 0.4e9
    assert np.all(np.diff(resumed) > 0)
    assert node.sim.model_elapsed - paused_model_time < (resumed[-1] - paused_at) * 1e-9 - 0.4

    # ~/step is only for lockstep mode
    response = ros.call(Trigger, "/flutter_sim/step", Trigger.Request())
    assert not response.success and "lockstep" in response.message
    ros.stop_sim(node)
