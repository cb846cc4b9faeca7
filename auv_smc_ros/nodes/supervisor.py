"""
Supervisor node: the way-point transition sigma (42)-(44) and the mission's goals.

Goals arrive as a ``nav_msgs/Path`` on ``waypoints``, a ``geometry_msgs/PoseStamped`` on
``goal_pose`` (one DP goal, as RViz's "2D Goal Pose" sends), or by setting the ``waypoints``
parameter (``ros2 param set``: the SetParameters service). A new goal replaces the mission in
progress. ``~/start`` restarts the mission of the ``waypoints`` parameter, ``~/cancel`` clears the
plan (the controller then holds a zero wrench). The remaining way-points, current first, go out on
``plan`` (reliable, transient-local), stamped with the odometry stamp that produced them.
"""

import math
from typing import Any, Dict, Optional

from auv_smc_ros.core.waypoints import Mission, WaypointSupervisor
from auv_smc_ros.nodes import diagnostics, qos
from auv_smc_ros.nodes.common import run_node
from auv_smc_ros.nodes.conversions import (ns_to_time, odometry_to_state, path_to_points,
                                           points_to_path, time_to_ns, WORLD_FRAME)
from auv_smc_ros.nodes.params import ParameterSet, ParamSpec
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry, Path
import numpy as np
from rclpy.node import Node
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker, MarkerArray


class SupervisorSettings:
    """Validated supervisor parameters."""

    def __init__(self, values: Dict[str, Any]) -> None:
        flat = [float(v) for v in values['waypoints']]
        if len(flat) % 2:
            raise ValueError(f'waypoints must hold x1, y1, x2, y2, ... (an even count), got '
                             f'{len(flat)} values')
        self.acceptance_radius = float(values['acceptance_radius'])
        self.final_radius = float(values['final_radius'])
        for name in ('acceptance_radius', 'final_radius'):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0:
                raise ValueError(f'{name} must be a finite number > 0, got {value!r}')
        self.waypoints = np.array(flat, dtype=float).reshape(-1, 2)
        if self.waypoints.size:
            Mission(self.waypoints, self.acceptance_radius, self.final_radius)
        self.frame_id = str(values['frame_id'])
        self.publish_every_update = bool(values['publish_every_update'])
        self.diagnostics_period = float(values['diagnostics_period'])
        if not self.diagnostics_period > 0:
            raise ValueError(f'diagnostics_period must be > 0, got {self.diagnostics_period!r}')


SPECS = [
    ParamSpec('waypoints', [], 'mission way-points x1, y1, x2, y2, ... in frame_id [m]; '
              'setting it starts that mission'),
    ParamSpec('acceptance_radius', 1.0, 'eps_i of the intermediate way-point balls [m]',
              0.0, 1e6),
    ParamSpec('final_radius', 0.5, 'eps_n of the final way-point [m]', 0.0, 1e6),
    ParamSpec('frame_id', WORLD_FRAME, 'world frame of goals and plan (NED)'),
    ParamSpec('publish_every_update', False, 'publish plan on every odometry (lockstep), not '
              'only when it changes'),
    ParamSpec('diagnostics_period', 1.0, 'period of /diagnostics [s, node clock]', 0.0, 3600.0),
]


class SupervisorNode(Node):
    """Holds sigma and publishes the plan (``ros2 run auv_smc_ros supervisor``)."""

    def __init__(self, **kwargs) -> None:
        super().__init__('supervisor', **kwargs)
        self.params = ParameterSet(self, SPECS, SupervisorSettings, self.on_parameters)
        self.supervisor: Optional[WaypointSupervisor] = None
        self.last_stamp_ns = 0
        self._next_diagnostics_ns = 0
        self.plan_pub = self.create_publisher(Path, 'plan', qos.LATCHED)
        self.marker_pub = self.create_publisher(MarkerArray, 'markers', qos.LATCHED)
        self.diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', qos.DIAGNOSTICS)
        self.create_subscription(Odometry, 'odom', self.on_odom, qos.STREAM)
        self.create_subscription(Path, 'waypoints', self.on_waypoints, qos.LATCHED)
        self.create_subscription(PoseStamped, 'goal_pose', self.on_goal_pose, qos.STREAM)
        self.create_service(Trigger, '~/start', self.on_start)
        self.create_service(Trigger, '~/cancel', self.on_cancel)
        if self.settings.waypoints.size:
            self.start_mission(self.settings.waypoints, 'waypoints parameter')
        elif not self.settings.publish_every_update:
            self.publish_plan()
        self.get_logger().info('supervisor ready: waiting for goals')

    @property
    def settings(self) -> SupervisorSettings:
        """Return the current validated settings."""
        return self.params.config

    # Goals ---------------------------------------------------------------------------------
    def start_mission(self, points: np.ndarray, source: str) -> bool:
        """Replace the mission in progress by ``points``; False (and a log) if refused."""
        settings = self.settings
        try:
            mission = Mission(points, settings.acceptance_radius, settings.final_radius)
        except ValueError as err:
            self.get_logger().error(f'goal from {source} refused: {err}')
            return False
        self.supervisor = WaypointSupervisor(mission)
        self.get_logger().info(f'new mission from {source}: {mission.n} way-point(s)')
        self.publish_markers()
        if not self.settings.publish_every_update:
            # In lockstep the plan goes out with the next odometry, stamped with it.
            self.publish_plan()
        return True

    def on_waypoints(self, msg: Path) -> None:
        """Start the mission of a nav_msgs/Path."""
        if msg.header.frame_id and msg.header.frame_id != self.settings.frame_id:
            self.get_logger().error(f'waypoints refused: frame_id {msg.header.frame_id!r} is not '
                                    f'{self.settings.frame_id!r}')
            return
        self.start_mission(path_to_points(msg), 'waypoints topic')

    def on_goal_pose(self, msg: PoseStamped) -> None:
        """Start a single-point (DP) mission."""
        if msg.header.frame_id and msg.header.frame_id != self.settings.frame_id:
            self.get_logger().error(f'goal_pose refused: frame_id {msg.header.frame_id!r} is not '
                                    f'{self.settings.frame_id!r}')
            return
        point = np.array([[msg.pose.position.x, msg.pose.position.y]])
        self.start_mission(point, 'goal_pose topic')

    def on_parameters(self, settings: SupervisorSettings, changed: set) -> None:
        """Start the mission of a newly set ``waypoints`` parameter (validated already)."""
        if 'waypoints' in changed:
            if settings.waypoints.size:
                self.start_mission(settings.waypoints, 'waypoints parameter')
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
        response.success = self.start_mission(points, '~/start')
        response.message = f'started {len(points)} way-point(s)' if response.success \
            else 'refused, see the log'
        return response

    def on_cancel(self, request: Trigger.Request, response: Trigger.Response):
        """Drop the mission: an empty plan (the controller holds a zero wrench)."""
        had = self.supervisor is not None
        self.supervisor = None
        if not self.settings.publish_every_update:
            self.publish_plan()
        self.publish_markers()
        response.success = True
        response.message = 'mission cancelled' if had else 'no mission in progress'
        return response

    # Odometry ------------------------------------------------------------------------------
    def on_odom(self, msg: Odometry) -> None:
        """Apply (42)-(43) for the measured position; publish the plan when it changed."""
        stamp_ns = time_to_ns(msg.header.stamp)
        self.last_stamp_ns = stamp_ns
        changed = False
        if self.supervisor is not None:
            before = self.supervisor.sigma
            state = odometry_to_state(msg)
            self.supervisor.update(stamp_ns * 1e-9, state[:2])
            changed = self.supervisor.sigma != before
            if changed:
                self.get_logger().info(
                    f'way-point {before + 1} reached at t = {stamp_ns * 1e-9:.3f} s; now '
                    f'{self.supervisor.sigma + 1} of {self.supervisor.mission.n}')
        if changed or self.settings.publish_every_update:
            self.publish_plan(stamp_ns)
        if stamp_ns >= self._next_diagnostics_ns:
            self._next_diagnostics_ns = stamp_ns + int(self.settings.diagnostics_period * 1e9)
            self.publish_diagnostics(msg.header.stamp)

    def publish_plan(self, stamp_ns: Optional[int] = None) -> None:
        """Publish the remaining way-points, current first (empty: no mission)."""
        stamp_ns = self.last_stamp_ns if stamp_ns is None else stamp_ns
        points = np.empty((0, 2)) if self.supervisor is None else self.supervisor.plan
        self.plan_pub.publish(points_to_path(points, stamp_ns, self.settings.frame_id))

    def publish_diagnostics(self, stamp) -> None:
        """Report sigma and the mission's size."""
        sup = self.supervisor
        if sup is None:
            values = {'sigma': -1, 'waypoints': 0}
            message = 'no mission'
        else:
            values = {'sigma': sup.sigma, 'waypoints': sup.mission.n,
                      'current_x': float(sup.plan[0, 0]), 'current_y': float(sup.plan[0, 1]),
                      'switch_times': ' '.join(f'{t:.3f}' for t in sup.switch_times)}
            message = 'final way-point (DP)' if sup.at_final else \
                f'way-point {sup.sigma + 1} of {sup.mission.n}'
        self.diag_pub.publish(diagnostics.status_array(
            stamp, self.get_fully_qualified_name(), diagnostics.OK, message, values))

    def publish_markers(self) -> None:
        """Publish the way-points and their eps balls as visualization markers."""
        array = MarkerArray()
        clear = Marker(action=Marker.DELETEALL)
        clear.header.frame_id = self.settings.frame_id
        array.markers.append(clear)
        if self.supervisor is not None:
            mission = self.supervisor.mission
            for i, (x, y) in enumerate(mission.waypoints):
                radius = mission.radius(i)
                marker = Marker(ns='waypoint_balls', id=i, type=Marker.CYLINDER,
                                action=Marker.ADD)
                marker.header.frame_id = self.settings.frame_id
                marker.header.stamp = ns_to_time(self.last_stamp_ns)
                marker.pose.position.x, marker.pose.position.y = float(x), float(y)
                marker.pose.orientation.w = 1.0
                marker.scale.x = marker.scale.y = 2.0 * radius
                marker.scale.z = 0.05
                final = i == mission.n - 1
                marker.color.r, marker.color.g, marker.color.b = \
                    (0.9, 0.2, 0.2) if final else (0.2, 0.5, 0.9)
                marker.color.a = 0.4
                array.markers.append(marker)
        self.marker_pub.publish(array)


def main(args=None) -> int:
    """Run ``ros2 run auv_smc_ros supervisor``."""
    return run_node('supervisor', __doc__.strip().splitlines()[0], SupervisorNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
