"""The three nodes over real DDS in one process: lockstep determinism, namespaces, bags."""

import threading

from auv_smc_ros.core.model.currents import GaussMarkov
from auv_smc_ros.core.scenario import load_scenario
from auv_smc_ros.core.simulation.metrics import trajectory_metrics
from auv_smc_ros.harness import Harness
import numpy as np
import pytest


def offline_prefix(scenario, rows):
    trajectory = scenario.run()
    assert trajectory.t.size >= rows
    return trajectory


@pytest.mark.parametrize('executor, duration, overrides', [
    ('events', 30.0, {}),
    ('events', 20.0, {'disturbance': 'case2', 'uncertainty': 0.2, 'seed': 3,
                      'current': (0.2, 45.0),   # physical, varying fast
                      'current_variation': GaussMarkov(speed_time_constant=5.0,
                                                       direction_time_constant=5.0,
                                                       sample_period=0.5, seed=2)}),
    ('single', 8.0, {}),
])
def test_lockstep_equals_offline_simulate_step_by_step(executor, duration, overrides):
    scenario = load_scenario('ros_waypoints').with_overrides(duration=duration, **overrides)
    with Harness(scenario, executor=executor) as harness:
        result = harness.run()
    trajectory = offline_prefix(scenario, result.t.size)
    rows = result.t.size
    assert rows == trajectory.t.size  # ran the whole duration
    np.testing.assert_allclose(result.t, trajectory.t, rtol=0, atol=1e-12)
    np.testing.assert_allclose(result.state[:, :2], trajectory.state[:, :2], rtol=0, atol=1e-9)
    np.testing.assert_allclose(result.state, trajectory.state, rtol=0, atol=1e-9)
    np.testing.assert_allclose(result.tau, trajectory.tau, rtol=0, atol=1e-7)
    np.testing.assert_array_equal(result.sigma, trajectory.sigma)
    offline = trajectory_metrics(trajectory)
    assert result.metrics['switch_times'] == pytest.approx(offline['switch_times'])
    assert result.metrics['reached'] == offline['reached']
    assert result.metrics['unanswered_odometry'] == 0


def test_mission_stops_when_complete_and_reaches_the_goal(tmp_path):
    scenario = load_scenario('ros_dp')
    bag = tmp_path / 'dp.mcap'
    with Harness(scenario, bag=str(bag)) as harness:
        result = harness.run()
    metrics = result.metrics
    assert metrics['reached'] and metrics['duration'] < scenario.duration
    assert abs(metrics['final_distance'] - 0.5) <= 0.01 and metrics['final_speed'] <= 1e-3
    for key in ('switch_times', 'dp_engaged_time', 'time_to_ball', 'tv_tau_u', 'tv_tau_r',
                'control_energy', 'max_abs_tau_u', 'max_abs_tau_r'):
        assert key in metrics
    # Recorded counts equal what went over the topics, read back by an independent reader.
    from rosbags.highlevel import AnyReader
    with AnyReader([bag]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        odom_conn = [c for c in reader.connections if c.topic == '/odom']
        last = None
        for connection, timestamp, raw in reader.messages(connections=odom_conn):
            last = reader.deserialize(raw, connection.msgtype)
    assert counts['/odom'] == result.t.size == len(harness.monitor.odom)
    assert counts['/wrench_cmd'] == len(harness.monitor.wrench)
    assert counts['/plan'] == len(harness.monitor.plan)
    assert counts['/diagnostics'] >= 2
    assert result.counts == {k: counts[k] for k in result.counts}
    assert last.pose.pose.position.x == pytest.approx(result.state[-1, 0], abs=1e-12)


def test_two_vehicles_in_one_process_do_not_see_each_other():
    first = load_scenario('ros_waypoints').with_overrides(duration=12.0)
    second = load_scenario('ros_dp').with_overrides(duration=12.0, disturbance='case1')
    results = {}

    def run(name, scenario):
        with Harness(scenario, namespace=f'/{name}', private_clock=True) as harness:
            topics = {n for n, _ in harness.simulator.get_topic_names_and_types()}
            results[name] = (harness.run(), topics)

    threads = [threading.Thread(target=run, args=('auv1', first)),
               threading.Thread(target=run, args=('auv2', second))]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=120)
    assert set(results) == {'auv1', 'auv2'}
    for name, scenario in (('auv1', first), ('auv2', second)):
        result, topics = results[name]
        assert f'/{name}/odom' in topics and f'/{name}/wrench_cmd' in topics
        trajectory = scenario.run()
        np.testing.assert_allclose(result.state[:, :2], trajectory.state[:, :2], atol=1e-9)
        np.testing.assert_allclose(result.tau, trajectory.tau, atol=1e-7)


def test_realtime_mode_measures_latency_and_missed_periods():
    scenario = load_scenario('ros_dp').with_overrides(duration=1.0)
    with Harness(scenario, mode='realtime', real_time_factor=2.0) as harness:
        result = harness.run()
    metrics = result.metrics
    assert metrics['mode'] == 'realtime'
    assert result.t[-1] == pytest.approx(1.0)
    assert metrics['latency_median_ms'] > 0 and metrics['latency_p99_ms'] >= \
        metrics['latency_median_ms']
    assert 'missed_periods' in metrics
    # every odometry got its command
    assert metrics['unanswered_odometry'] <= 1


def test_lockstep_with_actuator_limits_equals_offline_and_reruns_from_the_bag(tmp_path):
    from auv_smc_ros.analysis.rerun import rerun
    from auv_smc_ros.core.control.command import ActuatorLimits
    limits = ActuatorLimits(max_surge_force=15.0, max_yaw_torque=5.0)
    scenario = load_scenario('ros_dp').with_overrides(duration=15.0, limits=limits)
    bag = tmp_path / 'limited.mcap'
    with Harness(scenario, bag=str(bag)) as harness:
        result = harness.run()
        assert harness.controller.settings.limits == limits
        assert harness.controller.clipped_surge > 0 and harness.controller.clipped_yaw > 0
    trajectory = scenario.run()
    assert result.t.size == trajectory.t.size
    np.testing.assert_allclose(result.state, trajectory.state, rtol=0, atol=1e-9)
    np.testing.assert_allclose(result.tau, trajectory.tau, rtol=0, atol=1e-7)
    assert np.abs(result.tau).max(axis=0).tolist() == [15.0, 5.0]
    assert rerun(bag).ok
    # Limits given as controller overrides go into the bag's scenario record too.
    plain = scenario.with_overrides(limits=ActuatorLimits())
    overridden = tmp_path / 'overridden.mcap'
    with Harness(plain, bag=str(overridden), controller_overrides=limits.as_parameters()) as h:
        again = h.run()
    np.testing.assert_array_equal(again.tau, result.tau)
    checked = rerun(overridden)
    assert checked.ok and max(checked.max_diff) < 1e-9


def test_a_failed_goal_surfaces_through_the_nodes():
    from dataclasses import replace
    from auv_smc_ros.core.control.command import ActuatorLimits
    from auv_smc_ros.nodes import qos
    from auv_smc_ros.nodes.controller_status import controller_status
    from std_msgs.msg import String
    # ros_dp with 0.1 N m of yaw circles beside its goal: one failed approach fails it (43 s).
    base = load_scenario('ros_dp')
    mission = replace(base.mission, rule=replace(base.mission.rule, max_failed_approaches=1),
                      on_failure='surface')
    scenario = base.with_overrides(mission=mission, limits=ActuatorLimits(0.0, 0.1),
                                   duration=60.0, control_period=0.05, integration_step=0.05)
    offline = scenario.run()
    failed = trajectory_metrics(offline)['goal_failed_time']
    assert failed == pytest.approx(43.15)
    actions = []
    with Harness(scenario) as harness:
        assert harness.supervisor.settings.on_failure.value == 'surface'
        harness.monitor.create_subscription(String, 'failure_action',
                                            lambda msg: actions.append(msg.data),
                                            qos.LATCHED)
        result = harness.run()
        harness.spin_for(0.3)
        assert result.metrics['goal_failed_time'] == pytest.approx(failed, abs=1e-9)
        np.testing.assert_allclose(result.state, offline.state[:result.t.size], atol=1e-9)
        np.testing.assert_allclose(result.tau, offline.tau[:result.t.size], atol=1e-7)
        assert not np.any(result.tau[result.t >= failed - 1e-9])
        assert actions[-1] == 'surface' and '' in actions
        controller = harness.controller
        assert controller.surfacing and not len(controller.plan)
        _, message, values = controller_status(controller)
        assert message.startswith('goal failed: surfacing') and \
            values['failure_action'] == 'surface'
        harness.supervisor.cancel_mission('test')      # a cancel is no failure: ''
        harness.spin_for(0.3)
        assert actions[-1] == '' and not controller.surfacing


def test_missed_way_points_and_a_failed_goal_through_the_nodes():
    from auv_smc_ros.core.control.command import ActuatorLimits
    from diagnostic_msgs.msg import DiagnosticArray
    # 0.1 N m of yaw torque: turns of about 13 m radius, so the 1 m balls are passed beside.
    scenario = load_scenario('ros_waypoints').with_overrides(
        limits=ActuatorLimits(0.0, 0.1), duration=800.0, control_period=0.05,
        integration_step=0.05)
    offline = trajectory_metrics(scenario.run())
    assert offline['missed_waypoints'] and offline['goal_failed']
    reports = []
    with Harness(scenario) as harness:
        harness.monitor.create_subscription(
            DiagnosticArray, '/diagnostics',
            lambda msg: reports.extend(s for s in msg.status if 'supervisor' in s.name), 100)
        result = harness.run()
        harness.spin_for(0.3)
    metrics = result.metrics
    assert metrics['missed_waypoints'] == offline['missed_waypoints']
    assert metrics['goal_failed'] and metrics['goal_failed_time'] == pytest.approx(
        offline['goal_failed_time'], abs=1e-9)
    # The harness stops once the goal has failed (the vehicle holds), not at the duration.
    assert result.t[-1] < scenario.duration
    last = {kv.key: kv.value for kv in reports[-1].values}
    assert reports[-1].level == b'\x02' and last['goal'] == 'failed'
    assert int(last['missed_waypoints']) == len(offline['missed_waypoints'])
    assert last['missed'] == ' '.join(str(i + 1) for i in offline['missed_waypoints'])
    assert any(r.level == b'\x01' and 'missed' in r.message for r in reports)
