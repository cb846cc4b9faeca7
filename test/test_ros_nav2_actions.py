"""
The supervisor's Nav2 actions against a real rclpy ActionClient (nav2_simple_commander style).

nav2_msgs is the Jazzy definition built by test/interfaces/build.py (the ``ros_interfaces``
fixture); the harness steps the closed loop in lockstep while the client waits.
"""

import math
import time

from auv_smc_ros.core.control.command import ActuatorLimits
from auv_smc_ros.core.guidance.goal_plan import GoalRejected
from auv_smc_ros.core.guidance.waypoints import MAX_WAYPOINTS, Mission, MissRule
from auv_smc_ros.core.scenario import load_scenario
from auv_smc_ros.harness import Harness
from auv_smc_ros.nodes import qos
from auv_smc_ros.nodes.conversions import points_to_path
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
import numpy as np
import pytest
from rclpy.action import ActionClient
from rclpy.node import Node
from std_srvs.srv import Trigger

SHORT = [[3.0, 0.0], [5.0, 2.0]]
FAR = [[20.0, 0.0], [30.0, 0.0]]
STATUS_SUCCEEDED, STATUS_CANCELED, STATUS_ABORTED = 4, 5, 6


def weak_yaw(rule=MissRule()):
    """Return ros_waypoints with 0.1 N m of yaw torque (turns of ~13 m) at 20 Hz."""
    base = load_scenario('ros_waypoints')
    return base.with_overrides(
        duration=60.0, control_period=0.05, integration_step=0.05,
        limits=ActuatorLimits(0.0, 0.1), mission=Mission(np.array(SHORT), 1.0, 0.5, rule))


@pytest.fixture
def commander(ros_interfaces, request):
    """Yield an idle harness and a client node with both action clients, ready."""
    from nav2_msgs.action import FollowWaypoints, NavigateToPose
    scenario = getattr(request, 'param', None) or \
        load_scenario('ros_waypoints').with_overrides(duration=60.0)
    with Harness(scenario, send_mission=False) as harness:
        node = Node('commander', context=harness.context)
        harness.executor.add_node(node)
        harness.nodes.append(node)
        follow = ActionClient(node, FollowWaypoints, 'follow_waypoints')
        navigate = ActionClient(node, NavigateToPose, 'navigate_to_pose')
        harness._spin_until(lambda: follow.server_is_ready() and navigate.server_is_ready(),
                            10.0, 'the action servers')
        yield Commander(harness, node, follow, navigate, FollowWaypoints, NavigateToPose)


class Commander:
    """What nav2_simple_commander's BasicNavigator does, spun by the harness."""

    def __init__(self, harness, node, follow, navigate, follow_type, navigate_type):
        self.harness, self.node = harness, node
        self.follow, self.navigate = follow, navigate
        self.FollowWaypoints, self.NavigateToPose = follow_type, navigate_type
        self.feedback = []

    def pose(self, x, y, frame='odom_ned'):
        pose = PoseStamped()
        pose.header.frame_id = frame
        pose.pose.position.x, pose.pose.position.y = float(x), float(y)
        pose.pose.orientation.w = 1.0
        return pose

    def send(self, client, goal):
        future = client.send_goal_async(goal, feedback_callback=lambda m: self.feedback.append(
            m.feedback))
        return self.harness.spin_until_future(future)

    def follow_waypoints(self, points, frame='odom_ned', **fields):
        goal = self.FollowWaypoints.Goal(poses=[self.pose(*p, frame=frame) for p in points],
                                         **fields)
        return self.send(self.follow, goal)

    def go_to_pose_stamped(self, pose, **fields):
        return self.send(self.navigate, self.NavigateToPose.Goal(pose=pose, **fields))

    def go_to_pose(self, x, y, **fields):
        return self.send(self.navigate, self.NavigateToPose.Goal(pose=self.pose(x, y),
                                                                 **fields))

    def wait_for_result(self, handle, limit_s=60.0, chunk_s=2.0):
        """Step the loop until the goal's result arrives; return it."""
        future = handle.get_result_async()
        sim = self.harness.simulator
        while not future.done() and sim.t < limit_s:
            self.harness.run(until_s=sim.t + chunk_s)
            self.harness.spin_for(0.05)
        assert future.done(), f'no result by t = {sim.t} s'
        return future.result()


def final_distance(harness, point):
    x = harness.simulator.state
    return math.hypot(x[0] - point[0], x[1] - point[1])


def test_follow_waypoints_to_completion(commander):
    handle = commander.follow_waypoints(SHORT)
    assert handle.accepted
    answer = commander.wait_for_result(handle)
    assert answer.status == STATUS_SUCCEEDED
    assert answer.result.error_code == answer.result.NONE
    assert list(answer.result.missed_waypoints) == []
    # Feedback named way-point 0 and then 1, in order, and nothing else.
    seen = [f.current_waypoint for f in commander.feedback]
    assert seen[0] == 0 and seen[-1] == 1 and sorted(seen) == seen and set(seen) == {0, 1}
    # Succeeded inside the final ball; the DP law keeps holding it.
    assert final_distance(commander.harness, SHORT[-1]) <= 0.5 + 0.05
    assert commander.harness.supervisor.at_final


def test_follow_waypoints_goal_index_and_loops(commander):
    points = [[3.0, 0.0], [5.0, 2.0], [3.0, 4.0]]
    handle = commander.follow_waypoints(points, goal_index=1, number_of_loops=1)
    assert handle.accepted
    commander.harness.spin_for(0.2)
    mission = commander.harness.supervisor.mission
    # From pose 1, then one more pass from pose 0: 1, 2, 0, 1, 2.
    np.testing.assert_array_equal(mission.waypoints, np.array(points)[[1, 2, 0, 1, 2]])


TIGHT_TURN = [[4.0, 0.0], [4.5, 2.5], [14.0, 2.5]]   # p_2 is inside a 13 m turn


@pytest.mark.parametrize('commander', [weak_yaw()], indirect=True, ids=['weak_yaw'])
def test_a_missed_way_point_is_in_the_result(commander):
    handle = commander.follow_waypoints(TIGHT_TURN)
    answer = commander.wait_for_result(handle)
    # The miss rule gave up pose 1 (capture line) and the vehicle went on to pose 2: success
    # with the missed way-point listed, as Nav2's follower without stop_on_failure.
    assert answer.status == STATUS_SUCCEEDED
    missed = answer.result.missed_waypoints
    assert [m.index for m in missed] == [1]
    assert (missed[0].goal.pose.position.x, missed[0].goal.pose.position.y) == (4.5, 2.5)
    assert missed[0].error_code == commander.FollowWaypoints.Result.UNKNOWN
    assert answer.result.error_code == 0


@pytest.mark.parametrize('commander', [weak_yaw(MissRule(max_failed_approaches=1))],
                         indirect=True, ids=['weak_yaw_one_approach'])
def test_a_failed_goal_is_aborted_with_unknown(commander):
    handle = commander.follow_waypoints(TIGHT_TURN[:2])   # the final point: no capture line
    answer = commander.wait_for_result(handle)
    assert answer.status == STATUS_ABORTED
    assert answer.result.error_code == commander.FollowWaypoints.Result.UNKNOWN
    assert 'goal pose 1 was not reached in 1 approaches' in answer.result.error_msg
    assert [m.index for m in answer.result.missed_waypoints] == [1]
    assert commander.harness.supervisor.supervisor.failed


def test_navigate_to_pose_feedback_and_result(commander):
    handle = commander.go_to_pose(4.0, 3.0)
    assert handle.accepted
    answer = commander.wait_for_result(handle)
    assert answer.status == STATUS_SUCCEEDED
    assert answer.result.error_code == 0
    feedback = commander.feedback
    assert len(feedback) > 10
    distance = [f.distance_remaining for f in feedback]
    assert distance[0] == pytest.approx(5.0, abs=0.05)   # from (0, 0) to (4, 3)
    assert distance[-1] <= 0.55 and distance[-1] < distance[len(distance) // 2] < distance[0]
    times = [f.navigation_time.sec + f.navigation_time.nanosec * 1e-9 for f in feedback]
    assert times == sorted(times) and times[-1] > 1.0
    assert all(f.current_pose.header.frame_id == 'odom_ned' for f in feedback)
    moving = [f for f in feedback if f.estimated_time_remaining.sec > 0]
    assert moving, 'Nav2 estimates the time remaining while the vehicle moves'
    assert feedback[-1].current_pose.pose.position.x == pytest.approx(
        commander.harness.simulator.state[0], abs=0.05)


@pytest.mark.parametrize('goal, reason', [
    (lambda c: c.FollowWaypoints.Goal(), 'poses is empty'),
    (lambda c: c.FollowWaypoints.Goal(poses=[c.pose(1.0, 2.0, frame='nowhere')]),
     "poses[0].header.frame_id 'nowhere' has no transform to 'odom_ned'"),
    (lambda c: c.FollowWaypoints.Goal(poses=[c.pose(1.0, 2.0), c.pose(math.nan, 2.0)]),
     'poses[1].x is nan'),
    (lambda c: c.FollowWaypoints.Goal(poses=[c.pose(1.0, 2.0)], goal_index=1),
     'goal_index 1 is not the index of one of the 1 poses'),
    (lambda c: c.NavigateToPose.Goal(pose=c.pose(1.0, 2.0), behavior_tree='x.xml'),
     'behaviour trees are not supported'),
    (lambda c: c.NavigateToPose.Goal(pose=c.pose(math.inf, 2.0)), 'poses[0].x is inf'),
], ids=['empty', 'frame', 'nan', 'goal_index', 'behavior_tree', 'inf'])
def test_a_bad_goal_is_rejected_and_the_mission_kept(commander, goal, reason, caplog):
    first = commander.follow_waypoints(FAR)
    assert first.accepted
    commander.harness.run(until_s=1.0)
    request = goal(commander)
    client = commander.navigate if isinstance(request, commander.NavigateToPose.Goal) \
        else commander.follow
    refused = commander.harness.supervisor.refused_goals
    handle = commander.send(client, request)
    assert not handle.accepted
    assert commander.harness.supervisor.refused_goals == refused + 1
    np.testing.assert_array_equal(commander.harness.supervisor.mission.waypoints, FAR)
    # The goal in progress goes on.
    status = commander.harness.supervisor.nav2.active
    assert status is not None and status.handle.goal_id == first.goal_id
    assert reason in commander.harness.supervisor.nav2.last_rejection


@pytest.mark.parametrize('count, fields, reason', [
    (10 ** 6, {}, 'poses has 1000000 (poses|points); at most 10000 are accepted'),
    (MAX_WAYPOINTS + 1, {}, 'poses has 10001 (poses|points)'),
    (2, {'number_of_loops': 2 ** 32 - 1}, 'number_of_loops 4294967295 make 8589934592'),
    (6000, {'number_of_loops': 1, 'goal_index': 1}, 'make 11999 way-points'),
])
def test_an_oversized_goal_is_refused_by_its_count_before_any_pose_is_converted(
        commander, count, fields, reason):
    # Issue 23: every pose of a 10**6-pose goal was converted before the count was checked
    # (40 s of the supervisor's only thread). The goal object as rclpy hands it over: here one
    # pose object a million times over (cheap to build), whose conversion would take seconds.
    pose = commander.pose(1.0, 2.0)
    goal = commander.FollowWaypoints.Goal(poses=[pose] * count, **fields)
    actions = commander.harness.supervisor.nav2
    start = time.perf_counter()
    with pytest.raises(GoalRejected, match=reason):
        actions.plan('follow_waypoints', goal)
    assert time.perf_counter() - start < 0.05


@pytest.mark.parametrize('count', [1, 2, 100, MAX_WAYPOINTS])
def test_a_goal_of_any_accepted_size_is_planned(commander, count):
    goal = commander.FollowWaypoints.Goal(
        poses=[commander.pose(float(i), float(i % 3)) for i in range(count)])
    start = time.perf_counter()
    plan = commander.harness.supervisor.nav2.plan('follow_waypoints', goal)
    assert plan.mission.n == count and time.perf_counter() - start < 2.0


def test_a_burst_of_goals_gets_an_answer_each(commander):
    # Issue 23: of 200 back-to-back goals 10 got an answer (the goal service kept the last 10
    # requests). A client that keeps its own answers (its goal service deep enough: rcl's
    # default of 10 loses answers on the client's side when it sends without spinning).
    from rclpy.action import ActionClient
    from rclpy.qos import QoSProfile
    client = ActionClient(commander.node, commander.FollowWaypoints, 'follow_waypoints',
                          goal_service_qos_profile=QoSProfile(depth=1000))
    harness = commander.harness
    harness._spin_until(client.server_is_ready, 10.0, 'the action server')
    refused = harness.supervisor.refused_goals
    goals = []
    for i in range(200):
        x = math.nan if i % 7 == 3 else 3.0 + 0.01 * i          # every 7th is refused
        goals.append(commander.FollowWaypoints.Goal(poses=[commander.pose(x, 1.0)]))
    goals.append(commander.FollowWaypoints.Goal(poses=[commander.pose(1.0, 1.0)] * 10001))
    futures = [client.send_goal_async(goal) for goal in goals]
    harness._spin_until(lambda: all(f.done() for f in futures), 30.0, '201 answers')
    accepted = [f.result().accepted for f in futures]
    assert accepted == [i % 7 != 3 for i in range(200)] + [False]
    assert harness.supervisor.refused_goals == refused + accepted.count(False)
    # The last accepted goal is the mission; the others were pre-empted (aborted), as Nav2's.
    last = max(i for i in range(200) if accepted[i])
    np.testing.assert_allclose(harness.supervisor.mission.waypoints, [[3.0 + 0.01 * last, 1.0]])


def test_cancel_stops_the_mission(commander):
    handle = commander.follow_waypoints(FAR)
    commander.harness.run(until_s=2.0)
    cancel = commander.harness.spin_until_future(handle.cancel_goal_async())
    assert len(cancel.goals_canceling) == 1
    answer = commander.wait_for_result(handle)
    assert answer.status == STATUS_CANCELED
    assert commander.harness.supervisor.mission is None
    result = commander.harness.run(until_s=commander.harness.simulator.t + 1.0)
    assert np.all(result.tau[-5:] == 0.0)   # the controller holds a zero wrench


def test_a_new_goal_preempts_the_one_in_progress(commander):
    first = commander.follow_waypoints(FAR)
    commander.harness.run(until_s=2.0)
    second = commander.go_to_pose(*SHORT[0])
    assert second.accepted
    answer = commander.wait_for_result(first, limit_s=4.0)
    assert answer.status == STATUS_ABORTED
    assert answer.result.error_code == 0   # Nav2's pre-empted goal: an empty result
    assert 'preempted by a new navigate_to_pose goal' in answer.result.error_msg
    np.testing.assert_array_equal(commander.harness.supervisor.mission.waypoints, [SHORT[0]])
    assert commander.wait_for_result(second).status == STATUS_SUCCEEDED


def test_a_topic_goal_preempts_an_action_goal(commander):
    handle = commander.follow_waypoints(FAR)
    commander.harness.run(until_s=1.0)
    pub = commander.node.create_publisher(Path, 'waypoints', qos.LATCHED)
    pub.publish(points_to_path(SHORT))
    answer = commander.wait_for_result(handle, limit_s=3.0)
    assert answer.status == STATUS_ABORTED
    assert 'a new mission from waypoints topic' in answer.result.error_msg


def test_the_cancel_service_aborts_an_action_goal(commander):
    handle = commander.follow_waypoints(FAR)
    commander.harness.run(until_s=1.0)
    client = commander.node.create_client(Trigger, '/supervisor/cancel')
    commander.harness._spin_until(client.service_is_ready, 10.0, '~/cancel')
    commander.harness.spin_until_future(client.call_async(Trigger.Request()))
    answer = commander.wait_for_result(handle, limit_s=3.0)
    assert answer.status == STATUS_ABORTED
    assert 'cancelled by ~/cancel' in answer.result.error_msg


def test_without_nav2_msgs_there_are_no_actions():
    # No ros_interfaces fixture here: nav2_msgs is not importable (PyPI has no wheel of it).
    with pytest.raises(ImportError):
        import nav2_msgs.action  # noqa: F401
    scenario = load_scenario('ros_waypoints').with_overrides(duration=1.0)
    with Harness(scenario, send_mission=False) as harness:
        assert harness.supervisor.nav2 is None
        assert harness.run().steps > 0   # and the topics still serve


def test_a_goal_in_map_is_transformed_into_the_odometry_frame(commander):
    # map -> odom is the supervisor's map_to_odom (the identity): map is ENU, x east.
    handle = commander.follow_waypoints([[0.0, 4.0], [2.0, 6.0]], frame='map')
    assert handle.accepted
    commander.harness.spin_for(0.2)
    np.testing.assert_allclose(commander.harness.supervisor.mission.waypoints,
                               [[4.0, 0.0], [6.0, 2.0]], atol=1e-12)


def yaw_limited(torque, duration, rule):
    """Return ros_waypoints at 20 Hz with ``torque`` N m of yaw torque and the miss ``rule``."""
    return load_scenario('ros_waypoints').with_overrides(
        duration=duration, control_period=0.05, integration_step=0.05,
        limits=ActuatorLimits(0.0, torque), mission=Mission(np.array(SHORT), 1.0, 0.5, rule))


@pytest.mark.parametrize('commander', [yaw_limited(0.3, 130.0, MissRule(max_failed_approaches=3))],
                         indirect=True, ids=['yaw_0.3_three_approaches'])
def test_number_of_recoveries_counts_the_failed_approaches(commander):
    # 4 m abeam with 0.3 N m of yaw torque: the vehicle overshoots, turns and comes back, three
    # times (failed approaches at about 8, 56 and 112 s offline).
    handle = commander.go_to_pose(0.0, 4.0)
    answer = commander.wait_for_result(handle, limit_s=130.0, chunk_s=5.0)
    assert answer.status == STATUS_ABORTED
    recoveries = [f.number_of_recoveries for f in commander.feedback]
    assert recoveries == sorted(recoveries) and recoveries[0] == 0
    assert set(recoveries) == {0, 1, 2}   # the third failed approach ends the goal
    events = commander.harness.supervisor.supervisor.events
    assert [e.kind.value for e in events] == ['failed_approach'] * 3 + ['goal_failed']


@pytest.mark.parametrize('commander', [load_scenario('ros_3d').with_overrides(duration=30.0)],
                         indirect=True, ids=['ros_3d'])
def test_a_6dof_goal_flies_its_poses_depths_and_one_too_deep_is_refused(commander):
    # plant 6dof (issue 21): the poses' z (NED, down) are the way-points' depths.
    poses = [commander.pose(10.0, 0.0), commander.pose(20.0, 0.0)]
    poses[0].pose.position.z, poses[1].pose.position.z = 3.0, 4.0
    handle = commander.send(commander.follow, commander.FollowWaypoints.Goal(poses=poses))
    assert handle.accepted
    commander.harness.run(until_s=1.0)
    supervisor = commander.harness.supervisor
    assert supervisor.mission.n == 2 and supervisor.depths == (3.0, 4.0)
    deep = commander.pose(10.0, 5.0)
    deep.pose.position.z = 150.0          # below the REMUS 100's 100 m
    refused = supervisor.refused_goals
    answer = commander.wait_for_result(commander.go_to_pose_stamped(deep), limit_s=5.0)
    assert answer.status == STATUS_ABORTED
    assert supervisor.refused_goals == refused + 1 and supervisor.depths == (3.0, 4.0)
