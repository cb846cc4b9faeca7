"""The REMUS 100 actuator model (core/model/actuators.py): forces, dynamics, limits, inversion."""

import math

from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.model.actuators import (actuated_dynamics, ActuatedPlant, actuator_rates,
                                              actuator_wrench, ActuatorKind, allocate,
                                              allocate_for_state, initial_actuator_state,
                                              Propeller, propeller_thrust, RemusActuators, Rudder,
                                              rudder_force, yaw_authority)
from auv_smc_ros.core.model.currents import ConstantCurrent
from auv_smc_ros.core.model.integrate import rk4_step
from auv_smc_ros.core.model.vehicle import PlantParams, VehicleParams
from auv_smc_ros.core.scenario import load_scenario, parse_scenario, scenario_to_mapping
from auv_smc_ros.core.scenario.files import config_dir, load_actuator_file
from auv_smc_ros.core.simulation.batch import simulate_batch
from auv_smc_ros.core.simulation.metrics import trajectory_metrics
from auv_smc_ros.core.simulation.simulate import ACTUATOR_COLUMNS
import numpy as np
import pytest

ACT = RemusActuators()


def test_the_parameter_file_is_the_defaults_with_their_sources():
    path = config_dir() / 'remus100_actuators.yaml'
    assert load_actuator_file(path) == ACT
    text = path.read_text()
    for source in ('Fossen', 'Allen, W. S. Vorus and T. Prestero', 'Prestero',
                   'DSTO-TR-2576', 'Assumed'):
        assert source in text
    assert ACT.propeller.max_rpm == 1525.0
    assert math.degrees(ACT.rudder.max_angle) == pytest.approx(15.0)
    assert ACT.rudder.x_fin == pytest.approx(-0.638, abs=1e-3)


@pytest.mark.parametrize('section, values, words', [
    ('propeller', {'diameter': 0.0}, ['actuators.propeller.diameter', '> 0']),
    ('propeller', {'max_rpm': float('nan')}, ['actuators.propeller.max_rpm', 'finite']),
    ('propeller', {'thrust_deduction': 1.0}, ['actuators.propeller.thrust_deduction', '< 1']),
    ('propeller', {'kt_0': 'big'}, ['actuators.propeller.kt_0', 'number']),
    ('rudder', {'max_angle_deg': 95.0}, ['actuators.rudder.max_angle', '90']),
    ('rudder', {'max_rate_deg_s': -1.0}, ['actuators.rudder.max_rate', '> 0']),
    ('rudder', {'N_uudr': 0.0}, ['actuators.rudder.N_uudr', 'not be 0']),
    ('rudder', {'wing': 1.0}, ['unknown actuators.rudder parameter', 'wing']),
])
def test_bad_values_are_refused_naming_the_field(section, values, words):
    data = ACT.as_mapping()
    data[section].update(values)
    with pytest.raises(ConfigError) as err:
        RemusActuators.from_mapping(data, source='x.yaml')
    for word in words:
        assert word in str(err.value)
    assert str(err.value).startswith('x.yaml')


def test_mapping_round_trip():
    assert RemusActuators.from_mapping(ACT.as_mapping()) == ACT


def test_propeller_thrust_follows_the_linearised_wageningen_curve():
    prop = Propeller()
    # Bollard: T = rho D^4 K_T0 n^2.
    n = 1200.0 / 60.0
    thrust, torque = propeller_thrust(1200.0, 0.0, prop)
    assert thrust == pytest.approx(1030.0 * 0.14 ** 4 * 0.4566 * n * n)
    assert torque == pytest.approx(1030.0 * 0.14 ** 5 * 0.0700 * n * n)
    # At J = ja_max the coefficients are kt_max, kq_max.
    u = 0.6632 * n * 0.14 / 0.944
    thrust, torque = propeller_thrust(1200.0, u, prop)
    assert thrust == pytest.approx(1030.0 * 0.14 ** 4 * 0.1798 * n * n)
    assert torque == pytest.approx(1030.0 * 0.14 ** 5 * 0.0312 * n * n)
    # Thrust falls with the advance speed; reverse uses K_T0; nothing at rest.
    speeds = np.linspace(0.0, 2.0, 5)
    assert np.all(np.diff(propeller_thrust(np.full(5, 1000.0), speeds, prop)[0]) < 0)
    assert propeller_thrust(-800.0, 1.0, prop)[0] == pytest.approx(
        -propeller_thrust(800.0, 0.0, prop)[0])
    assert propeller_thrust(0.0, 1.5, prop) == (0.0, 0.0)


def test_rudder_force_grows_with_the_square_of_the_speed_through_the_water():
    rud = Rudder()
    delta = math.radians(10.0)
    x0, y0, n0 = rudder_force(delta, 0.0, 0.0, 0.0, rud)
    assert (x0, y0, n0) == (0.0, 0.0, 0.0)          # nothing at rest
    x1, y1, n1 = rudder_force(delta, 1.0, 0.0, 0.0, rud)
    x2, y2, n2 = rudder_force(delta, 2.0, 0.0, 0.0, rud)
    assert y2 == pytest.approx(4.0 * y1) and n2 == pytest.approx(4.0 * n1)
    assert y1 == pytest.approx(9.64 * delta) and n1 == pytest.approx(-6.15 * delta)
    assert x1 < 0.0 and x1 == pytest.approx(-9.64 * delta ** 2)   # a drag
    # Flow from behind reverses the lift; the drag stays a drag.
    xb, yb, nb = rudder_force(delta, -1.0, 0.0, 0.0, rud)
    assert yb == pytest.approx(-y1) and xb == pytest.approx(x1)
    # Sway and yaw rate change the water speed at the fin: U^2 = u^2 + (v + x_fin r)^2.
    _, y3, _ = rudder_force(delta, 1.0, 0.3, 0.2, rud)
    assert y3 == pytest.approx(9.64 * (1.0 + (0.3 - 0.638 * 0.2) ** 2) * delta, rel=1e-3)
    # Authority: 15 deg at 0.5 m/s gives 0.40 N m, at 1.5 m/s 3.62 N m.
    assert yaw_authority(0.5, 0.0, 0.0, ACT) == pytest.approx(0.4025, abs=1e-4)
    assert yaw_authority(1.5, 0.0, 0.0, ACT) == pytest.approx(3.6226, abs=1e-4)


def test_a_current_gives_the_rudder_authority_at_rest_over_the_ground():
    # Vehicle at rest heading north, current of 0.5 m/s towards the south: u_r = 0.5 m/s.
    z = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    still = allocate_for_state(0.0, 0.3, z, ACT)
    against = allocate_for_state(0.0, 0.3, z, ACT, current_ne=(-0.5, 0.0))
    assert still.rudder == 0.0 and still.rudder_saturated       # no flow: neutral
    assert against.tau_r == pytest.approx(0.3) and not against.rudder_saturated


def test_propeller_lag_and_rudder_servo():
    act = RemusActuators()
    state = np.array([0.0, 0.0])

    def f(t, s, cmd, _):
        return np.array(actuator_rates(s[0], s[1], cmd[0], cmd[1], act))
    cmd = np.array([3000.0, math.radians(40.0)])      # both beyond their limits
    t, h = 0.0, 0.001
    rudder_at = {}
    while t < 1.0 - 1e-12:
        state = rk4_step(f, t, state, cmd, h, None)
        t += h
        rudder_at[round(t, 3)] = state[1]
    # rpm: first-order lag towards the clipped 1525 rpm, 63 % after T_n = 1 s.
    assert state[0] == pytest.approx(1525.0 * (1 - math.exp(-1.0)), rel=1e-6)
    # rudder: slews at 30 deg/s until close, never beyond 15 deg.
    assert math.degrees(rudder_at[0.2]) == pytest.approx(6.0, abs=1e-6)
    assert math.degrees(state[1]) == pytest.approx(15.0, abs=0.05)
    assert max(rudder_at.values()) <= math.radians(15.0) + 1e-12


@pytest.mark.parametrize('u_r', [0.3, 0.5, 1.0, 1.5, 2.0])
def test_allocation_inverts_the_model_within_the_envelope(u_r):
    rng = np.random.default_rng(int(u_r * 10))
    authority = yaw_authority(u_r, 0.0, 0.0, ACT)
    tau_u = rng.uniform(-20.0, 40.0, 50)   # the propeller gives 54 N at 2 m/s
    tau_r = rng.uniform(-0.9, 0.9, 50) * authority
    v_r, r = 0.05 * u_r, 0.02
    alloc = allocate(tau_u, tau_r, np.full(50, u_r), np.full(50, v_r), np.full(50, r), ACT)
    assert not alloc.rudder_saturated.any() and not alloc.rpm_saturated.any()
    wrench = actuator_wrench(alloc.rpm, alloc.rudder, u_r, v_r, r, ACT)
    np.testing.assert_allclose(wrench.X, tau_u, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(wrench.N, tau_r, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(alloc.tau_u, tau_u, rtol=1e-9, atol=1e-9)
    # Beyond the envelope: clipped, flagged, and what is delivered is the limit.
    over = allocate(1e4, 10.0 * authority, u_r, 0.0, 0.0, ACT)
    assert over.rpm_saturated and over.rudder_saturated
    assert over.rpm == 1525.0 and over.rudder == pytest.approx(-ACT.rudder.max_angle)
    assert over.tau_r == pytest.approx(authority)


def test_allocation_of_one_vehicle_equals_the_batch_bit_for_bit():
    rng = np.random.default_rng(5)
    z = np.column_stack((np.zeros((20, 2)), rng.uniform(-3, 3, 20), rng.uniform(-0.5, 2, 20),
                         rng.uniform(-0.2, 0.2, 20), rng.uniform(-0.3, 0.3, 20)))
    tau = rng.uniform(-30, 60, (20, 2))
    batch = allocate_for_state(tau[:, 0], tau[:, 1], z, ACT, (0.2, -0.1))
    for i in range(20):
        one = allocate_for_state(float(tau[i, 0]), float(tau[i, 1]), z[i], ACT, (0.2, -0.1))
        for a, b in zip(batch, one):
            assert np.asarray(a)[i] == b


def test_steady_speed_at_constant_rpm_balances_thrust_and_drag():
    plant = ActuatedPlant(PlantParams(VehicleParams()), ACT)
    xa = initial_actuator_state(np.zeros(6))
    cmd = np.array([600.0, 0.0])
    for k in range(6000):      # 60 s at 10 ms
        xa = rk4_step(actuated_dynamics, k * 0.01, xa, cmd, 0.01, plant)
    u = xa[3]
    thrust = actuator_wrench(600.0, 0.0, u, 0.0, 0.0, ACT).X
    assert xa[6] == pytest.approx(600.0, rel=1e-6)
    assert thrust == pytest.approx(-VehicleParams().X_u * u, rel=1e-4)
    assert abs(xa[1]) < 1e-12 and abs(xa[5]) < 1e-12     # straight: rudder neutral


def test_the_actuated_plant_in_a_current_sees_the_water_speed():
    still = ActuatedPlant(PlantParams(VehicleParams()), ACT)
    flowing = ActuatedPlant(PlantParams(VehicleParams(), current=ConstantCurrent(-0.5, 0.0)),
                            ACT)
    xa = np.array([0, 0, 0, 0, 0, 0, 0.0, math.radians(10)])
    assert actuated_dynamics(0.0, xa, np.zeros(2), still)[5] == 0.0
    # Into a 0.5 m/s current at rest over the ground: the rudder turns the vehicle.
    r_dot = actuated_dynamics(0.0, xa, np.zeros(2), flowing)[5]
    assert r_dot == pytest.approx(-6.15 * 0.25 * math.radians(10) / 8.33, rel=1e-6)


def test_simulate_and_batch_agree_bit_for_bit_with_actuators():
    scenario = load_scenario('ros_waypoints').with_overrides(
        actuators='remus', duration=12.0, uncertainty=0.2, current=(0.2, 90.0),
        infeasible='warn')
    vehicles = [scenario.with_overrides(seed=s).true_vehicle() for s in (0, 1)]
    plant = scenario.plant()
    batch = simulate_batch(scenario.mission, scenario.controller, vehicles, plant.disturbance,
                           scenario.initial_state, scenario.duration, scenario.control_period,
                           scenario.integration_step, record=True, currents=plant.current,
                           actuators=scenario.remus,
                           declared_current=scenario.declared_current(),
                           adaptation=scenario.adaptation_config())
    for i, seed in enumerate((0, 1)):
        single = scenario.with_overrides(seed=seed).run()
        np.testing.assert_array_equal(batch.state[:, i], single.state)
        np.testing.assert_array_equal(batch.tau[:, i], single.tau)
        metrics = trajectory_metrics(single)
        for key in ('rudder_saturated_fraction', 'rpm_saturated_fraction'):
            assert batch.metrics[i][key] == metrics[key]
        assert batch.metrics[i]['yaw_exerted_rms'] == pytest.approx(metrics['yaw_exerted_rms'])


def test_ros_waypoints_through_the_actuators_shows_the_fin_envelope():
    scenario = load_scenario('ros_waypoints').with_overrides(actuators='remus', duration=60.0,
                                                             infeasible='warn')
    trajectory = scenario.run()
    assert trajectory.actuators.shape == (trajectory.t.size, len(ACTUATOR_COLUMNS))
    act = trajectory.actuators
    assert np.all(np.abs(act[:, 1]) <= ACT.rudder.max_angle + 1e-12)
    assert np.all(np.abs(act[:, 3]) <= ACT.rudder.max_angle + 1e-12)
    assert np.all(np.abs(act[:, 2]) <= ACT.propeller.max_rpm)
    metrics = trajectory_metrics(trajectory)
    # The law asks for far more yaw moment than the rudder can give at 0.5 m/s.
    assert metrics['rudder_saturated_fraction'] > 0.5
    assert metrics['yaw_demand_rms'] > 10.0 * metrics['yaw_exerted_rms']
    assert metrics['yaw_exerted_rms'] < yaw_authority(0.55, 0.0, 0.0, ACT)


def test_ideal_actuators_leave_the_run_unchanged():
    scenario = load_scenario('ros_dp').with_overrides(duration=5.0)
    default = scenario.run()
    explicit = scenario.with_overrides(actuators='ideal').run()
    np.testing.assert_array_equal(default.state, explicit.state)
    assert default.actuators is None


def test_scenario_field_round_trips_and_bad_names_are_refused():
    scenario = load_scenario('ros_dp').with_overrides(actuators='remus')
    data = scenario_to_mapping(scenario)
    parsed = parse_scenario(data, source='x.yaml')
    assert parsed.actuators is ActuatorKind.REMUS and parsed.actuator_model == ACT
    data['actuators'] = 'thrusters'
    with pytest.raises(ConfigError, match=r"actuators must be one of \['ideal', 'remus'\]"):
        parse_scenario(data, source='x.yaml')
    data['actuators'] = 'remus'
    data['actuator_model'] = 'no_such_file'
    with pytest.raises(ConfigError, match='actuator_model'):
        parse_scenario(data, source='x.yaml')


def test_simulate_cli_takes_actuators(tmp_path, capsys):
    from auv_smc_ros.commands import main
    out = tmp_path / 'run.json'
    csv = tmp_path / 'run.csv'
    code = main(['simulate', '--scenario', 'ros_dp', '--actuators', 'remus', '--duration', '5',
                 '--json', str(out), '--trajectory', str(csv)])
    assert code == 1   # 5 s: NOT reached (exit 1), the outputs written
    text = capsys.readouterr().out
    assert 'rudder saturated' in text
    import json
    assert 'rudder_saturated_fraction' in json.loads(out.read_text())
    assert 'rudder_saturated' in csv.read_text().splitlines()[0]
    with pytest.raises(SystemExit) as err:
        main(['simulate', '--scenario', 'ros_dp', '--actuators', 'oars'])
    assert err.value.code == 2
