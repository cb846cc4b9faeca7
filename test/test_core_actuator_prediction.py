"""The current observer fed the wrench the REMUS actuators exert (issue 22), and waypoint_turns."""

from dataclasses import replace
import math

from auv_smc_ros.core.control.actuator_prediction import ActuatorPrediction, servo_angle
from auv_smc_ros.core.control.config import CurrentWrench
from auv_smc_ros.core.control.current_observer import CurrentTracker
from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.model.actuators import (actuator_rates, actuator_wrench, allocate,
                                              RemusActuators)
from auv_smc_ros.core.scenario import load_scenario
from auv_smc_ros.core.simulation.batch import simulate_scenario_seeds
from auv_smc_ros.core.simulation.metrics import trajectory_metrics, waypoint_turns
import numpy as np
import pytest


def _survey(wrench, **overrides):
    scenario = load_scenario('remus_survey').with_overrides(**overrides)
    current = replace(scenario.controller.current, wrench=wrench)
    return scenario.with_overrides(controller=replace(scenario.controller, current=current))


def test_the_prediction_follows_the_propeller_lag_and_the_servo():
    actuators = RemusActuators()
    prediction = ActuatorPrediction(actuators)
    x = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0])
    assert prediction.applied(x, 0.0, (0.0, 0.0), None).tolist() == [0.0, 0.0, 0.0]
    # 20 N asked at 1 m/s: nothing yet (the propeller was stopped over the first period) ...
    first = prediction.applied(x, 0.02, (20.0, 0.0), None)
    assert first[0] == 0.0
    # ... then the rpm rises with its 1 s lag towards the allocator's command.
    second = prediction.applied(x, 0.04, (20.0, 0.0), None)
    rpm_cmd = float(allocate(20.0, 0.0, 1.0, 0.0, 0.0, actuators).rpm)
    assert prediction.rpm == pytest.approx(rpm_cmd * (1.0 - math.exp(-0.04)), rel=1e-9)
    # (at 1 m/s a propeller spinning up from rest still brakes: K_T(J) < 0 at large J)
    spun_up = actuator_wrench(rpm_cmd * (1.0 - math.exp(-0.02)), 0.0, 1.0, 0.0, 0.0, actuators)
    assert second[0] == pytest.approx(spun_up.X, rel=1e-9) and second[0] < 20.0
    # The rudder is rate limited (30 deg/s): 0.6 deg after 0.02 s of a hard-over command.
    prediction.applied(x, 0.06, (20.0, -100.0), None)
    assert prediction.rudder == pytest.approx(math.radians(0.6), rel=1e-6)
    wrench = prediction.applied(x, 0.08, (20.0, -100.0), None)
    expected = actuator_wrench(prediction.rpm, prediction.rudder, 1.0, 0.0, 0.0, actuators)
    assert wrench[1] != 0.0 and abs(wrench[1]) < abs(expected.N) + 1e-12
    # A long gap: stopped and neutral again.
    prediction.applied(x, 5.0, (20.0, 0.0), None)
    assert prediction.rpm == 0.0 and prediction.rudder == 0.0


def test_the_servo_is_the_plants_rate_limited_lag_solved_exactly():
    actuators = RemusActuators()
    for start, command, dt in ((0.0, 0.3, 0.02), (0.0, 0.3, 0.7), (0.1, 0.08, 0.05),
                               (0.2, -0.26, 1.0)):
        delta, steps = start, 20000
        for _ in range(steps):
            delta += dt / steps * actuator_rates(0.0, delta, 0.0, command, actuators)[1]
        assert servo_angle(start, command, dt, actuators) == pytest.approx(delta, abs=1e-5)


def test_the_prediction_broadcasts_like_one_vehicle():
    actuators = RemusActuators()
    rows = np.array([[0.0, 0.0, 0.1, 0.8, 0.05, 0.01], [0.0, 0.0, -0.3, 1.4, -0.1, 0.02]])
    taus = np.array([[30.0, 0.5], [10.0, -1.0]])
    current = (np.array([0.1, -0.2]), np.array([0.3, 0.0]))
    many = ActuatorPrediction(actuators)
    ones = [ActuatorPrediction(actuators), ActuatorPrediction(actuators)]
    for k in range(4):
        got = many.applied(rows + 0.01 * k, 0.02 * k, taus, current)
        for i, one in enumerate(ones):
            want = one.applied(rows[i] + 0.01 * k, 0.02 * k, taus[i],
                               (float(current[0][i]), float(current[1][i])))
            np.testing.assert_allclose(got[i], want, rtol=1e-12, atol=1e-12)


def test_the_wrench_setting_validates_and_defaults_to_the_command():
    scenario = load_scenario('ros_waypoints')
    assert scenario.controller.current.wrench is CurrentWrench.COMMAND
    assert load_scenario('remus_survey').controller.current.wrench is CurrentWrench.ACTUATORS
    with pytest.raises(ConfigError, match='current.wrench'):
        replace(scenario.controller.current, wrench='thrust')
    # With ideal actuators there is nothing to predict: the tracker uses the command.
    tracker = CurrentTracker(load_scenario('remus_survey').controller)
    assert tracker.prediction is None


@pytest.mark.parametrize('direction', [90.0, 270.0])
def test_the_survey_across_a_current_reaches_with_the_actuators_wrench(direction):
    # Fed the command, the observer reads the spinning-up propeller as a 2.9 m/s current and
    # the vehicle spins out; fed the actuators' wrench it flies the survey (the first 60 s).
    before = _survey('command', current=(0.3, direction), duration=60.0).run()
    after = _survey('actuators', current=(0.3, direction), duration=60.0).run()
    spun, flown = trajectory_metrics(before), trajectory_metrics(after)
    assert spun['waypoint_turns'] > 3.0
    assert flown['waypoint_turns'] < 0.1
    assert np.max(np.abs(after.state[:, 5])) < 0.2
    assert np.hypot(*(after.state[-1, :2] - (80.0, 0.0))) < 15.0


def test_waypoint_turns_counts_per_target_and_the_batch_agrees():
    psi = np.concatenate([np.linspace(0.0, 5.0 * np.pi, 200), np.full(50, 5.0 * np.pi)])
    sigma = np.concatenate([np.zeros(120, dtype=int), np.ones(130, dtype=int)])
    turns = waypoint_turns(psi, sigma)
    assert turns == pytest.approx(2.5 * 119 / 199, rel=1e-9)   # 5 pi over 199 steps
    assert waypoint_turns(psi[:1], sigma[:1]) == 0.0
    scenario = _survey('actuators', current=(0.3, 90.0), duration=20.0, uncertainty=0.2)
    batch = simulate_scenario_seeds(scenario, [3, 4]).metrics
    for seed, metrics in zip([3, 4], batch):
        single = trajectory_metrics(scenario.with_overrides(seed=seed).run())
        assert metrics['waypoint_turns'] == pytest.approx(single['waypoint_turns'], rel=1e-9,
                                                          abs=1e-12)
        assert metrics['final_distance'] == pytest.approx(single['final_distance'], rel=1e-9)
