"""Plant mismatch families as campaign cells: runs = single runs, ratios to the nominal plant."""

import json
from math import inf

from auv_smc_ros.analysis.campaign import run_campaign
from auv_smc_ros.analysis.campaign_cells import CampaignConfig, CampaignError
from auv_smc_ros.analysis.campaign_mismatch import batch_kernel, mismatch_ratios, navigation_groups
from auv_smc_ros.analysis.run_table import (MISMATCH, RunTable, table_from_bytes,
                                            table_from_metrics, table_to_bytes)
from auv_smc_ros.commands import main
from auv_smc_ros.core.scenario import load_scenario
from auv_smc_ros.core.simulation.compiled import available as compiled_available
from auv_smc_ros.core.simulation.metrics import trajectory_metrics
import numpy as np
import pytest


def test_families_are_cells_and_each_run_is_its_single_run_with_its_nominal_ratios():
    config = CampaignConfig(scenarios=(load_scenario('ros_dp'),), cases=('none',), runs=3,
                            seed=11, duration=8.0, plant_mismatch=('none', 'rudder', 'latency'))
    result = run_campaign(config)
    assert [c.labels['plant_mismatch'] for c in result.cases] == ['none', 'rudder', 'latency']
    assert 'nominal_success_rate' not in result.cases[0].summary
    for case in result.cases[1:]:
        family = case.labels['plant_mismatch']
        for run in case.metrics:
            single = load_scenario('ros_dp').with_overrides(
                duration=8.0, uncertainty=0.2, seed=run['seed'], plant_mismatch=family)
            ours = trajectory_metrics(single.run())
            nominal = trajectory_metrics(single.with_overrides(plant_mismatch='none').run())
            assert run['tv_tau_r'] == pytest.approx(ours['tv_tau_r'], rel=1e-9)
            assert run['final_distance'] == pytest.approx(ours['final_distance'], rel=1e-9)
            assert run['mismatch_tv_ratio_r'] == pytest.approx(
                ours['tv_tau_r'] / nominal['tv_tau_r'], rel=1e-9)
            assert run['mismatch_energy_ratio'] == pytest.approx(
                ours['control_energy'] / nominal['control_energy'], rel=1e-9)
            assert run['nominal_reached'] == float(nominal['reached'])
        s = case.summary
        assert 0.0 <= s['nominal_success_rate'] <= 1.0
        assert s['mismatch_tv_ratio_u']['worst'] >= s['mismatch_tv_ratio_u']['median']
    # The nominal cell's runs are the reference runs of the family cells.
    np.testing.assert_allclose(
        [r['tv_tau_r'] for r in result.cases[0].metrics],
        [r['tv_tau_r'] / r['mismatch_tv_ratio_r'] for r in result.cases[1].metrics], rtol=1e-12)


def test_latency_runs_are_grouped_by_their_odometry_delay():
    scenario = load_scenario('ros_waypoints').with_overrides(plant_mismatch='latency')
    seeds = list(range(30))
    groups = navigation_groups(scenario, seeds)
    assert sorted(s for _, members in groups for s in members) == seeds
    delays = [flown.navigation.timing(flown.control_period)[1] for flown, _ in groups]
    assert len(set(delays)) == len(delays) > 3 and max(delays) <= 10
    for flown, members in groups:
        assert flown.controller == scenario.controller and flown.mission == scenario.mission
        for seed in members:
            run = scenario.with_overrides(seed=seed).run_navigation()
            assert run.timing(0.01) == flown.navigation.timing(0.01)
    assert navigation_groups(scenario.with_overrides(plant_mismatch='thrust'), seeds) == [
        (scenario.with_overrides(plant_mismatch='thrust'), seeds)]


def test_campaign_command_writes_the_mismatch_table(tmp_path, capsys):
    out = tmp_path / 'campaign'
    assert main(['campaign', '--scenario', 'remus_survey', '--runs', '2', '--disturbances',
                 'none', '--duration', '30', '--plant-mismatch', 'lag,rudder', '--quiet',
                 '--out', str(out)]) == 0
    text = (out / 'campaign.md').read_text()
    assert '## Structural mismatch: against the same runs on the nominal plant' in text
    assert '| remus_survey | none | lag |' in text and '| remus_survey | none | rudder |' in text
    assert '| numpy (the current observer) |' in text     # the first feature it lacks
    assert 'plant mismatch families lag, rudder' in text
    header = (out / 'runs.csv').read_text().splitlines()[0]
    assert header.startswith('mission,case,plant_mismatch,') and 'mismatch_tv_ratio_u' in header
    data = json.loads((out / 'campaign.json').read_text())
    assert data['settings']['plant_mismatch'] == ['lag', 'rudder']
    assert data['results'][1]['plant_mismatch'] == 'rudder'
    assert 'mismatch_energy_ratio' in data['results'][1]
    plan = json.loads((out / 'campaign_plan.json').read_text())
    assert plan['settings']['cells'][0]['scenario']['plant_mismatch'] == 'lag'
    with pytest.raises(SystemExit) as stop:
        main(['campaign', '--scenario', 'ros_dp', '--plant-mismatch', 'rudder,bogus'])
    assert stop.value.code == 2 and 'bogus' in capsys.readouterr().err


def test_the_report_names_the_batch_kernel_of_a_family():
    paper = load_scenario('paper_dp').with_overrides(uncertainty=0.2)
    expected = 'compiled' if compiled_available() else 'numpy (numba is not installed)'
    assert batch_kernel(paper, 'auto') == expected
    assert batch_kernel(paper.with_overrides(plant_mismatch='added_mass'), 'auto') == expected
    if compiled_available():
        assert batch_kernel(paper.with_overrides(plant_mismatch='damping'), 'auto') == \
            'numpy (a true vehicle of another structure)'
        assert batch_kernel(paper.with_overrides(plant_mismatch='latency'), 'auto').startswith(
            'numpy (the navigation model')
    assert batch_kernel(paper, 'numpy') == 'numpy'
    assert mismatch_ratios({'tv_tau_u': 0.0, 'tv_tau_r': 2.0, 'control_energy': 3.0},
                           {'tv_tau_u': 0.0, 'tv_tau_r': 1.0, 'control_energy': 0.0,
                            'reached': True}) == {
        'mismatch_tv_ratio_u': 1.0, 'mismatch_tv_ratio_r': 2.0, 'mismatch_energy_ratio': inf,
        'nominal_reached': 1.0}


def test_option_errors_and_the_simulate_option(capsys, tmp_path):
    with pytest.raises(CampaignError, match='ideal actuators have none'):
        CampaignConfig(scenarios=(load_scenario('ros_dp'),), plant_mismatch=('lag',)).cells()
    with pytest.raises(CampaignError, match='plant_mismatch'):
        CampaignConfig(scenarios=(load_scenario('ros_dp'),), plant_mismatch=('heavy',))
    cells = CampaignConfig(scenarios=(load_scenario('ros_dp'),), plant_mismatch=('lag',),
                           actuators='remus', infeasible='warn').cells()
    assert len(cells) == 4 and cells[0].scenario.plant_mismatch.value == 'lag'
    path = tmp_path / 'run.json'
    assert main(['simulate', '--scenario', 'ros_dp', '--duration', '2', '--seed', '3',
                 '--plant-mismatch', 'thrust', '--json', str(path)]) == 1   # 2 s: NOT reached
    assert 'plant mismatch thrust (seed 3): thrust_gain' in capsys.readouterr().out
    data = json.loads(path.read_text())
    assert data['plant_mismatch']['family'] == 'thrust'
    assert 0.7 <= data['plant_mismatch']['true']['thrust_gain'] <= 1.3
    assert main(['simulate', '--scenario', 'ros_dp', '--plant-mismatch', 'lag']) == 2
    assert 'ideal actuators have none' in capsys.readouterr().err


def test_a_run_table_of_before_the_mismatch_columns_still_reads():
    metrics = {'reached': True, 'goal_failed': False, 'held': True, 'visited': True,
               'reached_held': True, 'time_to_ball': 1.0, 'dp_engaged_time': 0.0,
               'goal_failed_time': None, 'final_distance': 0.1, 'final_speed': 0.0,
               'max_abs_tau_u': 1.0, 'max_abs_tau_r': 1.0, 'tv_tau_u': 1.0, 'tv_tau_r': 1.0,
               'control_energy': 1.0, 'duration': 1.0, 'hold_fraction': 1.0, 'samples': 2,
               'switch_times': [], 'missed_waypoints': [], 'cross_track_max': []}
    table = table_from_metrics([4], [metrics])
    assert np.isnan(table['mismatch_tv_ratio_u'][0])
    old = {name: value for name, value in table.columns.items() if name not in MISMATCH}
    again = RunTable(old)
    assert again == table and 'nominal_reached' not in again.metrics()[0]
    ratios = {'mismatch_tv_ratio_u': 2.0, 'mismatch_tv_ratio_r': 1.5,
              'mismatch_energy_ratio': 1.25, 'nominal_reached': 0.0}
    family = table_from_metrics([5], [dict(metrics, **ratios)])
    assert {k: family.metrics()[0][k] for k in ratios} == ratios
    assert table_from_bytes(table_to_bytes(again)) == table
