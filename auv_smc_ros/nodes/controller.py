"""
Controller node: odometry and plan in, wrench commands out (Theorem 2).

More than one pose in ``plan``: the way-point law (45)-(48) towards the first; exactly one: the
DP law (17)-(18); none, or disabled: a zero wrench. Every command is stamped with the stamp of
the odometry it answers. All control logic is in :mod:`auv_smc_ros.core.control.smc`.

Faults (README, "Faults and bad input"): odometry that fails
:func:`~auv_smc_ros.core.validation.validate_odometry` is counted, warned about (throttled,
naming the field) and answered with the previous command held, so a lockstep simulator does
not stall; the last good state stands. A plan that fails
:func:`~auv_smc_ros.core.validation.validate_points` is refused and the last good plan kept.
Every command goes through :func:`~auv_smc_ros.core.validation.command_for_plan`: finite (a
non-finite law result becomes a zero wrench and an ERROR) and within the actuator limits (by
default the vehicle's, :func:`~auv_smc_ros.core.control.command.vehicle_limits`; ``.inf``:
none).

Real time (issue 23): /diagnostics carries the age of the commands as they go out (node clock
minus their stamp: p99 and max of the last 1000) and the deadlines they missed (one trigger
period, or ``command_deadline``); odometry older than ``max_odom_age`` on arrival is not
answered (the command in force holds, ``odom_timeout`` then stops the vehicle). When the plan
its commands use changes, a TimeReference on ``plan_in_force`` names it (``rerun`` reads it).

What triggers a command (``control_trigger``): ``odom`` (default) answers every odometry
message, stamped with its stamp; ``tick`` answers every ``control_tick``
(sensor_msgs/TimeReference, published by the simulator at each control instant when its
navigation model is active) with the command for that instant, stamped with the tick's stamp,
computed from the latest accepted odometry (held between samples; a zero wrench before the
first). In lockstep (``wait_for_plan``) a tick is answered only once the odometry it names
(``time_ref``) has arrived and the plan of the newest accepted odometry too. ``timer``: a stack
without our simulator's ticks (real time, or a foreign simulator on ``/clock``): the controller
runs its own timer at ``control_rate`` on the node clock (ROS time: it honours
``use_sim_time``) and answers every period with the command for that instant, stamped with the
node clock; with the estimator on, the estimate is predicted to that instant between odometry
samples (each accepted sample corrects it), otherwise the latest odometry is held. Nothing is
published before the first accepted odometry; ``wait_for_plan`` does not apply.

Currents (issue 10): the laws use a current estimate ``(V_north, V_east)``: the observer of
:mod:`auv_smc_ros.core.control.current_observer` on every answered odometry (``current.estimator:
observer``, the default; ``none``: the paper's laws), or, while it is fresh, a current given on
``current_input`` (geometry_msgs/TwistStamped in the earth frame ``frame_id``:
twist.linear.x north, .y east [m/s], e.g. a DVL water-track or an external estimator). An
input refused by :func:`~auv_smc_ros.core.model.currents.check_earth_vector` (not finite, vertical,
faster than ``current.max_speed``, another frame) is logged naming the field and value and
counted; one older than ``current_input_timeout`` (node clock) is dropped with a WARN on
/diagnostics and the controller falls back to its own estimate.

A failed goal is an empty plan (a zero wrench); ``failure_action`` says which action
(:mod:`~auv_smc_ros.nodes.controller_failure`), reported on /diagnostics.

The 6-DOF plant (``plant: 6dof``): :mod:`~auv_smc_ros.nodes.controller_sixdof` (the offline
loop's command, the pitch moment on torque.y; ``control_trigger: odom``, no estimator).

The parameters and their validation are in :mod:`auv_smc_ros.nodes.controller_params`.
"""

from typing import List, Optional, Tuple

from auv_smc_ros.core.control.command import command_for_plan
from auv_smc_ros.core.control.current_observer import clip_speed, CurrentTracker
from auv_smc_ros.core.estimation.estimator import StateEstimator
from auv_smc_ros.core.guidance.los import IlosTracker
from auv_smc_ros.core.guidance.points import validate_points
from auv_smc_ros.core.model.sixdof import horizontal_state
from auv_smc_ros.core.validation import OdometryGate, RateMonitor, Rejection
from auv_smc_ros.nodes import diagnostics, qos
from auv_smc_ros.nodes.boundary import Boundary
from auv_smc_ros.nodes.common import (check_odometry, on_clock_jump_back, run_node,
                                      ThrottledLog)
from auv_smc_ros.nodes.controller_current import take_current_input
from auv_smc_ros.nodes.controller_failure import FailureActionMixin
from auv_smc_ros.nodes.controller_params import (CLOCKED_TRIGGERS, controller_specs,
                                                 ControllerSettings, TRIGGER_TICK, TRIGGER_TIMER)
from auv_smc_ros.nodes.controller_sixdof import attitude_rejection, SixDofControl
from auv_smc_ros.nodes.controller_status import controller_status
from auv_smc_ros.nodes.conversions import (header_stamp_and_body, ns_to_time,
                                           odometry_to_state, path_to_points, time_to_ns,
                                           wrench_command)
from auv_smc_ros.nodes.deadlines import ControllerTiming
from auv_smc_ros.nodes.params import ParameterSet
from auv_smc_ros.nodes.sixdof_conversions import odometry_to_sixdof, path_to_points3
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped, Wrench, WrenchStamped
from nav_msgs.msg import Odometry, Path
import numpy as np
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import TimeReference
from std_msgs.msg import String
from std_srvs.srv import SetBool


class ControllerNode(FailureActionMixin, Node):
    """The SMC controller as a ROS 2 node (``ros2 run auv_smc_ros controller``)."""

    def __init__(self, **kwargs) -> None:
        super().__init__('controller', **kwargs)
        self.params = ParameterSet(self, controller_specs(), ControllerSettings,
                                   on_change=self._on_settings)
        self.enabled = True
        self.plan = np.empty((0, 2))
        self.plan_z = np.empty(0)            # the plan's depths (plant 6dof)
        # plant 6dof: the diving law beside the horizontal laws (None: the 3-DOF plant).
        self.sixdof = SixDofControl(self.settings) if self.settings.depth is not None else None
        self.plan_stamp_ns: Optional[int] = None
        self.pending_odom: Optional[Odometry] = None
        self.last_odom_time = None
        self.gate = OdometryGate(self.settings.max_stamp_jump)
        self.last_output = None
        self.last_tau = (0.0, 0.0)
        self.timed_out = False
        self.commands = 0
        self.rejected_odometry = 0
        self.rejected_plans = 0
        self.nonfinite_commands = 0
        self.clipped_surge = 0
        self.clipped_yaw = 0
        self.bounded_commands = 0
        self.clock_jumps = 0
        # Real time: the age of each command when it goes out (node clock minus its stamp),
        # the deadlines missed, the odometry too old to answer.
        self.timing = ControllerTiming()
        self.last_rejection: Optional[str] = None
        self.rejections_reported = 0
        self._report = diagnostics.ReportSchedule()
        self._log = ThrottledLog(self.get_logger())
        self.boundary = Boundary(self, self.settings.frames)
        self.wrench_pub = self.boundary.publisher(WrenchStamped, 'wrench_cmd', qos.STREAM)
        self.diag_pub = self.boundary.publisher(DiagnosticArray, '/diagnostics', qos.DIAGNOSTICS)
        self.boundary.subscription(Odometry, 'odom', self.on_odom, qos.ODOM_INPUT)
        self.wrench_unstamped_pub = self.boundary.publisher(
            Wrench, self.settings.wrench_unstamped_topic, qos.STREAM) \
            if self.settings.wrench_unstamped_topic else None
        # Raw, so that a plan equal to the last one but for its stamp (the supervisor sends
        # one per odometry in lockstep) costs no deserialisation.
        self._plan_body: Optional[bytes] = None
        self._wrench = WrenchStamped()
        # Which plan the commands use from which stamp on (for rerun): a TimeReference when it
        # changes, header.stamp the first command's, time_ref the plan's stamp.
        self.plan_in_force_pub = self.boundary.publisher(TimeReference, 'plan_in_force',
                                                         qos.STREAM)
        self._plan_changed = False
        self.boundary.subscription(String, 'failure_action', self.on_failure_action,
                                   qos.LATCHED)
        self.boundary.subscription(Path, 'plan', self.on_plan_data, qos.LATCHED, raw=True)
        self.tracker = CurrentTracker(self.settings.config, self.settings.actuators)
        self.baseline = IlosTracker(self.settings.config)   # controller_type: ilos
        self.current_input = None            # (V_north, V_east, node clock time) of the last
        self.current_source = 'none'         # 'observer', 'input' or 'none'
        self.current_used = None
        self.rejected_current_inputs = 0
        self.stale_current_inputs = 0
        self._stale_reported = True
        self.stale_warning: Optional[str] = None
        self.boundary.subscription(TwistStamped, 'current_input', self.on_current_input,
                                   qos.STREAM)
        self.create_service(SetBool, '~/enable', self.on_enable)
        # The estimate the laws read (core.estimator: disabled, the latest odometry held), the
        # accepted odometry not yet given to it (tick mode), the measured odometry rate.
        self.estimator = StateEstimator(self.settings.config.estimator,
                                        self.settings.config.vehicle)
        self.queued_odometry: List[Tuple[int, np.ndarray]] = []
        self.odom_rate_monitor = RateMonitor()
        # Tick mode: the latest accepted odometry (held, for the current observer), the newest
        # stamp seen (accepted or rejected) and of the newest accepted one, and a tick waiting.
        self.measured_state: Optional[np.ndarray] = None
        self.last_received_odom_ns: Optional[int] = None
        self.last_accepted_odom_ns: Optional[int] = None
        self.pending_tick: Optional[TimeReference] = None
        self.ticks = 0
        if self.settings.control_trigger == TRIGGER_TICK:
            self.boundary.subscription(TimeReference, 'control_tick', self.on_tick, qos.STREAM)
        if self.settings.control_trigger == TRIGGER_TIMER:
            # The node clock: ROS time, so /clock drives it under use_sim_time.
            self.create_timer(1.0 / self.settings.control_rate, self.on_control_timer)
        self.create_timer(0.1, self.check_timeout)
        self._jump_handle = on_clock_jump_back(self, self.on_clock_jump_back)
        self.get_logger().info('controller ready: odom + plan -> wrench_cmd')

    @property
    def settings(self) -> ControllerSettings:
        """Return the current validated settings."""
        return self.params.config

    def _on_settings(self, settings: ControllerSettings, changed: set) -> None:
        """Give the observer the new gains after an accepted change (it keeps its estimate)."""
        self.tracker.config = settings.config
        self.baseline.config = settings.config
        if self.sixdof is not None:
            self.sixdof.reconfigure(settings)

    def on_current_input(self, msg: TwistStamped) -> None:
        """Take an external current (earth frame); refuse a bad one, keeping the last good."""
        take_current_input(self, msg)

    def current_for_law(self):
        """
        Return the current the law uses now, and set :attr:`current_source`.

        A fresh input (younger than ``current_input_timeout``) wins; a stale one is dropped
        once (WARN on /diagnostics, a warning) and the observer's estimate (or none) is used.
        """
        settings = self.settings
        if self.current_input is not None:
            v_north, v_east, received = self.current_input
            age = (self.get_clock().now() - received).nanoseconds * 1e-9
            if age <= settings.current_input_timeout:
                self.current_source = 'input'
                return clip_speed(v_north, v_east, settings.config.current.max_speed)
            self.current_input = None
            self.stale_current_inputs += 1
            self._stale_reported = True
            self.stale_warning = (f'current_input stale ({age:.2f} s > current_input_timeout '
                                  f'{settings.current_input_timeout} s): falling back to '
                                  f'the {settings.config.current.estimator.value} estimate')
            self.get_logger().warning(self.stale_warning)
            self._report.reset()    # report it at once
        estimate = self.tracker.estimate
        self.current_source = 'observer' if estimate is not None else 'none'
        return estimate

    def on_plan_data(self, data: bytes) -> None:
        """Take a serialised plan; deserialise it only when more than its stamp changed."""
        stamp_ns, body = header_stamp_and_body(data)
        if stamp_ns is not None and body == self._plan_body:
            self.plan_stamp_ns = stamp_ns
            self._answer_pending()
            return
        self._plan_body = None
        try:
            msg = deserialize_message(data, Path)
        except Exception as error:  # noqa: B902 - rclpy raises RMWError and others for bad CDR
            self.rejected_plans += 1
            self._log.error('plan', f'plan refused: {len(data)} bytes that are not a '
                            f'nav_msgs/Path ({type(error).__name__}); keeping the last good '
                            f'plan ({len(self.plan)} point(s))')
            return
        if self.on_plan(msg) and stamp_ns is not None:
            self._plan_body = body

    def _answer_pending(self) -> None:
        if self.pending_tick is not None:
            self._answer_tick_if_ready()
        if self.pending_odom is not None and self.settings.wait_for_plan:
            if self.plan_stamp_ns >= time_to_ns(self.pending_odom.header.stamp):
                odom, self.pending_odom = self.pending_odom, None
                self.answer(odom)

    def on_plan(self, msg: Path) -> bool:
        """Store the remaining way-points; answer a waiting odometry of the same stamp."""
        msg, refusal = self.boundary.path_in(msg, 'plan')
        if refusal is not None:
            self.rejected_plans += 1
            self._log.error('plan', f'plan refused ({refusal}); keeping the last good plan')
            return False
        points = path_to_points(msg)
        rejection = validate_points(points, 'plan', allow_empty=True)
        if rejection is not None:
            self.rejected_plans += 1
            self._log.error('plan', f'plan refused ({rejection}); keeping the last good plan '
                            f'({len(self.plan)} point(s))')
            return False
        self.plan = points
        self.plan_z = path_to_points3(msg)[:, 2]
        self.plan_stamp_ns = time_to_ns(msg.header.stamp)
        self._plan_changed = True
        self._answer_pending()
        return True

    def on_odom(self, msg: Odometry) -> None:
        """Answer odometry with a command (in lockstep, once its plan has arrived)."""
        converted, refusal = self.boundary.odometry_in(msg)
        if refusal is not None:
            # Refused for its frame: answered like any rejected sample (the command held).
            self.reject(msg, Rejection('frame_id', msg.header.frame_id, refusal))
            return
        msg = converted
        stamp_ns, rejection = check_odometry(self, self.gate, msg, self.settings.max_stamp_jump,
                                             self.sixdof is not None)
        if rejection is None and self.sixdof is not None:
            rejection = attitude_rejection(msg)
        tick_mode = self.settings.control_trigger in CLOCKED_TRIGGERS
        if tick_mode:
            self.last_received_odom_ns = stamp_ns if self.last_received_odom_ns is None \
                else max(self.last_received_odom_ns, stamp_ns)
        if rejection is not None:
            if tick_mode:
                self._count_rejection(rejection)
                self._answer_tick_if_ready()
            else:
                self.reject(msg, rejection)
            return
        if not tick_mode and self._stale(stamp_ns):
            return
        self.last_odom_time = self.get_clock().now()
        if self.gate.resynchronised:
            self._report.reset()   # the stamps' time base changed: report at once
            self.estimator.reset()   # and its estimates are on the old one
            self.queued_odometry = []
        if self.timed_out:
            self.timed_out = False
            self._report.reset()   # report OK again at once
            self.get_logger().info('odometry is back: resuming')
        self.odom_rate_monitor.add(stamp_ns)
        if tick_mode:
            self.measured_state = odometry_to_state(msg)
            self.queued_odometry.append((stamp_ns, self.measured_state))
            self.last_accepted_odom_ns = stamp_ns
            self._answer_tick_if_ready()
            return
        if self.settings.wait_for_plan and (
                self.plan_stamp_ns is None
                or self.plan_stamp_ns < stamp_ns):
            self.pending_odom = msg
            return
        self.answer(msg)

    def _stale(self, stamp_ns: int) -> bool:
        """
        Tell whether odometry stamped ``stamp_ns`` is too old to answer (``max_odom_age``).

        Its age is the node clock minus its stamp: under load the odometry waits in the
        subscription's queue while ``/clock`` (depth 1) moves on, so a controller that fell
        behind sees its backlog as old samples and skips them to the newest (the command in
        force holds meanwhile; with no fresh sample for ``odom_timeout`` the vehicle stops). An
        age beyond ``max_stamp_jump`` is not lateness but another clock (a stack without
        ``use_sim_time``): warned about, not refused.
        """
        settings = self.settings
        age = (self.get_clock().now().nanoseconds - stamp_ns) * 1e-9
        stale, warning = self.timing.odometry_age(age, settings.max_odom_age,
                                                  settings.max_stamp_jump)
        if warning is not None:
            self._log.warning('odom_stale' if stale else 'odom_clock', warning)
        return stale

    def reject(self, msg: Odometry, rejection) -> None:
        """
        Count and warn about a rejected odometry sample; answer it with the command held.

        The answer (the previous command, zero after a timeout or when disabled) carries the
        sample's stamp, so a lockstep simulator waiting for it goes on; the law is not
        evaluated and the last good state stands.
        """
        self._count_rejection(rejection)
        tau_u, tau_r = self.last_tau if self.enabled and not self.timed_out else (0.0, 0.0)
        msg_out = wrench_command(tau_u, tau_r, msg.header.stamp, self.boundary.frames.ned_body)
        if self.sixdof is not None and self.enabled and not self.timed_out:
            msg_out.wrench.torque.y = self.sixdof.tau_q   # the pitch moment held too
        self._publish_wrench(msg_out)
        self._diagnostics_due(msg.header.stamp)

    def _count_rejection(self, rejection) -> None:
        self.rejected_odometry += 1
        self.last_rejection = str(rejection)
        held = 'state' if self.settings.control_trigger in CLOCKED_TRIGGERS else 'command'
        self._log.warning(f'odom:{rejection.field}',
                          f'odometry rejected: {rejection}; holding the previous {held}')

    # Tick mode -------------------------------------------------------------------------------
    def on_tick(self, msg: TimeReference) -> None:
        """Answer a control instant (in lockstep once its odometry and plan have arrived)."""
        self.pending_tick = msg
        self.timing.tick_rate.add(time_to_ns(msg.header.stamp))
        self._answer_tick_if_ready()

    def _answer_tick_if_ready(self) -> None:
        tick = self.pending_tick
        if tick is None:
            return
        if self.settings.wait_for_plan:
            if tick.source == 'odom' and (self.last_received_odom_ns is None or
                                          self.last_received_odom_ns < time_to_ns(tick.time_ref)):
                return     # its odometry is still in flight
            if self.last_accepted_odom_ns is not None and (
                    self.plan_stamp_ns is None or self.plan_stamp_ns < self.last_accepted_odom_ns):
                return     # the supervisor's answer to that odometry is still in flight
        self.pending_tick = None
        self.ticks += 1
        self.answer(None, tick.header.stamp)

    def on_control_timer(self) -> None:
        """
        Answer the control instant ``now`` of the node clock (``control_trigger: timer``).

        Nothing before the first accepted odometry; then the command for now, from the
        estimate predicted to now (or the latest odometry held), stamped now.
        """
        if self.last_accepted_odom_ns is None:
            return
        self.ticks += 1
        self.answer(None, self.get_clock().now().to_msg())

    def answer(self, msg: Optional[Odometry], stamp=None) -> None:
        """
        Compute and publish the command for one odometry sample (or tick: ``msg`` None).

        In tick mode the state is the latest accepted odometry (a zero wrench while there is
        none) and the command carries ``stamp``.
        """
        level, message = diagnostics.OK, None
        if msg is not None:
            stamp = msg.header.stamp
            state = odometry_to_state(msg) if self.sixdof is None else odometry_to_sixdof(msg)
            state_ns = time_to_ns(msg.header.stamp)
        else:
            state, state_ns = self.measured_state, self.last_accepted_odom_ns
        current = None
        if state is not None:
            # The observer takes each accepted measurement once (at its stamp), with the
            # command applied since the previous one (the last one published).
            self.tracker.update(state if self.sixdof is None else horizontal_state(state),
                                state_ns * 1e-9, self.last_tau)
            current = self.current_for_law()
        state = self.estimate(state if msg is not None else None, time_to_ns(stamp))
        self.current_used = current
        command = None
        if self.enabled and state is not None and not self.timed_out:
            command = self.command(state, state_ns, current)
        if command is not None:
            out, tau_u, tau_r = command.output, command.tau_u, command.tau_r
            self.clipped_surge += command.clipped_u
            self.clipped_yaw += command.clipped_r
            if command.nonfinite:
                self.nonfinite_commands += 1
                level, message = diagnostics.ERROR, 'non-finite command: zero wrench'
                self._log.error('nonfinite', f'the control law gave a non-finite command '
                                f'(tau_u {float(out.tau_u)!r}, tau_r {float(out.tau_r)!r}) for '
                                f'state {state.tolist()}: publishing a zero wrench')
            elif command.bounded:
                self.bounded_commands += 1
                level = diagnostics.WARN
                message = 'command beyond the default bound: clipped'
                self._log.warning('bounded', f'the control law asked for tau_u '
                                  f'{float(out.tau_u)!r} N, tau_r {float(out.tau_r)!r} N m '
                                  f'(state {state.tolist()}), beyond the default bound; '
                                  f'clipped to ({tau_u!r}, {tau_r!r})')
        else:
            out, tau_u, tau_r = None, 0.0, 0.0
            if self.sixdof is not None:
                self.sixdof.hold()
        wrench = wrench_command(tau_u, tau_r, stamp, self.boundary.frames.ned_body,
                                out=self._wrench)
        if self.sixdof is not None:
            wrench.wrench.torque.y = self.sixdof.tau_q
        self._publish_wrench(wrench)
        if self._plan_changed:
            self._plan_changed = False
            event = TimeReference(time_ref=ns_to_time(self.plan_stamp_ns), source='plan')
            event.header.stamp = stamp
            self.plan_in_force_pub.publish(event)
        self.commands += 1
        self.last_output = out
        self.last_tau = (tau_u, tau_r)
        self._record_age(stamp)
        self._diagnostics_due(stamp, level, message)

    def command(self, state: np.ndarray, state_ns: int, current):
        """Return the Command of the laws for ``state`` (6-DOF: tau_q in ``sixdof``)."""
        settings = self.settings
        if self.sixdof is not None:
            return self.sixdof.command(state_ns * 1e-9, state, self.plan, self.plan_z, current,
                                       self.current_source == 'input', self.baseline)
        return command_for_plan(state, self.plan, settings.final_radius, settings.config,
                                settings.limits, current, self.baseline, state_ns * 1e-9)

    def deadline(self) -> float:
        """Return the deadline of a command [s] (``command_deadline`` or one trigger period)."""
        settings = self.settings
        return self.timing.deadline(settings.command_deadline, settings.control_trigger,
                                    settings.control_rate, self.odom_rate_monitor)

    def _record_age(self, stamp) -> None:
        """Record the age of the command stamped ``stamp`` now that it went out."""
        age = (self.get_clock().now().nanoseconds - time_to_ns(stamp)) * 1e-9
        self.timing.record(age, self.deadline(), self.settings.max_stamp_jump)

    def _publish_wrench(self, msg: WrenchStamped) -> None:
        """Publish a command built in FRD on wrench_cmd (and unstamped, when configured)."""
        msg = self.boundary.wrench_out(msg)
        self.wrench_pub.publish(msg)
        if self.wrench_unstamped_pub is not None:
            self.wrench_unstamped_pub.publish(msg.wrench)

    def _diagnostics_due(self, stamp, level=diagnostics.OK, message=None) -> None:
        """Publish /diagnostics when a period has passed (stamp time) or at once if not OK."""
        stamp_ns = time_to_ns(stamp)
        if self._report.due(stamp_ns, self.settings.diagnostics_period) \
                or level != diagnostics.OK:
            self.publish_diagnostics(stamp, level, message)

    def estimate(self, measured: Optional[np.ndarray], stamp_ns: int) -> Optional[np.ndarray]:
        """
        Return the state the law reads at ``stamp_ns`` (None: no odometry yet).

        Odometry mode (``measured`` given) without an estimator: the measured state, as the
        paper. Otherwise the estimator is predicted to ``stamp_ns`` with the last command and
        corrected with ``measured`` (odometry mode) or with the odometry queued since the last
        tick, in order.
        """
        config = self.settings.config
        if measured is not None and not config.estimator.enabled:
            return measured
        estimator = self.estimator
        if estimator.config != config.estimator or estimator.vehicle != config.vehicle:
            estimator = self.estimator = StateEstimator(config.estimator, config.vehicle)
        # The model in the current the laws used with that command (None: still water).
        estimator.predict(stamp_ns, np.array(self.last_tau, dtype=float), self.current_used)
        samples = [(stamp_ns, measured)] if measured is not None else self.queued_odometry
        for sample_ns, z in samples:
            estimator.correct(sample_ns, z)
        self.queued_odometry = []
        return estimator.state[0] if estimator.has_sample[0] else None

    def publish_diagnostics(self, stamp, level=diagnostics.OK, message=None) -> None:
        """Report mode, e, beta, S1, S2, the last command and the fault counters."""
        level, message, values = controller_status(self, level, message)
        self.diag_pub.publish(diagnostics.status_array(
            stamp, self.get_fully_qualified_name(), level, message, values))

    def check_timeout(self) -> None:
        """
        Stop the vehicle when no odometry was accepted for longer than ``odom_timeout``.

        Zero wrench once, ERROR on /diagnostics (repeated every ``diagnostics_period``); the
        stamp baseline is cleared, so a restarted odometry source (stamps from 0) is accepted.
        A node clock behind the last accepted odometry (a backwards jump the jump callback did
        not report) is handled as the jump: the timeout counts from now.
        """
        if self.last_odom_time is None:
            return
        now = self.get_clock().now()
        age = (now - self.last_odom_time).nanoseconds * 1e-9
        if age < 0.0:
            self.on_clock_jump_back(age)
            return
        if self.timed_out:
            if self._report.due(now.nanoseconds, self.settings.diagnostics_period):
                self.publish_diagnostics(now.to_msg(), diagnostics.ERROR,
                                         f'odometry timeout ({age:.2f} s)')
            return
        if age > self.settings.odom_timeout:
            self.timed_out = True
            self.gate.reset()
            self.estimator.reset()
            self.queued_odometry = []
            self.odom_rate_monitor.reset()
            self.last_tau = (0.0, 0.0)
            if self.sixdof is not None:
                self.sixdof.hold()
            self.pending_odom = None
            self.wrench_pub.publish(wrench_command(0.0, 0.0, now.to_msg()))
            self.get_logger().error(f'no odometry for {age:.2f} s (odom_timeout '
                                    f'{self.settings.odom_timeout} s): zero wrench')
            self._report.due(now.nanoseconds, self.settings.diagnostics_period)
            self.publish_diagnostics(now.to_msg(), diagnostics.ERROR,
                                     f'odometry timeout ({age:.2f} s)')

    def on_clock_jump_back(self, delta_s: float) -> None:
        """
        Handle the node clock jumping backwards (``/clock`` restarted) or changing source.

        The odometry timeout counts from now (it would not fire before the clock passed the old
        time again), the odometry stamp baseline is cleared (the source restarted: its stamps
        start again) and the next diagnostics go out at once. The command held is kept.
        """
        if delta_s < 0.0:
            self.clock_jumps += 1
        self._report.reset()
        self.gate.reset()
        self.timing.ages.reset()     # the ages were on the old time base
        self.estimator.reset()       # its estimates are on the old time base
        self.queued_odometry = []
        if self.last_odom_time is not None:
            self.last_odom_time = self.get_clock().now()
        if delta_s < 0.0:
            self._log.warning('clock', f'the node clock jumped back ({delta_s:+.3f} s): '
                              'odometry timeout and stamps restart from now')

    def on_enable(self, request: SetBool.Request, response: SetBool.Response):
        """Enable or disable the controller (disabled: zero wrench on every odometry)."""
        self.enabled = bool(request.data)
        response.success = True
        response.message = 'enabled' if self.enabled else 'disabled: publishing zero wrench'
        self.get_logger().info(response.message)
        return response


def main(args=None) -> int:
    """Run ``ros2 run auv_smc_ros controller``."""
    return run_node('controller', __doc__.strip().splitlines()[0], ControllerNode, args,
                    specs=controller_specs())


if __name__ == '__main__':
    raise SystemExit(main())
