"""Parameters over DDS: descriptors, live sets that take effect at the next step, refusals that
change nothing, and the whole configuration declared."""

from __future__ import annotations

import math

import pytest
from geometry_msgs.msg import Vector3Stamped
from rcl_interfaces.msg import ParameterType

from flutter_ros.interface.settings import NODE_PARAMETERS
from flutter_ros.model.config import FIELD_SPECS
from tests.ros.rosharness import BEST_EFFORT, RosHarness, harness_fixture, wait_until

ros = harness_fixture()


@pytest.fixture(scope="module")
def sim(ros: RosHarness):
    flight = ros.collect(Vector3Stamped, "/fin/flight_condition", BEST_EFFORT)
    node = ros.sim()
    wait_until(lambda: len(flight) > 5, 10.0, "the flight condition")
    yield node, flight
    ros.stop_sim(node)


def test_every_model_and_node_field_is_declared_with_units(ros: RosHarness, sim) -> None:
    node, _ = sim
    names = set(FIELD_SPECS) | set(NODE_PARAMETERS)
    assert names <= set(node._parameters)
    (speed, half_width, length, omega0, rho, mode) = ros.describe(
        "flutter_sim", "flight.speed", "freeplay.half_width", "reference.length", "reference.omega0",
        "reference.air_density", "time.mode")
    assert speed.type == ParameterType.PARAMETER_DOUBLE and "[m/s]" in speed.description and not speed.read_only
    assert "[rad]" in half_width.description and not half_width.read_only
    assert half_width.floating_point_range[0].from_value == 0.0
    assert "[m]" in length.description and length.read_only
    assert "[rad/s]" in omega0.description and omega0.read_only
    assert "[kg/m^3]" in rho.description and rho.read_only
    assert mode.read_only and "lockstep" in mode.additional_constraints


def test_live_set_takes_effect(ros: RosHarness, sim) -> None:
    node, flight = sim
    (result,) = ros.set_parameters("flutter_sim", **{"flight.speed": 150.0})
    assert result.successful
    wait_until(lambda: flight[-1].vector.x == 150.0, 5.0, "U = 150 m/s on /fin/flight_condition")
    assert flight[-1].vector.y == pytest.approx(15.0)  # V = U/(omega0 L)
    (result,) = ros.set_parameters("flutter_sim", **{"freeplay.offset": 0.01})
    assert result.successful
    wait_until(lambda: flight[-1].vector.z == 0.01, 5.0, "the offset")
    (result,) = ros.set_parameters("flutter_sim", **{"freeplay.half_width": math.radians(0.2)})
    assert result.successful
    assert node.sim._stepper.conditions.half_width == math.radians(0.2)


@pytest.mark.parametrize(("name", "value", "why"), [
    ("freeplay.half_width", -0.001, "out of range"),
    ("freeplay.offset", 0.2, "limits.max_offset"),
    ("flight.speed", -10.0, "out of range"),
    ("flight.speed", 3001.0, "limits.max_speed"),  # above the default limit, inside the ceiling
    ("limits.max_offset", -0.1, "out of range"),
    ("freeplay.half_width", float("nan"), "out of range"),
    ("flight.speed", float("inf"), "out of range"),  # the descriptor's range [0, speed ceiling]
    ("flight.speed", 1e10, "out of range"),
    ("limits.max_speed", 1e10, "out of range"),
    ("limits.max_disturbance", 1e308, "out of range"),
    ("limits.divergence_bound", 1e30, "out of range"),
    ("use_sim_time", True, "use_sim_time is fixed at start-up"),
    ("time.physics_rate", 500.0, "read-only"),
    ("reference.omega0", 20.0, "read-only"),
])
def test_invalid_set_is_refused_with_a_reason_and_changes_nothing(ros: RosHarness, sim, name, value, why) -> None:
    node, flight = sim
    before = node.get_parameter(name).value
    state_before = (node.sim.airspeed_mps, node.sim.offset, node.sim._stepper.conditions.half_width)
    (result,) = ros.set_parameters("flutter_sim", **{name: value})
    assert not result.successful
    assert why in result.reason
    assert node.get_parameter(name).value == before
    assert (node.sim.airspeed_mps, node.sim.offset, node.sim._stepper.conditions.half_width) == state_before
