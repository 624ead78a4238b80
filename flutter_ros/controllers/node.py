"""A thin rclpy node around a control law: /fin/joint_states in, one /fin/offset_cmd per state out.

At start the node logs its law, gains and topics. A law that declares ``max_loop_delay`` [s] (the switching
:class:`~flutter_ros.controllers.laws.LcoSuppressor`) is only let loose once the node has measured its loop
over the first states: the delay from a state's sampling to its command acting is the state's age at arrival
(real-time stamps are the sim's wall clock) plus one state period (the command shows at the sim's next tick
and in the next state). Over a slower loop the node refuses, with the numbers, and publishes nothing.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from geometry_msgs.msg import Vector3Stamped
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64

from flutter_ros.controllers.laws import FinMeasurement
from flutter_ros.interface import topics
from flutter_ros.ros.signals import spin_until_interrupted

__all__ = ["LawNode", "GainSpec", "LoopCheck", "measurement_from_joint_state", "run_law_node"]

#: States measured before a law with ``max_loop_delay`` is let loose.
LOOP_CHECK_STATES = 200
#: |wall clock − stamp| above this [s]: the stamps are sim time (sim_time or lockstep), the loop is paced by
#: the sim, and the delay check does not apply.
SIM_TIME_OFFSET = 1.0


class LoopCheck:
    """The achieved loop delay over the first states [s]: state age at arrival + state period."""

    def __init__(self, n_states: int = LOOP_CHECK_STATES) -> None:
        self.n_states = n_states
        self._stamps: list[float] = []
        self._ages: list[float] = []

    def add(self, stamp_s: float, wall_s: float) -> bool:
        """One state: ``stamp_s`` its header stamp and ``wall_s`` the wall time it arrived [s since the
        epoch]; True once ``n_states`` are in."""
        self._stamps.append(stamp_s)
        self._ages.append(wall_s - stamp_s)
        return len(self._stamps) >= self.n_states

    @property
    def sim_time(self) -> bool:
        """The median state age is beyond ``SIM_TIME_OFFSET``: the stamps are sim time, not wall clock."""
        return bool(self._ages) and abs(float(np.median(self._ages))) > SIM_TIME_OFFSET

    def figures(self) -> dict[str, float]:
        """p50/p99 state age, median state period and the loop delay (p99 age + period) [s]."""
        ages = np.asarray(self._ages)
        period = float(np.median(np.diff(self._stamps))) if len(self._stamps) > 1 else float("nan")
        p50, p99 = (float(v) for v in np.percentile(ages, (50, 99)))
        return {"age_p50": p50, "age_p99": p99, "period": period, "loop_delay": p99 + period}

#: (default, description with units, minimum, maximum) of one gain parameter.
GainSpec = tuple[float, str, float, float]


def measurement_from_joint_state(msg: JointState) -> FinMeasurement:
    """A :class:`FinMeasurement` from the sim's JointState (joints ``alpha``, ``beta``; beta effort: hinge moment)."""
    ia, ib = msg.name.index("alpha"), msg.name.index("beta")
    t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
    return FinMeasurement(t, msg.position[ia], msg.position[ib], msg.velocity[ia], msg.velocity[ib], msg.effort[ib])


class LawNode(Node):
    """Subscribes the state, calls ``law``, publishes the offset; gains are live parameters.

    ROS parameters (besides the gains): ``state_topic``, ``offset_topic``, ``flight_condition_topic``,
    ``state_reliability`` (``best_effort``, the sim's default, or ``reliable``). The flight speed of the
    latest ``/fin/flight_condition`` (x, U∞ [m/s]) goes into each measurement (NaN until one arrives).

    Parameters
    ----------
    name : str
        Node name (also the law's name in the logs' first line).
    make_law : callable
        ``make_law(gains)`` builds the law from ``{gain name: value}``; called at start and on every gain
        change (a ValueError refuses the change, its message the reason).
    gains : Mapping[str, GainSpec]
        Gain parameters: name → (default, description with units, minimum, maximum).
    **kwargs
        Passed to rclpy's Node (``context``, ``parameter_overrides``, ...).
    """

    def __init__(self, name: str, make_law: Callable[[Mapping[str, float]], Callable[[FinMeasurement], float]],
                 gains: Mapping[str, GainSpec], **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self._make_law = make_law
        self._gains = dict(gains)
        for key, (default, description, lo, hi) in gains.items():
            rng = FloatingPointRange(from_value=lo, to_value=hi, step=0.0)
            self.declare_parameter(key, float(default), ParameterDescriptor(description=description,
                                                                           floating_point_range=[rng]))
        text = ParameterDescriptor(read_only=True)
        state_topic = self.declare_parameter("state_topic", topics.JOINT_STATES.name, text).value
        offset_topic = self.declare_parameter("offset_topic", topics.OFFSET_CMD.name, text).value
        flight_topic = self.declare_parameter("flight_condition_topic", topics.FLIGHT_CONDITION.name, text).value
        reliability = self.declare_parameter("state_reliability", "best_effort", ParameterDescriptor(
            read_only=True, description="reliability requested for the state: best_effort or reliable")).value
        state_qos = QoSProfile(depth=qos_profile_sensor_data.depth, history=qos_profile_sensor_data.history,
                               reliability=ReliabilityPolicy[reliability.upper()])
        self.law = make_law(self._values())
        self.add_on_set_parameters_callback(self._on_set)
        self._pub = self.create_publisher(Float64, offset_topic, 10)
        self.create_subscription(JointState, state_topic, self._on_state, state_qos)
        self._speed = float("nan")  #: U∞ of the latest flight condition [m/s]
        self.create_subscription(Vector3Stamped, flight_topic, self._on_flight_condition, state_qos)
        self._out = Float64()
        max_delay = getattr(self.law, "max_loop_delay", None)
        self._loop_check: LoopCheck | None = LoopCheck() if max_delay is not None else None
        self.refused: str | None = None  #: why the law was not let loose (None: running)
        gains = ", ".join(f"{k} = {v:.6g}" for k, v in self._values().items())
        check = (f"; measuring the loop over {LOOP_CHECK_STATES} states first (the law needs a loop delay <= "
                 f"{max_delay * 1e3:.3g} ms)" if max_delay is not None else "")
        self.get_logger().info(f"{type(self.law).__name__}: {gains}; states from {state_topic} ({reliability}), "
                               f"offset to {offset_topic}{check}")

    def _values(self, override: Sequence[Parameter] = ()) -> dict[str, float]:
        values = {k: self.get_parameter(k).value for k in self._gains}
        values.update({p.name: p.value for p in override if p.name in self._gains})
        return values

    def _on_set(self, params: list[Parameter]) -> SetParametersResult:
        try:
            self.law = self._make_law(self._values(params))
        except ValueError as err:
            return SetParametersResult(successful=False, reason=str(err))
        return SetParametersResult(successful=True)

    def _on_flight_condition(self, msg: Vector3Stamped) -> None:
        self._speed = msg.vector.x

    def _on_state(self, msg: JointState) -> None:
        if self.refused is not None:
            return
        m = measurement_from_joint_state(msg)._replace(speed=self._speed)
        if self._loop_check is not None and not self._checked(m.t):
            return
        self._out.data = float(self.law(m))
        self._pub.publish(self._out)

    def _checked(self, stamp_s: float) -> bool:
        """Whether the loop check is done and passed (refuses, with the numbers, if it failed)."""
        check = self._loop_check
        done = check.add(stamp_s, time.time())
        if not (done or check.sim_time):  # sim-time stamps are known at the first state: lockstep waits for it
            return False
        self._loop_check = None
        max_delay = self.law.max_loop_delay
        if check.sim_time:
            self.get_logger().info("state stamps are sim time: the loop is paced by the sim (lockstep or sim time), "
                                   "no delay check")
            return True
        f = check.figures()
        numbers = (f"loop delay {f['loop_delay'] * 1e3:.3g} ms = state age p99 {f['age_p99'] * 1e3:.3g} ms (p50 "
                   f"{f['age_p50'] * 1e3:.3g} ms) + state period {f['period'] * 1e3:.3g} ms")
        if f["loop_delay"] > max_delay:
            self.refused = (f"{numbers} exceeds the {max_delay * 1e3:.3g} ms this switching law survives: refusing "
                            "to switch (it would drive the fin into a larger limit cycle than open loop); run the sim "
                            "in lockstep (time.mode:=lockstep) or use freeplay_preload")
            self.get_logger().error(self.refused)
            return False
        self.get_logger().info(f"{numbers}: within the law's {max_delay * 1e3:.3g} ms, switching")
        return True


def run_law_node(make_node: Callable[[], Node], args: list[str] | None = None) -> int:
    """Spin the law's node until SIGINT/SIGTERM (:func:`flutter_ros.ros.signals.spin_until_interrupted`:
    exit code 0, also on the second signal ``ros2 launch`` sends after the terminal's).

    ``make_node`` builds the node once rclpy is initialised; ``args`` are rclpy's command-line arguments
    (default ``sys.argv``: ``--ros-args -p kp:=0.2`` sets a gain).
    """
    return spin_until_interrupted(make_node, args)
