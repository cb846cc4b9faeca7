"""Online adaptation: the effectiveness estimates, the allocator's use of them, the switch."""

import math

from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.estimation.adaptation import (ActuatorGains, Adaptation,
                                                    AdaptationConfig, adapted_actuators,
                                                    EffectivenessEstimator)
from auv_smc_ros.core.estimation.estimator import EstimatorConfig, StateEstimator
from auv_smc_ros.core.model.actuators import (actuator_wrench, allocate, allocate_for_state,
                                              RemusActuators)
from auv_smc_ros.core.model.manoeuvres import turning_radius
from auv_smc_ros.core.model.vehicle import VehicleParams
from auv_smc_ros.core.scenario import load_scenario
from auv_smc_ros.core.scenario.loading import parse_scenario, scenario_to_mapping
from auv_smc_ros.core.simulation.batch import simulate_scenario_seeds
import numpy as np
import pytest

ACT = RemusActuators()
ON = AdaptationConfig(enabled=True)


def test_the_inversion_with_gains_delivers_the_demand_on_the_true_actuators():
    gains = ActuatorGains(0.8, 0.3)
    alloc = allocate(20.0, 0.5, 1.5, 0.0, 0.0, ACT, gains)
    # What a vehicle whose thrust and rudder lift are those fractions of the model's gets.
    true = actuator_wrench(alloc.rpm, alloc.rudder, 1.5, 0.0, 0.0, ACT, gains)
    assert true.N == pytest.approx(0.5, rel=1e-9)
    assert true.X == pytest.approx(20.0, rel=1e-9)
    plain = allocate(20.0, 0.5, 1.5, 0.0, 0.0, ACT)
    assert abs(alloc.rudder) == pytest.approx(abs(plain.rudder) / 0.3, rel=1e-9)
    # Gains of 1: the plain inversion, bit for bit.
    same = allocate(20.0, 0.5, 1.5, 0.0, 0.0, ACT, ActuatorGains(1.0, 1.0))
    assert (same.rpm, same.rudder) == (plain.rpm, plain.rudder)


def test_the_adapted_actuators_turn_wider_with_a_weaker_rudder():
    vehicle = VehicleParams()
    weak = adapted_actuators(ACT, ActuatorGains(1.0, 0.3))
    assert weak.rudder.N_uudr == pytest.approx(0.3 * ACT.rudder.N_uudr)
    assert weak.rudder.x_fin == pytest.approx(ACT.rudder.x_fin)
    assert turning_radius(1.0, vehicle, weak) > 2.0 * turning_radius(1.0, vehicle, ACT)


def test_config_is_validated_naming_the_field():
    with pytest.raises(ConfigError, match='adaptation.memory'):
        AdaptationConfig(memory=0.0)
    with pytest.raises(ConfigError, match='min_gain'):
        AdaptationConfig(min_gain=1.5)
    with pytest.raises(ConfigError, match='enabled'):
        AdaptationConfig(enabled='yes')
    with pytest.raises(ConfigError, match='max_boost'):
        AdaptationConfig(max_boost=0.5)
    assert Adaptation.parse(True) is Adaptation.ON and Adaptation.parse('off') is Adaptation.OFF
    with pytest.raises(ConfigError, match='adaptation'):
        Adaptation.parse('sometimes')


@pytest.mark.parametrize('rudder_gain', [0.15, 0.5, 2.0])
def test_the_remus_survey_learns_the_true_rudder_and_stays_bounded(rudder_gain):
    scenario = load_scenario('remus_survey').with_overrides(duration=150.0)
    single = scenario.run()
    assert single.gains is not None         # on by default with REMUS actuators
    from auv_smc_ros.core.model.true_plant import TrueVehicle
    from auv_smc_ros.core.model.vehicle import PlantParams
    from auv_smc_ros.core.simulation.simulate import simulate
    true = TrueVehicle.of(scenario.vehicle, rudder_gain=rudder_gain, thrust_gain=0.8)
    flown = simulate(scenario.mission, scenario.controller, PlantParams(true),
                     scenario.initial_state, scenario.duration, scenario.control_period,
                     limits=scenario.limits, actuators=scenario.remus, adaptation=ON)
    thrust, rudder = flown.gains[-1]       # the estimates
    assert rudder == pytest.approx(rudder_gain, rel=0.1)
    assert thrust == pytest.approx(0.8, rel=0.1)
    assert np.all((flown.gains >= ON.min_gain) & (flown.gains <= ON.max_gain))


def test_the_inversion_caps_the_boost_of_a_weak_rudder():
    estimator = EffectivenessEstimator(AdaptationConfig(True, max_boost=2.0), VehicleParams(),
                                       ACT)
    estimator.yaw.moment[:] = 0.3 * estimator.yaw.information     # an estimate of 0.3
    assert estimator.estimates_of(0).rudder_gain == pytest.approx(0.3)
    assert estimator.gains_of(0).rudder_gain == 0.5                 # 1 / max_boost
    estimator.yaw.moment[:] = 1.7 * estimator.yaw.information       # stronger: used as it is
    assert estimator.gains_of(0).rudder_gain == pytest.approx(1.7)
    assert EffectivenessEstimator(ON, VehicleParams(), ACT).config.max_boost == 1.0


def test_no_excitation_no_drift():
    # Straight and steady at 1.5 m/s, rudder neutral: the rudder estimate does not move.
    vehicle = VehicleParams()
    estimator = EffectivenessEstimator(ON, vehicle, ACT)
    z = np.array([0.0, 0.0, 0.0, 1.5, 0.0, 0.0])
    rpm = float(allocate(-vehicle.X_u * 1.5, 0.0, 1.5, 0.0, 0.0, ACT).rpm)
    estimator.rpm[:] = rpm      # the propeller already turning (the model starts stopped)
    for k in range(500):
        noisy = z + np.array([0, 0, 0, 0.0, 0.0, 0.002 * math.sin(k)])
        estimator.update(k * 20_000_000, noisy)
        estimator.applied(rpm, 0.0)
    assert estimator.gains_of(0).rudder_gain == 1.0
    assert estimator.gains_of(0).thrust_gain == pytest.approx(1.0, abs=0.02)


def test_off_is_the_model_and_the_batch_equals_the_single_runs():
    scenario = load_scenario('remus_survey').with_overrides(
        duration=40.0, plant_mismatch='rudder', uncertainty=0.2)
    off = scenario.with_overrides(adaptation='off')
    assert off.adaptation_config().enabled is False and off.run().gains is None
    seeds = [3, 5]
    batch = simulate_scenario_seeds(scenario, seeds, record=True, kernel='numpy')
    for i, seed in enumerate(seeds):
        single = scenario.with_overrides(seed=seed).run()
        np.testing.assert_array_equal(batch.state[:, i], single.state)
        np.testing.assert_array_equal(batch.tau[:, i], single.tau)


def test_the_switch_round_trips_through_the_file_and_defaults_by_actuators_and_tuning():
    survey = load_scenario('remus_survey')
    assert survey.adaptation is Adaptation.AUTO and survey.adaptation_config().enabled
    assert 'adaptation' not in scenario_to_mapping(survey)      # fingerprints unchanged
    ideal = load_scenario('ros_waypoints')
    assert not ideal.adaptation_config().enabled
    assert not ideal.controller.estimator.innovation_gate
    tuned = ideal.with_overrides(navigation='medium', tuning='navigation')
    assert tuned.controller.estimator.innovation_gate
    assert not tuned.with_overrides(adaptation='off').controller.estimator.innovation_gate
    mapping = scenario_to_mapping(survey.with_overrides(adaptation='off'))
    assert mapping['adaptation'] == 'off'
    assert parse_scenario(mapping).adaptation is Adaptation.OFF
    mapping['adaptation'] = 'maybe'
    with pytest.raises(ConfigError, match='adaptation'):
        parse_scenario(mapping)


def test_the_innovation_gate_follows_a_model_that_is_wrong():
    # A yaw rate the model does not predict (a constant 0.1 rad/s step): with the gate the
    # estimate reaches it sooner; with the model right (no step) the gate changes nothing.
    vehicle = VehicleParams()
    design = EstimatorConfig(True, heading_time=3.0, yaw_rate_time=1.0, velocity_time=2.0,
                             bias_time=0.0, innovation_sigma=(0.01, 0.02, 0.02, 0.005))
    gated = EstimatorConfig(**{**design.__dict__, 'innovation_gate': True})
    period = 50_000_000

    def fly(config, step):
        estimator = StateEstimator(config, vehicle)
        for k in range(41):
            estimator.predict(k * period, np.zeros((1, 2)))
            z = np.array([0, 0, 0, 0, 0, step if k > 0 else 0.0])
            estimator.correct(k * period, z)
        return estimator.state[0]

    assert abs(fly(gated, 0.1)[5] - 0.1) < 0.5 * abs(fly(design, 0.1)[5] - 0.1)
    np.testing.assert_array_equal(fly(gated, 0.0), fly(design, 0.0))
    with pytest.raises(ConfigError, match='innovation_sigma'):
        EstimatorConfig(innovation_sigma=(0.1, 0.0, 0.1, 0.1))


def test_the_allocator_uses_the_gains_of_the_state_it_allocates_at():
    estimator = EffectivenessEstimator(ON, VehicleParams(), ACT)
    z = np.array([0.0, 0.0, 0.0, 1.5, 0.0, 0.0])
    gains = estimator.update(0, z)
    assert float(gains.rudder_gain[0]) == 1.0       # the prior, before any data
    alloc = allocate_for_state(10.0, 0.5, z, ACT, None, estimator.gains_of(0))
    assert alloc.rudder == allocate_for_state(10.0, 0.5, z, ACT).rudder
