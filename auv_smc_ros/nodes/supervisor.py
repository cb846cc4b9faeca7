"""
Supervisor node: the way-point transition sigma (42)-(44) and the mission's goals.

Goals arrive as a ``nav_msgs/Path`` on ``waypoints``, a ``geometry_msgs/PoseStamped`` on
``goal_pose`` (one DP goal, as RViz's "2D Goal Pose" sends), or by setting the ``waypoints``
parameter (``ros2 param set``: the SetParameters service). A new goal replaces the mission in
progress. ``~/start`` restarts the mission of the ``waypoints`` parameter, ``~/cancel`` clears the
plan (the controller then holds a zero wrench). The remaining way-points, current first, go out on
``plan`` (reliable, transient-local), stamped with the odometry stamp that produced them; with
``passing: fly_over``, while an intermediate way-point's ball is entered, the plan's first pose
is the aim point beyond it that the controller steers for (the way-point is in
``/diagnostics``: ``current_x``, ``current_y``).

Geodetic goals (latitude, longitude about the ``datum.*`` parameters) arrive as a
``geographic_msgs/GeoPoseStamped`` on ``goal_geo`` and a ``geographic_msgs/GeoPath`` on
``waypoints_geo`` (:mod:`~auv_smc_ros.nodes.geo_goals`).

The 6-DOF plant (``plant: 6dof``, ``depth``): a goal's poses carry the way-points' depths (z; the
``waypoint_depths`` parameter for the ``waypoints`` parameter), checked against the vehicle's
depth envelope (:mod:`~auv_smc_ros.nodes.supervisor_depth`: above the surface or below the
maximum depth refused in one line naming the way-point; too shallow, or too steep a leg for
the pitch limit, through ``infeasible``); the plan's poses carry them as z.

Goals in another frame than ``frame_id`` are transformed into it with TF (a ``map -> odom``
from the ``map_to_odom`` parameter when no other node gives ``odom`` a parent;
:mod:`~auv_smc_ros.nodes.goal_frames`).

Faults (README, "Faults and bad input"): a goal that is empty, non-finite, too long
(:data:`~auv_smc_ros.core.guidance.waypoints.MAX_WAYPOINTS`) or in a frame with no transform to
``frame_id`` is refused with a logged reason and the mission in progress kept; consecutive
duplicate way-points are collapsed with a warning. Odometry that fails
:func:`~auv_smc_ros.core.validation.validate_odometry` is counted and warned about and does not
move sigma.

A goal declared failed (``max_failed_approaches``) empties the plan; what the vehicle does then,
the ``on_failure`` parameter of the mission (:mod:`~auv_smc_ros.core.guidance.failure`: hold or
surface), goes out on ``failure_action`` (std_msgs/String, reliable, transient-local: ``''``
while no goal has failed, else ``hold`` or ``surface``), before the empty plan.

Restart: a supervisor that starts a mission from its ``waypoints`` parameter first listens on
``plan`` (transient-local) until its first odometry; a plan on offer there (the previous
instance's last publication, while that publisher lives) that is a tail of the mission resumes
the mission at that way-point instead of p_1.

The parameters and their validation are in :mod:`auv_smc_ros.nodes.supervisor_params`.
"""

from typing import Optional

from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.guidance.feasibility import (apply_policy, check_mission,
                                                   InfeasibleMissionError)
from auv_smc_ros.core.guidance.points import collapse_duplicates
from auv_smc_ros.core.guidance.resume import nearest_leg_index, ResumeMode
from auv_smc_ros.core.guidance.supervisor import WaypointSupervisor
from auv_smc_ros.core.guidance.waypoints import EventKind, Mission
from auv_smc_ros.core.runlog import IDLE, sigma_of_plan
from auv_smc_ros.core.validation import OdometryGate
from auv_smc_ros.nodes import diagnostics, qos
from auv_smc_ros.nodes.boundary import Boundary
from auv_smc_ros.nodes.common import (check_odometry, on_clock_jump_back, run_node,
                                      ThrottledLog)
from auv_smc_ros.nodes.conversions import (ns_to_time, odometry_to_state,
                                           path_to_points, points_to_path, time_to_ns,
                                           with_header_stamp)
from auv_smc_ros.nodes.geo_goals import GeoGoals
from auv_smc_ros.nodes.goal_frames import GoalFrames
from auv_smc_ros.nodes.nav2_actions import attach_nav2_actions
from auv_smc_ros.nodes.params import ParameterSet
from auv_smc_ros.nodes.sixdof_conversions import path_to_points3, points3_to_path
from auv_smc_ros.nodes.supervisor_depth import goal_depths, plan_depths
from auv_smc_ros.nodes.supervisor_params import SPECS, SupervisorSettings
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path
import numpy as np
from rclpy.node import Node
from rclpy.serialization import serialize_message
from std_msgs.msg import String
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker, MarkerArray


class SupervisorNode(Node):
    """Holds sigma and publishes the plan (``ros2 run auv_smc_ros supervisor``)."""

    def __init__(self, **kwargs) -> None:
        super().__init__('supervisor', **kwargs)
        self.params = ParameterSet(self, SPECS, SupervisorSettings, self.on_parameters)
        self.supervisor: Optional[WaypointSupervisor] = None
        self.last_stamp_ns = 0
        self.gate = OdometryGate(self.settings.max_stamp_jump)
        self.rejected_odometry = 0
        self.refused_goals = 0
        self.infeasible_goals = 0
        self.last_pose: Optional[tuple] = None
        self.last_depth: Optional[float] = None   # plant 6dof: of the last odometry [m]
        self.depths: tuple = ()                   # plant 6dof: the mission's way-point depths
        self.resumed_from: Optional[int] = None
        self._recovery_sub = None
        self._log = ThrottledLog(self.get_logger())
        self._report = diagnostics.ReportSchedule()
        self._plan_key = None
        self._plan_data = b''
        self.boundary = Boundary(self, self.settings.frames)
        self.goal_frames = GoalFrames(self.boundary, self.settings.map_to_odom)
        self.plan_pub = self.boundary.publisher(Path, 'plan', qos.LATCHED)
        self.failure_pub = self.boundary.publisher(String, 'failure_action', qos.LATCHED)
        self._failure_sent: Optional[str] = None
        self.marker_pub = self.boundary.publisher(MarkerArray, 'markers', qos.LATCHED)
        self.diag_pub = self.boundary.publisher(DiagnosticArray, '/diagnostics', qos.DIAGNOSTICS)
        self.boundary.subscription(Odometry, 'odom', self.on_odom, qos.ODOM_INPUT)
        self.boundary.subscription(Path, 'waypoints', self.on_waypoints, qos.LATCHED)
        self.boundary.subscription(PoseStamped, 'goal_pose', self.on_goal_pose, qos.STREAM)
        self.create_service(Trigger, '~/start', self.on_start)
        self.create_service(Trigger, '~/cancel', self.on_cancel)
        self._jump_handle = on_clock_jump_back(self, self.on_clock_jump_back)
        self.nav2 = attach_nav2_actions(self)   # None without nav2_msgs
        self.geo_goals = GeoGoals(self)   # goal_geo, waypoints_geo (with geographic_msgs)
        if self.settings.waypoints.size:
            # Publish nothing before the first odometry: a previous instance's plan on offer
            # may resume the mission (see the module docstring).
            self.start_mission(self.settings.waypoints, 'waypoints parameter', publish=False,
                               depths=self.settings.waypoint_depths)
            self._recovery_sub = self.boundary.subscription(Path, 'plan', self.on_recovery_plan,
                                                            qos.LATCHED)
        elif not self.settings.publish_every_update:
            self.publish_plan()
        self.get_logger().info('supervisor ready: waiting for goals')

    @property
    def mission(self) -> Optional[Mission]:
        """Return the mission in progress (None: no mission, the vehicle holds)."""
        return None if self.supervisor is None else self.supervisor.mission

    @property
    def at_final(self) -> bool:
        """Tell whether the final way-point is current (the DP law holds the vehicle there)."""
        return self.supervisor is not None and bool(self.supervisor.at_final)

    @property
    def goal_failed(self) -> bool:
        """Tell whether the mission's goal was declared failed (empty plan: the vehicle holds)."""
        return self.supervisor is not None and self.supervisor.failed

    @property
    def goal_failed_ns(self) -> Optional[int]:
        """Return the stamp [ns] of the odometry at which the goal was declared failed."""
        if not self.goal_failed:
            return None
        return next(round(e.t * 1e9) for e in self.supervisor.events
                    if e.kind is EventKind.GOAL_FAILED)

    @property
    def events(self) -> Optional[list]:
        """Return the way-point events of the mission in progress (None: no mission)."""
        return None if self.supervisor is None else list(self.supervisor.events)

    @property
    def settings(self) -> SupervisorSettings:
        """Return the current validated settings."""
        return self.params.config

    # Goals ---------------------------------------------------------------------------------
    def start_mission(self, points: np.ndarray, source: str, publish: bool = True,
                      depths=None) -> bool:
        """
        Replace the mission in progress by ``points``; False (and a log) if refused.

        Consecutive duplicate way-points are collapsed (with a warning) before the mission is
        built; a refused goal keeps the mission in progress. ``depths``: the way-points' depths
        (plant 6dof: :func:`~auv_smc_ros.nodes.supervisor_depth.goal_depths`).
        """
        settings = self.settings
        try:
            collapsed, dropped = collapse_duplicates(points)
            mission = Mission(collapsed, settings.acceptance_radius, settings.final_radius,
                              settings.rule, settings.ball_window, settings.ball_margin,
                              settings.passing, settings.on_failure)
        except ValueError as err:
            self.refused_goals += 1
            kept = 'no mission' if self.supervisor is None else \
                f'keeping the mission in progress (way-point {self.supervisor.sigma + 1} of ' \
                f'{self.supervisor.mission.n})'
            self.get_logger().error(f'goal from {source} refused: {err}; {kept}')
            return False
        if dropped:
            self.get_logger().warning(
                f'goal from {source}: way-point(s) {[i + 1 for i in dropped]} repeat the one '
                f'before them and were dropped ({len(dropped)} of '
                f'{len(collapsed) + len(dropped)})')
        try:
            mission = self.check_feasibility(mission, source)
            depths = self._goal_depths(points, dropped, depths, mission, source)
        except (InfeasibleMissionError, ConfigError) as err:
            self.refused_goals += 1
            kept = 'no mission' if self.supervisor is None else \
                f'keeping the mission in progress (way-point {self.supervisor.sigma + 1} of ' \
                f'{self.supervisor.mission.n})'
            self.get_logger().error(f'{err}; {kept}')
            for line in getattr(err, 'details', ()):
                self.get_logger().error(f'  {line}')
            return False
        self._end_recovery()
        self.supervisor = WaypointSupervisor(mission)
        self.publish_failure_action()
        self.depths = depths
        self.get_logger().info(f'new mission from {source}: {mission.n} way-point(s)')
        if self.nav2 is not None:
            self.nav2.mission_changed(f'a new mission from {source}')
        self.publish_markers()
        if publish and not self.settings.publish_every_update:
            # In lockstep the plan goes out with the next odometry, stamped with it.
            self.publish_plan()
        return True

    def check_feasibility(self, mission: Mission, source: str) -> Mission:
        """
        Check a goal against the vehicle's envelope from the last pose; apply ``infeasible``.

        Returns the goal to fly (enlarged with ``adapt``); raises InfeasibleMissionError with
        ``refuse``. Before the first odometry the pose is unknown and the turn onto p_1 is not
        judged (:func:`~auv_smc_ros.core.guidance.feasibility.check_mission`).
        """
        settings = self.settings
        if settings.envelope.trivial:
            return mission
        problems = check_mission(mission, settings.envelope, self.last_pose,
                                 settings.declared_current)
        self.infeasible_goals += bool(problems)
        mission, lines = apply_policy(mission, problems, settings.infeasible,
                                      f'goal from {source}')
        for line in lines:
            self.get_logger().warning(line)
        return mission

    def _goal_depths(self, points, dropped, depths, mission: Mission, source: str) -> tuple:
        """Return the depths of a goal's way-points (plant 6dof; () on the 3-DOF plant)."""
        if self.settings.depth is None:
            return ()
        start = None if self.last_pose is None or self.last_depth is None else \
            (self.last_pose[0], self.last_pose[1], self.last_depth)
        kept, lines = goal_depths(self.settings, points, dropped, depths, mission, source, start)
        for line in lines:
            self.get_logger().warning(line)
        return kept

    def on_recovery_plan(self, msg: Path) -> None:
        """Resume the parameter mission at the way-point a plan on offer names (restart)."""
        sup = self.supervisor
        if self._recovery_sub is None or sup is None:
            return
        msg, refusal = self.boundary.path_in(msg, 'plan')
        if refusal is not None:
            return
        points = path_to_points(msg)
        mission = sup.mission
        sigma = sigma_of_plan(points, mission.waypoints)
        if sigma == IDLE:
            self.get_logger().info('a plan on offer is not a tail of the waypoints parameter: '
                                   'starting from the first way-point')
            return
        if sigma > sup.sigma:
            sup.resume_at(sigma)
            self.resumed_from = sigma
            self.last_stamp_ns = max(self.last_stamp_ns, time_to_ns(msg.header.stamp))
            self.get_logger().info(f'resuming the mission at way-point {sigma + 1} of '
                                   f'{mission.n} (plan on offer)')

    def _end_recovery(self) -> None:
        if self._recovery_sub is not None:
            self.destroy_subscription(self._recovery_sub)
            self._recovery_sub = None

    def on_waypoints(self, msg: Path) -> None:
        """Start the mission of a nav_msgs/Path."""
        msg, refusal = self.goal_frames.path_in(msg, 'waypoints')
        if refusal is not None:
            self.refused_goals += 1
            self.get_logger().error(f'waypoints refused: {refusal}; mission kept')
            return
        self.start_mission(path_to_points(msg), 'waypoints topic',
                           depths=path_to_points3(msg)[:, 2])

    def on_goal_pose(self, msg: PoseStamped) -> None:
        """Start a single-point (DP) mission."""
        msg, refusal = self.goal_frames.pose_in(msg, 'goal_pose')
        if refusal is not None:
            self.refused_goals += 1
            self.get_logger().error(f'goal_pose refused: {refusal}; mission kept')
            return
        point = np.array([[msg.pose.position.x, msg.pose.position.y]])
        self.start_mission(point, 'goal_pose topic', depths=[msg.pose.position.z])

    def on_parameters(self, settings: SupervisorSettings, changed: set) -> None:
        """Start the mission of a newly set ``waypoints`` parameter (validated already)."""
        if 'waypoints' in changed or 'waypoint_depths' in changed:
            if settings.waypoints.size:
                self.start_mission(settings.waypoints, 'waypoints parameter',
                                   depths=settings.waypoint_depths)
            else:
                self.get_logger().info('waypoints parameter cleared; the mission in progress '
                                       'is kept (use ~/cancel to stop)')

    def on_start(self, request: Trigger.Request, response: Trigger.Response):
        """Restart the mission of the ``waypoints`` parameter from its first point."""
        points = self.settings.waypoints
        if not points.size:
            response.success = False
            response.message = 'the waypoints parameter is empty: nothing to start'
            return response
        response.success = self.start_mission(points, '~/start',
                                              depths=self.settings.waypoint_depths)
        response.message = f'started {len(points)} way-point(s)' if response.success \
            else 'refused, see the log'
        return response

    def on_cancel(self, request: Trigger.Request, response: Trigger.Response):
        """Drop the mission: an empty plan (the controller holds a zero wrench)."""
        response.success = True
        response.message = 'mission cancelled' if self.cancel_mission('~/cancel') \
            else 'no mission in progress'
        return response

    def cancel_mission(self, source: str) -> bool:
        """Drop the mission (an empty plan); return whether there was one."""
        had = self.supervisor is not None
        self._end_recovery()
        self.supervisor = None
        self.publish_failure_action()
        if self.nav2 is not None:
            self.nav2.mission_changed(f'the mission was cancelled by {source}')
        if not self.settings.publish_every_update:
            self.publish_plan()
        self.publish_markers()
        return had

    # Odometry ------------------------------------------------------------------------------
    def on_odom(self, msg: Odometry) -> None:
        """Apply (42)-(43) for the measured position; publish the plan when it changed."""
        converted, refusal = self.boundary.odometry_in(msg)
        if refusal is not None:
            self.rejected_odometry += 1
            self._log.warning('odom:frame', f'odometry refused: {refusal}; sigma unchanged')
            return
        msg = converted
        stamp_ns, rejection = check_odometry(self, self.gate, msg, self.settings.max_stamp_jump)
        if rejection is not None:
            # No sigma update and no plan: a lockstep controller answers it without one.
            self.rejected_odometry += 1
            self._log.warning(f'odom:{rejection.field}',
                              f'odometry rejected: {rejection}; sigma unchanged')
            return
        self.last_stamp_ns = stamp_ns
        changed = self._recovery_sub is not None   # first odometry: announce the plan
        if changed and self.resumed_from is None and self.supervisor is not None \
                and self.settings.resume is ResumeMode.NEAREST_LEG:
            sigma = nearest_leg_index(odometry_to_state(msg)[:2], self.supervisor.mission)
            if sigma > 0:
                self.supervisor.resume_at(sigma)
                self.resumed_from = sigma
                self.get_logger().info(f'resuming the mission at way-point {sigma + 1} of '
                                       f'{self.supervisor.mission.n} (nearest leg)')
        self._end_recovery()
        report = remark = False
        state = odometry_to_state(msg)
        self.last_pose = (float(state[0]), float(state[1]), float(state[2]))
        self.last_depth = float(msg.pose.pose.position.z)
        if self.supervisor is not None:
            sup = self.supervisor
            known, failed, aim = len(sup.events), sup.failed, sup.aim
            sup.update(stamp_ns * 1e-9, state[:2])
            for event in sup.events[known:]:
                report = True
                remark = remark or event.kind in (EventKind.MISSED, EventKind.GOAL_FAILED)
                self._log_event(event)
            changed = changed or sup.failed != failed or sup.aim != aim or any(
                e.kind in (EventKind.REACHED, EventKind.MISSED) for e in sup.events[known:])
        if changed or self.settings.publish_every_update:
            self.publish_plan(stamp_ns)
        if self.nav2 is not None and self.supervisor is not None:
            self.nav2.on_odometry(msg, state, stamp_ns)
        if remark:
            self.publish_markers()   # a missed ball turns orange, a failed goal grey
        if self.gate.resynchronised:
            self._report.reset()   # the stamps' time base changed: report at once
        if self._report.due(stamp_ns, self.settings.diagnostics_period) or report:
            self.publish_diagnostics(msg.header.stamp)

    def on_clock_jump_back(self, delta_s: float) -> None:
        """Accept the restarted stamps after the node clock jumped back (``/clock`` restarted)."""
        self.gate.reset()
        self._report.reset()
        if delta_s < 0.0:
            self._log.warning('clock', f'the node clock jumped back ({delta_s:+.3f} s): '
                              'odometry stamps restart from now')

    def _log_event(self, event) -> None:
        """Log a way-point event: reached (info), missed / failed approach (warning), failed."""
        sup = self.supervisor
        n = sup.mission.n
        where = f'way-point {event.index + 1} of {n}'
        at = f't = {event.t:.3f} s'
        logger = self.get_logger()
        if event.kind is EventKind.REACHED:
            logger.info(f'{where} reached at {at}; now {sup.sigma + 1} of {n}'
                        if event.index + 1 == sup.sigma else f'{where} reached at {at}')
        elif event.kind is EventKind.MISSED:
            logger.warning(f'{where} MISSED at {at}: passed {event.distance:.2f} m from it '
                           f'(ball {sup.mission.acceptance_radius:g} m); going on to '
                           f'{event.index + 2}')
        elif event.kind is EventKind.FAILED_APPROACH:
            rule = sup.mission.rule
            limit = rule.max_failed_approaches
            ball = sup.mission.radius(event.index)
            logger.warning(f'{where}: failed approach {sup.failed_approaches}'
                           f'{f" of {limit}" if limit else ""} at {at} (closest '
                           f'{event.distance:.2f} m, ball {ball:g} m)')
        else:
            action = 'surfacing: no thrust, the planes to rise' if sup.surfacing else 'holding'
            logger.error(f'goal FAILED at {at}: {where} was not reached in '
                         f'{sup.mission.rule.max_failed_approaches} approaches (now '
                         f'{event.distance:.2f} m from it); {action} (empty plan)')

    def publish_failure_action(self) -> None:
        """Publish what a failed goal does on ``failure_action`` ('' while none has), on change."""
        sup = self.supervisor
        action = sup.mission.on_failure.value if sup is not None and sup.failed else ''
        if action != self._failure_sent:
            self.failure_pub.publish(String(data=action))
            self._failure_sent = action

    def publish_plan(self, stamp_ns: Optional[int] = None) -> None:
        """Publish the remaining way-points, current first (empty: no mission)."""
        self.publish_failure_action()   # before the plan it explains
        stamp_ns = self.last_stamp_ns if stamp_ns is None else stamp_ns
        points = np.empty((0, 2)) if self.supervisor is None else self.supervisor.plan
        if self.settings.depth is not None:   # plant 6dof: each pose's z its depth
            points = np.column_stack((points, plan_depths(self.depths, len(points))))
        key = (points.tobytes(), self.settings.frame_id)
        if key != self._plan_key:
            # The poses (and their headers) change only with the plan; in lockstep the same plan
            # goes out on every odometry, serialised once, with just the Path's stamp replaced.
            frames = self.settings.frames
            path = points_to_path(points, stamp_ns, frames.ned_world) if points.shape[1] == 2 \
                else points3_to_path(points, stamp_ns, frames.ned_world)
            self._plan_data = serialize_message(self.boundary.path_out(path))
            self._plan_key = key
        self.plan_pub.publish(with_header_stamp(self._plan_data, stamp_ns))

    def publish_diagnostics(self, stamp) -> None:
        """Report sigma and the mission's size."""
        sup = self.supervisor
        counters = {'rejected_odometry': self.rejected_odometry,
                    'refused_goals': self.refused_goals,
                    'infeasible_goals': self.infeasible_goals}
        level = diagnostics.OK
        if sup is None:
            values = {'sigma': -1, 'waypoints': 0}
            message = 'no mission'
        else:
            missed = sup.missed
            values = {'sigma': sup.sigma, 'waypoints': sup.mission.n,
                      'goal': sup.status.value,
                      'switch_times': ' '.join(f'{t:.3f}' for t in sup.switch_times),
                      'missed_waypoints': len(missed),
                      'missed': ' '.join(str(i + 1) for i in missed),
                      'failed_approaches': sup.failed_approaches,
                      'on_failure': sup.mission.on_failure.value}
            if not sup.failed:
                current_x, current_y = self.boundary.point_out(*sup.remaining[0])
                values.update(current_x=float(current_x), current_y=float(current_y))
            if sup.failed:
                level = diagnostics.ERROR
                message = 'goal failed: surfacing' if sup.surfacing else 'goal failed: holding'
            else:
                message = 'final way-point (DP)' if sup.at_final else \
                    f'way-point {sup.sigma + 1} of {sup.mission.n}'
                if missed:
                    level = diagnostics.WARN
                    message += f'; missed {len(missed)}'
        if self.resumed_from is not None:
            values['resumed_from'] = self.resumed_from
        values.update(counters)
        boundary_level, problem, boundary_values = self.boundary.diagnostic()
        values.update(boundary_values)
        if boundary_level > level:
            level, message = boundary_level, problem
        self.diag_pub.publish(diagnostics.status_array(
            stamp, self.get_fully_qualified_name(), level, message, values))

    def destroy_node(self) -> None:
        """Destroy the action servers too (rclpy leaves them to the caller)."""
        if self.nav2 is not None:
            self.nav2.destroy()
        self.goal_frames.destroy()
        super().destroy_node()

    def publish_markers(self) -> None:
        """Publish the way-points and their eps balls as visualization markers."""
        array = MarkerArray()
        clear = Marker(action=Marker.DELETEALL)
        clear.header.frame_id = self.settings.frame_id
        array.markers.append(clear)
        if self.supervisor is not None:
            mission = self.supervisor.mission
            missed = set(self.supervisor.missed)
            for i, (x, y) in enumerate(mission.waypoints):
                radius = mission.radius(i)
                marker = Marker(ns='waypoint_balls', id=i, type=Marker.CYLINDER,
                                action=Marker.ADD)
                marker.header.frame_id = self.settings.frame_id
                marker.header.stamp = ns_to_time(self.last_stamp_ns)
                marker.pose.position.x, marker.pose.position.y = \
                    self.boundary.point_out(float(x), float(y))
                marker.pose.orientation.w = 1.0
                marker.scale.x = marker.scale.y = 2.0 * radius
                marker.scale.z = 0.05
                final = i == mission.n - 1
                marker.color.r, marker.color.g, marker.color.b = \
                    (1.0, 0.6, 0.0) if i in missed else \
                    ((0.5, 0.5, 0.5) if self.supervisor.failed else (0.9, 0.2, 0.2)) if final \
                    else (0.2, 0.5, 0.9)
                marker.color.a = 0.4
                array.markers.append(marker)
        self.marker_pub.publish(array)


def main(args=None) -> int:
    """Run ``ros2 run auv_smc_ros supervisor``."""
    return run_node('supervisor', __doc__.strip().splitlines()[0], SupervisorNode, args,
                    specs=SPECS)


if __name__ == '__main__':
    raise SystemExit(main())
