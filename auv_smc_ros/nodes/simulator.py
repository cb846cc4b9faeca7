"""
Vehicle simulator node: the REMUS 100 plant (1)-(2) integrated with RK4, publishing odometry.

Two modes (ARCHITECTURE.md, "Time"):

* ``lockstep``: odometry for t_k goes out, and the plant integrates to t_k+1 only when the
  command stamped t_k has arrived (zero-order hold over the step). Deterministic: the trajectory
  equals the offline :func:`auv_smc_ros.core.simulation.simulate.simulate` of the same scenario.
* ``realtime``: a steady-clock timer steps the plant every ``step_period / real_time_factor``
  seconds with the latest command; command latency and missed periods are measured. A command
  that arrives after its step is applied from the next step when it is newer than the one in
  force and answers a state at most ``max_command_age`` old (else stale: dropped); no new
  command for ``command_timeout`` zeroes the one held; periods the process cannot serve are
  dropped, never made up by a longer step (``dropped_time``). /diagnostics carries the command
  age (p99, max), ``late_commands``, ``command_timeouts`` (issue 23).

With ``publish_clock`` the node is the ``/clock`` source (the other nodes use ``use_sim_time``).
``~/reset`` puts the vehicle back to ``initial_state`` (sim time keeps running forward).

Currents (:mod:`auv_smc_ros.core.model.currents`): the ``current`` parameter ([speed m/s, direction
it flows towards deg], [] for none) with ``current_model`` (``physical``: the hydrodynamics on the
water-relative velocity; ``paper``: Remark 6's added acceleration) and an optional Gauss-Markov
variation (``current_variation.*``). The current can be changed at run time by setting the
parameter or by a geometry_msgs/TwistStamped on ``set_current`` (twist.linear.x north, .y east
[m/s] in the earth frame ``frame_id``; a vector that is not finite, has a vertical component,
is faster than MAX_CURRENT_SPEED or is in another frame is refused with an error naming the
field and the value, and the last good current stays). It takes effect from the next step.
The odometry twist is the ground velocity (what a DVL bottom-track / INS gives); with
``publish_current`` the true current at each odometry stamp goes out on ``true_current``
(TwistStamped, earth frame).

Navigation (``navigation.*`` parameters, :mod:`auv_smc_ros.core.estimation.navigation`): when the
model is active, ``odom`` carries the navigation solution (noisy, at its own rate, delayed, with
lost samples; each message stamped with its sample's time), ``odom/truth`` the true state at every
step, and ``control_tick`` (sensor_msgs/TimeReference) the control instant t_k at every step:
``header.stamp`` = t_k, ``time_ref`` = the stamp of the newest ``odom`` published so far
(``source`` 'odom'; 'none' before the first), so that a controller answering ticks knows which
odometry it must have seen. The command for t_k is stamped t_k. Inactive (the default), ``odom``
is the true state, and no truth or tick is published.

The 6-DOF plant (``plant: 6dof``, ``depth``: :mod:`~auv_smc_ros.nodes.sixdof_params`): the REMUS
100 of :mod:`~auv_smc_ros.core.model.sixdof` (its vehicle drawn within ``uncertainty`` from
``seed``) starts at ``depth.initial_depth``, level; ``odom`` carries z, roll, pitch and all six
velocities (:mod:`~auv_smc_ros.nodes.sixdof_conversions`); ideal actuators take tau_u, tau_q,
tau_r from ``wrench_cmd``'s force.x, torque.y, torque.z, ``actuators: remus`` the propeller,
rudder and stern-plane set-points on ``actuator_cmd`` (joints ``propeller_joint``,
``rudder_joint``, ``stern_joint``). A step beyond :func:`~auv_smc_ros.core.bounds.
check_sixdof_state` is refused as on the 3-DOF plant. Not with the navigation model, the
paper's disturbance cases or its current model.

Faults (README, "Faults and bad input"): a non-finite ``wrench_cmd`` is refused (the previous
command held); a finite one beyond the vehicle's default bound
(:func:`~auv_smc_ros.core.bounds.command_bound` of the true vehicle) is clipped to it, as an
actuator saturates; a step whose result would not be finite or leave the valid state range
(:func:`~auv_smc_ros.core.simulation.simulate.checked_plant_step`) keeps the last good state and
zeroes the command, with an error: the node never publishes a non-finite or absurd state. A change
of ``step_period`` at run time keeps sim time continuous (the stamps go on from the current time
with the new period).

The parameters and their validation are in :mod:`auv_smc_ros.nodes.simulator_params`.
"""

import time
from typing import Any, Callable, List, Optional

from auv_smc_ros.core.estimation.navigation import NavigationModel
from auv_smc_ros.core.model.actuators import ActuatorKind
from auv_smc_ros.core.model.currents import check_earth_vector, earth_components, polar
from auv_smc_ros.core.simulation.simulate import checked_actuated_step, checked_plant_step
from auv_smc_ros.core.simulation.sixdof_step import (checked_sixdof_actuated_step,
                                                     checked_sixdof_step)
from auv_smc_ros.nodes import diagnostics, qos
from auv_smc_ros.nodes.actuator_io import actuator_message, actuator_values
from auv_smc_ros.nodes.boundary import Boundary
from auv_smc_ros.nodes.common import run_node, ThrottledLog
from auv_smc_ros.nodes.conversions import (ns_to_time, state_to_odometry, time_to_ns,
                                           wrench_to_tau)
from auv_smc_ros.nodes.deadlines import CommandIntake
from auv_smc_ros.nodes.params import ParameterSet
from auv_smc_ros.nodes.simulator_params import (LOCKSTEP, REALTIME, simulator_specs,
                                                SimulatorSettings)
from auv_smc_ros.nodes.simulator_status import simulator_status
from auv_smc_ros.nodes.sixdof_conversions import sixdof_to_odometry, wrench_to_sixdof_tau
from auv_smc_ros.nodes.tf import TfPublisher
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped, WrenchStamped
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState, TimeReference
from std_srvs.srv import Trigger


class SimulatorNode(Node):
    """
    The simulated vehicle (``ros2 run auv_smc_ros simulator``).

    Besides its topics, services and parameters, an in-process driver (the harness) may read
    ``state`` (``[x, y, psi, u, v, r]``; the 12-state on the 6-DOF plant), ``t`` [s],
    ``stamp_ns``, ``step_index``, ``running``, ``finished``, ``latencies_s`` and
    ``missed_periods``, and steer the stepping with :meth:`start`, :meth:`stop` and
    :meth:`set_step_callback` (the lockstep hook: called after every step, on the executor's
    thread, before the next odometry is answered).
    """

    def __init__(self, **kwargs) -> None:
        super().__init__('simulator', **kwargs)
        self.params = ParameterSet(self, simulator_specs(), SimulatorSettings,
                                   self.on_parameters)
        settings = self.settings
        self.state = settings.initial_state.copy()
        self.step_index = 0
        # Sim time is base + (step_index - base_index) * period of the period in force: a new
        # step_period at run time goes on from the current time (see on_parameters).
        self._base_index, self._base_ns, self._base_t = 0, 0, 0.0
        self._period_ns, self._period_s = settings.step_ns, settings.step_period
        # plant 6dof: the 12-state, tau (tau_u, tau_q, tau_r), and the stern planes' angle too.
        self.sixdof = settings.sixdof
        self.tau = np.zeros(2 if self.sixdof is None else 3)
        # actuators: remus: the actual propeller speed [rpm] and rudder angle [rad], and the
        # set-points held over the step.
        self.actuator_state = np.zeros(len(settings.joint_names))
        self.setpoint = np.zeros(len(settings.joint_names))
        self.refused_actuator_commands = 0
        self.clipped_wrenches = 0
        self.refused_wrenches = 0
        self.plant_faults = 0
        #: Real time: timer periods the executor could not serve (the step was skipped: sim
        #: time fell behind real time), and the ratio of sim time to real time since the start.
        self.skipped_periods = 0
        self.real_time_ratio = 1.0
        self._rt_origin: Optional[tuple] = None   # (monotonic s, step index) at start
        self._report = diagnostics.ReportSchedule()
        self._reported = (0, 0, 0, 0)
        self._log = ThrottledLog(self.get_logger())
        self._slow_log = ThrottledLog(self.get_logger(), 10.0)
        self.running = False
        self.finished = False
        self.stale_commands = 0
        self.missed_periods = 0
        #: Real time: the commands taken (on time or late), their ages and latencies, the
        #: command timeout; the sim time dropped behind the wall clock [s].
        self.intake = CommandIntake()
        self.latencies_s = self.intake.latencies_s
        self.dropped_time = 0.0
        self.step_hook: Optional[Callable[['SimulatorNode'], None]] = None
        self._published_wall: Optional[float] = None
        self._answered = True
        self._timer = None
        # Reused every step (publish() serialises at once): no per-step message building.
        self._odom_msg = Odometry()
        self._clock_msg = ClockMsg()
        self._next_clock_ns: Optional[int] = None
        self.boundary = Boundary(self, settings.frames)
        self.odom_pub = self.boundary.publisher(Odometry, 'odom', qos.STREAM)
        self.navigation: Optional[NavigationModel] = None
        self.truth_pub = self.tick_pub = None
        self._deliveries: List[Any] = []      # the odometry of the current step (resends)
        self._last_odom_ns: Optional[int] = None
        self.published_odometry = 0
        self.lost_odometry = 0
        if settings.navigation.active:
            self.navigation = NavigationModel(settings.navigation, settings.step_period,
                                              [settings.seed])
            self.truth_pub = self.boundary.publisher(Odometry, 'odom/truth', qos.STREAM)
            self.tick_pub = self.boundary.publisher(TimeReference, 'control_tick', qos.STREAM)
            self._truth_msg = Odometry()
            self._tick_msg = TimeReference()
            self._measure()
        self.clock_pub = self.boundary.publisher(ClockMsg, '/clock', qos.CLOCK) \
            if settings.publish_clock else None
        self.remus = settings.actuators is ActuatorKind.REMUS
        self._command_topic = 'actuator_cmd' if self.remus else 'wrench_cmd'
        if self.remus:
            self.boundary.subscription(JointState, 'actuator_cmd', self.on_actuator_cmd,
                                       qos.STREAM)
            self.actuator_state_pub = self.boundary.publisher(JointState, 'actuator_states',
                                                              qos.STREAM)
            self._actuator_msg = JointState()
        else:
            self.boundary.subscription(WrenchStamped, 'wrench_cmd', self.on_wrench, qos.STREAM)
        self.tf = TfPublisher(self.boundary, ns_to_time(0))   # publish_tf: the /tf edge
        self._tf_odom = Odometry()
        self._next_tf_ns: Optional[int] = None
        self.rejected_currents = 0
        self._current_msg = TwistStamped()
        self.current_pub = self.boundary.publisher(TwistStamped, 'true_current', qos.STREAM)
        self.boundary.subscription(TwistStamped, 'set_current', self.on_set_current, qos.STREAM)
        self.create_service(Trigger, '~/reset', self.on_reset)
        self.diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', qos.DIAGNOSTICS)
        self.get_logger().info(f'simulator ready ({settings.mode}, step {settings.step_period} s)')
        # Lockstep watchdog on the steady clock: start once a controller is there (autostart),
        # and send the current odometry again when its command is overdue (a restarted or late
        # controller then picks the run up where it stopped).
        self._watchdog = self.create_timer(0.5, self.on_watchdog,
                                           clock=Clock(clock_type=ClockType.STEADY_TIME))
        if settings.autostart and settings.mode == REALTIME:
            self.start()

    @property
    def settings(self) -> SimulatorSettings:
        """Return the current validated settings."""
        return self.params.config

    @property
    def stamp_ns(self) -> int:
        """Return the sim time of the current state [ns]."""
        return self.stamp_of_step(self.step_index)

    def stamp_of_step(self, step: int) -> int:
        """Return the sim time of step ``step`` [ns] in the time base in force."""
        return self._base_ns + (int(step) - self._base_index) * self._period_ns

    @property
    def t(self) -> float:
        """Return the sim time of the current state [s] (k * step_period, as offline)."""
        return self._base_t + (self.step_index - self._base_index) * self._period_s

    def on_parameters(self, settings: SimulatorSettings, changed: set) -> None:
        """Keep sim time continuous when ``step_period`` changes; retime the real-time timer."""
        if 'step_period' not in changed or settings.step_ns == self._period_ns:
            return
        self._base_ns, self._base_t = self.stamp_ns, self.t
        self._base_index = self.step_index
        self._period_ns, self._period_s = settings.step_ns, settings.step_period
        self.get_logger().info(f'step_period now {settings.step_period} s from t = '
                               f'{self._base_t:.6f} s')
        if self._timer is not None:
            self.destroy_timer(self._timer)
            self._timer = None
            if self.running and settings.mode == REALTIME:
                self._timer = self.create_timer(
                    settings.step_period / settings.real_time_factor, self.on_timer,
                    clock=Clock(clock_type=ClockType.STEADY_TIME))

    def start(self) -> None:
        """
        Start or resume stepping.

        Lockstep: publish the current odometry (again, after a pause); realtime: start the
        stepping timer.
        """
        if self.running or self.finished:
            return
        self.running = True
        settings = self.settings
        if settings.mode == REALTIME:
            period = settings.step_period / settings.real_time_factor
            self._rt_origin = (time.monotonic(), self.step_index)
            self.intake.started(self.stamp_ns)   # the command timeout counts from here
            if self._timer is None:
                self._timer = self.create_timer(period, self.on_timer,
                                                clock=Clock(clock_type=ClockType.STEADY_TIME))
            else:
                self._timer.reset()
        self.publish_state()

    def stop(self, finished: bool = False) -> None:
        """
        Stop stepping after the current step (``start`` resumes).

        With ``finished``, the run is over: ``start`` no longer resumes it (``~/reset`` may).
        """
        if finished:
            self.finished = True
        self.running = False

    def set_step_callback(self, callback: Optional[Callable[['SimulatorNode'], None]]) -> None:
        """Call ``callback(node)`` after every step (None: no callback)."""
        self.step_hook = callback

    def publish_state(self) -> None:
        """Publish /clock and the odometry of the current state."""
        settings = self.settings
        stamp = ns_to_time(self.stamp_ns)
        if self.clock_pub is not None and (self._next_clock_ns is None
                                           or self.stamp_ns >= self._next_clock_ns):
            self._next_clock_ns = self.stamp_ns + settings.clock_ns
            self._clock_msg.clock = stamp
            self.clock_pub.publish(self._clock_msg)
        # The true current first: a controller that takes it as its current input has the value
        # of this stamp when the odometry arrives (lockstep = offline with a truth input).
        if settings.publish_current:
            self.current_pub.publish(self.true_current_message(stamp))
        self._answered = False
        self._published_wall = time.perf_counter()
        self.intake.published(self.stamp_ns, self._published_wall)
        if self.remus:
            self.actuator_state_pub.publish(actuator_message(
                *self.actuator_state[:2], stamp, settings.joint_names, settings.child_frame_id,
                out=self._actuator_msg, stern=self.actuator_state[-1]))
        if self.navigation is None:
            self.odom_pub.publish(self._odometry(self.state, self.stamp_ns, self._odom_msg))
        else:
            self.publish_navigation(stamp)
        if settings.publish_tf and (self._next_tf_ns is None
                                    or self.stamp_ns >= self._next_tf_ns):
            self._next_tf_ns = self.stamp_ns + settings.tf_ns
            self.tf.publish(self._odometry(self.state, self.stamp_ns, self._tf_odom))

    def publish_navigation(self, stamp) -> None:
        """Publish the truth, the odometry delivered at this step and the control tick."""
        settings = self.settings
        self.truth_pub.publish(self._odometry(self.state, self.stamp_ns, self._truth_msg))
        for stamp_ns, z in self._deliveries:
            self.odom_pub.publish(self._odometry(z, stamp_ns, self._odom_msg))
        tick = self._tick_msg
        tick.header.stamp = stamp
        tick.header.frame_id = settings.frame_id
        if self._last_odom_ns is None:
            tick.source = 'none'
        else:
            tick.source = 'odom'
            tick.time_ref = ns_to_time(self._last_odom_ns)
        self.tick_pub.publish(tick)

    def _odometry(self, state, stamp_ns: int, out: Odometry) -> Odometry:
        """Return the Odometry of a NED/FRD ``state`` in the node's convention and frames."""
        settings = self.settings
        build = state_to_odometry if self.sixdof is None else sixdof_to_odometry
        if not settings.frames.enu:
            return build(state, stamp_ns, settings.frame_id, settings.child_frame_id, out=out)
        return self.boundary.odometry_out(build(state, stamp_ns, out=out))

    def _measure(self) -> None:
        """Take this step's odometry sample and collect the deliveries due (once per step)."""
        self._deliveries = []
        for sample in self.navigation.step(self.step_index, self.state[None, :]):
            if not sample.valid[0]:
                self.lost_odometry += 1
                continue
            stamp_ns = self.stamp_of_step(sample.stamp_step)
            self._deliveries.append((stamp_ns, sample.state[0]))
            self._last_odom_ns = stamp_ns
            self.published_odometry += 1

    def true_current(self) -> tuple:
        """Return the current ``(V_north, V_east)`` [m/s] at the current sim time."""
        settings = self.settings
        plant_current = settings.plant.current
        if plant_current is not None:
            v_north, v_east, _, _ = plant_current.velocity(self.t)
            return float(v_north), float(v_east)
        if settings.current is not None:   # the paper model: a constant current
            return earth_components(*settings.current)
        return 0.0, 0.0

    def true_current_message(self, stamp) -> TwistStamped:
        """Fill the reused ``true_current`` message for ``stamp``."""
        msg = self._current_msg
        msg.header.stamp = stamp
        msg.header.frame_id = self.settings.frame_id
        v_north, v_east = self.true_current()
        msg.twist.linear.x, msg.twist.linear.y, _ = self.boundary.vector_out(v_north, v_east, 0.0)
        return msg

    def on_set_current(self, msg: TwistStamped) -> None:
        """
        Set the current from an earth-frame vector (twist.linear.x north, .y east [m/s]).

        The vector goes through :func:`~auv_smc_ros.core.model.currents.check_earth_vector` and
        then through the ``current`` parameter (so ``ros2 param get`` shows it and the same
        validation applies); a refused one is logged with the reason, the last good current
        stays.
        """
        linear, angular = msg.twist.linear, msg.twist.angular
        x, y, z = self.boundary.vector_in(linear.x, linear.y, linear.z)   # to NED
        reason = check_earth_vector(x, y, z, msg.header.frame_id,
                                    self.settings.frame_id, where='twist.linear')
        if reason is None and (angular.x, angular.y, angular.z) != (0.0, 0.0, 0.0):
            reason = (f'twist.angular is {[angular.x, angular.y, angular.z]!r}: a current is '
                      'irrotational (angular must be 0)')
        if reason is None:
            speed, direction = polar(float(x), float(y))
            result = self.set_parameters([Parameter('current', value=[speed, direction])])[0]
            if result.successful:
                self.get_logger().info(f'current set to {speed:.3f} m/s towards '
                                       f'{direction:.1f} deg')
                return
            reason = result.reason
        self.rejected_currents += 1
        self.get_logger().error(f'set_current refused: {reason}; keeping the current '
                                f'{self.settings.current!r}')

    def advance(self) -> None:
        """Integrate over one step with the held command; stop at ``duration``."""
        settings = self.settings
        six = self.sixdof is not None
        if self.remus:
            xa = np.concatenate((self.state, self.actuator_state))
            step = checked_sixdof_actuated_step if six else checked_actuated_step
            xa, fault = step(self.t, xa, self.setpoint, settings.step_period, settings.substeps,
                             self.sixdof if six else settings.actuated_plant)
            size = self.state.size
            self.state, self.actuator_state = xa[:size].copy(), xa[size:].copy()
            command = self.setpoint
        else:
            step = checked_sixdof_step if six else checked_plant_step
            self.state, fault = step(self.t, self.state, self.tau, settings.step_period,
                                     settings.substeps, self.sixdof if six else settings.plant)
            command = self.tau
        if fault is not None:
            self.plant_faults += 1
            self._log.error('plant', f'step at t = {self.t:.6f} s refused: {fault} (command '
                            f'{command.tolist()}); the last good state kept, command zeroed')
            self.tau = np.zeros_like(self.tau)
            self.setpoint = np.zeros_like(self.setpoint)
        self.step_index += 1
        if settings.duration and self.t >= settings.duration - 1e-12:
            self.finished = True
        if self.navigation is not None:
            self._measure()
        self.publish_state()
        if self._report.due(self.stamp_ns, settings.diagnostics_period):
            self.publish_diagnostics()
        if self.finished:
            self.running = False
        if self.step_hook is not None:
            self.step_hook(self)
        if not self.running and self._timer is not None:
            self._timer.cancel()

    def publish_diagnostics(self) -> None:
        """Report the stepping (:func:`~auv_smc_ros.nodes.simulator_status.simulator_status`)."""
        level, message, values = simulator_status(self)
        self.diag_pub.publish(diagnostics.status_array(
            ns_to_time(self.stamp_ns), self.get_fully_qualified_name(), level, message, values))

    def on_wrench(self, msg: WrenchStamped) -> None:
        """Take the command for the current odometry; in lockstep, step on it."""
        converted, refusal = self.boundary.wrench_in(msg)
        if refusal is not None:
            self.get_logger().error(f'wrench_cmd refused: {refusal}; holding the previous '
                                    'command', throttle_duration_sec=1.0)
            self.stale_commands += 1
            return
        msg = converted
        stamp_ns = time_to_ns(msg.header.stamp)
        if not self._timely(stamp_ns):
            self.stale_commands += 1
            return
        tau = wrench_to_tau(msg) if self.sixdof is None else wrench_to_sixdof_tau(msg)
        if not np.all(np.isfinite(tau)):
            self._log.error('wrench', f'wrench_cmd with non-finite values {tau.tolist()} '
                            'refused; holding the previous command')
            self.stale_commands += 1
            self.refused_wrenches += 1
            return
        bound = np.array(self.settings.wrench_bound)
        if np.any(np.abs(tau) > bound):
            clipped = np.clip(tau, -bound, bound)
            self.clipped_wrenches += 1
            self._log.error('bound', f'wrench_cmd {tau.tolist()} beyond the bound of the vehicle '
                            f'(+-{bound[0]:.0f} N, +-{bound[1]:.0f} N m): clipped to '
                            f'{clipped.tolist()}')
            tau = clipped
        self._take(stamp_ns)
        self.tau = tau
        if self.settings.mode == LOCKSTEP and self.running and not self.finished:
            self.advance()

    def _timely(self, stamp_ns: int) -> bool:
        """
        Tell whether a command stamped ``stamp_ns`` is to be applied (else it is stale).

        The command for the current step, once; in real time also a late one (for an earlier
        step, the controller could not answer in time) that is newer than the command in force
        and answers a state at most ``max_command_age`` old: applied from the next step, as an
        actuator takes a command when it arrives (:class:`~auv_smc_ros.nodes.deadlines.
        CommandIntake`).
        """
        settings = self.settings
        return self.intake.timely(stamp_ns, self.stamp_ns, self._answered,
                                  settings.mode == REALTIME,
                                  int(settings.max_command_age * 1e9))

    def _take(self, stamp_ns: int) -> None:
        """Count a command taken (its age, latency, late or not) as in force from now."""
        if stamp_ns == self.stamp_ns:
            self._answered = True
        self.intake.take(stamp_ns, self.stamp_ns, time.perf_counter())

    def on_actuator_cmd(self, msg: JointState) -> None:
        """``actuators: remus``: take the set-points for the current odometry; step on them."""
        stamp_ns = time_to_ns(msg.header.stamp)
        if not self._timely(stamp_ns):
            self.stale_commands += 1
            return
        values, reason = actuator_values(msg, self.settings.joint_names)
        if values is None:
            self._log.error('actuator_cmd', f'actuator_cmd refused: {reason}; holding the '
                            'previous set-points')
            self.stale_commands += 1
            self.refused_actuator_commands += 1
            return
        self._take(stamp_ns)
        # The model clips the set-points to +-n_max and +-delta_max (core.actuators).
        self.setpoint = np.array(values, dtype=float)
        if self.settings.mode == LOCKSTEP and self.running and not self.finished:
            self.advance()

    def on_watchdog(self) -> None:
        """Lockstep: autostart when peers appear; resend odometry whose command is overdue."""
        settings = self.settings
        if settings.mode != LOCKSTEP or self.finished:
            return
        if not self.running:
            if settings.autostart and self.odom_pub.get_subscription_count() > 0 \
                    and self.count_publishers(self.resolve_topic_name(self._command_topic)) > 0:
                self.start()
            return
        if not self._answered and time.perf_counter() - self._published_wall > 0.5:
            self.publish_state()

    def on_timer(self) -> None:
        """
        Realtime: step with the latest command; count a missed period if none came.

        The timer's schedule is real time; when the executor cannot serve it every period (an
        overloaded process), rcl skips the expirations it missed and sim time falls behind:
        those periods are dropped (never one longer step, never a burst of steps the
        controller could not answer), counted as skipped, their sim time as ``dropped_time``,
        and the real-time ratio drops below 1. No new command for ``command_timeout`` zeroes
        the command held.
        """
        if not self.running:
            return
        if not self._answered:
            self.missed_periods += 1
        settings = self.settings
        if self._rt_origin is not None:
            wall, first = self._rt_origin
            due = int((time.monotonic() - wall) * settings.real_time_factor
                      / settings.step_period)
            done = self.step_index - first   # this is the timer's (done + 1)-th expiration
            # On time, due == done + 1 (rcl never fires early); each period more behind is one
            # the executor could not serve.
            skipped = max(self.skipped_periods, due - done - 1)
            if skipped > self.skipped_periods:
                self._slow_log.warning('behind', f'sim time {skipped * settings.step_period:.2f} '
                                       's behind the wall clock: the periods the process could '
                                       'not serve are dropped (sim time slows, no longer step)')
            self.skipped_periods = skipped
            self.dropped_time = skipped * settings.step_period
            self.real_time_ratio = min(1.0, (done + 1) / max(due, 1))
        self._command_timeout()
        self.advance()

    def _command_timeout(self) -> None:
        """Zero a held command once no new one came for ``command_timeout`` of sim time."""
        waited = self.intake.timed_out(self.stamp_ns, int(self.settings.command_timeout * 1e9))
        if waited is not None and (np.any(self.tau) or np.any(self.setpoint)):
            self.intake.command_timeouts += 1
            self._log.error('command_timeout', f'no new {self._command_topic} for '
                            f'{waited:.2f} s (command_timeout '
                            f'{self.settings.command_timeout} s): command zeroed')
            self.tau = np.zeros_like(self.tau)
            self.setpoint = np.zeros_like(self.setpoint)
            self._report.reset()   # report it at once

    def on_reset(self, request: Trigger.Request, response: Trigger.Response):
        """
        Put the vehicle back to ``initial_state`` with zero command.

        Sim time keeps running forward (the stamps stay monotonic for the other nodes); a run
        that was finished because its mission was complete may step again (not one whose
        ``duration`` is over).
        """
        settings = self.settings
        self.state = settings.initial_state.copy()
        self.tau = np.zeros_like(self.tau)
        self.actuator_state = np.zeros_like(self.actuator_state)
        self.setpoint = np.zeros_like(self.setpoint)
        self.finished = bool(settings.duration and self.t >= settings.duration - 1e-12)
        response.success = True
        response.message = f'reset to {self.state.tolist()} at t = {self.t:.3f} s'
        self.get_logger().info(response.message)
        if self.running and self.settings.mode == LOCKSTEP:
            self.publish_state()
        return response


def main(args=None) -> int:
    """Run ``ros2 run auv_smc_ros simulator``."""
    return run_node('simulator', __doc__.strip().splitlines()[0], SimulatorNode, args,
                    specs=simulator_specs())


if __name__ == '__main__':
    raise SystemExit(main())
