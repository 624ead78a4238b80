"""Commands move the response the way the paper says (sim-time mode, as fast as possible, Table 1).

Paper (Table 1, freeplay ±0.1°): damped oscillations below U/(ω0 L) = 13, limit cycles that jump
across the whole band for 15-49 (LCO_1, Fig. 8), divergence above the linear flutter speed (paper
≈ 115; this model 89.4, README). With ω0 = 10 rad/s and L = 1 m, V = U/10.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Vector3Stamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray
from std_srvs.srv import SetBool, Trigger

from tests.ros.rosharness import RELIABLE, RosHarness, harness_fixture, wait_until

ros = harness_fixture()

DELTA = math.radians(0.1)  # Table 1 freeplay half width [rad]
OMEGA0 = 10.0  # reference frequency [rad/s] (msg_config default)

FAST = {"time.mode": "sim_time", "time.real_time_factor": 0.0, "time.publish_rate": 100.0,
        "qos.state.reliability": "reliable"}


def stamp_s(m) -> float:
    return m.header.stamp.sec + m.header.stamp.nanosec * 1e-9


class Run:
    """The sim in sim-time mode and what it publishes."""

    def __init__(self, ros: RosHarness, **params) -> None:
        self.ros = ros
        self.joints: list[JointState] = ros.collect(JointState, "/fin/joint_states", RELIABLE)
        self.flight: list[Vector3Stamped] = ros.collect(Vector3Stamped, "/fin/flight_condition", RELIABLE)
        self.diags: list[DiagnosticArray] = ros.collect(DiagnosticArray, "/diagnostics", RELIABLE)
        self.node = ros.sim(**{**FAST, **params})
        self.speed = ros.publisher(Float64, "/fin/speed_cmd")
        self.offset = ros.publisher(Float64, "/fin/offset_cmd")
        self.commands = ros.publisher(Float64MultiArray, "/fin_controller/commands")

    def now(self) -> float:
        return stamp_s(self.joints[-1]) if self.joints else 0.0

    def run_for(self, t_hat: float) -> list[JointState]:
        """Wait for ``t_hat`` units of ω0 t of sim time; the states of that span."""
        wait_until(lambda: bool(self.joints), 10.0, "a first state")
        start = self.now()
        wait_until(lambda: self.now() >= start + t_hat / OMEGA0, 60.0, f"{t_hat} units of sim time")
        return [m for m in list(self.joints) if stamp_s(m) > start]

    def command_speed(self, u: float) -> None:
        self.speed.publish(Float64(data=u))
        wait_until(lambda: bool(self.flight) and self.flight[-1].vector.x == u, 10.0, f"speed {u} m/s applied")

    def command_offset(self, offset: float, forward: bool = False) -> None:
        if forward:
            self.commands.publish(Float64MultiArray(data=[offset]))
        else:
            self.offset.publish(Float64(data=offset))
        wait_until(lambda: bool(self.flight) and self.flight[-1].vector.z == offset, 10.0, f"offset {offset}")

    def close(self) -> None:
        self.ros.stop_sim(self.node)


def beta(states: list[JointState]) -> np.ndarray:
    return np.array([m.position[1] for m in states])


def tail(states: list[JointState], t_hat: float) -> list[JointState]:
    end = stamp_s(states[-1])
    return [m for m in states if stamp_s(m) >= end - t_hat / OMEGA0]


@pytest.fixture
def run(ros: RosHarness):
    runs: list[Run] = []

    def make(**params) -> Run:
        runs.append(Run(ros, **params))
        return runs[-1]

    yield make
    for r in runs:
        r.close()


def test_speed_command_decay_lco_divergence_and_recovery(ros: RosHarness, run) -> None:
    r = run(**{"flight.speed": 250.0})
    # V = 2: the 0.1 deg beta disturbance decays (paper Fig. 5: damped below V = 13)
    r.command_speed(20.0)
    ros.call(Trigger, "/flutter_sim/reset", Trigger.Request())
    quiet = beta(tail(r.run_for(60.0), 20.0))
    assert np.ptp(quiet) < 0.01 * DELTA

    # V = 25: the oscillation persists and jumps across the whole band (LCO_1, Fig. 8)
    r.command_speed(250.0)
    ros.call(Trigger, "/flutter_sim/reset", Trigger.Request())
    lco = beta(tail(r.run_for(100.0), 20.0))
    assert np.ptp(lco) > 2 * DELTA

    # V = 130, above flutter: divergence is reported (diagnostics ERROR) and the state is held, finite
    r.command_speed(1300.0)
    wait_until(lambda: any(_model(d)["diverged"] == "true" for d in r.diags[-3:]), 30.0, "the divergence report")
    err = [d for d in r.diags if _model(d)["diverged"] == "true"][-1]
    assert _status(err, "model").level == b"\x02"
    held = r.run_for(2.0)
    positions = np.array([m.position for m in held])
    assert np.all(np.isfinite(positions)) and np.all(np.isfinite([m.velocity for m in held]))
    assert np.all(positions == positions[0])
    assert np.max(np.abs(positions[0])) <= 0.35  # the last state inside limits.divergence_bound

    # a lower speed clears the hold (seen while paused, so that the resumed physics cannot re-diverge
    # first: the held state is the last inside the bound, and at V = 2 it may well leave it again)
    ros.call(SetBool, "/flutter_sim/pause", SetBool.Request(data=True))
    r.speed.publish(Float64(data=20.0))
    wait_until(lambda: _model(r.diags[-1])["diverged"] == "false", 10.0, "divergence cleared by a lower speed")
    assert _model(r.diags[-1])["flight speed [m/s]"] == "20"
    # and reset starts over from the initial conditions (beta(0) = 0.1 deg); reset while still paused,
    # so that no state of the resumed held motion is in flight when the window below starts
    # the window starts from the reset's sim time, not from the last state received: as fast as possible, the
    # probe may still be taking states of the held motion from before the pause
    ros.call(Trigger, "/flutter_sim/reset", Trigger.Request())
    reset_s = r.node.sim.sim_ns * 1e-9  # paused: the sim time of the reset state
    ros.call(SetBool, "/flutter_sim/pause", SetBool.Request(data=False))
    wait_until(lambda: r.now() >= reset_s + 0.2 / OMEGA0, 30.0, "states after the reset")
    after = r.run_for(1.0)
    assert not np.all(beta(after) == beta(after)[0])
    assert np.max(np.abs(beta(after))) < 2 * DELTA


def test_offset_command_moves_the_beta_equilibrium(ros: RosHarness, run) -> None:
    """Below the LCO onset β settles about the actuator offset: the centre of the band moves, the
    oscillation that the step excites decays, and its mean lies inside the new band."""
    r = run(**{"flight.speed": 20.0})
    for offset, forward in ((0.02, False), (-0.03, True)):  # Float64 topic, then ros2_control array
        r.command_offset(offset, forward)
        states = r.run_for(80.0)
        first, last = beta(states[: len(states) // 8]), beta(tail(states, 10.0))
        assert np.ptp(last) < 0.5 * np.ptp(first)
        assert abs(np.mean(last) - offset) <= DELTA


def _status(array: DiagnosticArray, part: str):
    return next(s for s in array.status if s.name.endswith(part))


def _model(array: DiagnosticArray) -> dict[str, str]:
    return {kv.key: kv.value for kv in _status(array, "model").values}
