"""Closed loop through ROS 2: the sim node (in-process or the installed executable) on an isolated domain,
a controller (callable law, rclpy node, or external process), profiles, disturbances, delay and drops.

Every controller command reaches the fin through the harness, which applies the :class:`CommandLink`
(delay, drops) in sim time: a callable law is called by the harness; a node or a process publishes on
``/fin/offset_cmd`` as usual and the harness relays to the sim's own input topic. In lockstep mode each
relayed command advances the sim by one period (``time.lockstep_period``), so the loop is
deterministic; a dropped command still steps the sim, with the held offset. The sim starts last and
publishes its t = 0 state once the harness (and the controller) subscribe: that state starts the loop.
Kicks after t = 0 go to the sim's disturbance topic at the state of their time; in lockstep the sim
answers with the kicked state at that same time, which is the one the controller answers.
"""

from __future__ import annotations

import os
import subprocess
import threading
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from flutter_ros.fin.simulation import initial_rates_with_jumps
from flutter_ros.model.config import FinConfig
from flutter_ros.testing.loop import FIN_INPUT_TOPIC, STATE_DEPTH, HarnessLoop, spin_until_finished
from flutter_ros.testing.options import ClosedLoopError, Controller, ExternalController, NodeController, SimOptions
from flutter_ros.testing.processes import sim_command, stop_process
from flutter_ros.testing.profiles import Disturbance, Profile, initial_kick, rate_jumps
from flutter_ros.testing.response import ClosedLoopResponse

__all__ = ["ClosedLoopError", "ExternalController", "FinSim", "NodeController", "SimOptions"]


class FinSim:
    """Runs closed loops against the sim on one ROS domain; one bag per run under ``bag_folder``.

    Made by the ``fin_sim`` fixture; usable directly: ``FinSim(domain_id=101, bag_folder=tmp)``.

    Parameters
    ----------
    domain_id : int
        ROS_DOMAIN_ID of the runs (lease one with :func:`~flutter_ros.testing.domains.lease_domain`).
    bag_folder : Path
        Where each run's bag goes (``run1``, ``run2``, ... ; :attr:`bags` lists them).
    options : SimOptions, optional
        How the sim is started, for every run unless :meth:`run` is given others (default lockstep,
        in process, recorded).
    timeout : float
        Wall time allowed for the controller and the sim to come up, and for a run to make progress [s].
    """

    def __init__(self, domain_id: int, bag_folder: Path, options: SimOptions | None = None,
                 *, timeout: float = 20.0) -> None:
        self.domain_id = domain_id
        self.bag_folder = Path(bag_folder)
        self.options = options or SimOptions()
        self.timeout = timeout
        self.bags: list[Path] = []
        self._runs = 0

    # ---- public ----
    def run(self, controller: Controller, *, speed: Profile | float, duration: float,
            offset: Profile | float | None = None, disturbances: Sequence[Disturbance] = (),
            delay: float = 0.0, drop_rate: float = 0.0, seed: int = 0,
            options: SimOptions | None = None) -> ClosedLoopResponse:
        """One closed-loop run of ``duration`` [s] sim time; returns the sampled response.

        Raises :class:`ClosedLoopError` if the sim or the controller does not come up, or the loop
        stalls, within the ``timeout``.

        Parameters
        ----------
        controller : callable, NodeController, ExternalController or None
            A law ``f(FinMeasurement) -> offset [rad]`` called by the harness; a node (spun here)
            or a process publishing on ``/fin/offset_cmd``; None: only the ``offset`` profile.
        speed : Profile or float
            Flight speed [m/s] against sim time (set through the ``flight.speed`` parameter).
        offset : Profile or float, optional
            Offset [rad] with no controller, or added to a callable law's output.
        disturbances : sequence
            :class:`BetaKick` and :class:`PitchImpulse`: at t = 0 they set the initial conditions, later
            they go to the sim's disturbance topic at the state of their time (exact in lockstep; in
            sim-time mode when the harness sees that state).
        delay, drop_rate, seed
            Injected between controller and fin (:class:`CommandLink`), in sim time.
        duration : float
            Sim time run [s] (from the sim's t = 0 state).
        options : SimOptions, optional
            This run's options instead of the harness's.
        """
        opts = options or self.options
        self._runs += 1
        run_name = f"run{self._runs}"
        relayed = isinstance(controller, (NodeController, ExternalController))
        params = self._sim_parameters(opts, speed, offset, disturbances, run_name, state_readers=2 if relayed else 1)
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=self.domain_id)
        executor = SingleThreadedExecutor(context=ctx)
        process: subprocess.Popen[bytes] | None = None
        ext: subprocess.Popen[bytes] | None = None
        sim_node = None
        controller_node: Node | None = None
        loop: HarnessLoop | None = None
        try:
            loop = HarnessLoop(ctx, opts, controller, speed, offset, rate_jumps(disturbances), delay, drop_rate, seed,
                               duration)
            executor.add_node(loop.node)
            spinner = threading.Thread(target=spin_until_finished, args=(executor, loop), daemon=True)
            spinner.start()
            try:
                # the controller first and the sim last, so the sim's t = 0 state finds everyone subscribed
                if isinstance(controller, NodeController):
                    controller_node = controller.make(ctx)
                    executor.add_node(controller_node)
                elif isinstance(controller, ExternalController):
                    ext = self._spawn(list(controller.argv), controller.env)
                if relayed:
                    loop.wait_for_controller(self.timeout, ext)
                if opts.launch == "in_process":
                    from flutter_ros.ros.sim_node import FinSimNode

                    overrides = [Parameter(k, value=v) for k, v in params.items()]
                    sim_node = FinSimNode(context=ctx, parameter_overrides=overrides)
                    executor.add_node(sim_node)
                else:
                    process = self._spawn(sim_command() + ["--ros-args", "--log-level", "warn"]
                                          + [a for k, v in params.items() for a in ("-p", f"{k}:={_ros_arg(v)}")])
                loop.wait_ready(self.timeout, process)
                loop.start()
                loop.wait_done(self.timeout, process, ext)
            finally:
                loop.stop()
                spinner.join()  # nothing is destroyed while it spins (rclpy fails on that)
                if ext is not None:
                    stop_process(ext)
        finally:
            if controller_node is not None:
                executor.remove_node(controller_node)
                controller_node.destroy_node()
            if sim_node is not None:
                sim_node.close()
                sim_node.destroy_node()
            if loop is not None:
                loop.node.destroy_node()
            executor.shutdown()
            rclpy.try_shutdown(context=ctx)
            if process is not None:
                stop_process(process)
        bag = self.bag_folder / run_name if opts.record else None
        if bag is not None:
            self.bags.append(bag)
        return loop.response(bag)

    # ---- helpers ----
    def _sim_parameters(self, opts: SimOptions, speed: Profile | float, offset: Profile | float | None,
                        disturbances: Sequence[Disturbance], run_name: str, state_readers: int) -> dict[str, Any]:
        speed_p = speed if isinstance(speed, Profile) else Profile.hold(speed)
        offset0 = offset(0.0) if isinstance(offset, Profile) else float(offset or 0.0)
        params: dict[str, Any] = {
            "time.mode": opts.mode,
            "time.lockstep_period": opts.period,
            "time.lockstep_wait_matching_subscriptions": state_readers,
            "time.physics_rate": 1.0 / opts.period,
            "time.publish_rate": 1.0 / opts.period,
            "time.real_time_factor": opts.real_time_factor,
            "qos.state.reliability": "reliable" if opts.mode == "lockstep" else "best_effort",
            "qos.state.depth": STATE_DEPTH,
            "topics.offset_cmd": FIN_INPUT_TOPIC,
            "flight.speed": float(speed_p(0.0)),
            "freeplay.offset": offset0,
            "record.enabled": opts.record,
            "record.folder": str(self.bag_folder),
            "record.run_name": run_name,
        }
        params.update(opts.parameters)
        beta0, alpha_rate0, beta_rate0 = initial_kick(disturbances)
        if beta0 is not None:
            params["initial.beta"] = float(beta0)
        if alpha_rate0 or beta_rate0:
            # kicks at t = 0 add to the configured initial rates (the SI adapter converts them)
            model_fields = FinConfig().to_flat_dict()
            config = FinConfig.from_flat_dict({k: v for k, v in params.items() if k in model_fields})
            params["initial.alpha_dot"], params["initial.beta_dot"] = initial_rates_with_jumps(
                config, alpha_rate0, beta_rate0)
        return params

    def _spawn(self, argv: list[str], env: Mapping[str, str] | None = None) -> subprocess.Popen[bytes]:
        full_env = dict(os.environ, ROS_DOMAIN_ID=str(self.domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                        OPENBLAS_NUM_THREADS="1")
        full_env.update(env or {})
        return subprocess.Popen(argv, env=full_env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)

def _ros_arg(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)
