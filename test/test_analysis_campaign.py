"""The robustness campaign: batch = single runs, report = per-run metrics, workers invariant."""

import json
import math
from pathlib import Path

from auv_smc_ros.analysis.campaign import run_campaign
from auv_smc_ros.analysis.campaign_cells import CampaignConfig, CampaignError
from auv_smc_ros.analysis.campaign_report import ProgressBar
from auv_smc_ros.analysis.campaign_results import summarize, SUMMARY_METRICS
from auv_smc_ros.commands import main
from auv_smc_ros.core.model.disturbances import DisturbanceCase
from auv_smc_ros.core.scenario import load_scenario
from auv_smc_ros.core.scenario.files import config_dir
from auv_smc_ros.core.simulation.batch import simulate_scenario_seeds
import numpy as np
import pytest

FAST = ['--duration', '12', '--control-period', '0.01']
SCALARS = ('dp_engaged_time', 'time_to_ball', 'final_distance', 'final_speed', 'max_abs_tau_u',
           'max_abs_tau_r', 'tv_tau_u', 'tv_tau_r', 'control_energy', 'duration')


def _assert_metrics_equal(batch: dict, single: dict, tol=1e-9):
    assert batch['reached'] == single['reached']
    assert batch['samples'] == single['samples']
    np.testing.assert_allclose(batch['switch_times'], single['switch_times'], atol=tol)
    for key in SCALARS:
        if single[key] is None:
            assert batch[key] is None, key
        else:
            assert batch[key] == pytest.approx(single[key], rel=tol, abs=tol), key


@pytest.fixture(scope='module')
def near_dp(tmp_path_factory):
    """Return a DP scenario file with a near target, so some runs reach it within 12 s."""
    text = (config_dir() / 'scenarios' / 'paper_dp.yaml').read_text()
    text = text.replace('name: paper_dp', 'name: near_dp')
    text = text.replace('waypoints: [[8.0, 10.0]]', 'waypoints: [[3.0, 1.0]]')
    text = text.replace('phi: 0.001}', 'phi: 0.05}')
    path = tmp_path_factory.mktemp('scenario') / 'near_dp.yaml'
    path.write_text(text)
    return path


@pytest.fixture(scope='module')
def reports(near_dp, tmp_path_factory):
    """Run the campaign command with 1 and with 2 workers; return both report directories."""
    out = {}
    for workers in (1, 2):
        out[workers] = tmp_path_factory.mktemp(f'campaign{workers}')
        assert main(['campaign', '--scenario', str(near_dp), '--runs', '5', '--seed', '3',
                     '--disturbances', 'none,case2', '--uncertainty', '0.2', '--workers',
                     str(workers), '--chunk', '2', '--out', str(out[workers]), '--quiet']
                    + FAST) == 0
    return out


def test_batch_run_equals_the_single_simulate_run(near_dp, tmp_path):
    scenario = load_scenario(near_dp).with_overrides(
        duration=12.0, control_period=0.01, uncertainty=0.2, disturbance='case2')
    config = CampaignConfig(scenarios=(load_scenario(near_dp),), cases=('case2',), runs=3,
                            seed=3, duration=12.0, control_period=0.01)
    result = run_campaign(config)
    assert tuple(result.cases[0].seeds) == (3, 4, 5)
    for seed, batch in zip(result.cases[0].seeds, result.cases[0].metrics):
        metrics_file = tmp_path / f'{seed}.json'
        assert main(['simulate', '--scenario', str(near_dp), '--uncertainty', '0.2', '--seed',
                     str(seed), '--disturbance', 'case2', '--json', str(metrics_file)]
                    + FAST) == (0 if batch['reached'] else 1)    # 1: NOT reached
        _assert_metrics_equal(batch, json.loads(metrics_file.read_text()))
    # The campaign's scenario is exactly the single run's (same timing and plant).
    assert config.scenario_for(load_scenario(near_dp), DisturbanceCase.CASE2) == scenario


def test_actuator_limits_apply_to_every_run_as_to_the_single_run(near_dp, tmp_path):
    config = CampaignConfig(scenarios=(load_scenario(near_dp),), cases=('case1',), runs=2,
                            seed=7, duration=12.0, control_period=0.01, max_yaw_torque=3.0)
    result = run_campaign(config)
    for seed, batch in zip(result.cases[0].seeds, result.cases[0].metrics):
        assert batch['max_abs_tau_r'] == 3.0
        metrics_file = tmp_path / f'{seed}.json'
        assert main(['simulate', '--scenario', str(near_dp), '--uncertainty', '0.2', '--seed',
                     str(seed), '--disturbance', 'case1', '--max-yaw-torque', '3',
                     '--json', str(metrics_file)] + FAST) == (0 if batch['reached'] else 1)
        _assert_metrics_equal(batch, json.loads(metrics_file.read_text()))
    scenario = config.scenario_for(load_scenario(near_dp), DisturbanceCase.CASE1)
    assert scenario.limits.max_yaw_torque == 3.0 and math.isinf(scenario.limits.max_surge_force)


def test_report_files_and_numbers(reports, near_dp):
    out = reports[1]
    cases = ('none', 'case2')
    names = ['campaign.json', 'campaign.md', 'runs.csv', 'runs.parquet']
    names += [f'hist_near_dp_{c}.png' for c in cases]
    for name in names:
        assert (out / name).is_file() and (out / name).stat().st_size > 100, name
    assert (out / 'hist_near_dp_none.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    data = json.loads((out / 'campaign.json').read_text())
    assert data['settings']['seeds'] == [3, 7]
    assert [(r['mission'], r['case']) for r in data['results']] == [('near_dp', c)
                                                                    for c in cases]
    base = load_scenario(near_dp)
    markdown = (out / 'campaign.md').read_text()
    for row in data['results']:
        scenario = base.with_overrides(duration=12.0, control_period=0.01, uncertainty=0.2,
                                       disturbance=row['case'])
        metrics = simulate_scenario_seeds(scenario, [3, 4, 5, 6, 7]).metrics
        reached = [m['reached'] for m in metrics]
        assert row['runs'] == 5 and row['reached'] == sum(reached)
        assert row['success_rate'] == pytest.approx(np.mean(reached), abs=1e-12)
        assert row['compute_time_s'] > 0
        for name in SUMMARY_METRICS:
            values = np.array([math.inf if m[name] is None else m[name] for m in metrics])
            for key, expected in (('median', np.median(values)), ('worst', values.max())):
                got = row[name][key]
                if math.isinf(expected):
                    assert got is None, (name, key)
                else:
                    assert got == pytest.approx(expected, rel=1e-12, abs=1e-12), (name, key)
        assert f'| near_dp | {row["case"]} | {100 * row["success_rate"]:.1f} % ' in markdown
    # The study is not trivial: at 12 s some runs are in the ball, some are not.
    rates = [row['success_rate'] for row in data['results']]
    assert any(0 < r for r in rates)
    lines = (out / 'runs.csv').read_text().splitlines()
    assert lines[0].startswith('mission,case,seed,reached,time_to_ball')
    assert len(lines) == 1 + 2 * 5


def test_two_workers_give_the_same_results(reports):
    one, two = (json.loads((reports[w] / 'campaign.json').read_text()) for w in (1, 2))
    for row in one['results'] + two['results']:
        row.pop('compute_time_s')
    for data in (one, two):
        data.pop('wall_time_s')
        for key in ('workers', 'runner'):
            data['settings'].pop(key)
    assert one == two
    assert (reports[1] / 'runs.csv').read_text() == (reports[2] / 'runs.csv').read_text()


def test_missing_time_to_ball_is_never():
    scenario = load_scenario('paper_waypoints')
    config = CampaignConfig(scenarios=(scenario,), cases=('none',), runs=2, duration=2.0,
                            control_period=0.01)
    seen = []
    result = run_campaign(config, progress=lambda done, total, label: seen.append(done))
    summary = result.cases[0].summary
    assert summary['success_rate'] == 0.0 and summary['never_in_ball'] == 2
    assert summary['time_to_ball'] == {'median': math.inf, 'worst': math.inf}
    assert seen == [0, 2]


def test_summarize_and_progress(capsys):
    metrics = [{'reached': r, 'time_to_ball': t, 'final_distance': d, 'tv_tau_u': 1.0,
                'tv_tau_r': 2.0, 'control_energy': e}
               for r, t, d, e in ((True, 3.0, 0.1, 5.0), (False, None, 2.0, 9.0),
                                  (True, 5.0, 0.3, 1.0))]
    summary = summarize(metrics)
    assert summary['success_rate'] == pytest.approx(2 / 3)
    assert summary['time_to_ball'] == {'median': 5.0, 'worst': math.inf}
    assert summary['final_distance'] == {'median': 0.3, 'worst': 2.0}
    assert summary['control_energy'] == {'median': 5.0, 'worst': 9.0}
    bar = ProgressBar(interval=0.0)
    bar(0, 400, '')
    bar(200, 400, 'paper_dp none')
    err = capsys.readouterr().err
    assert '200/400 runs' in err and 'first chunks' in err and 'paper_dp none' in err
    bar(300, 400, '')
    err = capsys.readouterr().err
    assert '300/400 runs' in err and 'runs/s' in err and 's left' in err


def test_the_time_left_leaves_out_the_first_chunk(monkeypatch, capsys):
    # The first chunk pays for starting the workers and compiling the kernel (100 s here); the
    # next ones run 10 runs/s: 100 runs left are 10 s, not the 37 s a rate counted from the
    # start would give.
    from auv_smc_ros.analysis import campaign_report
    clock = iter([0.0, 0.0, 100.0, 110.0])
    monkeypatch.setattr(campaign_report.time, 'perf_counter', lambda: next(clock))
    bar = ProgressBar(interval=0.0)
    for done in (0, 200, 300):
        bar(done, 400, '')
    assert capsys.readouterr().err.splitlines()[-1].endswith('~10 s left')
    assert campaign_report.kernel_compile_note('numpy') is None


@pytest.mark.parametrize('argv, expected', [
    (['--runs', '0'], 'runs must be an integer >= 1'),
    (['--workers', '0'], 'workers must be an integer >= 1'),
    (['--uncertainty', '1.5'], 'uncertainty.fraction must be in [0, 1)'),
    (['--control-period', '-1'], 'control_period must be > 0'),
    (['--control-period', '0'], 'control_period must be > 0'),
    (['--scenario', 'no_such_scenario'], 'not found'),
    (['--current', '-1', '0'], 'current speed must be >= 0 [m/s], got -1.0'),
    (['--current', '3.5', '0'], 'current speed 3.5 m/s is above the maximum 3.0 m/s'),
    (['--current', '0.3', 'nan'], 'current direction must be finite, got nan'),
    (['--current', '0.3', '0', '--current-model', 'paper', '--current-variation', '1'],
     'current_variation needs current_model physical'),
    (['--max-surge-force', '-1'], 'max_surge_force must be >= 0'),
])
def test_campaign_option_errors_are_one_line(argv, expected, capsys, tmp_path):
    assert main(['campaign', '--out', str(tmp_path / 'c'), '--quiet'] + argv) == 2
    err = capsys.readouterr().err
    assert err.startswith('campaign: error: ') and err.count('\n') == 1 and expected in err, err
    assert not Path(tmp_path / 'c').exists()


def test_unknown_disturbance_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(['campaign', '--disturbances', 'none,case9'])
    assert exit_info.value.code == 2
    assert 'case9' in capsys.readouterr().err


def test_config_validation():
    with pytest.raises(CampaignError):
        CampaignConfig(scenarios=(), runs=1)


def test_current_sweep_cells_and_speed_ranges():
    from auv_smc_ros.analysis.current_sweep import (current_cells, CurrentCell,
                                                    parse_speed_range, sweep_cells, SweepError)
    from auv_smc_ros.core.errors import ConfigError
    assert parse_speed_range('0.3') == (0.3,)
    assert parse_speed_range('0:0.3') == (0.0, 0.1, 0.2, 0.3)
    assert parse_speed_range('0.1:0.5:0.2') == (0.1, 0.3, 0.5)
    for bad in ('fast', '0.5:0.1', '0:1:0', '0:nan'):
        with pytest.raises(SweepError, match='current speed must be'):
            parse_speed_range(bad)
    cells = current_cells((0.0, 0.3), 4, (False, True))
    assert len(cells) == 2 + 4 * 2        # still water has one direction
    assert CurrentCell(0.3, 90.0, True) in cells and CurrentCell(0.3, 270.0, False) in cells
    assert CurrentCell.from_labels(CurrentCell(0.3, 90.0, True).labels) == \
        CurrentCell(0.3, 90.0, True)
    assert len(sweep_cells('0.3', 12, True, True)) == 24
    with pytest.raises(SweepError, match='--also-constant needs --current-variation'):
        sweep_cells('0.3', 12, False, True)
    with pytest.raises(ConfigError, match='above the maximum'):
        current_cells((3.5,), 2)
    with pytest.raises(CampaignError, match='either a current or a current sweep'):
        CampaignConfig(scenarios=(load_scenario('ros_dp'),), current=(0.1, 0.0),
                       current_cells=cells)


def test_current_sweep_runs_every_cell_as_the_single_runs(tmp_path):
    from dataclasses import replace

    from auv_smc_ros.analysis.campaign_report import write_report
    from auv_smc_ros.analysis.current_sweep import current_cells
    from auv_smc_ros.core.simulation.metrics import trajectory_metrics
    base = load_scenario('ros_waypoints')
    config = CampaignConfig(scenarios=(base,), cases=('none',), runs=2, seed=4,
                            current_variation_seed=10, duration=8.0,
                            current_cells=current_cells((0.3,), 2, (False, True)))
    result = run_campaign(config)
    assert [c.labels for c in result.cases][3] == {
        'mission': 'ros_waypoints', 'case': 'none', 'current_speed': '0.3',
        'current_direction': '180', 'current_variation': 'gauss-markov'}
    varying = result.cases[3]
    # run 1 of a varying cell: uncertainty seed 5, Gauss-Markov seed 10 + 1
    scenario = config.cells()[3].scenario
    single = scenario.with_overrides(seed=5, current_variation=replace(
        scenario.current_variation, seed=11))
    assert single.current == (0.3, 180.0)
    one = trajectory_metrics(single.run())
    runs = varying.metrics
    _assert_metrics_equal(runs[1], one)
    assert runs[1]['cross_track_max'] == one['cross_track_max']
    assert runs[0]['control_energy'] != runs[1]['control_energy']
    assert 'cross_track' in varying.summary and len(varying.summary['cross_track_per_leg']) == 9
    files = {p.name for p in write_report(result, tmp_path)}
    assert 'polar_ros_waypoints.png' in files
    text = (tmp_path / 'campaign.md').read_text()
    assert '| ros_waypoints | none | 0.3 | 180 | gauss-markov |' in text and 'leg 9' in text
    rows = (tmp_path / 'runs.csv').read_text().splitlines()
    assert rows[0].startswith('mission,case,current_speed,current_direction,current_variation,')
    assert rows[0].endswith(',cross_track') and len(rows) == 1 + 4 * 2
    assert rows[-1].startswith('ros_waypoints,none,0.3,180,gauss-markov,5,')


def test_controllers_multiply_the_cells():
    from auv_smc_ros.analysis.current_sweep import current_cells
    from auv_smc_ros.core.control.config import ControllerType
    config = CampaignConfig(scenarios=(load_scenario('ros_waypoints'),), cases=('none',),
                            controllers=('smc', 'ilos'),
                            current_cells=current_cells((0.3,), 2))
    cells = config.cells()
    assert [(c.labels['current_direction'], c.labels['controller']) for c in cells] == [
        ('0', 'smc'), ('0', 'ilos'), ('180', 'smc'), ('180', 'ilos')]
    assert [c.scenario.controller.controller_type for c in cells[:2]] == [
        ControllerType.SMC, ControllerType.ILOS]
    with pytest.raises(CampaignError, match='controllers must be among'):
        CampaignConfig(scenarios=(load_scenario('ros_dp'),), controllers=('pid',))


def test_the_flat_cross_track_summary_is_the_per_run_one():
    from auv_smc_ros.analysis.current_sweep import cross_track_summary, cross_track_summary_flat
    rng = np.random.default_rng(5)
    rows = [rng.uniform(0, 2, size=n) for n in rng.integers(0, 6, size=200)]
    for row in rows[::7]:
        if row.size:
            row[0] = np.nan                      # a leg not flown
    rows[3] = np.array([np.nan, np.inf])         # a run with no finite leg
    counts = np.array([r.size for r in rows])
    flat = cross_track_summary_flat(np.concatenate(rows), counts)
    assert flat == cross_track_summary(rows) and flat['cross_track_per_leg']
    worst = max(float(np.max(r[np.isfinite(r)])) for r in rows if np.isfinite(r).any())
    assert flat['cross_track']['worst'] == worst
    assert cross_track_summary_flat(np.array([]), np.zeros(4, dtype=int)) == {}
    assert cross_track_summary([]) == {}
