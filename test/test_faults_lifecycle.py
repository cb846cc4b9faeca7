"""Faults over the whole loop: restarts, simulator reset, actuator limits, odometry injected."""

import math

from auv_smc_ros.core.scenario import load_scenario
from auv_smc_ros.harness import Harness
from auv_smc_ros.nodes import qos
from auv_smc_ros.nodes.conversions import points_to_path, state_to_odometry
from nav_msgs.msg import Odometry, Path
import numpy as np
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_srvs.srv import Trigger

SHORT = [[3.0, 0.0], [5.0, 2.0]]


def final_distance(result, point):
    return float(np.hypot(result.state[-1, 0] - point[0], result.state[-1, 1] - point[1]))


def add_client(harness):
    client = Node('test_client', context=harness.context)
    harness.executor.add_node(client)
    harness.nodes.append(client)
    return client


def test_actuator_limits_clip_and_the_goal_is_still_reached():
    limits = {'max_surge_force': 15.0, 'max_yaw_torque': 5.0}
    with Harness(load_scenario('ros_dp'), controller_overrides=limits) as harness:
        result = harness.run()
        controller = harness.controller
        assert controller.clipped_surge > 0 and controller.clipped_yaw > 0
    assert result.metrics['reached'], result.metrics
    assert np.max(np.abs(result.tau[:, 0])) <= 15.0
    assert np.max(np.abs(result.tau[:, 1])) <= 5.0
    assert final_distance(result, (8.0, 10.0)) == pytest.approx(0.5, abs=0.01)


def test_restarted_controller_resumes_the_mission():
    with Harness(load_scenario('ros_dp')) as harness:
        first = harness.run(until_s=10.0)
        old = harness.controller
        new = harness.restart('controller')
        assert new is harness.controller and new is not old and old not in harness.nodes
        result = harness.run()
        assert new.commands > 0
    assert first.t[-1] == pytest.approx(10.0)
    assert result.metrics['reached'], result.metrics
    assert final_distance(result, (8.0, 10.0)) == pytest.approx(0.5, abs=0.01)
    # The run went on from where it stopped: no sample was lost or unanswered.
    assert result.metrics['unanswered_odometry'] == 0
    assert np.all(np.diff(result.t) > 0)


@pytest.fixture
def waypoint_harness():
    scenario = load_scenario('ros_waypoints').with_overrides(duration=60.0)
    mission = scenario.mission.__class__([[3.0, 0.0], [6.0, 3.0], [9.0, 3.0]],
                                         scenario.mission.acceptance_radius,
                                         scenario.mission.final_radius)
    with Harness(scenario.with_overrides(mission=mission)) as harness:
        yield harness


def test_supervisor_taking_over_resumes_at_the_current_waypoint(waypoint_harness):
    harness = waypoint_harness
    harness.run(until_s=12.0)
    sigma = harness.supervisor.supervisor.sigma
    assert sigma == 1
    new = harness.restart('supervisor', handover=True)
    assert new.resumed_from == sigma and new.supervisor.sigma == sigma
    result = harness.run()
    assert result.metrics['reached'], result.metrics
    # It never steered back to p_1: the first ball was visited once, at about 4 s.
    assert len(result.metrics['switch_times']) == 2
    assert result.metrics['switch_times'][0] < 12.0


def test_supervisor_crash_and_respawn_starts_the_mission_again(waypoint_harness):
    harness = waypoint_harness
    harness.run(until_s=12.0)
    new = harness.restart('supervisor')
    assert new.resumed_from is None and new.supervisor.sigma == 0
    result = harness.run()
    # Back via p_1: the metrics cover the mission since it started again at 12 s.
    assert result.metrics['mission_start_time'] >= 12.0
    assert len(result.metrics['switch_times']) == 2
    assert result.metrics['reached'], result.metrics
    assert final_distance(result, (9.0, 3.0)) == pytest.approx(0.5, abs=0.01)


def test_supervisor_crash_and_respawn_resumes_from_the_nearest_leg(waypoint_harness):
    harness = waypoint_harness
    harness.run(until_s=12.0)
    assert harness.supervisor.supervisor.sigma == 1   # on the leg p_1 -> p_2
    harness.node_params['supervisor']['resume'] = 'nearest_leg'
    new = harness.restart('supervisor')
    result = harness.run()
    assert new.resumed_from == 1
    # Straight on towards p_2: never back to p_1 (which is behind the vehicle).
    x_after = result.state[result.t > 12.0, 0]
    assert x_after.min() >= result.state[result.t <= 12.0, 0][-1] - 0.05
    assert final_distance(result, (9.0, 3.0)) == pytest.approx(0.5, abs=0.01)
    assert result.state[-1, 0] > 8.0


def test_simulator_reset_restarts_cleanly_and_the_mission_runs_again():
    scenario = load_scenario('ros_waypoints').with_overrides(duration=80.0)
    with Harness(scenario, send_mission=False) as harness:
        client = add_client(harness)
        harness.supervisor.set_parameters([Parameter('waypoints', value=[3.0, 0.0, 5.0, 2.0])])
        harness.run(until_s=6.0)
        assert harness.simulator.state[0] > 1.0
        reset = client.create_client(Trigger, '/simulator/reset')
        harness._spin_until(reset.service_is_ready, 10.0, 'reset')
        assert harness.spin_until_future(reset.call_async(Trigger.Request())).success
        np.testing.assert_array_equal(harness.simulator.state, scenario.initial_state)
        start = client.create_client(Trigger, '/supervisor/start')
        harness._spin_until(start.service_is_ready, 10.0, 'start')
        assert harness.spin_until_future(start.call_async(Trigger.Request())).success
        assert harness.supervisor.supervisor.sigma == 0
        result = harness.run()
    after = result.t > 6.0
    assert result.state[after][0, 0] == pytest.approx(0.0, abs=0.01)   # from initial_state
    assert result.metrics['reached'], result.metrics
    assert final_distance(result, SHORT[-1]) == pytest.approx(0.5, abs=0.01)
    assert result.metrics['mission_start_time'] >= 6.0


def test_plan_whose_first_point_holds_the_vehicle_goes_straight_on():
    scenario = load_scenario('ros_waypoints').with_overrides(duration=60.0)
    with Harness(scenario, send_mission=False) as harness:
        client = add_client(harness)
        pub = client.create_publisher(Path, 'waypoints', qos.LATCHED)
        pub.publish(points_to_path([[0.3, 0.0], [4.0, 3.0]]))   # p_1 holds the vehicle
        harness._spin_until(lambda: harness.supervisor.supervisor is not None, 5.0, 'goal')
        result = harness.run()
        # sigma passed p_1 at the first odometry (t = 0), before any plan went out.
        assert harness.supervisor.supervisor.switch_times == [0.0]
        assert harness.supervisor.supervisor.sigma == 1
    assert result.metrics['time_to_ball'] is not None
    assert final_distance(result, (4.0, 3.0)) == pytest.approx(0.5, abs=0.01)


def test_injected_bad_odometry_does_not_disturb_a_lockstep_run():
    with Harness(load_scenario('ros_dp')) as harness:
        client = add_client(harness)
        pub = client.create_publisher(Odometry, 'odom', qos.STREAM)
        harness.run(until_s=5.0)
        harness._spin_until(lambda: pub.get_subscription_count() >= 3, 10.0, 'odom subs')
        stamp = harness.simulator.stamp_ns
        bad = [state_to_odometry([math.nan, 0, 0, 0, 0, 0], stamp),
               state_to_odometry([50.0, 50.0, 0, 0, 0, 0], stamp - 1_000_000_000),
               state_to_odometry([50.0, 50.0, 0, 0, 0, 0], stamp + 100_000_000_000)]
        zero_q = state_to_odometry([50.0, 50.0, 0, 0, 0, 0], stamp)
        zero_q.pose.pose.orientation.w = 0.0
        bad.append(zero_q)
        for msg in bad:
            pub.publish(msg)
        harness.spin_for(0.3)
        assert harness.controller.rejected_odometry == 4
        assert harness.supervisor.rejected_odometry == 4
        result = harness.run()
        # The monitor saw the injected samples too: judge by the simulator's own state.
        state = harness.simulator.state
        assert harness.simulator.finished and harness.simulator.t < 40.0
    assert np.hypot(state[0] - 8.0, state[1] - 10.0) == pytest.approx(0.5, abs=0.01)
    assert np.all(np.isfinite(result.tau))
