"""The node's typed settings: one field per declared parameter, the flat ``section.name`` dict both ways, each
value checked against its spec and the cross-field rules, a live change as a changed copy."""

from __future__ import annotations

import dataclasses

import pytest

from flutter_ros.fin.envelope import envelope
from flutter_ros.interface.settings import (
    LIVE_PARAMETERS,
    NODE_PARAMETERS,
    SPEED_PARAMETERS,
    USE_SIM_TIME,
    NodeSettings,
    TopicNames,
    parameter_spec,
    validate_change,
)
from flutter_ros.interface.topics import DIAGNOSTICS, DISTURBANCE, JOINT_STATES
from flutter_ros.model.config import ConfigError, FinConfig


def test_flat_dict_round_trip_in_declaration_order() -> None:
    flat = NodeSettings().to_flat_dict()
    assert list(flat) == list(NODE_PARAMETERS)
    assert flat == {name: p.default for name, p in NODE_PARAMETERS.items()}
    assert NodeSettings.from_flat_dict(flat) == NodeSettings()


def test_sections_are_attributes() -> None:
    s = NodeSettings.from_flat_dict({"time.mode": "lockstep", "time.lockstep_period": 0.02, "record.enabled": False})
    assert s.time.mode == "lockstep" and s.time.lockstep_period == 0.02 and not s.record.enabled
    assert s.sampling_rates() == (50.0, 50.0)  # lockstep: one step and one state per period
    assert NodeSettings().physics_period_ns == 1_000_000 and NodeSettings().publish_every == 2  # 1000 / 500 Hz


def test_topic_names_answer_fixed_names_too() -> None:
    names = TopicNames.of({DISTURBANCE: "/elsewhere"})
    assert names[DISTURBANCE] == "/elsewhere" and names[JOINT_STATES] == JOINT_STATES.name
    assert names[DIAGNOSTICS] == "/diagnostics"  # not renamable: no parameter
    assert "topics.diagnostics" not in NODE_PARAMETERS


@pytest.mark.parametrize(("values", "why"), [
    ({"time.mode": "fast"}, "time.mode"),
    ({"time.physics_rate": 0.0}, "time.physics_rate"),
    ({"time.publish_rate": 2000.0}, "must not exceed"),
    ({"freeplay.offset": 0.2}, "limits.max_offset"),
    ({"flight.speed": 3500.0, "limits.max_speed": 3000.0}, "limits.max_speed"),
    ({USE_SIM_TIME: True}, "use_sim_time"),
    ({"qos.state.depth": 0}, "qos.state.depth"),
])
def test_bad_values_are_refused_by_name(values: dict, why: str) -> None:
    with pytest.raises(ConfigError, match=why):
        NodeSettings.from_flat_dict(values)


def test_replace_dotted_is_a_checked_copy() -> None:
    before = NodeSettings()
    after = before.replace_dotted(**{"flight.speed": 150.0, "limits.divergence_bound": 0.2})
    assert after.flight.speed == 150.0 and after.limits.divergence_bound == 0.2
    assert before.flight.speed == 250.0 and dataclasses.replace(after.flight, speed=250.0) == before.flight
    with pytest.raises(ConfigError, match="unknown node parameter"):
        before.replace_dotted(**{"flight.sped": 1.0})
    with pytest.raises(ConfigError, match="limits.divergence_bound"):
        before.replace_dotted(**{"limits.divergence_bound": 0.0})  # the range excludes 0


def test_live_and_speed_parameters_come_from_the_declarations() -> None:
    live = {name for name, p in NODE_PARAMETERS.items() if p.live}
    assert live == {"flight.speed", "limits.max_speed", "limits.max_offset", "limits.max_disturbance",
                    "limits.divergence_bound", "display.angle_scale"}
    assert LIVE_PARAMETERS == live | {"freeplay.offset", "freeplay.half_width"}
    assert SPEED_PARAMETERS == ("flight.speed", "limits.max_speed")


def test_speeds_are_bounded_by_the_model_ceiling() -> None:
    env = envelope(FinConfig())
    assert parameter_spec("flight.speed", env).maximum == env.speed_ceiling
    assert parameter_spec("flight.speed").maximum is None
    current = NodeSettings().to_flat_dict() | {"freeplay.offset": 0.0}
    assert validate_change("flight.speed", env.speed_ceiling * 1.01, current, env) is not None
    assert validate_change("limits.max_offset", 0.05, current | {"freeplay.offset": 0.08}) is not None
    assert validate_change("flight.speed", 100.0, current, env) is None
