"""The actuator's actual state on /fin/actuator/joint_states (joint ``fin_actuator``): published with every
state, recorded and read back. Checked against the actuator's own physics: the electromechanical preset is a
second-order servo (ω_a = 150 rad/s, ζ = 0.7), so after an offset step its published rate is the derivative
of its published position, it settles on the command, and its peak rate is the closed form's."""

from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import Vector3Stamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from flutter_ros.bag import bag_info
from flutter_ros.interface import topics
from flutter_ros.runs.reader import read_fin_run
from tests.ros.rosharness import BEST_EFFORT, RosHarness, harness_fixture, wait_until

ros = harness_fixture()

STEP = 0.02  #: offset command [rad]
OMEGA = 150.0  #: the preset's natural frequency [rad/s]
ZETA = 0.7


def _stamp(msg) -> float:
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def test_actuator_position_and_rate_are_published_and_recorded(ros: RosHarness, tmp_path) -> None:
    actuator = ros.collect(JointState, topics.ACTUATOR_STATES.name, BEST_EFFORT)
    flight = ros.collect(Vector3Stamped, topics.FLIGHT_CONDITION.name, BEST_EFFORT)
    node = ros.sim(**{"actuator.preset": "electromechanical", "flight.speed": 50.0, "record.enabled": True,
                      "record.folder": str(tmp_path), "record.run_name": "run"})
    offset = ros.publisher(Float64, topics.OFFSET_CMD.name)
    try:
        wait_until(lambda: len(actuator) > 50, 20.0, "actuator states")
        offset.publish(Float64(data=STEP))
        wait_until(lambda: len(actuator) > 10 and abs(actuator[-1].position[0] - STEP) < 1e-5
                   and abs(actuator[-1].velocity[0]) < 1e-3, 20.0, "the actuator settled on the command")
    finally:
        ros.destroy_publisher(offset)
        ros.stop_sim(node)

    msgs = list(actuator)
    assert msgs and all(list(m.name) == [topics.ACTUATOR_JOINT] for m in msgs)
    # on the wire: the actuator's position is the band centre the flight condition reports, state by state
    z = {_stamp(m): m.vector.z for m in flight}
    common = [m for m in msgs if _stamp(m) in z]
    assert common
    assert [m.position[0] for m in common] == [z[_stamp(m)] for m in common]

    # recorded with every state (the subscription above is best effort and may miss some under load)
    counts = {i.name: i.message_count for i in bag_info(tmp_path / "run").topics}
    assert counts[topics.ACTUATOR_STATES.name] == counts[topics.JOINT_STATES.name] > 0
    run = read_fin_run(tmp_path / "run")
    t, p, v = run.t, run.signal("actuator")[1], run.signal("actuator_rate")[1]
    assert p.size == t.size and v.size == t.size
    np.testing.assert_array_equal(p, run.offset)  # the flight condition's offset, held onto the state stamps
    assert abs(p[-1] - STEP) < 1e-5
    # position and rate lie on the closed-form step response of the second-order servo,
    # p(τ) = u [1 − e^{−ζωτ} (cos ω_d τ + ζ/√(1−ζ²) sin ω_d τ)], ṗ(τ) = u ω/√(1−ζ²) e^{−ζωτ} sin ω_d τ, whatever
    # the (real-time, irregular) sample times: τ of each state on the rise is found from its position
    wd = OMEGA * math.sqrt(1 - ZETA**2)
    tau = np.linspace(0.0, math.pi / wd, 20001)
    decay = np.exp(-ZETA * OMEGA * tau)
    p_tau = STEP * (1 - decay * (np.cos(wd * tau) + ZETA / math.sqrt(1 - ZETA**2) * np.sin(wd * tau)))
    v_tau = STEP * OMEGA / math.sqrt(1 - ZETA**2) * decay * np.sin(wd * tau)
    peak_index = int(np.argmax(p))
    rise = np.flatnonzero((p > 1e-3 * STEP) & (np.arange(p.size) < peak_index) & (p < p_tau[-1]))
    assert rise.size >= 1
    np.testing.assert_allclose(v[rise], np.interp(np.interp(p[rise], p_tau, tau), tau, v_tau),
                               atol=1e-3 * v_tau.max())
    assert np.abs(v).max() <= v_tau.max() * (1 + 1e-6)  # the peak rate of the step response bounds them all


def test_ideal_actuator_has_zero_rate(ros: RosHarness) -> None:
    actuator = ros.collect(JointState, topics.ACTUATOR_STATES.name, BEST_EFFORT)
    node = ros.sim(**{"flight.speed": 50.0})
    offset = ros.publisher(Float64, topics.OFFSET_CMD.name)
    try:
        wait_until(lambda: len(actuator) > 10, 20.0, "actuator states")
        offset.publish(Float64(data=STEP))
        wait_until(lambda: actuator[-1].position[0] == STEP, 20.0, "the ideal actuator at the command")
    finally:
        ros.destroy_publisher(offset)
        ros.stop_sim(node)
    assert all(m.velocity[0] == 0.0 for m in list(actuator))
