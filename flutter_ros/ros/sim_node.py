"""``ros2 run flutter_ros sim``: the fin model on ROS 2 topics in real time, sim time or lockstep.

The node only wires publishers, subscriptions, services, parameters and one timer (diagnostics) to
plain objects: :class:`FinSimulation` (the model in SI), :class:`SimRunner` (the stepping loop of the
clock modes), :class:`CommandGate`, :class:`SimDiagnostics` and the :class:`Recorder`.
Topics, QoS, parameters and time modes: docs/node.md.
"""

# ruff: noqa: E402  (OPENBLAS_NUM_THREADS must be set before numpy is first imported)
from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy: one BLAS thread per node

import gc
import sys
import time
from collections.abc import Callable
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from rcl_interfaces.msg import ParameterDescriptor, ParameterType, SetParametersResult
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message, serialize_message
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray
from std_srvs.srv import SetBool, Trigger

from flutter_ros.bag.errors import BagWriterError
from flutter_ros.bag.repair import find_unfinished_bags
from flutter_ros.cli import command_hint
from flutter_ros.fin.actuator import ACTUATOR_PRESETS
from flutter_ros.fin.commands import CommandGate, CommandRejected, WarningThrottle
from flutter_ros.fin.derived import derived_quantities
from flutter_ros.fin.pacing import RealTimeSchedule
from flutter_ros.fin.sampling import check_rates, model_modes
from flutter_ros.fin.simulation import FinSimulation
from flutter_ros.model.config import DEFAULT_NODE_NAME, ConfigError, FinConfig
from flutter_ros.ros.diagnostics import SimDiagnostics
from flutter_ros.ros.parameters import (
    NodeSettings,
    all_parameter_defaults,
    descriptor,
    model_defaults,
    validate_change,
)
from flutter_ros.ros.qos import CLOCK_QOS, DIAGNOSTICS_QOS, describe_incompatible, keep_last, policy_name
from flutter_ros.ros.recording import Recorder
from flutter_ros.ros.runner import SimRunner
from flutter_ros.ros.signals import install_interrupt_handlers
from flutter_ros.ros.topics import ACTUATED_JOINT, CLOCK, DIAGNOSTICS

__all__ = ["FinSimNode", "main"]

_TYPES = {JointState: "sensor_msgs/msg/JointState", WrenchStamped: "geometry_msgs/msg/WrenchStamped",
          Vector3Stamped: "geometry_msgs/msg/Vector3Stamped", Float64: "std_msgs/msg/Float64",
          Float64MultiArray: "std_msgs/msg/Float64MultiArray", DiagnosticArray: "diagnostic_msgs/msg/DiagnosticArray",
          Clock: "rosgraph_msgs/msg/Clock"}


class FinSimNode(Node):
    """The ``flutter_sim`` node. ``close()`` stops the physics thread and finishes the bag."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(DEFAULT_NODE_NAME, **kwargs)
        defaults = all_parameter_defaults()
        for name, default in defaults.items():
            self.declare_parameter(name, default, descriptor(name, default))
        self._values = {name: self.get_parameter(name).value for name in defaults}
        config = FinConfig.from_flat_dict({name: self._values[name] for name in model_defaults()})
        s = self.settings = NodeSettings.from_values(self._values)
        self.mode = s["time.mode"]

        self.sim = FinSimulation(config, s["flight.speed"], s["limits.divergence_bound"],
                                 ACTUATOR_PRESETS[s["actuator.preset"]])
        self._declare_derived(config)
        self.gate = CommandGate(s["limits.max_speed"], s["limits.max_offset"], s["limits.max_disturbance"])
        self.diagnostics = SimDiagnostics(self.get_fully_qualified_name(), self.mode)
        self._throttle = WarningThrottle(1.0)

        state_qos = keep_last(s["qos.state.reliability"], s["qos.state.depth"])
        command_qos = keep_last(s["qos.commands.reliability"], s["qos.commands.depth"])
        self._pubs = {
            "joint_states": self._publisher(JointState, s["topics.joint_states"], state_qos, self._on_state_matched),
            "hinge_moment": self._publisher(WrenchStamped, s["topics.hinge_moment"], state_qos),
            "flight_condition": self._publisher(Vector3Stamped, s["topics.flight_condition"], state_qos),
            "diagnostics": self._publisher(DiagnosticArray, DIAGNOSTICS.name, DIAGNOSTICS_QOS),
        }
        if self.mode != "real_time":
            self._pubs["clock"] = self._publisher(Clock, CLOCK.name, CLOCK_QOS)
        self._subs = [
            self._subscription(Float64, s["topics.speed_cmd"], command_qos, self._on_speed),
            self._subscription(Float64, s["topics.offset_cmd"], command_qos, self._on_offset),
            self._subscription(Float64MultiArray, s["topics.commands"], command_qos, self._on_forward_command),
            self._subscription(Float64MultiArray, s["topics.disturbance"], command_qos, self._on_disturbance),
            self._subscription(JointState, s["topics.joint_commands"], command_qos, self._on_joint_command),
        ]
        self.recorder = self._open_recorder(state_qos, command_qos)
        self.runner = SimRunner(self.sim, s, lambda: self.get_clock().now().nanoseconds, self._emit,
                                self._report_divergence)

        self.create_service(Trigger, "~/reset", self._on_reset)
        self.create_service(SetBool, "~/pause", self._on_pause)
        self.create_service(Trigger, "~/step", self._on_step)
        self.add_on_set_parameters_callback(self._check_parameters)
        self.add_post_set_parameters_callback(self._apply_parameters)
        self.create_timer(s["diagnostics.period"], self._publish_diagnostics)
        self.get_logger().info(
            f"{self.mode} mode, U = {self.sim.speed:.6g} m/s (V = {self.sim.sample(0).speed_nd:.4g}), "
            f"physics {s['time.physics_rate']} Hz, state every {self.runner.publish_every} tick(s), recording: "
            f"{self.recorder.path if self.recorder else 'off'}; model: {config.mass.model} mass, S_beta = "
            f"{self._values['derived.fin_static_unbalance']:.6g} m0 L^2, linear flutter at V = "
            f"{self._values['derived.flutter_speed']:.6g} ({self._values['derived.flutter_airspeed']:.6g} m/s); "
            f"actuator {self.sim.actuator.model.describe()}")
        self._sampling_problems: tuple[str, ...] = ()
        self._check_sampling(log_ok=True)
        self.runner.start()
        self._offer_initial_state(self._pubs["joint_states"].get_subscription_count())

    # ---- wiring helpers ----
    def _declare_derived(self, config: FinConfig) -> None:
        """The identified / derived model quantities as read-only parameters, recorded with the others."""
        for name, q in derived_quantities(config, self.sim.system).items():
            text = f"{q.description} [{q.units}]; read-only (derived from the model parameters)"
            self.declare_parameter(name, q.value, ParameterDescriptor(
                name=name, type=ParameterType.PARAMETER_DOUBLE, description=text, read_only=True))
            self._values[name] = q.value

    def _publisher(self, msg_type: type, topic: str, qos: QoSProfile,
                   matched: Callable[[Any], None] | None = None) -> Any:
        def incompatible(event: Any) -> None:
            self._incompatible(topic, qos, "subscription", event)
        callbacks = PublisherEventCallbacks(incompatible_qos=incompatible, matched=matched)
        return self.create_publisher(msg_type, topic, qos, event_callbacks=callbacks)

    def _subscription(self, msg_type: type, topic: str, qos: QoSProfile, callback: Any) -> Any:
        topic = self.resolve_topic_name(topic)  # ~/disturbance: named in full in warnings and diagnostics

        def incompatible(event: Any) -> None:
            self._incompatible(topic, qos, "publisher", event)
        return self.create_subscription(msg_type, topic, callback, qos, raw=True,
                                        event_callbacks=SubscriptionEventCallbacks(incompatible_qos=incompatible))

    def _open_recorder(self, state_qos: QoSProfile, command_qos: QoSProfile) -> Recorder | None:
        s = self.settings
        if not s["record.enabled"]:
            return None
        for bag in find_unfinished_bags(s["record.folder"]):
            self.get_logger().warning(f"unfinished bag {bag} (a killed run): repair it with "
                                      f"'{command_hint(f'bag repair {bag}')}'")
        qos = {"diagnostics": DIAGNOSTICS_QOS, "clock": CLOCK_QOS}
        topics = [(p.topic_name, _TYPES[p.msg_type], qos.get(key, state_qos)) for key, p in self._pubs.items()]
        topics += [(sub.topic_name, _TYPES[sub.msg_type], command_qos) for sub in self._subs]
        try:
            return Recorder.open(s["record.folder"], s["record.run_name"], topics, parameters=self._values,
                                 compression=s["record.compression"], queue_size=s["record.queue_size"])
        except BagWriterError as err:
            self.get_logger().error(f"recording is off for this run: {err}")
            self.diagnostics.stats.recording = f"failed: {err}"
            self.diagnostics.stats.recording_ok = False
            return None

    # ---- output ----
    def _emit(self, key: str, data: bytes, stamp: int) -> None:
        publisher = self._pubs[key]
        publisher.publish(data)
        if self.recorder is not None:
            self.recorder.write(publisher.topic_name, data, stamp, stamp)

    def _report_divergence(self) -> None:
        self.get_logger().error(f"diverged: |alpha| or |beta| passed limits.divergence_bound = "
                                f"{self._values['limits.divergence_bound']} rad at U = {self.sim.speed:.6g} m/s; "
                                "state held until ~/reset or a lower speed")

    # ---- commands ----
    def _received(self, sub_index: int, data: bytes, msg_type: type) -> Any:
        if self.recorder is not None:
            self.recorder.write(self._subs[sub_index].topic_name, data, self.runner.clock_ns())
        return deserialize_message(data, msg_type)

    # The speed is a condition of the next step (it never advances a lockstep sim); the offset is the
    # controller's command (in lockstep it advances one period); a disturbance changes the state now.
    def _on_speed(self, data: bytes) -> None:
        msg = self._received(0, data, Float64)
        self._command(lambda: self.sim.set_speed(self.gate.speed(msg.data)), 0, self.runner.publish_next)

    def _on_offset(self, data: bytes) -> None:
        msg = self._received(1, data, Float64)
        self._command(lambda: self.sim.set_offset(self.gate.offset(msg.data)), 1, self.runner.command_applied)

    def _on_forward_command(self, data: bytes) -> None:
        msg = self._received(2, data, Float64MultiArray)
        self._command(lambda: self.sim.set_offset(self.gate.forward_command(msg.data)), 2,
                      self.runner.command_applied)

    def _on_disturbance(self, data: bytes) -> None:
        msg = self._received(3, data, Float64MultiArray)
        self._command(lambda: self.sim.disturb(*self.gate.disturbance(msg.data)), 3, self.runner.state_changed)

    def _on_joint_command(self, data: bytes) -> None:
        """ros2_control's joint_state_topic_hardware_interface: the actuated joint's position is the offset."""
        msg = self._received(4, data, JointState)
        self._command(lambda: self.sim.set_offset(self.gate.joint_command(
            msg.name, msg.position, msg.velocity, msg.effort, ACTUATED_JOINT)), 4, self.runner.command_applied)

    def _command(self, apply: Callable[[], None], sub_index: int, then: Callable[[], None]) -> None:
        try:
            apply()
        except CommandRejected as err:
            stats = self.diagnostics.stats
            stats.rejected[err.kind] = stats.rejected.get(err.kind, 0) + 1
            held = self._throttle.take(err.kind, time.monotonic())
            if held is not None:
                more = f" ({held} more like it since the last warning)" if held else ""
                self.get_logger().warning(f"{self._subs[sub_index].topic_name}: refused: {err}; state unchanged{more}")
            return
        then()

    def _on_state_matched(self, event: Any) -> None:
        self._offer_initial_state(event.current_count)

    def _offer_initial_state(self, matched: int) -> None:
        """Lockstep: the t = 0 state goes out once ``matched`` reaches time.lockstep_wait_matching_subscriptions."""
        if matched >= self.settings["time.lockstep_wait_matching_subscriptions"]:
            self.runner.offer_initial_state()

    def _incompatible(self, topic: str, qos: QoSProfile, peer: str, event: Any) -> None:
        policy = policy_name(event.last_policy_kind)
        self.diagnostics.stats.incompatible_qos[topic] = policy
        if self._throttle.take(f"qos {topic}", time.monotonic()) is not None:
            self.get_logger().warning(describe_incompatible(topic, qos, peer, policy))

    # ---- services ----
    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.sim.reset()
        self.runner.state_changed()
        response.success = True
        response.message = f"model back to its initial conditions at sim time {self.sim.sim_ns * 1e-9:.6f} s"
        self.get_logger().info(response.message)
        return response

    def _on_pause(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        self.runner.set_paused(bool(request.data))
        response.success = True
        response.message = "paused" if self.runner.paused else "running"
        return response

    def _on_step(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        reason = self.runner.lockstep_step()
        response.success = reason is None
        response.message = reason or f"sim time {self.sim.sim_ns * 1e-9:.6f} s"
        return response

    # ---- parameters ----
    def _check_parameters(self, params: list[Parameter]) -> SetParametersResult:
        current = dict(self._values)
        current.update({p.name: p.value for p in params})
        for p in params:
            if p.name in self._values:
                reason = validate_change(p.name, p.value, current)
                if reason is not None:
                    return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _apply_parameters(self, params: list[Parameter]) -> None:
        for p in params:
            if p.name not in self._values:
                continue
            self._values[p.name] = p.value
            if p.name == "flight.speed":
                self.sim.set_speed(p.value)
                self._check_sampling()
            elif p.name == "freeplay.offset":
                self.sim.set_offset(p.value)
            elif p.name == "freeplay.half_width":
                self.sim.set_half_width(p.value)
            elif p.name == "limits.max_speed":
                self.gate.max_speed = p.value
            elif p.name == "limits.max_offset":
                self.gate.max_offset = p.value
            elif p.name == "limits.max_disturbance":
                self.gate.max_disturbance = p.value
            elif p.name == "limits.divergence_bound":
                self.sim.set_divergence_bound(p.value)
        self.runner.publish_next()

    def _check_sampling(self, log_ok: bool = False) -> None:
        """The rates against the model's modes at the current speed (flutter_ros.fin.sampling): warn with the
        numbers when they do not resolve them (again only when that changes)."""
        physics, publish = self.settings.sampling_rates()
        modes = model_modes(self.sim.config, self.sim.sample(0).speed_nd)
        check = check_rates(modes, physics, publish)
        if log_ok:
            self.get_logger().info(f"sampling: {check.summary()}")
        if check.problems != self._sampling_problems:
            for problem in check.problems:
                self.get_logger().warning(f"sampling: {problem}")
        self._sampling_problems = check.problems

    # ---- diagnostics ----
    def _publish_diagnostics(self) -> None:
        stats, runner, schedule = self.diagnostics.stats, self.runner, self.runner.schedule
        if self.recorder is not None:
            stats.recording = self.recorder.failure or str(self.recorder.path)
            stats.recording_ok = self.recorder.failure is None
        sample = self.sim.sample(0)
        stamp = runner.clock_ns()
        array = self.diagnostics.message(
            stamp_ns=stamp, wall_ns=time.monotonic_ns(), steps=self.sim.steps, publishes=runner.publishes,
            switches=self.sim.switch_count, overruns=schedule.overruns if schedule else 0,
            periods_ns=schedule.take_periods() if isinstance(schedule, RealTimeSchedule) else [],
            drift_s=runner.drift_s(), speed=sample.speed, speed_nd=sample.speed_nd, offset=sample.offset,
            diverged=self.sim.diverged, paused=runner.paused, dropped=self.recorder.dropped if self.recorder else 0,
            command_delays_ns=runner.take_command_delays())
        self._emit("diagnostics", serialize_message(array), stamp)

    def close(self) -> None:
        """Stop the physics thread and finish the bag (idempotent)."""
        self.runner.stop()
        if self.recorder is not None:
            self.recorder.close()


def main(args: list[str] | None = None) -> int:
    """Run the node until SIGINT/SIGTERM (exit code 0); 2 for an invalid configuration."""
    # rclpy's own handler would shut the context down under the physics thread; ours only ends the loop.
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    # a waiting physics tick gets the GIL within 0.2 ms of a busy thread (recorder, executor), not 5 ms
    sys.setswitchinterval(2e-4)
    interrupt = install_interrupt_handlers()  # a second signal (ros2 launch sends its own) is ignored
    node: FinSimNode | None = None
    try:
        node = FinSimNode()
        gc.freeze()  # the start-up heap (numpy, scipy, rclpy) out of every later collection: shorter GC pauses
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while rclpy.ok() and not interrupt.received:
            executor.spin_once(timeout_sec=0.1)  # returns at least every 0.1 s, so a signal is seen
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ConfigError, ParameterException) as err:
        print(f"sim: invalid configuration: {err}", file=sys.stderr)
        return 2
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
