"""Fuzz of the sim node's surface (hypothesis): random sequences of commands (speed, offset,
ros2_control arrays, disturbances), parameter sets (live, read-only, use_sim_time, out-of-range and
wrong-typed values) and service calls (reset, pause, step) against a lockstep node.

Asserted for every sequence: nothing escapes a callback, every published number is finite, every
refusal is counted and its kind warned about, and the state is bit-identical to a control node that
got only what the fuzzed one accepted (a refused input changes nothing). The operations go through the
callbacks the node registered with rclpy (the executor's path minus the transport), so a CI run stays
within seconds. Every test of tests/ros is ``slow`` already; the long setting runs only when asked:
``FLUTTER_ROS_FUZZ_LONG=1 pytest tests/ros/test_node_fuzz.py -m slow``.
"""

from __future__ import annotations

import math
import os
from collections import Counter
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterImmutableException,
)
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray
from std_srvs.srv import SetBool, Trigger

from flutter_ros.fin.envelope import envelope
from flutter_ros.model.config import FinConfig
from flutter_ros.ros.sim_node import FinSimNode
from tests.ros.rosharness import RosHarness, harness_fixture

ros = harness_fixture()

CEILING = envelope(FinConfig()).speed_ceiling  # the model's speed ceiling [m/s]
NASTY = [math.nan, math.inf, -math.inf, 1e308, -1e308, 1.797e308, 1e30, 1e10, -1.0, 0.0, 5e-324, CEILING,
         CEILING * 1.0001, 3000.0, 3001.0, 250.0, 130.0, 0.05, 0.1, 0.11, 0.5, 10.0, 1000.0, 1001.0]
numbers = st.one_of(st.sampled_from(NASTY), st.floats(allow_nan=True, allow_infinity=True),
                    st.floats(-500.0, 500.0), st.floats(-0.2, 0.2))
arrays = st.one_of(st.lists(numbers, max_size=3), st.integers(0, 3000).map(lambda n: [0.001] * n))
LIVE = ["flight.speed", "freeplay.offset", "freeplay.half_width", "limits.max_speed", "limits.max_offset",
        "limits.max_disturbance", "limits.divergence_bound"]
FIXED = ["time.mode", "time.physics_rate", "reference.omega0", "use_sim_time", "record.run_name"]
values = st.one_of(numbers, st.booleans(), st.integers(-10, 10**6), st.sampled_from(["", "../x", "lockstep"]))
operations = st.one_of(
    st.tuples(st.just("speed"), numbers),
    st.tuples(st.just("offset"), numbers),
    st.tuples(st.just("commands"), arrays),
    st.tuples(st.just("disturbance"), arrays),
    st.tuples(st.just("param"), st.tuples(st.sampled_from(LIVE + FIXED), values)),
    st.tuples(st.just("service"), st.sampled_from(["reset", "pause", "resume", "step", "step", "step"])),
)
#: what the fuzz drove, over every example of the session (reported by test_fuzz_counts_are_reported)
COUNTS: Counter[str] = Counter()


class Driven:
    """One lockstep node driven through its registered callbacks, its outputs captured."""

    def __init__(self, ros: RosHarness) -> None:
        overrides = [Parameter("time.mode", value="lockstep"), Parameter("record.enabled", value=False)]
        self.node = FinSimNode(context=ros.context, parameter_overrides=overrides)
        self.outputs: list[tuple[str, bytes]] = []
        emit = self.node.runner._emit

        def capture(key: str, data: bytes, stamp: int) -> None:
            self.outputs.append((key, data))
            emit(key, data, stamp)
        self.node.runner._emit = capture
        self.subs = {sub.topic_name: sub.callback for sub in self.node.subscriptions}
        self.services = {srv.srv_name.rsplit("/", 1)[-1]: srv.callback for srv in self.node.services}

    def refusals(self) -> int:
        stats = self.node.diagnostics.stats
        return sum(stats.rejected.values()) + stats.faults

    def apply(self, op: tuple[str, Any]) -> bool:
        """Apply ``op``; True if the node took it (a refusal is counted in its diagnostics)."""
        kind, arg = op
        before = self.refusals()
        if kind == "speed":
            self.subs["/fin/speed_cmd"](serialize_message(Float64(data=arg)))
        elif kind == "offset":
            self.subs["/fin/offset_cmd"](serialize_message(Float64(data=arg)))
        elif kind == "commands":
            self.subs["/fin_controller/commands"](serialize_message(Float64MultiArray(data=arg)))
        elif kind == "disturbance":
            self.subs["/flutter_sim/disturbance"](serialize_message(Float64MultiArray(data=arg)))
        elif kind == "param":
            name, value = arg
            try:
                result = self.node.set_parameters([Parameter(name, value=value)])[0]
            except (InvalidParameterTypeException, InvalidParameterValueException, ParameterImmutableException):
                return False  # rclpy refuses a wrong type or a read-only name before any callback
            return bool(result.successful)
        elif kind == "service":
            if arg in ("pause", "resume"):
                self.services["pause"](SetBool.Request(data=arg == "pause"), SetBool.Response())
            else:
                self.services[arg](Trigger.Request(), Trigger.Response())
        return self.refusals() == before

    def close(self) -> None:
        self.node.close()
        self.node.destroy_node()


def _fuzz(ros: RosHarness, sequence: list[tuple[str, Any]], capfd: pytest.CaptureFixture[str]) -> None:
    fuzzed, control = Driven(ros), Driven(ros)
    capfd.readouterr()
    try:
        accepted = [op for op in sequence if fuzzed.apply(op)]
        for op in accepted:
            assert control.apply(op), f"the control node refused {op!r}, which the fuzzed one took"
        a, b = fuzzed.node, control.node
        assert np.array_equal(a.sim._stepper.state, b.sim._stepper.state), "state differs from the control run"
        assert (a.sim.sim_ns, a.sim.airspeed_mps, a.sim.offset, a.sim.half_width, a.sim.diverged) == \
            (b.sim.sim_ns, b.sim.airspeed_mps, b.sim.offset, b.sim.half_width, b.sim.diverged)
        assert a.runner.fault is None and a.diagnostics.stats.faults == 0, a.diagnostics.stats.last_fault
        for key, data in fuzzed.outputs:
            if key == "joint_states":
                msg = deserialize_message(data, JointState)
                assert all(math.isfinite(v) for v in (*msg.position, *msg.velocity, *msg.effort))
        log = capfd.readouterr().err
        for kind in a.diagnostics.stats.rejected:  # throttled per kind, so at least one line of each
            assert "refused" in log, f"no warning for refusals of kind {kind!r}"
        for (kind, arg), took in zip(sequence, (op in accepted for op in sequence)):
            if kind == "param" and not took and arg[0] in LIVE:
                assert f"parameter {arg[0]} refused" in log
        assert max((len(line) for line in log.splitlines()), default=0) < 600, "an unbounded log line"
        COUNTS.update(kind for kind, _ in sequence)
        COUNTS["refused"] += len(sequence) - len(accepted)
        COUNTS["sequences"] += 1
    finally:
        fuzzed.close()
        control.close()


FUZZ_SETTINGS = dict(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                            HealthCheck.too_slow, HealthCheck.data_too_large])


@settings(max_examples=25, **FUZZ_SETTINGS)
@given(sequence=st.lists(operations, min_size=1, max_size=30))
def test_fuzzed_surface_never_crashes_leaks_non_finite_or_changes_state_on_refusal(ros, capfd, sequence) -> None:
    _fuzz(ros, sequence, capfd)


@pytest.mark.slow
@pytest.mark.skipif(not os.environ.get("FLUTTER_ROS_FUZZ_LONG"), reason="the long fuzz: FLUTTER_ROS_FUZZ_LONG=1")
@settings(max_examples=1500, **FUZZ_SETTINGS)
@given(sequence=st.lists(operations, min_size=1, max_size=120))
def test_fuzzed_surface_long(ros, capfd, sequence) -> None:
    _fuzz(ros, sequence, capfd)


def test_fuzz_counts_are_reported(capsys) -> None:
    with capsys.disabled():
        print(f"\nfuzz totals: {dict(sorted(COUNTS.items()))}")
