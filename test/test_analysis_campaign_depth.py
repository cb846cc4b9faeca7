"""
A campaign on the 6-DOF plant (issue 21): the 6-DOF batch per chunk, the depth figures, targets.

* the runs of a 6-DOF cell are the batch's (and so ``simulate_sixdof``'s) runs of the same
  seeds, whatever the chunking; their depth figures are in the run table and the summary;
* the report judges the issue's targets per cell and names the seeds;
* ``plant: 6dof`` flies a planar mission at its planar depth; a varying current flies each run's
  own Gauss-Markov seed; the paper's disturbance cases are refused on the 6-DOF plant in one
  line.
"""

from dataclasses import replace
import math

from auv_smc_ros.analysis.campaign import run_campaign
from auv_smc_ros.analysis.campaign_cells import CampaignConfig, CampaignError
from auv_smc_ros.analysis.campaign_depth import depth_summary, DEPTH_TARGETS, meets_issue
from auv_smc_ros.analysis.campaign_report import report_markdown
from auv_smc_ros.analysis.run_table import DEPTH, table_from_metrics
from auv_smc_ros.core.scenario import load_scenario
from auv_smc_ros.core.scenario.depth_batch import sixdof_seed_metrics
from auv_smc_ros.core.simulation.depth_trajectory import run_metrics
import pytest


def test_a_6dof_campaign_flies_the_6dof_batch_and_reports_the_depth_targets():
    base = load_scenario('ros_3d')
    config = CampaignConfig(scenarios=(base,), cases=('none',), runs=3, uncertainty=0.2,
                            seed=5, duration=40.0, chunk=2, current=(0.2, 30.0))
    result = run_campaign(config)
    cell = result.cases[0]
    scenario = config.cells()[0].scenario
    expected = sixdof_seed_metrics(scenario, [5, 6, 7])
    for got, want in zip(cell.metrics, expected):
        assert got['seed'] in (5, 6, 7)
        assert got['reached'] == want['reached']
        assert got['switch_times'] == want['switch_times']
        for name in DEPTH:
            if want[name] is None:
                assert name not in got
            else:
                assert got[name] == want[name]
    depth = cell.summary['depth']
    pitch = [m['max_abs_pitch_deg'] for m in expected]
    assert depth['max_abs_pitch_deg']['worst'] == max(pitch)
    assert depth['max_abs_pitch_deg']['within'] == sum(p <= 30.0 for p in pitch)
    text = report_markdown(result)
    assert '## Depth (6-DOF plant, issue 21)' in text and 'seeds 5..7' in text
    assert ('| met |' in text) == meets_issue(cell.summary)


def test_depth_summary_counts_the_runs_within_every_target():
    good = {'seed': 0, 'samples': 1, 'reached': True, 'goal_failed': False, 'held': True,
            'visited': True, 'reached_held': True, 'time_to_ball': 1.0,
            'dp_engaged_time': 1.0, 'goal_failed_time': None, 'final_distance': 0.1,
            'final_speed': 0.0, 'max_abs_tau_u': 1.0, 'max_abs_tau_r': 1.0, 'tv_tau_u': 1.0,
            'tv_tau_r': 1.0, 'control_energy': 1.0, 'duration': 1.0, 'hold_fraction': 1.0,
            'depth_rms_level': 0.1, 'level_off_overshoot': None, 'max_abs_pitch_deg': 20.0,
            'max_abs_roll_deg': 5.0, 'pitch_saturated_fraction': 0.0,
            'shallowest_after_dive': 1.0}
    runs = [dict(good), dict(good, max_abs_pitch_deg=31.0), dict(good, reached=False),
            dict(good, shallowest_after_dive=0.4)]
    summary = depth_summary(table_from_metrics([0, 1, 2, 3], runs))['depth']
    assert summary['all_targets'] == 1
    assert summary['max_abs_pitch_deg']['within'] == 3
    assert summary['shallowest_after_dive']['worst'] == 0.4     # the least
    assert summary['level_off_overshoot']['worst'] is None      # no level-off: not counted
    assert set(DEPTH_TARGETS) <= set(summary)
    planar = dict(good, **{name: None for name in DEPTH})
    assert depth_summary(table_from_metrics([0], [planar])) == {}
    many = {'runs': 100, 'reached': 99, 'depth': {'all_targets': 99}}
    assert meets_issue(many) and not meets_issue(dict(many, reached=98))


def test_plant_6dof_flies_a_planar_mission_at_its_planar_depth():
    config = CampaignConfig(scenarios=(load_scenario('paper_waypoints'),), cases=('none',),
                            runs=1, duration=5.0, plant='6dof')
    cell = config.cells()[0].scenario
    assert cell.plant_kind.value == '6dof'
    metrics = run_campaign(config).cases[0].metrics[0]
    assert math.isfinite(metrics['max_abs_pitch_deg'])


def test_the_paper_disturbance_cases_are_refused_on_the_6dof_plant():
    with pytest.raises(CampaignError, match=r'plant 6dof \(ros_3d\): the disturbance cases '
                       r'case1 are not modelled on it'):
        CampaignConfig(scenarios=(load_scenario('ros_3d'),), cases=('none', 'case1'), runs=1)
    with pytest.raises(CampaignError, match='plant must be one of'):
        CampaignConfig(scenarios=(load_scenario('ros_3d'),), cases=('none',), runs=1,
                       plant='7dof')


def test_a_varying_current_runs_the_single_vehicle_loop_with_each_runs_gauss_markov_seed():
    base = load_scenario('ros_3d')
    config = CampaignConfig(scenarios=(base,), cases=('none',), runs=2, seed=3, duration=5.0,
                            current=(0.3, 60.0), current_variation_seed=11)
    got = run_campaign(config).cases[0].metrics
    scenario = config.cells()[0].scenario
    for run, offset in zip(got, (0, 1)):
        single = scenario.with_overrides(seed=3 + offset, current_variation=replace(
            scenario.current_variation, seed=11 + offset))
        assert run['max_abs_pitch_deg'] == run_metrics(single.run())['max_abs_pitch_deg']
    assert got[0]['max_abs_pitch_deg'] != got[1]['max_abs_pitch_deg']
