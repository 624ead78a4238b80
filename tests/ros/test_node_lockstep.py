"""Lockstep over DDS: the t = 0 state is there without a kick, a speed command is a condition of the next
step (it does not advance), a disturbance jumps the rates at the current sim time and is published at
once, and the efforts are each support's own spring moment whichever DOF carries the freeplay.

Table 1 model; reference scales L = 1 m, ω0 = 10 rad/s (V = U/10); lockstep period 10 ms.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray
from std_srvs.srv import Trigger

from flutter_ros.integrate.exact import ExactStepper
from flutter_ros.interface.topics import JOINT_STATES
from flutter_ros.model.config import FinConfig
from flutter_ros.model.structure import support_stiffness
from tests.ros.rosharness import RELIABLE, RosHarness, harness_fixture, wait_until

ros = harness_fixture()

DELTA = math.radians(0.1)  #: Table 1 freeplay half width [rad]
OMEGA0 = 10.0  #: [rad/s]
PERIOD_NS = 10_000_000  #: time.lockstep_period default, 10 ms
LOCKSTEP = {"time.mode": "lockstep", "qos.state.reliability": "reliable"}
DISTURBANCE_TOPIC = "/flutter_sim/disturbance"


def stamp_ns(m) -> int:
    return m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec


def state(m: JointState) -> tuple[float, ...]:
    return (*m.position, *m.velocity, *m.effort)


class Loop:
    """A lockstep sim and a test acting as its controller: one command per state."""

    def __init__(self, ros: RosHarness, topic: str = "/fin/joint_states", **params) -> None:
        self.ros = ros
        self.joints: list[JointState] = ros.collect(JointState, topic, RELIABLE)
        self.flight: list[Vector3Stamped] = ros.collect(Vector3Stamped, "/fin/flight_condition", RELIABLE)
        self.node = ros.sim(**{**LOCKSTEP, "topics.joint_states": topic, **params})
        self.offset = ros.publisher(Float64, "/fin/offset_cmd")
        self.speed = ros.publisher(Float64, "/fin/speed_cmd")
        self.disturbance = ros.publisher(Float64MultiArray, DISTURBANCE_TOPIC)

    def wait_states(self, n: int) -> JointState:
        wait_until(lambda: len(self.joints) >= n, 10.0, f"state {n}")
        return self.joints[n - 1]

    def answer(self, offset: float = 0.0) -> JointState:
        """Send one offset command and wait for the state of its step."""
        n = len(self.joints)
        self.offset.publish(Float64(data=offset))
        return self.wait_states(n + 1)

    def settled(self) -> None:
        """A service round trip through the node: what it received before has been handled."""
        assert self.ros.describe("flutter_sim", "time.mode")

    def close(self) -> None:
        self.ros.stop_sim(self.node)
        for pub in (self.offset, self.speed, self.disturbance):
            self.ros.destroy_publisher(pub)


@pytest.fixture
def loop(ros: RosHarness):
    loops: list[Loop] = []

    def make(**params) -> Loop:
        loops.append(Loop(ros, **params))
        return loops[-1]

    yield make
    for lp in loops:
        lp.close()


def test_the_t0_state_is_published_when_the_node_is_up(loop) -> None:
    """No ~/step kick: the initial state (Table 1: α = 0, β = δ, at rest) is there to be answered."""
    lp = loop()
    first = lp.wait_states(1)
    assert stamp_ns(first) == 0
    assert list(first.position) == [0.0, DELTA] and list(first.velocity) == [0.0, 0.0]
    lp.settled()
    assert len(lp.joints) == 1 and lp.node.sim.steps == 0  # it waits for its command
    second = lp.answer(0.0)
    assert stamp_ns(second) == PERIOD_NS and lp.node.sim.steps == 1
    assert second.position[1] != DELTA  # the first command advanced the fin


def test_the_t0_state_waits_for_the_matching_subscriptions(ros: RosHarness, loop) -> None:
    """time.lockstep_wait_matching_subscriptions = 2: nothing with one subscriber, the t = 0 state at the second."""
    topic = "/wait/joint_states"
    lp = loop(topic=topic, **{"time.lockstep_wait_matching_subscriptions": 2})
    publisher = lp.node._pubs[JOINT_STATES]
    wait_until(lambda: publisher.get_subscription_count() == 1, 10.0, "the first subscription matched")
    lp.settled()
    assert lp.node.runner.publishes == 0 and not lp.joints
    later = ros.collect(JointState, topic, RELIABLE)
    wait_until(lambda: bool(later) and bool(lp.joints), 10.0, "the t = 0 state on both subscriptions")
    assert stamp_ns(later[0]) == stamp_ns(lp.joints[0]) == 0
    assert state(later[0]) == state(lp.joints[0])
    lp.settled()
    assert lp.node.runner.publishes == 1  # once, not once per match


def test_reset_publishes_the_initial_state_at_once(ros: RosHarness, loop) -> None:
    """After ~/reset the initial state is published at the reset time, and the loop goes on from it bit for bit."""
    lp = loop()
    initial = lp.wait_states(1)
    first_step = lp.answer(0.001)
    for _ in range(20):
        last = lp.answer(0.001)
    n = len(lp.joints)
    assert ros.call(Trigger, "/flutter_sim/reset", Trigger.Request()).success
    again = lp.wait_states(n + 1)
    assert state(again) == state(initial)
    assert stamp_ns(again) == stamp_ns(last)  # at the sim time of the reset: stamps never go back
    after = lp.answer(0.001)
    assert state(after) == state(first_step)
    assert stamp_ns(after) == stamp_ns(last) + PERIOD_NS


def test_a_speed_command_changes_the_next_step_without_advancing(loop) -> None:
    """Lockstep at 130 m/s; a speed command of 200 m/s publishes nothing and keeps the sim time; the next
    offset command's step is the exact stepper's step at V = 20 (not at V = 13)."""
    lp = loop(**{"flight.speed": 130.0})
    initial = lp.wait_states(1)
    lp.speed.publish(Float64(data=200.0))
    wait_until(lambda: lp.node.sim.airspeed_mps == 200.0, 10.0, "the speed applied")
    lp.settled()
    assert len(lp.joints) == 1 and lp.node.sim.sim_ns == 0 and lp.node.sim.steps == 0
    stepped = lp.answer(0.0)
    assert stamp_ns(stepped) == PERIOD_NS
    wait_until(lambda: any(stamp_ns(f) == PERIOD_NS for f in lp.flight), 10.0, "the flight condition")
    flight = next(f for f in lp.flight if stamp_ns(f) == PERIOD_NS)
    assert flight.vector.x == 200.0 and flight.vector.y == pytest.approx(20.0)

    def one_step(speed_nd: float) -> np.ndarray:
        stepper = ExactStepper(FinConfig(), speed_nd)
        stepper.step(PERIOD_NS * 1e-9 * OMEGA0)
        x = stepper.state
        return np.array([x[0], x[1], x[2] * OMEGA0, x[3] * OMEGA0])

    got = np.array([*stepped.position, *stepped.velocity])
    assert np.array_equal(got, one_step(20.0))
    assert not np.array_equal(got, one_step(13.0))
    assert list(initial.position) == [0.0, DELTA]


def test_a_disturbance_jumps_the_rates_now_and_the_next_step_starts_from_it(loop) -> None:
    """[Δα̇, Δβ̇] = [0.03, -0.02] rad/s: the kicked state is published at the same sim time (no step), the
    angles unchanged and the rates jumped; the next command's step starts from the kicked state."""
    lp = loop(**{"flight.speed": 200.0})
    lp.wait_states(1)
    for _ in range(10):
        before = lp.answer(0.0)
    steps = lp.node.sim.steps
    n = len(lp.joints)
    lp.disturbance.publish(Float64MultiArray(data=[0.03, -0.02]))
    kicked = lp.wait_states(n + 1)
    assert stamp_ns(kicked) == stamp_ns(before) and lp.node.sim.steps == steps
    assert list(kicked.position) == list(before.position)
    assert kicked.velocity[0] - before.velocity[0] == pytest.approx(0.03, abs=1e-15)
    assert kicked.velocity[1] - before.velocity[1] == pytest.approx(-0.02, abs=1e-15)

    stepper = ExactStepper(FinConfig(), 20.0)
    stepper.set_state(lp.node.sim._stepper.state)  # the kicked state, as the node holds it
    stepper.step(PERIOD_NS * 1e-9 * OMEGA0)
    nxt = lp.answer(0.0)
    x = stepper.state
    assert list(nxt.position) == [x[0], x[1]]
    assert list(nxt.velocity) == [x[2] * OMEGA0, x[3] * OMEGA0]


@pytest.mark.parametrize("data", [[float("nan"), 0.0], [0.0, float("inf")], [0.01], [0.01, 0.0, 0.0], [],
                                  [20.0, 0.0]])
def test_a_bad_disturbance_is_refused_and_the_state_is_intact(loop, data) -> None:
    lp = loop()
    lp.wait_states(1)
    lp.answer(0.0)
    x = lp.node.sim._stepper.state
    refused = sum(lp.node.diagnostics.stats.rejected.values())
    lp.disturbance.publish(Float64MultiArray(data=data))
    wait_until(lambda: sum(lp.node.diagnostics.stats.rejected.values()) > refused, 10.0, "the refusal")
    lp.settled()
    assert np.array_equal(lp.node.sim._stepper.state, x)
    assert len(lp.joints) == 2  # nothing published: the state did not change


@pytest.mark.parametrize("dof", ["beta", "alpha"])
def test_efforts_are_each_supports_own_spring_moment(ros: RosHarness, loop, dof: str) -> None:
    """α(0) = 3δ, β(0) = δ/2. The DOF with the freeplay has the dead-band spring K (q − offset ∓ δ) (0 inside),
    the other its linear support K q: beta's effort (and the hinge-moment topic) is the fin root spring's
    moment, alpha's the pitch support's, whichever carries the freeplay."""
    hinge = ros.collect(WrenchStamped, "/fin/hinge_moment", RELIABLE)
    lp = loop(**{"freeplay.dof": dof, "initial.alpha": 3 * DELTA, "initial.beta": 0.5 * DELTA,
                 "flight.speed": 50.0})
    lp.wait_states(1)
    for _ in range(60):
        lp.answer(0.0)
    config = FinConfig()
    k_alpha, k_beta = np.diag(support_stiffness(config))
    scale = config.reference.moment_scale(config.structure.mu)  # m0 L^3 omega0^2 [N m]

    def band(k: float, q: float) -> float:
        return k * (q - math.copysign(DELTA, q)) if abs(q) > DELTA else 0.0

    for m in lp.joints:
        alpha, beta = m.position
        expected_alpha = band(k_alpha, alpha) if dof == "alpha" else k_alpha * alpha
        expected_beta = band(k_beta, beta) if dof == "beta" else k_beta * beta
        assert m.effort[0] == pytest.approx(expected_alpha * scale, rel=1e-12, abs=1e-15)
        assert m.effort[1] == pytest.approx(expected_beta * scale, rel=1e-12, abs=1e-15)
    first = lp.joints[0]
    if dof == "alpha":  # the pitch spring carries the band: 2δ of it stretched; the fin spring is linear
        assert first.effort[0] == pytest.approx(k_alpha * 2 * DELTA * scale)
        assert first.effort[1] == pytest.approx(k_beta * 0.5 * DELTA * scale)
    else:  # the paper's case: the fin floats inside its band
        assert first.effort[0] == pytest.approx(k_alpha * 3 * DELTA * scale)
        assert first.effort[1] == 0.0
    wait_until(lambda: len(hinge) >= len(lp.joints), 10.0, "the hinge moments")
    by_stamp = {stamp_ns(h): h.wrench.torque.y for h in hinge}
    assert all(by_stamp[stamp_ns(m)] == m.effort[1] for m in lp.joints)
