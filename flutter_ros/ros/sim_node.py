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
from rcl_interfaces.msg import ParameterEvent, SetParametersResult
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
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
from flutter_ros.executables import command_hint
from flutter_ros.fin.actuator import ACTUATOR_PRESETS
from flutter_ros.fin.commands import CommandGate, CommandRejected, WarningThrottle
from flutter_ros.fin.envelope import envelope
from flutter_ros.fin.pacing import RealTimeSchedule
from flutter_ros.fin.simulation import FinSimulation, OutsideEnvelope
from flutter_ros.fin.topics import ACTUATED_JOINT, CLOCK, DIAGNOSTICS
from flutter_ros.model.config import DEFAULT_NODE_NAME, ConfigError, FinConfig
from flutter_ros.ros.diagnostics import SimDiagnostics
from flutter_ros.ros.live import PARAMETER_EVENTS_QOS, PARAMETER_EVENTS_TOPIC, Boundary
from flutter_ros.ros.markers import SimDisplay
from flutter_ros.ros.parameters import (
    USE_SIM_TIME,
    NodeSettings,
    all_parameter_defaults,
    descriptor,
    model_defaults,
)
from flutter_ros.ros.qos import CLOCK_QOS, DIAGNOSTICS_QOS, describe_incompatible, keep_last, policy_name
from flutter_ros.ros.recording import Recorder
from flutter_ros.ros.runner import SimRunner
from flutter_ros.ros.signals import install_interrupt_handlers
from flutter_ros.ros.sim_parameters import SimNodeParameters
from flutter_ros.ros.startup import RosArguments, parse_ros_arguments

__all__ = ["FinSimNode", "main"]

_TYPES = {JointState: "sensor_msgs/msg/JointState", WrenchStamped: "geometry_msgs/msg/WrenchStamped",
          Vector3Stamped: "geometry_msgs/msg/Vector3Stamped", Float64: "std_msgs/msg/Float64",
          Float64MultiArray: "std_msgs/msg/Float64MultiArray", DiagnosticArray: "diagnostic_msgs/msg/DiagnosticArray",
          Clock: "rosgraph_msgs/msg/Clock", ParameterEvent: "rcl_interfaces/msg/ParameterEvent"}


class FinSimNode(SimNodeParameters, Node):
    """The ``flutter_sim`` node. ``close()`` stops the physics thread and finishes the bag."""

    def __init__(self, ros_arguments: RosArguments | None = None, **kwargs: Any) -> None:
        super().__init__(DEFAULT_NODE_NAME, **kwargs)
        self._boundary = Boundary(self.get_logger(), self._callback_fault)
        defaults = all_parameter_defaults()
        for name in model_defaults():
            self.declare_parameter(name, defaults[name], descriptor(name, defaults[name]))
        config = FinConfig.from_flat_dict({name: self.get_parameter(name).value for name in model_defaults()})
        self.envelope = envelope(config)  # the speed ceiling bounds the speed parameters' ranges
        for name, default in defaults.items():
            if name not in model_defaults():
                self._declare_bounded(name, default)
        self._values = {name: self.get_parameter(name).value for name in defaults}
        self._commanded: tuple[str, float] | None = None  # a command applied, its parameter not yet set
        self._change_recorded = False
        self._use_sim_time = bool(self.get_parameter(USE_SIM_TIME).value)
        if ros_arguments is not None:
            self._check_arguments(ros_arguments)
        s = self.settings = NodeSettings.from_values({**self._values, USE_SIM_TIME: self._use_sim_time},
                                                     self.envelope)
        self.mode = s["time.mode"]
        self._check_topic_names()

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
            "actuator_states": self._publisher(JointState, s["topics.actuator_states"], state_qos),
            "diagnostics": self._publisher(DiagnosticArray, DIAGNOSTICS.name, DIAGNOSTICS_QOS),
        }
        if self.mode != "real_time":
            self._pubs["clock"] = self._publisher(Clock, CLOCK.name, CLOCK_QOS)
        guard = self._boundary.wrap
        self._subs = [
            self._subscription(Float64, s["topics.speed_cmd"], command_qos, guard("speed command", self._on_speed)),
            self._subscription(Float64, s["topics.offset_cmd"], command_qos,
                               guard("offset command", self._on_offset)),
            self._subscription(Float64MultiArray, s["topics.commands"], command_qos,
                               guard("forward command", self._on_forward_command)),
            self._subscription(Float64MultiArray, s["topics.disturbance"], command_qos,
                               guard("disturbance", self._on_disturbance)),
            self._subscription(JointState, s["topics.joint_commands"], command_qos,
                               guard("joint command", self._on_joint_command)),
        ]
        self.recorder = self._open_recorder(state_qos, command_qos)
        # real time refuses use_sim_time, so the node clock (ROS time) is the system clock: read it directly
        # (time.time_ns, 0.1 us) rather than through rclpy's Clock (3-8 us a tick)
        now_ns = time.time_ns if self.mode == "real_time" else (lambda: self.get_clock().now().nanoseconds)
        self.runner = SimRunner(self.sim, s, now_ns, self._emit,
                                self._report_divergence, self._report_fault)
        self.foxglove = None  # foxglove.enabled: the node serves Foxglove's WebSocket protocol (ros/foxglove)
        if s["foxglove.enabled"]:
            from flutter_ros.ros.foxglove.sim import start_sim_server  # the SDK loads only when asked for
            self.foxglove = start_sim_server(self, self._pubs.values(), self._subs)
        self.display = SimDisplay(self, config, self.foxglove, guard)  # markers, /robot_description, Foxglove time

        self.create_service(Trigger, "~/reset", guard("~/reset", self._on_reset, refused=self._service_fault))
        self.create_service(SetBool, "~/pause", guard("~/pause", self._on_pause, refused=self._service_fault))
        self.create_service(Trigger, "~/step", guard("~/step", self._on_step, refused=self._service_fault))
        self.add_pre_set_parameters_callback(guard("parameter log", self._log_refusals,
                                                   refused=lambda params: params))
        self.add_on_set_parameters_callback(guard("parameter check", self._check_parameters,
                                                  refused=self._parameters_fault))
        self.add_post_set_parameters_callback(guard("parameter change", self._apply_parameters))
        self.create_timer(s["diagnostics.period"], guard("diagnostics", self._publish_diagnostics))
        self.get_logger().info(
            f"{self.mode} mode, U = {self.sim.airspeed_mps:.6g} m/s (V = {self.sim.sample(0).speed_nd:.4g}), "
            f"physics {s['time.physics_rate']} Hz, state every {self.runner.publish_every} tick(s), recording: "
            f"{self.recorder.path if self.recorder else 'off'}; model: {config.mass.model} mass, S_beta = "
            f"{self._values['derived.fin_static_unbalance']:.6g} m0 L^2, linear flutter at V = "
            f"{self._values['derived.flutter_speed']:.6g} ({self._values['derived.flutter_airspeed']:.6g} m/s); "
            f"actuator {self.sim.actuator.model.describe()}")
        self._sampling_problems: tuple[str, ...] = ()
        self._sampling_speed: float | None = None
        self._check_sampling(log_ok=True)
        priority = s["time.realtime_priority"]
        refused = self.runner.start(priority)
        if refused is not None:
            self.get_logger().warning(f"time.realtime_priority = {priority}: {refused}; the physics thread runs "
                                      "under the host's default scheduling")
        elif priority > 0 and self.mode != "lockstep":
            self.get_logger().info(f"physics thread: SCHED_FIFO priority {priority}")
        self._offer_initial_state(self._pubs["joint_states"].get_subscription_count())

    # ---- wiring helpers ----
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

        def lost(event: Any) -> None:  # samples DDS knows it never delivered (gaps in a writer's sequence)
            self.diagnostics.stats.lost[topic] = int(event.total_count)
        callbacks = SubscriptionEventCallbacks(incompatible_qos=incompatible, message_lost=lost)
        return self.create_subscription(msg_type, topic, callback, qos, raw=True, event_callbacks=callbacks)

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
        topics.append((PARAMETER_EVENTS_TOPIC, _TYPES[ParameterEvent], PARAMETER_EVENTS_QOS))
        try:
            return Recorder.open(s["record.folder"], s["record.run_name"], topics, parameters=self._values,
                                 compression=s["record.compression"], queue_size=s["record.queue_size"],
                                 on_failure=self._recording_failed)
        except BagWriterError as err:
            self.get_logger().error(f"recording is off for this run: {err}")
            self.diagnostics.stats.recording = f"failed: {err}"
            self.diagnostics.stats.recording_ok = False
            return None

    def _recording_failed(self, reason: str) -> None:
        self.get_logger().error(f"recording is off from now on: {reason}; the simulation goes on")

    # ---- output ----
    def _emit(self, key: str, data: bytes, stamp: int) -> None:
        publisher = self._pubs[key]
        publisher.publish(data)
        if self.foxglove is not None:
            self.foxglove.log(publisher.topic_name, data, stamp)  # the same bytes, only queued (ros/foxglove)
        if self.recorder is not None:
            # sim clocks start at 0: publish_time is then the wall time of publication (rmw's source
            # timestamp, as rosbag2 records it), never 0; real time: the stamp itself
            publish = stamp if self.mode == "real_time" else time.time_ns()
            self.recorder.write(publisher.topic_name, data, stamp, publish)

    def _report_fault(self, reason: str) -> None:
        self.get_logger().error(f"physics fault, stepping held until ~/reset: {reason}")

    def _callback_fault(self, where: str, reason: str) -> None:
        stats = self.diagnostics.stats
        stats.faults += 1
        stats.last_fault = f"{where}: {reason}"[:300]

    @staticmethod
    def _service_fault(request: Any, response: Any) -> Any:
        response.success = False
        response.message = "internal error (logged); state unchanged"
        return response

    @staticmethod
    def _parameters_fault(params: list[Parameter]) -> SetParametersResult:
        return SetParametersResult(successful=False, reason="internal error while checking (logged)")

    def _report_divergence(self) -> None:
        bound = self._values["limits.divergence_bound"]
        self.get_logger().error(f"diverged: |alpha| or |beta| passed limits.divergence_bound = {bound} rad at "
                                f"U = {self.sim.airspeed_mps:.6g} m/s; state held until ~/reset or a lower speed")

    # ---- commands ----
    def _received(self, sub_index: int, data: bytes, msg_type: type) -> Any:
        topic = self._subs[sub_index].topic_name
        received = self.diagnostics.stats.received
        received[topic] = received.get(topic, 0) + 1
        stamp = self.runner.clock_ns()
        if self.recorder is not None:
            self.recorder.write(topic, data, stamp, stamp if self.mode == "real_time" else time.time_ns())
        if self.foxglove is not None:
            self.foxglove.log(topic, data, stamp)
        return deserialize_message(data, msg_type)

    # The speed is a condition of the next step (it never advances a lockstep sim); the offset is the
    # controller's command (in lockstep it advances one period); a disturbance changes the state now.
    def _on_speed(self, data: bytes) -> None:
        msg = self._received(0, data, Float64)
        self._command(lambda: self._set_commanded("flight.speed", self.gate.speed(msg.data)), 0,
                      self.runner.publish_next)

    def _on_offset(self, data: bytes) -> None:
        msg = self._received(1, data, Float64)
        self._command(lambda: self._set_commanded("freeplay.offset", self.gate.offset(msg.data)), 1,
                      self.runner.command_applied)

    def _on_forward_command(self, data: bytes) -> None:
        msg = self._received(2, data, Float64MultiArray)
        self._command(lambda: self._set_commanded("freeplay.offset", self.gate.forward_command(msg.data)), 2,
                      self.runner.command_applied)

    def _set_commanded(self, name: str, value: float) -> None:
        """A speed or offset command: the model takes it at once, so that the next tick shows it; its live
        parameter ``name`` follows in :meth:`_commit_commanded` (and with it /parameter_events and the bag),
        so ``ros2 param get`` and the limit checks see the live value. rclpy's ``set_parameters`` costs
        about 0.2 ms of Python: a tick in between would otherwise miss the command."""
        if self._values[name] == value:
            return
        self._apply_condition(name, float(value))
        self._record_change([Parameter(name, value=float(value))])  # in the bag before a state shows it
        self._commanded = (name, float(value))

    def _commit_commanded(self) -> None:
        """The parameter of the command just applied (:meth:`_set_commanded`); a refusal puts the model (and the
        bag's record of the condition) back."""
        if self._commanded is None:
            return
        name, value = self._commanded
        self._commanded, self._change_recorded = None, True
        try:
            result = self.set_parameters([Parameter(name, value=value)])[0]
        finally:
            self._change_recorded = False
        if not result.successful:
            self._apply_condition(name, self._values[name])
            self._record_change([Parameter(name, value=self._values[name])])
            raise CommandRejected(f"{name} refused", f"{name} = {value!r}: {result.reason}")

    def _on_disturbance(self, data: bytes) -> None:
        msg = self._received(3, data, Float64MultiArray)
        self._command(lambda: self.sim.disturb(*self.gate.disturbance(msg.data)), 3, self.runner.state_changed)

    def _on_joint_command(self, data: bytes) -> None:
        """ros2_control's joint_state_topic_hardware_interface: the actuated joint's position is the offset."""
        msg = self._received(4, data, JointState)
        self._command(lambda: self._set_commanded("freeplay.offset", self.gate.joint_command(
            msg.name, msg.position, msg.velocity, msg.effort, ACTUATED_JOINT)), 4, self.runner.command_applied)

    def _command(self, apply: Callable[[], None], sub_index: int, then: Callable[[], None]) -> None:
        """``apply()`` the command to the model, ``then()`` (the next tick shows it; in lockstep an offset steps),
        then set its parameter; a refusal is counted and warned about (throttled)."""
        try:
            try:
                apply()
            except OutsideEnvelope as err:
                raise CommandRejected("outside the model's range", str(err)) from None
            then()
            self._commit_commanded()
        except CommandRejected as err:
            stats = self.diagnostics.stats
            stats.rejected[err.kind] = stats.rejected.get(err.kind, 0) + 1
            held = self._throttle.take(err.kind, time.monotonic())
            if held is not None:
                more = f" ({held} more like it since the last warning)" if held else ""
                self.get_logger().warning(f"{self._subs[sub_index].topic_name}: refused: {err}; state unchanged{more}")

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
        self.runner.clear_fault()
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

    # ---- diagnostics ----
    def _publish_diagnostics(self) -> None:
        self._check_sampling()  # after a speed change (at most once a window)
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
            drift_s=runner.drift_s(), speed=sample.airspeed_mps, speed_nd=sample.speed_nd, offset=sample.offset,
            diverged=self.sim.diverged, paused=runner.paused, dropped=self.recorder.dropped if self.recorder else 0,
            command_delays_ns=runner.take_command_delays(),
            requested_rate=runner.requested_rate, fault=runner.fault, physics_alive=runner.thread_error is None,
            half_width=self.sim.half_width)
        self._emit("diagnostics", serialize_message(array), stamp)

    def close(self) -> None:
        """Stop the physics thread and finish the bag (idempotent)."""
        self.runner.stop()
        if self.foxglove is not None:
            self.foxglove.close()
        if self.recorder is not None:
            self.recorder.close()


def main(args: list[str] | None = None) -> int:
    """Run the node until SIGINT/SIGTERM (exit code 0); 2 for an invalid configuration (one line on stderr),
    1 when the physics thread or the executor failed past every fault boundary (the bag is finished)."""
    argv = sys.argv if args is None else args
    try:
        ros_arguments = parse_ros_arguments(argv)  # before rcl, whose own report of a bad file is a traceback
    except ConfigError as err:
        print(f"sim: invalid configuration: {err}", file=sys.stderr)
        return 2
    # rclpy's own handler would shut the context down under the physics thread; ours only ends the loop.
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    # a waiting physics tick gets the GIL within 0.2 ms of a busy thread (recorder, executor), not 5 ms
    sys.setswitchinterval(2e-4)
    interrupt = install_interrupt_handlers()  # a second signal (ros2 launch sends its own) is ignored
    node: FinSimNode | None = None
    try:
        node = FinSimNode(ros_arguments)
        gc.freeze()  # the start-up heap (numpy, scipy, rclpy) out of every later collection: shorter GC pauses
        # rclpy's events executor waits and dispatches in C++: the Python SingleThreadedExecutor rebuilds its
        # wait set (5 subscriptions, 3 + 6 services, their QoS event handlers, the timer) in Python at every
        # wake-up, holding the interpreter that the physics thread waits for (docs/node.md, Performance)
        executor = EventsExecutor()
        executor.add_node(node)
        while rclpy.ok() and not interrupt.received:
            executor.spin_once(timeout_sec=0.1)  # returns at least every 0.1 s, so a signal is seen
            if (error := node.runner.thread_error) is not None:
                print(f"sim: the physics thread stopped: {type(error).__name__}: {str(error)[:200]}",
                      file=sys.stderr)
                return 1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ConfigError, ParameterException) as err:
        print(f"sim: invalid configuration: {str(err).splitlines()[0][:400]}", file=sys.stderr)
        return 2
    except Exception as err:  # past every callback boundary: a clean stop (finished bag), exit 1, one line
        print(f"sim: stopped on an internal error: {type(err).__name__}: {str(err)[:200]}", file=sys.stderr)
        return 1
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
