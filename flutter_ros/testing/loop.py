"""The harness's own node in a closed-loop run (:class:`HarnessLoop`): collects the sim's states, calls
or relays the controller through the :class:`~flutter_ros.testing.link.CommandLink`, sends the kicks and
drives the speed; and the topic names and the state depth it shares with :mod:`flutter_ros.testing.harness`.
"""

from __future__ import annotations

import os
import subprocess
import threading
import time
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from geometry_msgs.msg import Vector3Stamped
from rcl_interfaces.srv import SetParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray
from std_srvs.srv import SetBool

from flutter_ros.controllers.node import measurement_from_joint_state
from flutter_ros.fin import topics
from flutter_ros.model.config import DEFAULT_NODE_NAME
from flutter_ros.testing.link import CommandLink
from flutter_ros.testing.options import ClosedLoopError, Controller, ExternalController, NodeController, SimOptions
from flutter_ros.testing.profiles import Profile, RateJump
from flutter_ros.testing.response import ClosedLoopResponse, command_effect_delays

__all__ = ["CONTROLLER_TOPIC", "DISTURBANCE_TOPIC", "FIN_INPUT_TOPIC", "FLIGHT_TOPIC", "HarnessLoop", "STATE_DEPTH",
           "STATE_TOPIC", "check_alive", "spin_until_finished"]

#: Topic the controllers publish on (the sim's default offset input, see docs/INTERFACES.md).
CONTROLLER_TOPIC = topics.OFFSET_CMD.name
#: The sim's offset input when it runs under the harness; only the harness publishes there.
FIN_INPUT_TOPIC = f"{topics.OFFSET_CMD.name}_relayed"
STATE_TOPIC = topics.JOINT_STATES.name
FLIGHT_TOPIC = topics.FLIGHT_CONDITION.name
#: The sim's disturbance input (its ``topics.disturbance`` default, ``~/disturbance``).
DISTURBANCE_TOPIC = f"/{DEFAULT_NODE_NAME}/disturbance"
#: Keep-last depth of the state topics between sim and harness, writer and reader. Lockstep has one state
#: in flight; a free-running sim-time sim gets this far (10 s at 1 kHz) ahead of a harness slowed by a
#: loaded machine before a reliable keep-last writer overwrites states the harness has not taken.
STATE_DEPTH = 10_000


def spin_until_finished(executor: SingleThreadedExecutor, loop: HarnessLoop) -> None:
    """Spin ``executor`` until ``loop`` has finished."""
    while not loop.finished.is_set():
        executor.spin_once(timeout_sec=0.05)


_UNKNOWN_NODE = "_NODE_NAME_UNKNOWN_"  # rmw's name of an endpoint whose node is not discovered yet

class HarnessLoop:
    """The harness node: collects states, calls or relays the controller, sends kicks, drives the speed.

    In lockstep every state gets exactly one command. A relayed controller's commands are paired with
    the states in order (the n-th command answers the n-th state); the answer to a state that a kick
    superseded (the sim republishes the kicked state at the same time) is dropped, so the controller's
    command that steps the sim is its answer to the kicked state.

    Parameters
    ----------
    ctx : rclpy.Context
        The run's context (on its leased domain); the harness node is created in it.
    opts : SimOptions
        How the sim runs (lockstep or sim time, the period).
    controller : Controller
        A callable law (called here), a NodeController or ExternalController (relayed), or None.
    speed : Profile or float
        Flight speed [m/s] against sim time, set on the sim through ``flight.speed``.
    offset : Profile or float or None
        Offset [rad] with no controller, or added to a callable law's output.
    jumps : list of RateJump
        The kicks after t = 0, in time order, sent to the sim's disturbance topic.
    delay, drop_rate, seed
        The :class:`~flutter_ros.testing.link.CommandLink` between controller and fin (sim time).
    duration : float
        Sim time of the run [s]; the loop finishes at the first state at or after it.
    """

    def __init__(self, ctx: rclpy.Context, opts: SimOptions, controller: Controller, speed: Profile | float,
                 offset: Profile | float | None, jumps: list[RateJump], delay: float, drop_rate: float, seed: int,
                 duration: float) -> None:
        self.opts = opts
        self.lockstep = opts.mode == "lockstep"
        self.controller = controller
        self.relayed = isinstance(controller, (NodeController, ExternalController))
        self.law = None if self.relayed else controller
        self.speed = speed if isinstance(speed, Profile) else Profile.hold(speed)
        self.offset = offset if isinstance(offset, Profile) else None if offset is None else Profile.hold(offset)
        self.jumps = deque(jumps)
        self.duration = duration
        self.link = CommandLink(delay, drop_rate, initial=self.offset(0.0) if self.offset else 0.0, seed=seed)
        self.node = Node("flutter_ros_harness", context=ctx)
        # lockstep: every state must arrive (each is answered); sim time: best effort, as in real time (a
        # reliable reader of a free-running 1 kHz writer stalled Fast DDS under load; lost states are gaps)
        state_qos = QoSProfile(depth=STATE_DEPTH, reliability=ReliabilityPolicy.RELIABLE if self.lockstep
                               else ReliabilityPolicy.BEST_EFFORT)
        self.node.create_subscription(JointState, STATE_TOPIC, self._on_state, state_qos)
        self.node.create_subscription(Vector3Stamped, FLIGHT_TOPIC, self._on_flight, state_qos)
        self.pub = self.node.create_publisher(Float64, FIN_INPUT_TOPIC, 10)
        self.kicks = self.node.create_publisher(Float64MultiArray, DISTURBANCE_TOPIC, 10) if jumps else None
        self.relay = (self.node.create_subscription(Float64, CONTROLLER_TOPIC, self._on_controller, 10)
                      if self.relayed else None)
        self.pause = self.node.create_client(SetBool, f"/{DEFAULT_NODE_NAME}/pause")
        self.params = self.node.create_client(SetParameters, f"/{DEFAULT_NODE_NAME}/set_parameters")
        self.rows: list[tuple[float, ...]] = []
        self.flight: dict[int, tuple[float, float]] = {}
        self._last_flight_ns = -1  # the latest flight stamp [ns] (sim time: the last state's own may be lost)
        self.t_now = 0.0
        self.current_speed = float(self.speed(0.0))
        self.finished = threading.Event()
        self.last_state_wall = time.monotonic()
        self._out = Float64()
        # one lock for the callbacks (executor thread) and start() (caller's thread)
        self._lock = threading.Lock()
        self._started = False
        self._early: list[JointState] = []  # states that came before start(): handled by start()
        self._states: deque[tuple[float, bool]] = deque()  # relayed lockstep: (t, superseded) awaiting answers
        self._answers: deque[float] = deque()  # relayed lockstep: commands awaiting their state
        self._final_stamp: int | None = None  # the state at the end: done once its flight condition is in too
        self._last_sequence: int | None = None  # the sim's state writer numbers its samples 1, 2, 3...
        self.foreign: str | None = None  # why a received state cannot be from this run's sim

    # ---- set-up ----
    def wait_for_controller(self, timeout: float, ext: subprocess.Popen[bytes] | None) -> None:
        """Until the controller's command publisher reaches the relay and its state subscription is on the graph
        (``ClosedLoopError`` after ``timeout`` [s], or when its process ``ext`` exits)."""
        node = self.node
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            check_alive(ext, "controller")
            if self.relay.get_publisher_count() >= 1 and node.count_subscribers(STATE_TOPIC) >= 2:
                return
            time.sleep(0.02)
        raise ClosedLoopError(f"the controller did not come up within {timeout} s on ROS_DOMAIN_ID "
                              f"{os.environ.get('ROS_DOMAIN_ID')}: publishers on {CONTROLLER_TOPIC}: "
                              f"{self.relay.get_publisher_count()}, subscriptions on {STATE_TOPIC} (with the "
                              f"harness's): {node.count_subscribers(STATE_TOPIC)}")

    def wait_ready(self, timeout: float, process: subprocess.Popen[bytes] | None) -> None:
        """Until the sim's inputs have matched the harness's writers (so no command or kick is lost);
        ``ClosedLoopError`` after ``timeout`` [s], or when the sim's ``process`` exits."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            check_alive(process, "sim")
            if (self.pub.get_subscription_count() >= 1 and self.params.service_is_ready()
                    and (self.kicks is None or self.kicks.get_subscription_count() >= 1)
                    and (self.lockstep or self.pause.service_is_ready())):
                self._check_state_publishers()
                return
            time.sleep(0.02)
        raise ClosedLoopError(f"no discovery within {timeout} s on ROS_DOMAIN_ID {os.environ.get('ROS_DOMAIN_ID')}: "
                              f"sim input subscriptions {self.pub.get_subscription_count()}, state publishers "
                              f"{self.node.count_publishers(STATE_TOPIC)}, parameter service "
                              f"{self.params.service_is_ready()}")

    def _check_state_publishers(self, settle_s: float = 2.0) -> None:
        """Only this run's sim may publish states: another one on the domain is named and fails the run.

        An endpoint can be on the graph before its node's name is (``_NODE_NAME_UNKNOWN_``): such a name
        is waited for, and passes if it stays unknown.
        """
        deadline = time.monotonic() + settle_s
        while True:
            publishers = self.node.get_publishers_info_by_topic(STATE_TOPIC)
            foreign = [p for p in publishers if p.node_name not in (DEFAULT_NODE_NAME, _UNKNOWN_NODE)]
            unknown = any(p.node_name == _UNKNOWN_NODE for p in publishers)
            if len(publishers) <= 1 and not foreign and not unknown:
                return
            if time.monotonic() > deadline:
                if len(publishers) <= 1 and not foreign:
                    return
                names = ", ".join(f"{p.node_namespace.rstrip('/')}/{p.node_name}" for p in publishers)
                raise ClosedLoopError(f"{len(publishers)} publishers on {STATE_TOPIC} ({names}) on "
                                      f"ROS_DOMAIN_ID {os.environ.get('ROS_DOMAIN_ID')}: another process shares "
                                      "this domain")
            time.sleep(0.05)

    def start(self) -> None:
        with self._lock:
            self._started = True
            self.last_state_wall = time.monotonic()
            if not self.lockstep and self.law is None and self.controller is None and self.offset is not None:
                self._command(0.0, self.offset(0.0))
            for msg in self._early:
                self._handle_state(msg)
            self._early.clear()
            self._pair()

    def wait_done(self, timeout: float, process: subprocess.Popen[bytes] | None,
                  ext: subprocess.Popen[bytes] | None) -> None:
        """Until the run's duration is reached; ``ClosedLoopError`` when no state came for ``timeout`` [s] (at
        most 10 s), or when the sim's ``process`` or the controller's ``ext`` exits."""
        stall = min(timeout, 10.0)
        while not self.finished.wait(0.1) or self.foreign is not None:
            if self.foreign is not None:
                raise ClosedLoopError(self.foreign)
            check_alive(process, "sim")
            check_alive(ext, "controller")
            if time.monotonic() - self.last_state_wall > stall:
                first = "no state" if not self.rows else f"no state after sim time {self.t_now:.4f} s"
                raise ClosedLoopError(f"the loop stalled: {first} for {stall} s (in lockstep, the sim publishes "
                                      "its t = 0 state once the harness and the controller subscribe, and a "
                                      "controller must answer every state with one command)")

    def stop(self) -> None:
        self.finished.set()

    # ---- callbacks (executor thread) ----
    def _on_state(self, msg: JointState, info: Any) -> None:
        sequence = info.get("publication_sequence_number") if isinstance(info, dict) else None
        with self._lock:
            if sequence is not None:  # one writer numbers its samples in order; a second writer breaks that
                if self._last_sequence is not None and sequence <= self._last_sequence and self.foreign is None:
                    self.foreign = (f"a state with publication sequence number {sequence} after "
                                    f"{self._last_sequence} on {STATE_TOPIC}: not from this run's sim (another "
                                    f"publisher on ROS_DOMAIN_ID {os.environ.get('ROS_DOMAIN_ID')})")
                    self.finished.set()
                self._last_sequence = sequence
            if self.foreign is not None:
                return
            if self._final_stamp is not None:
                return
            if not self._started:
                self._early.append(msg)
                return
            self._handle_state(msg)

    def _handle_state(self, msg: JointState) -> None:
        self.last_state_wall = time.monotonic()
        m = measurement_from_joint_state(msg)._replace(speed=self.current_speed)
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        row = (m.t, m.alpha, m.beta, m.alpha_rate, m.beta_rate, m.hinge_moment, stamp)
        if self.rows and self.rows[-1][6] == stamp:
            self.rows[-1] = row  # the kicked state replaces the one it superseded, at the same sim time
        else:
            self.rows.append(row)
        self.t_now = m.t
        kicked = self._kick(m.t)
        superseded = kicked and self.lockstep  # the sim answers a kick with the kicked state at this time
        if m.t >= self.duration - 1e-9 and not superseded:
            if self.opts.mode == "sim_time":
                self.pause.call_async(SetBool.Request(data=True))
            self._final_stamp = stamp
            self._finish_if_complete()
            return
        if self.relayed:
            if self.lockstep:
                self._states.append((m.t, superseded))
                self._pair()
        elif superseded:
            return
        elif self.law is not None:
            u = float(self.law(m)) + (self.offset(m.t) if self.offset is not None else 0.0)
            self._command(m.t, u)
        elif self.lockstep:
            self._command(m.t, self.offset(m.t) if self.offset is not None else 0.0)

    def _kick(self, t: float) -> bool:
        """Send the kicks due by sim time ``t`` [s] (summed) to the sim; whether there were any."""
        alpha_rate = beta_rate = 0.0
        due = False
        while self.jumps and self.jumps[0].at <= t + 1e-9:
            jump = self.jumps.popleft()
            alpha_rate += jump.alpha_rate
            beta_rate += jump.beta_rate
            due = True
        if due:
            self.kicks.publish(Float64MultiArray(data=[alpha_rate, beta_rate]))
        return due

    def _on_controller(self, msg: Float64) -> None:
        with self._lock:
            if self._final_stamp is not None:
                return
            if self.lockstep:
                self._answers.append(msg.data)
                if self._started:
                    self._pair()
            elif self._started:
                self._command(self.t_now, msg.data)

    def _pair(self) -> None:
        """Relayed lockstep: the n-th command answers the n-th state; a superseded state's answer is dropped."""
        while self._states and self._answers:
            t, superseded = self._states.popleft()
            u = self._answers.popleft()
            if not superseded:
                self._command(t, u)

    def _on_flight(self, msg: Vector3Stamped) -> None:
        ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        with self._lock:
            self.flight[ns] = (msg.vector.x, msg.vector.z)
            self._last_flight_ns = max(self._last_flight_ns, ns)
            self._finish_if_complete()

    def _finish_if_complete(self) -> None:
        """Done when the last state and its flight condition (speed, offset) are both in (sim time: the
        last state's own flight condition or a later one, as a best-effort sample may be lost)."""
        if self._final_stamp is None:
            return
        if self._final_stamp in self.flight or (not self.lockstep and self._last_flight_ns >= self._final_stamp):
            self.finished.set()

    def _command(self, t: float, u: float) -> None:
        """Through the link to the fin; a speed change first goes to the ``flight.speed`` parameter.

        The parameter service answers once the speed is set, so the command that steps the sim is sent
        after it; a speed command on its topic has no answer, and nothing orders it with the offset's.
        """
        self.link.send(t, u)
        self._out.data = self.link.output(t)
        target = float(self.speed(t))
        if target != self.current_speed:
            self.current_speed = target
            req = SetParameters.Request(parameters=[Parameter("flight.speed", value=target).to_parameter_msg()])
            out = Float64(data=self._out.data)
            self.params.call_async(req).add_done_callback(lambda _f: self.pub.publish(out))
            return
        self.pub.publish(self._out)

    # ---- result ----
    def response(self, bag: Path | None) -> ClosedLoopResponse:
        if len(self.rows) < 2:
            raise ClosedLoopError(f"only {len(self.rows)} states received")
        a = np.array(self.rows)
        stamps = a[:, 6].astype(np.int64)
        flight = np.array([self.flight.get(int(ns), (np.nan, np.nan)) for ns in stamps])
        cols = np.column_stack([a[:, :6], flight[:, 1], flight[:, 0]])  # ..., offset, speed
        if self.opts.mode == "sim_time":
            # a free-running sim may publish faster than this process takes states: back onto a uniform grid
            cols = cols[np.all(np.isfinite(cols), axis=1)]
            t = cols[0, 0] + self.opts.period * np.arange(int(round((cols[-1, 0] - cols[0, 0]) / self.opts.period)) + 1)
            cols = np.column_stack([t] + [np.interp(t, cols[:, 0], cols[:, k]) for k in range(1, 8)])
        delays = np.empty(0)
        if bag is not None and bag.exists():  # the relayed commands' receive stamps and the states, as recorded
            from flutter_ros.fin.run_reader import FinTopicNames, read_fin_run
            delays = command_effect_delays(read_fin_run(bag, names=FinTopicNames(offset_cmd=FIN_INPUT_TOPIC)))
        return ClosedLoopResponse(*cols.T, commands_sent=self.link.sent, commands_dropped=self.link.dropped, bag=bag,
                                  command_delays=delays)

def check_alive(p: subprocess.Popen[bytes] | None, what: str) -> None:
    """Raise :class:`ClosedLoopError` with the tail of its stderr if the process ``p`` (the ``what``, for the
    message) has exited."""
    if p is not None and p.poll() is not None:
        err = p.stderr.read().decode(errors="replace")[-2000:] if p.stderr else ""
        raise ClosedLoopError(f"the {what} process exited with code {p.returncode}:\n{err}")
