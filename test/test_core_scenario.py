"""Scenario and parameter files: loading, validation messages, and the simulate command."""

import csv
import json
from pathlib import Path

from auv_smc_ros.commands import main
from auv_smc_ros.core.control.config import FbarForm
from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.model.vehicle import VehicleParams
from auv_smc_ros.core.scenario import load_scenario, parse_scenario
from auv_smc_ros.core.scenario.files import config_dir, load_vehicle_file
from auv_smc_ros.core.simulation.simulate import TRAJECTORY_COLUMNS
import pytest
import yaml


def test_remus100_file_holds_the_paper_notes_parameters_and_provenance():
    path = config_dir() / 'remus100.yaml'
    vehicle = load_vehicle_file(path)
    assert vehicle == VehicleParams(m=30.48, Iz=3.45, X_udot=-0.93, Y_vdot=-35.5, N_rdot=-4.88,
                                    X_u=-8.81, Y_v=-65.5, N_r=-6.74, length=1.6)
    text = path.read_text()
    assert 'Prestero' in text and 'DSTO-TR-2576' in text
    data = yaml.safe_load(text)
    assert set(data['/**']['ros__parameters']) == {'vehicle'}


def test_paper_scenarios_have_the_papers_settings():
    dp = load_scenario('paper_dp')
    assert dp.mission.waypoints.tolist() == [[8.0, 10.0]] and dp.mission.final_radius == 0.5
    gains = dp.controller.dp
    assert (gains.k, gains.c1, gains.c2, gains.W1, gains.W2, gains.phi) == \
        (1.0, 0.5, 1.0, 1.0, 1.5, 0.001)
    assert dp.control_period == 0.001 and dp.controller.fbar_form is FbarForm.CHAIN
    wp = load_scenario('paper_waypoints')
    assert wp.mission.n == 9 and wp.mission.acceptance_radius == 1.0
    g = wp.controller.waypoint
    assert (g.u_d, g.c, g.W1, g.W2, g.phi) == (0.5, 0.5, 1.0, 0.25, 0.01)
    assert (wp.controller.D1, wp.controller.K1) == (0.2, 0.3)


def base_scenario():
    return yaml.safe_load((config_dir() / 'scenarios' / 'paper_dp.yaml').read_text())


@pytest.mark.parametrize('edit, expected', [
    (lambda d: d['controller']['dp'].update(phi=-1.0), 'dp.phi'),
    (lambda d: d['controller']['dp'].update(k='fast'),
     "controller.dp.k must be a number, got 'fast'"),
    (lambda d: d['controller'].update(fbar_form='exact'), "'exact'"),
    (lambda d: d['mission'].update(final_radius=0), 'final_radius'),
    (lambda d: d['mission'].update(waypoints=[[1, 2], [3]]), 'mission.waypoints[1]'),
    (lambda d: d['simulation'].update(integration_step=0.01), 'integration_step'),
    (lambda d: d['simulation'].update(contol_period=0.01), "unknown field(s) ['contol_period']"),
    (lambda d: d.update(speed=3), "unknown field(s) ['speed']"),
    (lambda d: d['disturbance'].update(case='storm'), "'storm'"),
    (lambda d: d['uncertainty'].update(fraction=2.0), 'uncertainty.fraction'),
    (lambda d: d['controller']['lemma1'].update(K1=0.1), 'K1 must exceed D1'),
    (lambda d: d.update(vehicle={'m': -40.0}), 'm - X_udot'),
    (lambda d: d['simulation'].update(initial_state=[0, 0, 0]), 'initial_state'),
])
def test_invalid_scenarios_name_the_field_and_value(tmp_path, edit, expected):
    data = base_scenario()
    edit(data)
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    message = str(info.value)
    assert expected in message
    assert str(path) in message


def test_malformed_yaml_and_missing_files(tmp_path):
    path = tmp_path / 'broken.yaml'
    path.write_text('mission: [unclosed\n')
    with pytest.raises(ConfigError, match='not valid YAML'):
        load_scenario(path)
    with pytest.raises(ConfigError, match='not found'):
        load_scenario('no_such_scenario')
    with pytest.raises(ConfigError, match='must be a mapping'):
        parse_scenario(['a list'], source='x.yaml')


def test_simulate_command_writes_json_and_csv(tmp_path, capsys):
    json_path, csv_path = tmp_path / 'm.json', tmp_path / 't.csv'
    code = main(['simulate', '--scenario', 'paper_waypoints', '--duration', '12',
                 '--control-period', '0.01', '--disturbance', 'case1',
                 '--uncertainty', '0.2', '--seed', '5', '--json', str(json_path),
                 '--trajectory', str(csv_path)])
    assert code == 1   # 12 s: NOT reached (exit 1), the outputs written
    out = capsys.readouterr().out
    assert 'paper_waypoints' in out and 'way-point switches' in out
    metrics = json.loads(json_path.read_text())
    for key in ('switch_times', 'dp_engaged_time', 'time_to_ball', 'final_distance',
                'final_speed', 'max_abs_tau_u', 'max_abs_tau_r', 'tv_tau_u', 'tv_tau_r',
                'control_energy', 'reached'):
        assert key in metrics
    assert len(metrics['switch_times']) == 2 and 3.5 < metrics['switch_times'][0] < 4.6
    with open(csv_path) as stream:
        rows = list(csv.reader(stream))
    assert tuple(rows[0]) == TRAJECTORY_COLUMNS
    assert len(rows) == 1 + 1201
    assert float(rows[-1][0]) == pytest.approx(12.0)


@pytest.mark.parametrize('argv, expected', [
    (['simulate', '--scenario', 'nope'], 'not found'),
    (['simulate', '--scenario', 'paper_dp', '--uncertainty', '3'], 'uncertainty'),
    (['simulate', '--scenario', 'paper_dp', '--control-period', '-1'], 'control-period'),
    (['simulate', '--scenario', 'paper_dp', '--control-period', '0'], 'control-period'),
])
def test_simulate_command_user_errors_are_one_line(argv, expected, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert expected in err and 'Traceback' not in err and len(err.strip().splitlines()) == 1


def test_fbar_form_option_changes_the_run(tmp_path):
    paths = []
    for form in ('chain', 'paper'):
        path = tmp_path / f'{form}.json'
        assert main(['simulate', '--scenario', 'paper_dp', '--duration', '5',
                     '--fbar-form', form, '--json', str(path)]) == 1   # 5 s: NOT reached
        paths.append(json.loads(Path(path).read_text()))
    assert paths[0]['control_energy'] != paths[1]['control_energy']


@pytest.mark.parametrize('name', ['paper_dp', 'paper_waypoints'])
def test_scenario_and_parameter_round_trips(name):
    from auv_smc_ros.core.scenario import scenario_to_mapping
    from auv_smc_ros.core.scenario.controller import (controller_from_parameters,
                                                      controller_to_parameters)
    scenario = load_scenario(name).with_overrides(disturbance='case2', current=(0.1, 30.0),
                                                  uncertainty=0.1, seed=4)
    again = parse_scenario(yaml.safe_load(yaml.safe_dump(scenario_to_mapping(scenario))))
    assert again == scenario
    params = controller_to_parameters(scenario.controller)
    assert params['dp.k'] == scenario.controller.dp.k and params['vehicle.m'] == 30.48
    assert params['fbar_form'] == 'chain' and params['lemma1.radius'] == 1e-6
    assert controller_from_parameters(params) == scenario.controller
    params['dp.phi'] = 0.0
    with pytest.raises(ConfigError, match='dp.phi'):
        controller_from_parameters(params)
