"""
Nav2-compatible actions of the supervisor: ``follow_waypoints`` and ``navigate_to_pose``.

When ``nav2_msgs`` is importable (always on a ROS machine with Nav2's messages installed), the
supervisor serves ``nav2_msgs/action/FollowWaypoints`` on ``follow_waypoints`` and
``nav2_msgs/action/NavigateToPose`` on ``navigate_to_pose`` (relative names: they take the
node's namespace, as Nav2's servers do), so that a ``nav2_simple_commander``-style client
(``followWaypoints``, ``goToPose``) drives the vehicle. The topics and services stay.

Semantics, as Nav2's waypoint follower and navigator have them:

* **accept / reject**: a goal is checked as the topics' goals are (every pose in a frame TF
  links to the supervisor's, which it is transformed into: goal_frames.py; poses non-empty and
  finite, at most :data:`~auv_smc_ros.core.guidance.waypoints.MAX_WAYPOINTS` way-points,
  ``goal_index`` in range, no behaviour tree) by
  :func:`~auv_smc_ros.core.guidance.goal_plan.plan_goal`; a refused goal is rejected and the
  reason logged (the action protocol carries none) and counted in ``refused_goals``. A
  FollowWaypoints goal too large by its count is refused before rclpy converts its poses to
  Python objects (:mod:`~auv_smc_ros.nodes.goal_size_guard`). The
  orientation of the poses is ignored (the vehicle controls its position).
* **execution**: an accepted goal becomes the supervisor's mission; FollowWaypoints' feedback
  is ``current_waypoint`` (the index in the goal's ``poses``, ``goal_index`` and
  ``number_of_loops`` applied), NavigateToPose's is the current pose, the navigation time,
  ``distance_remaining`` along the plan, Nav2's estimate of the time remaining and
  ``number_of_recoveries``: the failed approaches of the goal so far (a failed approach is
  the supervisor's recovery: it turns and comes back, see ``max_failed_approaches``). Feedback
  goes out when the way-point changes and at most every :data:`FEEDBACK_PERIOD_S` of odometry
  time otherwise.
* **success**: the final way-point is current and the vehicle is in its ball
  (:func:`~auv_smc_ros.core.guidance.goal_plan.goal_reached`); the result has ``error_code`` NONE
  and, for FollowWaypoints, the way-points the supervisor gave up on the way (its missed-way-point
  rule: capture line, slip radius) in ``missed_waypoints`` (goal pose index, pose, ``UNKNOWN``),
  as Nav2's follower with ``stop_on_failure: false`` lists the ones it could not reach. The
  vehicle keeps holding the final way-point (DP) afterwards.
* **failure**: the supervisor declared the goal failed (``max_failed_approaches`` failed
  approaches of one way-point: the vehicle holds); the goal is aborted with ``error_code``
  UNKNOWN (FollowWaypoints 600; NavigateToPose :data:`NAVIGATE_UNKNOWN`, as Jazzy defines no
  code) and that way-point among the missed ones.
* **cancel**: accepted; the mission is dropped (as ``~/cancel``: the controller holds a zero
  wrench) and the goal ends CANCELED.
* **pre-emption**: one mission at a time. A new goal on either action aborts the goal in
  progress (as Nav2's simple action server does, with an empty result: ``error_code`` NONE)
  and replaces its mission; so does a new mission from a topic, the ``waypoints`` parameter
  or ``~/start``, and ``~/cancel``. The aborted goal's ``error_msg`` says what took over.
"""

from dataclasses import dataclass
import functools
import importlib
from typing import Any, Optional

from auv_smc_ros.core.guidance.goal_plan import (distance_remaining, estimated_time_remaining,
                                                 goal_reached, GoalPlan, GoalRejected, plan_goal)
from auv_smc_ros.core.guidance.waypoints import EventKind, MAX_WAYPOINTS
from auv_smc_ros.nodes.goal_size_guard import BoundedGoalServer, UnconvertedGoal
from builtin_interfaces.msg import Duration
import numpy as np
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.clock import Clock, ClockType
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future

#: Longest interval between two feedback messages of a goal [s of odometry time].
FEEDBACK_PERIOD_S = 0.1
#: Period of the check for cancel requests [s, steady clock] (also when no odometry flows).
CANCEL_POLL_PERIOD_S = 0.02
#: NavigateToPose's error code of a failed goal (Nav2's UNKNOWN from Kilted on).
NAVIGATE_UNKNOWN = 9000
#: Requests each of an action's services (goal, cancel, result) keeps until the supervisor
#: takes them: a burst of goals, each answered (the default services depth, 10, lost all but
#: the last 10 of 200 back-to-back goals: no answer at all for the others).
SERVICE_QUEUE_DEPTH = 1000
#: The QoS of those services: reliable, volatile, keep the last SERVICE_QUEUE_DEPTH requests.
SERVICE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=SERVICE_QUEUE_DEPTH,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
#: The action servers, by action name: (module, type name).
ACTIONS = {'follow_waypoints': ('nav2_msgs.action', 'FollowWaypoints'),
           'navigate_to_pose': ('nav2_msgs.action', 'NavigateToPose')}


def _check_count(count: int, goal_index: int, loops: int) -> None:
    """Refuse a FollowWaypoints goal by its size alone (the poses are not converted yet)."""
    if count > MAX_WAYPOINTS:
        raise GoalRejected(f'poses has {count} poses; at most {MAX_WAYPOINTS} are accepted')
    if count and loops > 0 and 0 <= goal_index < count and \
            (count - goal_index) + loops * count > MAX_WAYPOINTS:
        raise GoalRejected(f'{count} poses from goal_index {goal_index} with number_of_loops '
                           f'{loops} make {(count - goal_index) + loops * count} way-points; '
                           f'at most {MAX_WAYPOINTS} are accepted')


def _count_refusal(count: int, goal_index: int, loops: int) -> Optional[str]:
    """Return why a FollowWaypoints goal of these sizes is refused (None: it is not)."""
    try:
        _check_count(count, goal_index, loops)
    except GoalRejected as err:
        return str(err)
    return None


def _server_class(action: str) -> type:
    """FollowWaypoints: refused by its size before rclpy converts it (goal_size_guard.py)."""
    return BoundedGoalServer if action == 'follow_waypoints' else ActionServer


def _server_options(action: str) -> dict:
    return {'size_rule': _count_refusal} if action == 'follow_waypoints' else {}


def _duration(seconds: float) -> Duration:
    ns = max(int(round(float(seconds) * 1e9)), 0)
    return Duration(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


@dataclass
class _ActiveGoal:
    """The goal whose mission is in progress."""

    action: str
    handle: Any
    plan: GoalPlan
    mission: Any          #: the supervisor's Mission object for this goal
    done: Future
    start_ns: Optional[int] = None
    last_feedback_ns: Optional[int] = None
    last_index: int = -1


class Nav2Actions:
    """
    The ``follow_waypoints`` and ``navigate_to_pose`` action servers of one supervisor node.

    The supervisor calls :meth:`mission_changed` when its mission is replaced or cancelled and
    :meth:`on_odometry` after each accepted odometry sample; everything else goes through
    the supervisor's public methods (``start_mission``, ``cancel_mission``).
    """

    def __init__(self, node, types: dict) -> None:
        self.node = node
        self.types = types
        self.active: Optional[_ActiveGoal] = None
        self.last_rejection = ''   #: the reason the last goal was rejected
        self.pose_depths: list = []   #: the last goal's poses' z in NED [m] (plant 6dof)
        self._starting = False
        self.servers = {
            action: _server_class(action)(
                node, types[action], action,
                # A partial of a coroutine function is awaited by rclpy (a lambda is not).
                execute_callback=functools.partial(self._execute, action),
                goal_callback=functools.partial(self._check, action),
                handle_accepted_callback=functools.partial(self._accepted, action),
                cancel_callback=lambda handle: CancelResponse.ACCEPT,
                goal_service_qos_profile=SERVICE_QOS, result_service_qos_profile=SERVICE_QOS,
                cancel_service_qos_profile=SERVICE_QOS, **_server_options(action))
            for action in ACTIONS}
        self._cancel_timer = node.create_timer(CANCEL_POLL_PERIOD_S, self._poll_cancel,
                                               clock=Clock(clock_type=ClockType.STEADY_TIME))

    # Goals ---------------------------------------------------------------------------------
    def plan(self, action: str, goal) -> GoalPlan:
        """Return the mission of a goal; raise GoalRejected with the reason."""
        settings = self.node.settings
        if action == 'navigate_to_pose':
            if goal.behavior_tree:
                raise GoalRejected(f'behavior_tree {goal.behavior_tree!r}: behaviour trees are '
                                   f'not supported (leave it empty)')
            poses, goal_index, loops = [goal.pose], 0, 0
        elif isinstance(goal, UnconvertedGoal):     # refused by its size, still in C
            raise GoalRejected(goal.reason)
        else:
            poses, goal_index, loops = goal.poses, goal.goal_index, goal.number_of_loops
            _check_count(len(poses), goal_index, loops)   # before any pose is looked at
        converted = []
        for i, pose in enumerate(poses):
            what = 'pose' if action == 'navigate_to_pose' else f'poses[{i}]'
            # Into the world frame (TF: a goal in map), then to the core's NED.
            pose, reason = self.node.goal_frames.pose_in(pose, action,
                                                         f'{what}.header.frame_id')
            if reason is not None:
                raise GoalRejected(reason.split(': ', 1)[1])
            converted.append(pose)
        points = np.array([[p.pose.position.x, p.pose.position.y] for p in converted],
                          dtype=float).reshape(-1, 2)
        # The poses' z in NED: their depths (plant 6dof).
        self.pose_depths = [float(p.pose.position.z) for p in converted]
        return plan_goal(points, settings.acceptance_radius, settings.final_radius,
                         goal_index=goal_index, number_of_loops=loops, rule=settings.rule,
                         ball_window=settings.ball_window, ball_margin=settings.ball_margin,
                         passing=settings.passing)

    def _check(self, action: str, goal) -> GoalResponse:
        try:
            plan = self.plan(action, goal)
        except GoalRejected as err:
            self.last_rejection = str(err)
            self.node.refused_goals += 1
            self.node.get_logger().error(f'{action} goal rejected: {err}; mission kept')
            return GoalResponse.REJECT
        self.node.get_logger().info(f'{action} goal accepted: {plan.mission.n} way-point(s)')
        return GoalResponse.ACCEPT

    def _accepted(self, action: str, handle) -> None:
        """Pre-empt the goal in progress (Nav2: the new goal aborts the old one), then run."""
        if self.active is not None:
            self._finish('abort', f'preempted by a new {action} goal')
        handle.execute()

    async def _execute(self, action: str, handle):
        """Run one goal: start its mission, then wait until it ends (result set by then)."""
        plan = self.plan(action, handle.request)   # accepted: it cannot be refused now
        done = Future()
        self._starting = True
        try:
            started = self.node.start_mission(plan.mission.waypoints, f'{action} action',
                                              depths=[self.pose_depths[i]
                                                      for i in plan.pose_index])
        finally:
            self._starting = False
        mission = self.node.mission
        if not started or mission is None or mission.n != plan.mission.n:
            handle.abort()
            return self._result(action, 'the supervisor refused the mission (see its log)')
        self.active = _ActiveGoal(action, handle, plan, mission, done)
        return await done

    # Called by the supervisor ------------------------------------------------------------
    def mission_changed(self, source: str) -> None:
        """Abort the goal in progress: another source replaced or cancelled its mission."""
        if self.active is not None and not self._starting:
            self._finish('abort', f'preempted: {source}')

    def on_odometry(self, msg, state, stamp_ns: int) -> None:
        """Publish feedback, and finish the goal once it is reached."""
        goal = self.active
        if goal is None:
            return
        if goal.start_ns is None:
            goal.start_ns = stamp_ns
        supervisor = self.node.supervisor
        if supervisor is None or supervisor.mission is not goal.mission:
            return
        index = goal.plan.current_pose_index(supervisor.sigma)
        if supervisor.failed:
            self._finish('abort', f'goal pose {index} was not reached in '
                         f'{supervisor.mission.rule.max_failed_approaches} approaches; the '
                         f'vehicle holds', failed=True)
            return
        if goal_reached(state[:2], supervisor.mission, supervisor.at_final):
            self._send_feedback(goal, msg, state, stamp_ns, supervisor)
            self._finish('succeed', '')
            return
        period_ns = int(FEEDBACK_PERIOD_S * 1e9)
        if index != goal.last_index or goal.last_feedback_ns is None or \
                stamp_ns - goal.last_feedback_ns >= period_ns:
            self._send_feedback(goal, msg, state, stamp_ns, supervisor)

    # Internals ---------------------------------------------------------------------------
    def _send_feedback(self, goal: _ActiveGoal, msg, state, stamp_ns: int, supervisor) -> None:
        goal.last_feedback_ns = stamp_ns
        goal.last_index = goal.plan.current_pose_index(supervisor.sigma)
        feedback = self.types[goal.action].Feedback()
        if goal.action == 'follow_waypoints':
            feedback.current_waypoint = goal.last_index
        else:
            distance = distance_remaining(state[:2], supervisor.remaining)
            speed = float(np.hypot(state[3], state[4]))
            odometry = self.node.boundary.odometry_out(msg)   # back to the node's convention
            feedback.current_pose.header = odometry.header
            feedback.current_pose.pose = odometry.pose.pose
            feedback.navigation_time = _duration((stamp_ns - goal.start_ns) * 1e-9)
            feedback.estimated_time_remaining = _duration(
                estimated_time_remaining(distance, speed))
            feedback.number_of_recoveries = sum(e.kind is EventKind.FAILED_APPROACH
                                                for e in supervisor.events)
            feedback.distance_remaining = distance
        goal.handle.publish_feedback(feedback)

    def _result(self, action: str, error_msg: str, goal: Optional[_ActiveGoal] = None,
                failed: bool = False):
        """
        Build a result: error code NONE unless the goal failed; the missed way-points.

        A missed way-point (the supervisor's missed-way-point rule) and the way-point of a
        failed goal are listed with FollowWaypoints' ``UNKNOWN`` code; a failed goal's
        ``error_code`` is its action's UNKNOWN (Jazzy's NavigateToPose defines none: 9000,
        Nav2's from Kilted on).
        """
        result = self.types[action].Result()
        result.error_code = (result.UNKNOWN if action == 'follow_waypoints'
                             else NAVIGATE_UNKNOWN) if failed else result.NONE
        result.error_msg = error_msg
        if action == 'follow_waypoints' and goal is not None:
            result.missed_waypoints = self._missed(goal, failed)
        return result

    def _missed(self, goal: _ActiveGoal, failed: bool) -> list:
        supervisor = self.node.supervisor
        if supervisor is None or supervisor.mission is not goal.mission:
            return []
        indices = list(supervisor.missed) + ([supervisor.sigma] if failed else [])
        poses = goal.handle.request.poses
        missed = []
        for index in goal.plan.missed_poses(indices):
            missed.append(self.types['missed_waypoint'](
                index=index, goal=poses[index],
                error_code=self.types['follow_waypoints'].Result.UNKNOWN))
        return missed

    def _finish(self, how: str, error_msg: str, failed: bool = False) -> None:
        """End the active goal (``succeed``, ``abort`` or ``canceled``) with its result."""
        goal, self.active = self.active, None
        if goal is None:
            return
        if goal.handle.is_active:
            getattr(goal.handle, how)()
        # (rclpy's logger ties one call site to one severity)
        if how == 'succeed':
            self.node.get_logger().info(f'{goal.action} goal succeeded')
        else:
            ended = {'abort': 'aborted', 'canceled': 'canceled'}[how]
            self.node.get_logger().warning(f'{goal.action} goal {ended}: {error_msg}')
        goal.done.set_result(self._result(goal.action, error_msg, goal, failed))

    def _poll_cancel(self) -> None:
        goal = self.active
        if goal is not None and goal.handle.is_cancel_requested:
            self._starting = True   # the goal itself asked: not a pre-emption
            try:
                self.node.cancel_mission(f'{goal.action} cancel request')
            finally:
                self._starting = False
            self._finish('canceled', 'canceled by the client')

    def destroy(self) -> None:
        """Destroy the action servers and the timer (the node is being destroyed)."""
        for server in self.servers.values():
            server.destroy()
        self.node.destroy_timer(self._cancel_timer)


def nav2_action_types() -> Optional[dict]:
    """
    Return the nav2_msgs types by action name, or None when nav2_msgs is missing.

    ``missed_waypoint`` is nav2_msgs/msg/MissedWaypoint (FollowWaypoints' result).
    """
    types = {}
    for action, (module, name) in list(ACTIONS.items()) + [
            ('missed_waypoint', ('nav2_msgs.msg', 'MissedWaypoint'))]:
        try:
            types[action] = getattr(importlib.import_module(module), name)
        except (ImportError, AttributeError):
            return None
    return types


def attach_nav2_actions(node) -> Optional[Nav2Actions]:
    """Serve the Nav2 actions on a supervisor node when nav2_msgs is importable; else None."""
    types = nav2_action_types()
    if types is None:
        node.get_logger().info('nav2_msgs is not installed: no follow_waypoints / '
                               'navigate_to_pose actions (the topics and services serve goals)')
        return None
    return Nav2Actions(node, types)


__all__ = ['ACTIONS', 'attach_nav2_actions', 'FEEDBACK_PERIOD_S', 'Nav2Actions',
           'nav2_action_types']
