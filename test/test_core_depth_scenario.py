"""The 6-DOF plant in scenarios: plant, [x, y, z] way-points, the depth section, the checks."""

import math

from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.guidance.depth import glide_length, GlidePath
from auv_smc_ros.core.guidance.depth_envelope import (check_depths, DepthEnvelope,
                                                      reachable_change)
from auv_smc_ros.core.guidance.feasibility import InfeasibleMissionError
from auv_smc_ros.core.model.sixdof import PlantKind
from auv_smc_ros.core.scenario import load_scenario, parse_scenario, scenario_to_mapping
from auv_smc_ros.core.scenario.files import config_dir
from auv_smc_ros.core.simulation.depth_trajectory import (DEPTH_COLUMNS, DepthTrajectory,
                                                          run_metrics)
from auv_smc_ros.core.simulation.metrics import trajectory_metrics
import numpy as np
import pytest
import yaml


def _ros_3d():
    return yaml.safe_load((config_dir() / 'scenarios' / 'ros_3d.yaml').read_text())


def _parse(data):
    return parse_scenario(data, source='test.yaml', base=config_dir() / 'scenarios')


@pytest.mark.parametrize('name', ['ros_3d', 'remus_dive_survey'])
def test_the_3d_scenarios_load_and_round_trip(name):
    scenario = load_scenario(name)
    assert scenario.plant_kind is PlantKind.SIX_DOF
    assert len(scenario.depths) == scenario.mission.n
    assert scenario.mission.waypoints.shape == (scenario.mission.n, 2)
    varied = scenario.with_overrides(current=(0.3, 45.0), uncertainty=0.2, seed=7)
    again = parse_scenario(yaml.safe_load(yaml.safe_dump(scenario_to_mapping(varied))))
    assert again == varied
    assert varied.feasibility() == (varied, [])


def test_planar_scenarios_stay_3dof_and_fly_at_the_planar_depth():
    scenario = load_scenario('ros_waypoints')
    assert scenario.plant_kind is PlantKind.THREE_DOF and scenario.depths is None
    assert 'depth' not in scenario_to_mapping(scenario) and 'plant' not in \
        scenario_to_mapping(scenario)
    six = scenario.with_overrides(plant_kind='6dof', duration=5.0)
    assert parse_scenario(yaml.safe_load(yaml.safe_dump(scenario_to_mapping(six)))) == six
    run = six.run()
    assert isinstance(run, DepthTrajectory)
    assert run.sixdof.state[0, 2] == 5.0 and run.sixdof.mission.depths == (5.0,) * 9
    assert run.columns[:12] == scenario.run().columns
    assert run.columns[12:] == DEPTH_COLUMNS and run.table().shape == (501, 24)


@pytest.mark.parametrize('edit, expected', [
    (lambda d: d.update(plant='3dof'), r'give depths \(\[x, y, z\]\): they need plant: 6dof'),
    (lambda d: d['mission']['waypoints'][2].pop(), r'mission.waypoints\[2\] must be \[x, y, z\]'),
    (lambda d: d['mission']['waypoints'][2].__setitem__(2, -1.0),
     r'mission.waypoints\[2\] \(9, 0, -1\): depth -1 m is above the surface'),
    (lambda d: d['mission']['waypoints'][4].__setitem__(2, 150.0),
     r"mission.waypoints\[4\] \(12, 8, 150\): depth 150 m is below the vehicle's maximum "
     r'depth 100 m'),
    (lambda d: d['depth'].update(initial_depth=-0.5), r'depth.initial_depth must be a finite'),
    (lambda d: d['depth']['glide'].update(max_angle_deg=25.0),
     'depth.glide.max_angle_deg 25 .* exceed the pitch the diving law commands'),
    (lambda d: d['depth']['station'].update(radius=2.5),
     'depth.station.radius 2.5 m must be inside mission.final_radius 2 m'),
    (lambda d: d['depth']['station'].update(mode='hover'), r'depth.station.mode must be one of'),
    (lambda d: d['depth'].update(wings=1), r"unknown field\(s\) \['wings'\] in depth"),
    (lambda d: d['depth']['envelope'].update(min_depth=200.0),
     'depth.envelope.min_depth .* must be above max_depth'),
    (lambda d: d.update(navigation={'level': 'medium'}), 'plant 6dof: the navigation model'),
    (lambda d: d['disturbance'].update(case='case1'), 'plant 6dof: the disturbance case case1'),
    (lambda d: d['disturbance'].update(current=[0.2, 0.0], current_model='paper'),
     'plant 6dof: its current is physical'),
    (lambda d: d.update(plant='9dof'), r"plant must be one of \['3dof', '6dof'\]"),
    (lambda d: d.update(plant_mismatch='damping'),
     'plant 6dof: the plant_mismatch family damping changes the 3-DOF plant'),
    (lambda d: d['depth'].update(model={'vehicle_6dof': {'m': -1.0}}), 'vehicle_6dof.m must be'),
])
def test_bad_3d_scenarios_are_refused_in_one_line(edit, expected):
    data = _ros_3d()
    edit(data)
    with pytest.raises(ConfigError, match=expected) as err:
        _parse(data)
    assert '\n' not in str(err.value) and str(err.value).startswith('test.yaml: ')


def test_reachable_change_inverts_the_glide_length():
    path = GlidePath(math.radians(15.0), 1.0)
    for length in (0.5, 1.0, 1.999, 2.0, 3.0, 40.0):
        assert glide_length(reachable_change(length, path), path) == pytest.approx(length)
    assert reachable_change(0.0, path) == 0.0 and reachable_change(-1.0, path) == 0.0


def _steep(policy):
    """ros_3d with way-point 4 at 6 m: 3.5 m down on a 5 m leg, 0.8 m fit before its ball."""
    data = _ros_3d()
    data['mission']['waypoints'][3][2] = 6.0
    data['infeasible'] = policy
    return _parse(data)


def test_a_leg_too_steep_for_the_pitch_limit_is_refused_warned_or_adapted():
    with pytest.raises(InfeasibleMissionError, match='1 way-point depth') as err:
        _steep('refuse').feasibility()
    assert len(err.value.details) == 1
    assert err.value.details[0] == ('way-point 4 (12, 4, 6): the leg is too steep for the pitch '
                                    'limit: the glide at 15 deg needs 14.1 m to dive 3.5 m, the '
                                    'leg has 4.0 m before the ball (adapt: 3.30 m)')
    warned, lines = _steep('warn').feasibility()
    assert warned.depths[3] == 6.0 and lines[0].startswith('infeasible (flown anyway): way-')
    adapted, lines = _steep('adapt').feasibility()
    reach = reachable_change(4.0, adapted.depth.glide)
    assert adapted.depths[3] == pytest.approx(2.5 + reach)
    assert adapted.depths[:3] + adapted.depths[4:] == _steep('adapt').depths[:3] + \
        _steep('adapt').depths[4:]
    assert lines[-1] == f'scenario ros_3d adapted: way-point depth(s) 4: 6 -> {2.5 + reach:.2f} m'
    assert adapted.feasibility() == (adapted, [])


def test_a_shallow_way_point_is_a_problem_and_the_goals_leg_only_when_stopping():
    envelope, path = DepthEnvelope(), GlidePath(math.radians(20.0), 10.0)
    points, radii = [(50.0, 0.0), (100.0, 0.0), (110.0, 0.0)], [5.0, 5.0, 2.0]
    problems = check_depths((0.0, 0.0, 5.0), points, (0.2, 0.5, 30.0), radii, envelope, path)
    assert [p.index for p in problems] == [0, 2]
    assert problems[0].adapted == 0.5 and 'shallower than the least depth 0.5 m' in \
        problems[0].reason
    assert problems[1].adapted is None          # the goal's depth cannot be moved
    loiter = check_depths((0.0, 0.0, 5.0), points, (0.2, 0.5, 30.0), radii, envelope, path,
                          goal_by_loiter=True)
    assert [p.index for p in loiter] == [0]


def test_a_goal_leg_too_steep_cannot_be_adapted_when_the_goal_is_held_by_stopping():
    data = _ros_3d()
    data['depth']['station']['mode'] = 'stop'
    data['infeasible'] = 'adapt'
    with pytest.raises(InfeasibleMissionError, match='cannot be adapted') as err:
        _parse(data).feasibility()
    assert err.value.details[0].startswith('way-point 9 (21, 16, 8): the leg is too steep')


def test_ros_3d_flies_its_depths_and_holds_the_goal_at_depth_by_loitering():
    run = load_scenario('ros_3d').run()
    metrics = run_metrics(run)
    assert metrics['reached'] and not metrics['missed_waypoints']
    assert metrics['depth_rms_level'] <= 0.15 and metrics['level_off_overshoot'] <= 0.5
    assert metrics['max_abs_pitch_deg'] <= 30.0 and metrics['max_abs_roll_deg'] <= 10.0
    assert metrics['max_depth'] == pytest.approx(8.0, abs=0.2)
    assert metrics['station_depth_max'] <= 0.05 and metrics['station_distance_max'] < 2.0
    assert metrics['pitch_saturated_fraction'] == 0.0
    for name in ('switch_times', 'time_to_ball', 'final_distance'):
        assert metrics[name] == trajectory_metrics(run)[name]


def test_the_loiter_goes_on_with_the_final_legs_glide_in_a_following_current():
    # A 0.3 m/s current towards 0 deg follows the vehicle onto the loiter circle (2.75 m still
    # to dive there): a glide restarted at a level slope pitched it to 33.1 deg (with the
    # water-track input); the glide now goes on, continuous in depth and slope.
    run = load_scenario('ros_3d').with_overrides(current=(0.3, 0.0)).run()
    six = run.sixdof
    begins = int(np.argmax(six.loitering))
    assert begins > 0
    before, after = begins - 1, begins
    assert abs(six.depth_reference[after] - six.depth_reference[before]) < 0.01
    assert abs(six.depth_slope[after] - six.depth_slope[before]) < 0.01
    assert six.depth_slope[before] > 0.1           # still gliding down at the loiter's start
    metrics = run_metrics(run)
    assert metrics['reached'] and metrics['max_abs_pitch_deg'] <= 30.0


def test_stopped_at_the_goal_the_buoyant_vehicle_rises():
    # The paper's DP on the 6-DOF plant at 5 m: the horizontal goal is reached and held, the
    # depth is not (the documented limit of station: stop).
    run = load_scenario('ros_dp').with_overrides(plant_kind='6dof').run()
    metrics = run_metrics(run)
    assert metrics['reached']
    assert metrics['min_depth'] < 4.0 and run.sixdof.state[-1, 2] < run.sixdof.state[-500, 2]
    assert metrics['station_time'] is None


def test_the_dive_survey_dives_through_the_stern_planes():
    # The first 120 s: from rest at the surface down to 10 m on the first lane.
    run = load_scenario('remus_dive_survey').with_overrides(duration=120.0).run()
    metrics = run_metrics(run)
    z = run.sixdof.state[:, 2]
    assert abs(z[-1] - 10.0) < 0.05 and metrics['level_off_overshoot'] <= 0.5
    assert metrics['max_abs_pitch_deg'] <= 30.0 and metrics['max_abs_roll_deg'] <= 10.0
    stern = run.sixdof.actuators[:, 5]
    assert abs(stern).max() > 0.05 and metrics['pitch_saturated_fraction'] < 0.05
    assert run.columns[-4:] == ('stern_cmd', 'stern', 'M_actuators', 'stern_saturated')
    assert 'rudder_saturated_fraction' in metrics


def test_simulate_plant_6dof_writes_the_depth_metrics_and_columns(tmp_path, capsys):
    from auv_smc_ros.commands import main
    path, csv = tmp_path / 'run.json', tmp_path / 'run.csv'
    assert main(['simulate', '--scenario', 'ros_waypoints', '--plant', '6dof', '--duration',
                 '12', '--json', str(path), '--trajectory', str(csv)]) == 1   # 12 s: NOT reached
    out = capsys.readouterr().out
    assert '  depth: error on level legs ' in out and '  attitude: max |pitch| ' in out
    import json
    metrics = json.loads(path.read_text())
    for name in ('depth_rms_level', 'level_off_overshoot', 'max_abs_pitch_deg',
                 'max_abs_roll_deg', 'pitch_saturated_fraction', 'shallowest_after_dive',
                 'switch_times', 'reached'):
        assert name in metrics
    assert metrics['depth_rms_level'] < 0.15 and len(metrics['switch_times']) == 2
    header = csv.read_text().splitlines()[0].split(',')
    assert header[:12] == ['time', 'x', 'y', 'psi', 'u', 'v', 'r', 'tau_u', 'tau_r', 'e',
                           'beta', 'sigma'] and tuple(header[12:]) == DEPTH_COLUMNS
    assert main(['simulate', '--scenario', 'ros_waypoints', '--duration', '1', '--json',
                 str(path)]) == 1    # 1 s: NOT reached
    assert 'max_abs_pitch_deg' not in json.loads(path.read_text())


@pytest.mark.parametrize('argv, expected', [
    # The nodes fly the 6-DOF plant (issue 21; test_ros_sixdof.py), not its navigation model.
    (['mission', '--scenario', 'ros_3d', '--navigation', 'low', '--duration', '1'],
     'mission: error: invalid option: plant 6dof: the navigation model'),
    (['campaign', '--scenario', 'ros_3d', '--runs', '1', '--quiet'],
     'campaign: error: plant 6dof (ros_3d): the disturbance cases case1, case2, case3 are not '
     'modelled on it (--disturbances none; a current is)'),
    (['simulate', '--scenario', 'ros_3d', '--plant', '3dof'],
     'simulate: error: invalid option: mission.waypoints give depths ([x, y, z]): they need '
     'plant: 6dof'),
    (['simulate', '--scenario', 'ros_3d', '--navigation', 'low'],
     'simulate: error: invalid option: plant 6dof: the navigation model'),
])
def test_what_does_not_fly_6dof_refuses_it_in_one_line(argv, expected, tmp_path, capsys):
    # Exit status 2 and one line: the nodes, a 6-DOF campaign with the paper's disturbance
    # cases, a 3-D mission on the 3-DOF plant, and what the 6-DOF loop does not simulate.
    from auv_smc_ros.commands import main
    if argv[0] == 'campaign':
        argv = argv + ['--out', str(tmp_path / 'campaign')]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert '\n' not in err and err.startswith(expected), err
