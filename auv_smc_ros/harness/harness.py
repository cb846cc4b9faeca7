"""
The Harness: the nodes of one vehicle in one process, from set-up to shutdown.

It validates the run's options, builds the nodes in a context of their own
(:mod:`~auv_smc_ros.harness.build`), steps the closed loop (:mod:`~auv_smc_ros.harness.
stepping`), restarts a node on request, and returns what the monitor saw
(:mod:`~auv_smc_ros.harness.report`).
"""

import os
from typing import Dict, List, Optional

from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.model.sixdof import horizontal_state, PlantKind
from auv_smc_ros.core.resources import check_memory
from auv_smc_ros.core.runlog import METADATA_NAME
from auv_smc_ros.core.scenario import Scenario
from auv_smc_ros.core.scenario.depth import mission_depths
from auv_smc_ros.harness.build import (bag_metadata, bring_up, make_executor, node_classes,
                                       NodeWiring, tear_down)
from auv_smc_ros.harness.launch_settings import settings_from_launch
from auv_smc_ros.harness.monitor import (Monitor, MONITORED, MONITORED_NAVIGATION,
                                         NAVIGATION_TOPICS, RECORDED_TOPICS)
from auv_smc_ros.harness.options import (checked_namespace, checked_real_time_factor,
                                         ExecutorKind, HARNESS_SAMPLE_BYTES, HarnessError, Mode)
from auv_smc_ros.harness.report import (allocator_metrics, final_metrics, HarnessResult,
                                        latency_metrics, monitored_run, sample_metrics)
from auv_smc_ros.harness.stepping import (mission_complete, spin_for, spin_until,
                                          step_until_stopped)
from auv_smc_ros.launch_file import LaunchDescription, node_parameters_from_launch
from auv_smc_ros.nodes.allocator import AllocatorNode
from auv_smc_ros.nodes.environment import dds_defaults
from auv_smc_ros.nodes.frames import frames_for, namespace_prefix
from auv_smc_ros.nodes.recorder import Recorder
from auv_smc_ros.nodes.scenario_params import CLOCK_PERIOD, node_parameters
from auv_smc_ros.nodes.simulator import SimulatorNode
import numpy as np
import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.context import Context
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node


class Harness:
    """
    Context manager that starts the nodes of one vehicle and always shuts them down.

    Parameters
    ----------
    scenario : Scenario
        Mission, controller gains, plant, timing (``control_period`` is the odometry and
        command period), disturbance and uncertainty.
    mode : str or Mode
        ``lockstep`` (default) or ``realtime``.
    namespace : str
        ROS namespace of the vehicle's nodes and topics (e.g. ``/auv1``).
    bag : str, optional
        Record the vehicle's topics into this MCAP file.
    executor : str or ExecutorKind
        ``events`` (default) or ``single``.
    stop_when_complete : bool
        Stop before ``duration`` once the vehicle has settled on the final ball (or the
        supervisor has declared the goal failed: the vehicle holds).
    private_clock : bool
        Remap ``/clock`` into the namespace, so several vehicles in one process each keep
        their own sim time.
    real_time_factor : float
        Realtime mode: simulated seconds per wall second.
    domain_id : int, optional
        ROS domain of the context (default: ``ROS_DOMAIN_ID``).
    record_topics : sequence of str, optional
        Topics to record (default :data:`RECORDED_TOPICS`).
    start_timeout_s, stall_timeout_s : float
        Wall-clock limits for discovery and for a step without progress.
    overwrite : bool
        Replace an existing bag file (otherwise an existing file is an error).
    send_mission : bool
        Give the supervisor the scenario's way-points at start-up (otherwise it starts idle
        and waits for a goal by topic or service).
    controller_overrides : dict, optional
        Extra controller parameters, set after the scenario's (which include its actuator
        limits as ``max_surge_force`` and ``max_yaw_torque``).
    launch : LaunchDescription, optional
        A launch file (:func:`~auv_smc_ros.launch_file.load_launch`): its simulator,
        supervisor and controller nodes get the file's namespaces (under ``namespace``), names,
        remaps and parameters (files, then ``<param>``; over the scenario's, except the
        harness's own stepping: :data:`~auv_smc_ros.launch_file.HARNESS_PARAMETERS`); a node
        the file lacks is started as without it. The remaps must close the loop.
    managed : bool
        Run the controller and the supervisor as lifecycle nodes
        (:mod:`~auv_smc_ros.nodes.lifecycle`): they come up unconfigured, publishing nothing,
        and the harness takes them through configure and activate (as Nav2's lifecycle
        manager does) before the run and after a :meth:`restart`.
    keep_samples : bool
        Keep every odometry, command and plan message for the result's arrays and metrics
        (default). ``False`` (soak runs: constant memory) keeps only counts and the last
        message: the result's arrays are empty, ``metrics`` holds the run's figures and the
        final state only, and the simulator's latency list is not kept.
    frame_convention : str
        ``ned`` (default) or ``enu``: the nodes' frames (REP-105 ENU/FLU with ``enu``); the
        result's arrays are in the core's NED/FRD either way.
    epoch_ns : int
        Added to the recorder's log times [ns]: sim time starts at 0 (1970 in Foxglove), an
        epoch such as the wall clock at start (``mission --epoch now``) gives the bag a real
        date. The message stamps stay sim time; the epoch is in the bag's metadata.

    """

    def __init__(self, scenario: Scenario, mode='lockstep', namespace: str = '',
                 bag: Optional[str] = None, executor='events', stop_when_complete: bool = True,
                 private_clock: bool = False, real_time_factor: float = 1.0,
                 domain_id: Optional[int] = None, record_topics=None,
                 start_timeout_s: float = 15.0, stall_timeout_s: float = 10.0,
                 overwrite: bool = False, send_mission: bool = True,
                 controller_overrides: Optional[Dict[str, object]] = None,
                 keep_samples: bool = True,
                 launch: Optional[LaunchDescription] = None, frame_convention='ned',
                 epoch_ns: int = 0, managed: bool = False) -> None:
        # A launch file's nodes may set the frames and the mission: the harness follows them.
        scenario, frame_convention = settings_from_launch(scenario, launch,
                                                          checked_namespace(namespace),
                                                          frame_convention)
        self.scenario = scenario
        self.sixdof = scenario.plant_kind is PlantKind.SIX_DOF
        self.frames = frames_for(frame_convention)
        self.epoch_ns = int(epoch_ns)
        if self.epoch_ns < 0:
            raise HarnessError(f'epoch_ns must be >= 0, got {epoch_ns!r}')
        self.mode = Mode(mode.value if isinstance(mode, Mode) else mode)
        self.namespace = checked_namespace(namespace)
        self.real_time_factor = checked_real_time_factor(real_time_factor)
        if keep_samples:
            check_memory(f'a run of duration {scenario.duration:g} s at control_period '
                         f'{scenario.control_period:g} s (the harness keeps every sample)',
                         scenario.duration / scenario.control_period + 1,
                         HARNESS_SAMPLE_BYTES)
        self.bag = None if bag is None else str(bag)
        self.executor_kind = ExecutorKind(executor.value if isinstance(executor, ExecutorKind)
                                          else executor)
        self.stop_when_complete = stop_when_complete
        self.private_clock = private_clock
        self.domain_id = domain_id
        self.record_topics = tuple(RECORDED_TOPICS if record_topics is None else record_topics)
        self.start_timeout_s = start_timeout_s
        self.stall_timeout_s = stall_timeout_s
        self.overwrite = overwrite
        self.send_mission = send_mission
        self.navigation = scenario.navigation.active
        if record_topics is None and self.navigation:
            self.record_topics += NAVIGATION_TOPICS
        if record_topics is None and self.sixdof and scenario.remus is not None:
            self.record_topics += ('actuator_cmd',)   # the stern planes of depth.png
        self.controller_overrides = dict(controller_overrides or {})
        self.keep_samples = bool(keep_samples)
        self.launch = launch
        self.managed = bool(managed)
        self._classes = node_classes(self.managed)
        self._wiring = NodeWiring(namespace, private_clock, launch)
        self.node_params: Dict[str, Dict[str, object]] = {}
        self.context: Optional[Context] = None
        self.executor = None
        self.nodes: List[Node] = []
        self.recorder = None
        self._started = False
        self._wall = 0.0

    # -- set-up ----------------------------------------------------------------------------
    def _node_kwargs(self, overrides: Dict[str, object], sim_time: bool = True,
                     role: Optional[str] = None) -> dict:
        return self._wiring.kwargs(self.context, overrides, sim_time, role)

    def __enter__(self) -> 'Harness':
        """Create the context, the nodes, the executor and the recorder."""
        dds_defaults()
        scenario = self.scenario
        if scenario.remus is not None and self.frames.enu:
            raise HarnessError('actuators: remus through the nodes runs in the ned frame '
                               'convention only (the allocator reads NED/FRD odometry)')
        if scenario.remus is not None and scenario.navigation.active:
            raise HarnessError('actuators: remus with a navigation model is not supported '
                               'through the nodes (the allocator pairs each command with the '
                               'odometry of its stamp); run it offline with simulate')
        self.context = Context()
        # No process arguments: the harness configures its nodes itself (and `mission
        # --launch-arg NAME:=VALUE` is not a ROS remap rule).
        init_kwargs = {'context': self.context, 'args': []}
        if self.domain_id is not None:
            init_kwargs['domain_id'] = int(self.domain_id)
        rclpy.init(**init_kwargs)
        try:
            self._create_nodes(scenario)
        except (InvalidParameterTypeException, InvalidParameterValueException, RCLError,
                ValueError) as error:
            # A scenario value that a node's declared range or validator refuses (a seed beyond
            # int32, a period outside the simulator's range): one line, not a bug.
            self.__exit__(None, None, None)
            if isinstance(error, ConfigError):
                raise
            raise ConfigError(f'the nodes refuse this run: {str(error).splitlines()[0]}') \
                from None
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def _create_nodes(self, scenario: Scenario) -> None:
        """Create the vehicle's nodes, the monitor, the recorder and the executor."""
        self.node_params = node_parameters(scenario, self.mode.value,
                                           real_time_factor=self.real_time_factor,
                                           send_mission=self.send_mission,
                                           clock_period=CLOCK_PERIOD,
                                           namespace=self.namespace,
                                           frame_convention=self.frames.convention.value)
        # One vehicle, one frame prefix (its nodes may sit in sub-namespaces of a launch file).
        prefix = namespace_prefix(self._wiring.own_namespace)
        for role, params in self.node_params.items():
            params['frame_prefix'] = prefix
            params.update(node_parameters_from_launch(
                self.launch and self.launch.node(role), self.namespace, role))
        controller_params = self.node_params['controller']
        controller_params.update(self.controller_overrides)
        self.simulator = SimulatorNode(**self._node_kwargs(self.node_params['simulator'],
                                                           sim_time=False, role='simulator'))
        self.supervisor = self._classes['supervisor'](
            **self._node_kwargs(self.node_params['supervisor'], role='supervisor'))
        self.controller = self._classes['controller'](
            **self._wiring.controller_kwargs(self.context, self.node_params))
        for node in (self.supervisor, self.controller):
            bring_up(node, self.managed)
        self.allocator = None
        if scenario.remus is not None:
            # wrench_cmd -> allocator -> actuator_cmd -> simulator (core.actuators inverted).
            self.allocator = AllocatorNode(**self._node_kwargs(self.node_params['allocator'],
                                                               role='allocator'))
        if self.launch is not None:
            # The monitor and the recorder listen where the (remapped) nodes talk.
            sim = self.simulator
            topics = {'odom': sim.odom_pub, 'wrench_cmd': self.controller.wrench_pub,
                      'plan': self.supervisor.plan_pub}
            if self.navigation:
                topics.update({'odom/truth': sim.truth_pub, 'control_tick': sim.tick_pub})
            self._wiring.follow_topics(topics)
        monitored = MONITORED_NAVIGATION if self.navigation else MONITORED
        self._monitored = monitored
        tap = self.bag is not None and set(monitored) <= set(self.record_topics)
        self._tapped = tap
        self.monitor = Monitor(keep=self.keep_samples, subscribe=not tap,
                               navigation=self.navigation,
                               **self._node_kwargs({}, sim_time=False))
        self.nodes = [self.simulator, self.supervisor, self.controller, self.monitor]
        if self.allocator is not None:
            self.nodes.append(self.allocator)
        if self.bag is not None:
            self._create_recorder(scenario, controller_params, tap)
        self.executor = make_executor(self.executor_kind, self.context)
        for node in self.nodes:
            self.executor.add_node(node)

    def _create_recorder(self, scenario: Scenario, controller_params: Dict[str, object],
                         tap: bool) -> None:
        """Create the recorder of the bag (a tap for the monitor with ``tap``)."""
        if self.overwrite and os.path.isfile(self.bag):
            os.remove(self.bag)
        # Log times are the simulator's sim time (what /clock carries), read in-process.
        recorder_node = Node('recorder', **self._node_kwargs({}, sim_time=False))
        self.nodes.append(recorder_node)
        simulator = self.simulator
        self.recorder = Recorder(
            recorder_node, self.bag, list(self.record_topics),
            message_info=self.executor_kind is not ExecutorKind.EVENTS,
            clock_ns=lambda: simulator.stamp_ns + self.epoch_ns,
            on_message=self.monitor.take if tap else None)
        self.recorder.add_metadata(METADATA_NAME, bag_metadata(
            scenario, controller_params, self.mode.value, self.epoch_ns,
            self.frames.convention.value))

    def __exit__(self, exc_type, exc, traceback) -> None:
        """Close the bag, destroy the nodes and shut the context down, whatever happened."""
        tear_down(self)

    def restart(self, name: str, handover: bool = False) -> Node:
        """
        Replace the ``controller`` or ``supervisor`` node by a new one with the same parameters.

        ``handover=False`` destroys the old node first (a crash and respawn);
        ``handover=True`` starts the new one first and destroys the old one once the new one
        has discovered the graph (a hot standby taking over: the old node's transient-local
        publications are still on offer while the new one starts). Call between runs.
        """
        classes = self._classes
        if name not in classes:
            raise HarnessError(f'restart: name must be one of {sorted(classes)}, got {name!r}')
        old = getattr(self, name)

        output = old.plan_pub if name == 'supervisor' else old.wrench_pub
        topic = output.topic_name

        def destroy() -> None:
            self.executor.remove_node(old)
            self.nodes.remove(old)
            old.destroy_node()
        if not handover:
            destroy()
            # A crashed process can no longer serve its transient-local data; here the old
            # writer may outlive destroy_node() for a moment (rclpy destroys handles once no
            # wait set uses them), so wait until the graph no longer lists it.
            self._spin_until(lambda: self.simulator.count_publishers(topic) == 0,
                             self.start_timeout_s, f'the old {name} to leave the graph')
        new = classes[name](**(self._wiring.controller_kwargs(self.context, self.node_params)
                               if name == 'controller'
                               else self._node_kwargs(self.node_params[name], role=name)))
        bring_up(new, self.managed)
        self.executor.add_node(new)
        self.nodes.append(new)
        setattr(self, name, new)
        if handover:
            ready = (lambda: new.plan_pub.get_subscription_count() > 0) \
                if name == 'supervisor' else (lambda: new.wrench_pub.get_subscription_count() > 0)
            self._spin_until(ready, self.start_timeout_s, f'the new {name} to discover peers')
            self.spin_for(0.3)
            destroy()
        return new

    # -- running ---------------------------------------------------------------------------
    def _spin_until(self, condition, timeout_s: float, what: str) -> None:
        spin_until(self.executor, condition, timeout_s, what)

    def _graph_ready(self) -> bool:
        """Tell whether every node has discovered the subscribers of its outputs."""
        sim, ctl, sup = self.simulator, self.controller, self.supervisor
        monitor = 0 if self._tapped else 1

        def recorded(topic: str) -> int:
            return int(self.recorder is not None and topic in self.record_topics)
        allocator = self.allocator is not None
        if sim.odom_pub.get_subscription_count() < 2 + allocator + monitor + recorded('odom'):
            return False
        if ctl.wrench_pub.get_subscription_count() < 1 + monitor + recorded('wrench_cmd'):
            return False
        if allocator and self.allocator.actuator_pub.get_subscription_count() < \
                1 + recorded('actuator_cmd'):
            return False
        if sup.plan_pub.get_subscription_count() < 1 + monitor + recorded('plan'):
            return False
        if self.navigation:
            if sim.truth_pub.get_subscription_count() < monitor + recorded('odom/truth'):
                return False
            if sim.tick_pub.get_subscription_count() < 1 + monitor + recorded('control_tick'):
                return False
        if self.recorder is not None:
            wanted = [self.recorder.resolve_topic_name(t) for t in self.record_topics
                      if t in self._monitored]
            if not set(wanted) <= set(self.recorder.subscribed_topics):
                return False
        return True

    def run(self, until_s: Optional[float] = None) -> HarnessResult:
        """
        Run the closed loop and return everything measured so far.

        Parameters
        ----------
        until_s : float, optional
            Pause once sim time reaches this [s]; a later ``run()`` continues from there (goals
            and service calls can be sent in between). Default: the scenario's duration, or
            earlier when the mission is complete.

        """
        if self.executor is None:
            raise HarnessError('use the harness as a context manager: with Harness(...) as h')
        sim = self.simulator
        if sim.finished:
            return self._result(self._wall, sim.step_index)
        if not self._started:
            self._spin_until(self._graph_ready, self.start_timeout_s, 'the nodes to discover '
                             'each other')
            self._started = True

        def hook(node: SimulatorNode) -> None:
            if not self.keep_samples:
                node.latencies_s.clear()
            if self.stop_when_complete and mission_complete(
                    node, self.supervisor, self.scenario.controller.dp.steerage_speed > 0.0):
                node.stop(finished=True)
            elif until_s is not None and node.t >= until_s - 1e-12:
                node.stop()
        sim.set_step_callback(hook)
        self._wall += step_until_stopped(self.executor, sim,
                                         0.5 if self.mode is Mode.LOCKSTEP else 0.05,
                                         self.stall_timeout_s)
        # Collect the answer to the last odometry, and everything still in flight.
        final_stamp = sim.stamp_ns
        self._spin_until(lambda: self.monitor.has_wrench(final_stamp)
                         and self.monitor.recorded_all(self.recorder, self.record_topics), 5.0,
                         'the last command')
        if self.recorder is not None and self.recorder.error is not None:
            raise HarnessError(f'recording failed: {self.recorder.error}')
        return self._result(self._wall, sim.step_index)

    def spin_for(self, seconds: float) -> None:
        """Spin the executor for ``seconds`` of wall time (services, goals) without stepping."""
        spin_for(self.executor, seconds)

    def spin_until_future(self, future, timeout_s: float = 5.0):
        """Spin until an rclpy future (a service call) completes; return its result."""
        self._spin_until(future.done, timeout_s, 'a service response')
        return future.result()

    # -- the result ------------------------------------------------------------------------
    def _run_figures(self, wall: float, steps: int) -> Dict[str, object]:
        return {'scenario': self.scenario.name, 'mode': self.mode.value,
                'executor': self.executor_kind.value, 'wall_time_s': wall,
                'steps_per_second': steps / wall if wall > 0 else None}

    def _result(self, wall: float, steps: int) -> HarnessResult:
        if not self.keep_samples:
            return self._counts_result(wall, steps)
        run = monitored_run(self.monitor, self.frames, self.navigation, self.sixdof)
        # The mission in force at the end (goals may have replaced the scenario's).
        mission = self.supervisor.mission or self.scenario.mission
        sixdof = None
        if self.sixdof:   # the mission's depths: the supervisor's (or the scenario's)
            sixdof = (self.scenario, self.supervisor.depths if self.supervisor.mission
                      else mission_depths(self.scenario))
        t, sigma, metrics = sample_metrics(run, mission, self.scenario.control_period,
                                           self.supervisor.goal_failed_ns,
                                           self.supervisor.events, self._run_figures(wall, steps),
                                           sixdof)
        if self.allocator is not None:
            metrics.update(self.allocator_metrics())
        latencies = list(self.simulator.latencies_s)
        if self.mode is Mode.REALTIME and latencies:
            metrics.update(latency_metrics(latencies, self.simulator.missed_periods))
        counts = {}
        if self.recorder is not None:
            counts = dict(self.recorder.counts)
        return HarnessResult(t=t, state=run.state, tau=run.tau, sigma=sigma, metrics=metrics,
                             wall_time_s=wall, steps=steps, latencies_s=latencies,
                             missed_periods=self.simulator.missed_periods, bag=self.bag,
                             counts=counts, received=dict(self.monitor.received))

    def allocator_metrics(self) -> Dict[str, object]:
        """Return the allocator's figures: how often it clipped, how much it delivered."""
        return allocator_metrics(self.allocator)

    def _horizontal_state(self) -> np.ndarray:
        """Return the simulator's state as ``[x, y, psi, u, v, r]`` (6-DOF: horizontal)."""
        state = self.simulator.state
        return horizontal_state(state) if self.sixdof else state

    def _counts_result(self, wall: float, steps: int) -> HarnessResult:
        """Return the result of a ``keep_samples=False`` run: counts and the final state."""
        mission = self.supervisor.mission or self.scenario.mission
        metrics = dict(self._run_figures(wall, steps), samples_kept=False,
                       **final_metrics(self._horizontal_state(), self.simulator.t, mission),
                       missed_periods=int(self.simulator.missed_periods))
        empty = np.zeros((0,))
        return HarnessResult(
            t=empty, state=np.zeros((0, 6)), tau=np.zeros((0, 2)),
            sigma=np.zeros((0,), dtype=np.int64), metrics=metrics, wall_time_s=wall,
            steps=steps, missed_periods=self.simulator.missed_periods, bag=self.bag,
            counts={} if self.recorder is None else dict(self.recorder.counts),
            received=dict(self.monitor.received))
