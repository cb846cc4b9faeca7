"""Flying on a navigation solution (issue 15): estimator, near-goal, DP settle, ball window."""

from dataclasses import replace
import math

from auv_smc_ros.core.control.command import command_for_plan
from auv_smc_ros.core.control.config import ControllerConfig
from auv_smc_ros.core.control.smc import dp_control, waypoint_control
from auv_smc_ros.core.control.tuning import (ball_margin, CURRENT_OBSERVER_BANDWIDTH,
                                             tune_for_navigation)
from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.estimation.estimator import EstimatorConfig, StateEstimator
from auv_smc_ros.core.estimation.navigation import navigation_preset
from auv_smc_ros.core.guidance.supervisor import WaypointSupervisor
from auv_smc_ros.core.guidance.waypoints import Mission, Passing
from auv_smc_ros.core.model.vehicle import VehicleParams
from auv_smc_ros.core.scenario import load_scenario, parse_scenario, scenario_to_mapping
from auv_smc_ros.core.simulation.batch import simulate_scenario_seeds
from auv_smc_ros.core.simulation.metrics import trajectory_metrics
from auv_smc_ros.core.validation import RateMonitor
import numpy as np
import pytest

MS = 10_000_000   # one 100 Hz control period [ns]


def test_estimator_predicts_between_samples_with_the_model_and_the_command():
    estimator = StateEstimator(EstimatorConfig(True), VehicleParams())
    x0 = np.array([[0.0, 0.0, 0.0, 0.5, 0.0, 0.0]])
    estimator.predict(0, np.zeros(2))
    assert estimator.state is None
    estimator.correct(0, x0)
    # 0.1 s with the surge force that balances the damping: u stays 0.5, x grows 0.05.
    tau = np.array([8.81 * 0.5, 0.0])
    for k in range(1, 11):
        estimator.predict(k * MS, tau)
    np.testing.assert_allclose(estimator.state[0], [0.05, 0, 0, 0.5, 0, 0], atol=1e-12)
    # Disabled: the sample is held, whatever the command.
    held = StateEstimator(EstimatorConfig(False), VehicleParams())
    held.correct(0, x0)
    held.predict(MS, tau)
    held.predict(2 * MS, tau)
    np.testing.assert_array_equal(held.state, x0)


def test_corrections_follow_the_time_constants_and_the_bias_learns_a_constant_push():
    config = EstimatorConfig(True, position_time=2.0, velocity_time=0.5, bias_time=2.0)
    estimator = StateEstimator(config, VehicleParams())
    estimator.predict(0, np.zeros(2))
    estimator.correct(0, np.zeros((1, 6)))
    # A position 1 m off, seen every 50 ms: after 2 s the estimate has moved 1 - e^-1 of it.
    for k in range(1, 201):
        estimator.predict(k * MS, np.zeros(2))
        if k % 5 == 0:
            estimator.correct(k * MS, np.array([[1.0, 0, 0, 0, 0, 0]]))
    assert estimator.state[0, 0] == pytest.approx(1 - math.exp(-1), abs=0.02)
    # The true vehicle is pushed by 0.1 m/s^2 the model does not know: the bias finds it, and
    # the velocity estimate is not left behind.
    vehicle = VehicleParams()
    estimator = StateEstimator(EstimatorConfig(True, velocity_time=0.5, bias_time=2.0), vehicle)
    true = np.zeros(6)
    estimator.predict(0, np.zeros(2))
    estimator.correct(0, true[None])
    for k in range(1, 3001):
        u_dot = vehicle.M1 * vehicle.X_u * true[3] + 0.1
        true = true + 0.01 * np.array([true[3], 0, 0, u_dot, 0, 0])
        estimator.predict(k * MS, np.zeros(2))
        estimator.correct(k * MS, true[None])
    assert estimator.bias[0, 0] == pytest.approx(0.1, rel=0.05)
    assert abs(estimator.state[0, 3] - true[3]) < 1e-3


def test_a_delayed_sample_is_compared_with_the_estimate_of_its_own_time():
    config = EstimatorConfig(True, position_time=1e-6)      # take the sample's position fully
    estimator = StateEstimator(config, VehicleParams())
    x = np.array([[0.0, 0.0, 0.0, 1.0, 0.0, 0.0]])
    tau = np.array([8.81, 0.0])                              # holds u = 1 m/s
    estimator.predict(0, tau)
    estimator.correct(0, x)
    for k in range(1, 11):
        estimator.predict(k * MS, tau)
    # A sample of t = 0.05 s, seen at 0.1 s, says x was 0.55 (0.5 m ahead of the prediction):
    # the estimate now is the prediction shifted by 0.5 m, not the sample's 0.55.
    estimator.correct(5 * MS, np.array([[0.55, 0.0, 0.0, 1.0, 0.0, 0.0]]))
    assert estimator.state[0, 0] == pytest.approx(0.1 + 0.5, abs=1e-6)


def test_estimator_drops_a_diverged_estimate_and_refuses_bad_parameters():
    estimator = StateEstimator(EstimatorConfig(True), VehicleParams())
    estimator.predict(0, np.zeros(2))
    estimator.correct(0, np.array([[0, 0, 0, 1e308, 0, 0]]))
    with np.errstate(all='ignore'):
        estimator.predict(MS, np.array([1e308, 0.0]))
    assert not estimator.has_sample[0]
    for field, value in (('position_time', 0.0), ('velocity_time', -1.0),
                         ('bias_time', math.inf), ('heading_time', 'slow')):
        with pytest.raises(ConfigError, match=f'estimator.{field} .*{value!r}'):
            EstimatorConfig(True, **{field: value})
    data = scenario_to_mapping(load_scenario('ros_dp'))
    data['controller']['estimator'] = {'enabled': 'yes'}
    with pytest.raises(ConfigError, match="controller.estimator.enabled .*'yes'"):
        parse_scenario(data, source='x.yaml')


def test_the_law_never_raises_on_an_overflowing_state():
    command = command_for_plan(np.array([1e200, 0, 0, 1e200, 0, 0]), np.array([[0.0, 0.0]]),
                               0.5, ControllerConfig())
    assert command.nonfinite and (command.tau_u, command.tau_r) == (0.0, 0.0)


def test_dp_settles_inside_the_ball_by_the_declared_margin():
    scenario = load_scenario('ros_dp')
    settled = scenario.with_overrides(controller=replace(
        scenario.controller, dp=replace(scenario.controller.dp, settle=0.2)))
    assert trajectory_metrics(settled.run())['final_distance'] == pytest.approx(0.3, abs=1e-3)
    with pytest.raises(ConfigError, match='dp.settle .*-0.1'):
        replace(scenario.controller.dp, settle=-0.1)


@pytest.mark.parametrize('law', ['dp', 'waypoint'])
def test_near_goal_blend_is_continuous_and_bounded(law):
    config = replace(ControllerConfig(), lemma1_radius=0.2, lemma1_blend=0.2)
    distances = np.linspace(0.0, 0.6, 6001)
    x = np.zeros((distances.size, 6))
    x[:, 3], x[:, 4], x[:, 5] = 0.3, 0.02, 0.05
    target = np.column_stack((distances * np.cos(0.4), distances * np.sin(0.4)))
    out = dp_control(x, target, 0.5, config) if law == 'dp' else \
        waypoint_control(x, target, config)
    # The 1/e terms act only above 0.2 m: bounded commands, no step anywhere (a switch at the
    # radius would jump by the difference of the two laws).
    assert np.all(np.isfinite(out.tau_r)) and np.abs(out.tau_r).max() < 60
    assert np.abs(np.diff(out.tau_u)).max() < 0.05 and np.abs(np.diff(out.tau_r)).max() < 0.5
    assert set(np.unique(out.mode[distances < 0.3])) == {3}


def test_ball_window_does_not_switch_on_one_noisy_sample():
    mission = Mission(np.array([[10.0, 0.0], [20.0, 0.0]]), 1.0, 0.5, ball_window=0.45)
    supervisor = WaypointSupervisor(mission)
    for k, x in enumerate((7.0, 7.2, 7.4, 7.6)):
        supervisor.update(0.1 * k, (x, 0.0))
    assert supervisor.update(0.4, (9.5, 0.0)) == 0          # one sample inside: no switch
    for k, x in enumerate((8.8, 9.2, 9.4, 9.6)):
        supervisor.update(0.5 + 0.1 * k, (x, 0.0))
    assert supervisor.sigma == 1 and supervisor.switch_times == [pytest.approx(0.8)]
    plain = WaypointSupervisor(replace(mission, ball_window=0.0))
    assert plain.update(0.0, (9.5, 0.0)) == 1               # the paper: the first sample


def test_tuning_is_tied_to_the_declared_accuracy_and_idempotent():
    scenario = load_scenario('ros_waypoints')
    sigma = math.hypot(0.05, 0.05)
    # The ball margin: 3.5 x the accuracy of the 5-sample mean, at most 0.6 eps_i, leaving a
    # ball of at least 1.5 x that accuracy.
    low_margin = 3.5 * math.sqrt(0.05 ** 2 + 0.05 ** 2 / 5)
    high_margin = 1.0 - 1.5 * math.sqrt(0.5 ** 2 + 0.5 ** 2 / 5)
    # The yaw channels: 3 s and 1 s at medium's noise densities (0.5 deg and 0.3 deg/s at
    # 20 Hz), in proportion below (0.2 deg, 0.1 deg/s at 100 Hz), kept above (high).
    low_heading, low_yaw = (3.0 * 0.2 * 0.1 / (0.5 * math.sqrt(0.05)),
                            1.0 * 0.1 * 0.1 / (0.3 * math.sqrt(0.05)))
    for level, settle, radius, phi, position_time, margin, yaw_times in (
            ('low', 3 * sigma, sigma, 0.3, 5.0, low_margin, (low_heading, low_yaw)),
            ('medium', 0.25, 0.1, 0.5, 20.0, 0.6, (3.0, 1.0)),
            ('high', 0.25, 0.1, 0.5, 20.0, high_margin, (3.0, 1.0))):
        nav = navigation_preset(level)
        controller, mission = tune_for_navigation(scenario.controller, scenario.mission, nav,
                                                  0.01)
        assert controller.dp.settle == pytest.approx(settle)
        assert controller.lemma1_radius == pytest.approx(radius)
        assert controller.lemma1_blend == controller.lemma1_radius
        assert controller.dp.phi == controller.waypoint.phi == pytest.approx(phi)
        assert controller.estimator.position_time == pytest.approx(position_time)
        assert (controller.estimator.heading_time, controller.estimator.yaw_rate_time) \
            == pytest.approx(yaw_times)
        assert controller.estimator.enabled
        assert mission.ball_window == pytest.approx(4.5 / nav.rate)
        assert ball_margin(nav, mission.acceptance_radius) == pytest.approx(margin)
        if level == 'low':   # 3.5 sigma_t fits in 0.6 eps_i: fly-by within eps_i - margin
            assert mission.passing is Passing.FLY_BY
            assert mission.ball_margin == pytest.approx(margin)
        else:                # it does not: fly-over way-points (no margin)
            assert mission.passing is Passing.FLY_OVER and mission.ball_margin == 0.0
        assert tune_for_navigation(controller, mission, nav, 0.01) == (controller, mission)
    # A channel without noise: one odometry period (a gain of 1 - 1/e per sample).
    exact_heading = replace(navigation_preset('low'), heading_noise_deg=0.0)
    assert tune_for_navigation(scenario.controller, scenario.mission, exact_heading, 0.01)[0] \
        .estimator.heading_time == pytest.approx(0.01)
    assert tune_for_navigation(scenario.controller, scenario.mission, navigation_preset('off'),
                               0.01) == (scenario.controller, scenario.mission)
    tuned = scenario.with_overrides(navigation='medium', tuning='navigation')
    assert parse_scenario(scenario_to_mapping(tuned)) == tuned


def test_batch_equals_single_runs_with_the_estimator_and_the_ball_window():
    scenario = load_scenario('ros_waypoints').with_overrides(
        duration=20.0, uncertainty=0.2, tuning='navigation',
        navigation=replace(navigation_preset('medium'), latency=0.1, dropout=0.1))
    batch = simulate_scenario_seeds(scenario, [1, 2], record=True)
    for i, seed in enumerate((1, 2)):
        single = scenario.with_overrides(seed=seed).run()
        np.testing.assert_array_equal(batch.state[:, i], single.state)
        np.testing.assert_array_equal(batch.tau[:, i], single.tau)
        np.testing.assert_array_equal(batch.sigma[:, i], single.sigma)


@pytest.mark.parametrize('name', ['ros_dp', 'ros_waypoints'])
def test_the_tuned_design_meets_the_low_noise_targets(name):
    # A regression guard of the campaign's figures (README): reached, TV <= 10 x, energy <= 2 x
    # and peaks <= 1.5 x the same design on the exact state.
    for seed in (0,):
        scenario = load_scenario(name).with_overrides(navigation='low', tuning='navigation',
                                                      uncertainty=0.2, seed=seed)
        noisy = trajectory_metrics(scenario.run())
        exact = trajectory_metrics(scenario.with_overrides(navigation='off').run())
        assert noisy['reached']
        for key, factor in (('tv_tau_u', 10), ('tv_tau_r', 10), ('control_energy', 2),
                            ('max_abs_tau_u', 1.5), ('max_abs_tau_r', 1.5)):
            assert noisy[key] <= factor * exact[key], key
        # The paper's design on the same odometry is far off.
        paper = trajectory_metrics(scenario.with_overrides(
            tuning='none', controller=load_scenario(name).controller,
            mission=load_scenario(name).mission).run())
        assert paper['tv_tau_u'] > 100 * exact['tv_tau_u']


def test_rate_monitor_measures_slow_odometry():
    monitor = RateMonitor(count=10)
    for k in range(9):
        monitor.add(k * 5 * MS)
    assert monitor.rate() is None
    monitor.add(9 * 5 * MS)
    monitor.add(9 * 5 * MS)                                   # a resend is not a sample
    assert monitor.rate() == pytest.approx(20.0)
    assert monitor.slower_than(100.0) == pytest.approx(20.0)
    assert monitor.slower_than(20.0) is None and monitor.slower_than(0.0) is None


def test_the_prediction_is_the_relative_motion_in_the_current_the_laws_used():
    # In a 0.3 m/s cross current the still-water model misses the Munk moment and the drag of
    # the water speed; given the current, the prediction is the plant's (nominal vehicle).
    from auv_smc_ros.core.model.currents import ConstantCurrent
    from auv_smc_ros.core.model.vehicle import dynamics, PlantParams
    vehicle = VehicleParams()
    x0 = np.array([1.0, 2.0, 0.7, 0.5, 0.05, 0.02])
    tau = np.array([5.0, 1.0])
    current = (0.1, -0.28)
    expected = dynamics(0.0, x0, tau, PlantParams(vehicle, current=ConstantCurrent(*current)))
    estimator = StateEstimator(EstimatorConfig(True, bias_time=0.0), vehicle, count=3)
    np.testing.assert_allclose(estimator._derivative(x0, tau, np.zeros(3), current), expected,
                               rtol=1e-12, atol=1e-12)
    still = dynamics(0.0, x0, tau, PlantParams(vehicle))
    assert abs(still[5] - expected[5]) > 0.05      # the Munk moment: > 0.05 rad/s^2 here
    # N vehicles, each with its own current, give each the single vehicle's bits.
    states = np.array([x0, x0 + 0.1, x0 - 0.1])
    currents = (np.array([0.1, 0.0, -0.2]), np.array([-0.28, 0.3, 0.0]))
    config = EstimatorConfig(True, current_model=True)
    many = StateEstimator(config, vehicle, count=3)
    many.correct(0, states)
    many.predict(0, np.zeros((3, 2)))
    many.predict(MS, np.tile(tau, (3, 1)), currents)
    for i in range(3):
        one = StateEstimator(config, vehicle)
        one.correct(0, states[i:i + 1])
        one.predict(0, np.zeros(2))
        one.predict(MS, tau, (currents[0][i], currents[1][i]))
        np.testing.assert_array_equal(many.state[i], one.state[0])
        # Without current_model the current is not used: the still-water prediction.
        still = StateEstimator(EstimatorConfig(True), vehicle)
        still.correct(0, states[i:i + 1])
        still.predict(0, np.zeros(2))
        still.predict(MS, tau, (currents[0][i], currents[1][i]))
        assert not np.array_equal(still.state[0], one.state[0])


def test_the_tuned_design_flies_the_way_points_in_a_current():
    # With the still-water prediction the estimate was 23 deg and 1.4 m off on the exact state
    # in a 0.3 m/s current, and way-points 4-7 were given up; in the current: 7 deg, 0.22 m.
    scenario = load_scenario('ros_waypoints').with_overrides(
        navigation='low', tuning='navigation', uncertainty=0.2, seed=0, current=(0.3, 0.0))
    assert scenario.controller.estimator.current_model     # a declared current
    assert not scenario.with_overrides(current=None).controller.estimator.current_model
    trajectory = scenario.with_overrides(navigation='off').run()
    metrics = trajectory_metrics(trajectory)
    assert metrics['reached'] and metrics['visited'] and not metrics['missed_waypoints']
    error = trajectory.estimate - trajectory.state
    assert np.nanmax(np.hypot(error[:, 0], error[:, 1])) < 0.3
    assert np.nanmax(np.abs(np.degrees(np.angle(np.exp(1j * error[:, 2]))))) < 8.0


@pytest.mark.parametrize('level, before', [
    # low: the yaw channels' time constants as at medium (3 s, 1 s) and the paper's observer
    ('low', {'heading_time': 3.0, 'yaw_rate_time': 1.0, 'bandwidth': 0.5}),
    # medium (the reference accuracy: the yaw time constants were those): the paper's observer
    # and the 3 / 1 / 2 s of heading, yaw rate and velocity (fly-over in a current has 0.3 /
    # 0.1 / 0.3 s since issue 22, with which even the paper's observer reaches way-point 1)
    ('medium', {'heading_time': 3.0, 'yaw_rate_time': 1.0, 'velocity_time': 2.0,
                'bandwidth': 0.5})])
def test_the_tuned_design_flies_across_a_current_from_the_start(level, before):
    # 0.3 m/s across the first leg, on the exact state. Before, the estimator relied on its
    # model for 3 s of heading and 1 s of yaw rate while its current (the observer's, 0.5 rad/s,
    # 13 s to settle) was wrong: 0.57 m and 11.6 deg off within 6 s at low (0.81 m, 11.1 deg
    # at medium), way-point 1 (3 m ahead) given up. Tuned: every ball entered, the estimate
    # within 0.2 m and 5 deg.
    base = load_scenario('ros_waypoints').with_overrides(uncertainty=0.2, seed=0)
    still = base.with_overrides(navigation=level, tuning='navigation').controller
    assert still.current.bandwidth == base.controller.current.bandwidth == 0.5  # as written
    scenario = base.with_overrides(navigation=level, tuning='navigation', current=(0.3, 90.0))
    assert scenario.controller.current.bandwidth == CURRENT_OBSERVER_BANDWIDTH
    exact = scenario.with_overrides(navigation='off')
    bandwidth = before.pop('bandwidth')
    old = replace(exact.controller, estimator=replace(exact.controller.estimator, **before),
                  current=replace(exact.controller.current, bandwidth=bandwidth))
    for design, reached in ((exact, True), (exact.with_overrides(tuning='none', controller=old),
                                            False)):
        trajectory = design.run()
        metrics = trajectory_metrics(trajectory)
        assert metrics['reached'] is metrics['visited'] is reached
        assert (0 in metrics['missed_waypoints']) is not reached
        start = trajectory.t <= 6.0
        error = trajectory.estimate[start] - trajectory.state[start]
        heading = np.nanmax(np.abs(np.degrees(np.angle(np.exp(1j * error[:, 2])))))
        position = np.nanmax(np.hypot(error[:, 0], error[:, 1]))
        assert bool(position < 0.2 and heading < 5.0) is reached
