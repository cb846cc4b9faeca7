"""Plant mismatch families: the true plant changes, the design model does not; off is as before."""

from dataclasses import replace
import math

from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.model.actuators import (actuated_dynamics, ActuatedPlant, actuator_rates,
                                              actuator_wrench, propeller_thrust, RemusActuators,
                                              rudder_force)
from auv_smc_ros.core.model.mismatch import (ADDED_MASS_RANGE, CROSS_FRACTION, draw_latency,
                                             draw_vehicle, LAG_RANGE, MAX_LATENCY,
                                             PlantMismatch, RUDDER_RANGE, SWAY_REFERENCE,
                                             THRUST_RANGE, YAW_REFERENCE)
from auv_smc_ros.core.model.true_plant import STRUCTURE_FIELDS, TrueVehicle
from auv_smc_ros.core.model.vehicle import dynamics, PlantParams, VehicleParams
from auv_smc_ros.core.scenario import load_scenario, parse_scenario, scenario_to_mapping
from auv_smc_ros.core.simulation.batch import compiled_unsupported, simulate_scenario_seeds
from auv_smc_ros.core.simulation.metrics import trajectory_metrics
from auv_smc_ros.core.simulation.simulate import simulate
import numpy as np
import pytest

FAMILIES = [f for f in PlantMismatch if f is not PlantMismatch.NONE]
SEEDS = range(40)


def _scenario(name, family, **changes):
    return load_scenario(name).with_overrides(uncertainty=0.2, plant_mismatch=family, **changes)


@pytest.mark.parametrize('family', FAMILIES, ids=lambda f: f.value)
def test_each_family_changes_the_plant_and_not_the_design_model(family):
    name = 'remus_survey' if family.needs_remus else 'ros_waypoints'
    base = _scenario(name, 'none', seed=3)
    scenario = base.with_overrides(plant_mismatch=family)
    # The design: controller, mission, nominal vehicle, allocator's actuators, envelope.
    assert scenario.controller == base.controller and scenario.mission == base.mission
    assert scenario.vehicle == base.vehicle and scenario.remus == base.remus
    assert scenario.envelope() == base.envelope()
    # The plant.
    changed = (scenario.true_vehicle() != base.true_vehicle()
               or scenario.run_navigation() != base.run_navigation())
    assert changed and scenario.mismatch_changes()
    assert base.mismatch_changes() == {}
    short = {'duration': 20.0}
    ours = scenario.with_overrides(**short).run()
    nominal = base.with_overrides(**short).run()
    assert not np.array_equal(ours.state, nominal.state)


def test_the_draws_follow_the_documented_distributions():
    vehicle = VehicleParams().perturbed(0.2, 9)
    rudder = [draw_vehicle('rudder', vehicle, s).rudder_gain for s in SEEDS]
    assert min(rudder) >= RUDDER_RANGE[0] and max(rudder) <= RUDDER_RANGE[1]
    assert min(rudder) < 0.25 and max(rudder) > 1.5     # log-uniform: both ends drawn
    thrust = [draw_vehicle('thrust', vehicle, s).thrust_gain for s in SEEDS]
    assert THRUST_RANGE[0] <= min(thrust) and max(thrust) <= THRUST_RANGE[1]
    for s in SEEDS:
        lag = draw_vehicle('lag', vehicle, s)
        factors = (lag.propeller_lag, lag.rudder_lag)
        assert all(LAG_RANGE[0] <= v <= LAG_RANGE[1] for v in factors)
        mass = draw_vehicle('added_mass', vehicle, s)
        assert type(mass) is VehicleParams and mass.m == vehicle.m
        for name in ('X_udot', 'Y_vdot', 'N_rdot'):
            assert ADDED_MASS_RANGE[0] <= getattr(mass, name) / getattr(vehicle, name) \
                <= ADDED_MASS_RANGE[1]
        damped = draw_vehicle('damping', vehicle, s)
        # The quadratic term takes what the linear one gave up, at the reference speeds.
        assert damped.Y_v + damped.Y_vv * SWAY_REFERENCE == pytest.approx(vehicle.Y_v)
        assert damped.N_r + damped.N_rr * YAW_REFERENCE == pytest.approx(vehicle.N_r)
        cross = CROSS_FRACTION * math.sqrt(vehicle.Y_v * vehicle.N_r)
        assert abs(damped.Y_r) <= cross and abs(damped.N_v) <= cross
        assert 0.0 <= draw_latency('latency', s) <= MAX_LATENCY
        assert draw_latency('rudder', s) == 0.0
    # Seeded: the same seed the same vehicle; another family another stream.
    assert draw_vehicle('rudder', vehicle, 4) == draw_vehicle('rudder', vehicle, 4)
    assert draw_vehicle('rudder', vehicle, 4).rudder_gain != \
        draw_vehicle('thrust', vehicle, 4).thrust_gain
    assert draw_vehicle('none', vehicle, 4) is vehicle


def test_a_neutral_true_vehicle_is_the_plant_of_eq_2():
    vehicle = VehicleParams().perturbed(0.2, 1)
    neutral = TrueVehicle.of(vehicle)
    rng = np.random.default_rng(0)
    x, tau = rng.normal(size=(50, 6)), rng.normal(size=(50, 2))
    for current in (None, load_scenario('ros_dp').with_overrides(
            current=(0.3, 30.0)).plant().current):
        ours = dynamics(0.0, x, tau, PlantParams(neutral, None, current))
        base = dynamics(0.0, x, tau, PlantParams(vehicle, None, current))
        assert np.array_equal(ours, base)     # +0 terms, gains of 1: the same numbers
        assert np.array_equal(dynamics(0.0, x[3], tau[3], PlantParams(neutral, None, current)),
                              ours[3])


def test_the_extra_terms_and_gains_are_those_documented():
    vehicle = TrueVehicle.of(VehicleParams(), Y_vv=-500.0, N_rr=-30.0, Y_r=3.0, N_v=-4.0,
                             thrust_gain=1.2, rudder_gain=0.5)
    base = VehicleParams()
    x = np.array([0.0, 0.0, 0.3, 0.8, -0.1, 0.2])
    tau = np.array([10.0, 2.0])
    ours = dynamics(0.0, x, tau, PlantParams(vehicle))
    # The base plant with the ideal actuators' delivered wrench, plus the extra terms.
    nominal = dynamics(0.0, x, tau * (1.2, 0.5), PlantParams(base))
    u, v, r = x[3:]
    assert ours[4] == pytest.approx(nominal[4] + base.M2 * (-500.0 * abs(v) * v + 3.0 * r))
    assert ours[5] == pytest.approx(nominal[5] + base.M3 * (-30.0 * abs(r) * r - 4.0 * v))
    assert np.array_equal(ours[:4], nominal[:4])
    # A wrench of three columns (the actuator model's) is not scaled again.
    wrench = np.array([10.0, 2.0, 1.0])
    assert dynamics(0.0, x, wrench, PlantParams(TrueVehicle.of(base, thrust_gain=2.0)))[3] == \
        dynamics(0.0, x, wrench, PlantParams(base))[3]
    with pytest.raises(ConfigError, match='rudder_gain must be > 0'):
        TrueVehicle.of(base, rudder_gain=0.0)


def test_the_true_actuators_scale_thrust_rudder_and_time_constants():
    act = RemusActuators()
    base = VehicleParams()
    true = TrueVehicle.of(base, thrust_gain=0.8, rudder_gain=0.15, propeller_lag=3.0,
                          rudder_lag=2.0)
    nominal = actuator_wrench(1000.0, 0.1, 1.4, 0.05, 0.02, act)
    assert actuator_wrench(1000.0, 0.1, 1.4, 0.05, 0.02, act, base) == nominal
    ours = actuator_wrench(1000.0, 0.1, 1.4, 0.05, 0.02, act, true)
    assert ours.N == pytest.approx(0.15 * nominal.N) and ours.Y == pytest.approx(0.15 * nominal.Y)
    thrust, _ = propeller_thrust(1000.0, 1.4, act.propeller)
    fin_drag, _, _ = rudder_force(0.1, 1.4, 0.05, 0.02, act.rudder)   # stern planes at 0
    assert ours.X == pytest.approx((1.0 - act.propeller.thrust_deduction) * 0.8 * thrust
                                   + 0.15 * fin_drag)
    n_dot, delta_dot = actuator_rates(0.0, 0.0, 600.0, 0.01, act)
    slow = actuator_rates(0.0, 0.0, 600.0, 0.01, act, true)
    assert slow[0] == pytest.approx(n_dot / 3.0) and slow[1] == pytest.approx(delta_dot / 2.0)
    # The allocator (no vehicle) and the model's own actuators are the nominal ones.
    xa = np.array([0.0, 0.0, 0.0, 1.4, 0.0, 0.0, 1000.0, 0.1])
    plant = ActuatedPlant(PlantParams(base), act)
    assert not np.array_equal(actuated_dynamics(0.0, xa, np.array([1000.0, 0.1]), replace(
        plant, plant=PlantParams(true))), actuated_dynamics(0.0, xa, np.array([1000.0, 0.1]),
                                                            plant))


def test_off_is_the_plant_and_the_run_of_before():
    # No family: the scenario's plant and run are those simulate gave with the drawn vehicle.
    for name, changes in (('ros_waypoints', {}), ('remus_survey', {'duration': 60.0}),
                          ('ros_dp', {'navigation': 'low', 'tuning': 'navigation'})):
        scenario = load_scenario(name).with_overrides(uncertainty=0.2, seed=6, **changes)
        assert type(scenario.true_vehicle()) is VehicleParams
        assert scenario.true_vehicle() == scenario.vehicle.perturbed(0.2, 6)
        assert scenario.run_navigation() is scenario.navigation
        plant = PlantParams(scenario.vehicle.perturbed(0.2, 6), scenario.plant().disturbance,
                            scenario.plant().current)
        before = simulate(scenario.mission, scenario.controller, plant, scenario.initial_state,
                          scenario.duration, scenario.control_period, scenario.integration_step,
                          limits=scenario.limits, navigation=scenario.navigation,
                          run_seed=scenario.seed, actuators=scenario.remus,
                          declared_current=scenario.declared_current(),
                          adaptation=scenario.adaptation_config())
        after = scenario.run()
        assert np.array_equal(before.table(), after.table())
    # ... and its file mapping has no plant_mismatch key (run logs, fingerprints unchanged).
    assert 'plant_mismatch' not in scenario_to_mapping(scenario)


@pytest.mark.parametrize('family, name', [(f, 'ros_dp') for f in FAMILIES
                                          if f not in (PlantMismatch.LATENCY, PlantMismatch.LAG)]
                         + [(f, 'remus_survey') for f in (PlantMismatch.RUDDER,
                                                          PlantMismatch.THRUST,
                                                          PlantMismatch.LAG)],
                         ids=str)
def test_the_batch_equals_the_single_runs_of_each_family(family, name):
    scenario = _scenario(name, family, duration=15.0, current=(0.2, 60.0))
    seeds = [2, 5]
    batch = simulate_scenario_seeds(scenario, seeds, record=True, kernel='numpy')
    for i, seed in enumerate(seeds):
        single = scenario.with_overrides(seed=seed).run()
        assert np.array_equal(single.state, batch.state[:, i])
        assert np.array_equal(single.tau, batch.tau[:, i])
        if single.actuators is not None:
            # the moment the true rudder exerted, the same in both
            assert batch.metrics[i]['yaw_exerted_rms'] == pytest.approx(
                trajectory_metrics(single)['yaw_exerted_rms'], rel=1e-12)


def test_the_compiled_kernel_is_not_asked_for_a_true_vehicle():
    scenario = _scenario('paper_dp', 'rudder', seed=1)
    plant = scenario.plant()
    args = (scenario.mission, scenario.controller, plant.disturbance, plant.current)
    assert compiled_unsupported(*args, vehicle=plant.vehicle) == \
        'a true vehicle of another structure'
    assert compiled_unsupported(*args, vehicle=scenario.with_overrides(
        plant_mismatch='added_mass').plant().vehicle) is None


def test_the_scenario_field_round_trips_and_is_checked():
    scenario = _scenario('remus_survey', 'lag', seed=2)
    again = parse_scenario(scenario_to_mapping(scenario))
    assert again == scenario and again.plant_mismatch is PlantMismatch.LAG
    with pytest.raises(ConfigError, match='ideal actuators have none'):
        _scenario('ros_dp', 'lag')
    with pytest.raises(ConfigError, match="plant_mismatch must be one of .*'bogus'"):
        _scenario('ros_dp', 'bogus')
    data = scenario_to_mapping(load_scenario('ros_dp'))
    data['plant_mismatch'] = 7
    with pytest.raises(ConfigError, match='plant_mismatch'):
        parse_scenario(data)
    assert set(STRUCTURE_FIELDS) <= set(TrueVehicle().as_dict())


def test_the_latency_family_delays_the_odometry_and_not_the_design():
    scenario = _scenario('ros_dp', 'latency', seed=3, navigation='low', tuning='navigation')
    declared = load_scenario('ros_dp').with_overrides(navigation='low', tuning='navigation')
    assert scenario.controller == declared.controller     # chosen for the declared latency
    added = draw_latency('latency', 3)
    assert scenario.run_navigation().latency == pytest.approx(declared.navigation.latency
                                                              + added)
    assert scenario.navigation == declared.navigation
