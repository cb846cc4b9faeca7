"""Smoke test of the benchmark code paths with tiny sizes: JSON structure and ratios, no timing."""

import dataclasses
import json
from pathlib import Path
import sys

# The benchmarks live outside the installed package (bench/ at the top of the repository).
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'bench'))
import bench  # noqa: E402
import pytest  # noqa: E402

TINY = bench.Sizes(law_calls=50, current_vehicles=3, current_seconds=0.05,
                   offline_seconds=0.05, batch_sizes=(1, 3),
                   batch_vehicle_steps=30, batch_min_steps=10, batch_max_steps=20,
                   campaign_runs=3,
                   campaign_seconds=0.02, campaign_workers=1, scale_n=3, scale_steps=20,
                   scale_campaign_runs=4, scale_campaign_seconds=0.02,
                   scale_memory_runs=(2, 4), scale_memory_seconds=0.02, lockstep_seconds=0.1,
                   executors=('events',), round_trips=20, realtime_seconds=0.3, idle_calls=5,
                   allocator_realtime_seconds=0.3,
                   recorder_messages=60, recorder_live_messages=40, recorder_burst=10,
                   load_vehicles=(2,), load_seconds=0.5)

ROW_KEYS = {'item', 'name', 'value', 'unit', 'reference', 'reference_name', 'target', 'met',
            'note', 'ratio'}


def _check_rows(results, items):
    assert {row['item'] for row in results['figures']} == set(items)
    for row in results['figures']:
        assert set(row) == ROW_KEYS
        if row['reference']:
            assert row['ratio'] == pytest.approx(row['value'] / row['reference'])
        else:
            assert row['ratio'] is None
        assert row['met'] in (None, True, False)


def test_core_items_json_and_ratios(tmp_path):
    results = bench.run_bench(['law', 'offline', 'batch'], sizes=TINY)
    _check_rows(results, ['law', 'offline', 'batch'])
    names = [row['name'] for row in results['figures']]
    assert 'dp_control median' in names and 'waypoint_control median' in names
    assert 'batch N=3' in names
    single = results['details']['offline']['closed_loop_steps_per_s']
    for row in results['figures']:
        if row['name'].startswith('batch N=') and row['unit'] == 'vehicle-steps/s':
            assert row['reference'] == single
    campaign = results['details']['batch']['campaign']
    assert campaign['extrapolated'] and campaign['runs'] == 3
    text = json.dumps(results)
    assert json.loads(text)['figures'] == results['figures']
    table = bench.format_table(results)
    assert table.splitlines()[0].split('|')[1].strip() == 'figure'
    assert len(table.splitlines()) == len(results['figures']) + 2


def test_current_item_rows_and_references():
    results = bench.run_bench(['current'], sizes=TINY)
    _check_rows(results, ['current'])
    names = [row['name'] for row in results['figures']]
    assert 'waypoint_control with a current estimate, median' in names
    assert 'batch N=3 ros_waypoints, 0.3 m/s Gauss-Markov, observer' in names
    rates = results['details']['current']['batch_vehicle_steps_per_s']
    for row in results['figures']:
        if row['unit'] == 'vehicle-steps/s':
            assert row['reference'] == rates['still water, paper laws']


def test_scale_item_compares_the_compiled_batch_with_the_compiled_reference():
    pytest.importorskip('numba')
    results = bench.run_bench(['scale'], sizes=dataclasses.replace(TINY, scale_rounds=1))
    _check_rows(results, ['scale'])
    details = results['details']['scale']
    rows = {row['name']: row for row in results['figures']}
    work = 'N=3, 20 steps of 1 ms'
    rates = details['rates']
    row = rows[f'compiled batch {work}, 1 thread']
    assert row['value'] == rates['kernel_1'] and row['reference'] == rates['reference_1']
    assert row['met'] == (row['ratio'] >= 0.7)
    two = rows[f'compiled batch {work}, 2 threads']
    assert two['value'] == rates['kernel_2'] and two['reference'] == rates['reference_2']
    fallback = rows[f'numpy batch (fallback) {work}, one core']
    assert fallback['value'] == details['numpy']['vehicle_steps_per_s']
    assert fallback['reference'] == rates['reference_1']
    # The reference does the batch's work: the same final states and metrics (8 vehicles, 3 s).
    agreement = details['reference_agreement']
    assert agreement['sigma_equal'] and agreement['ball_equal']
    assert agreement['state_rel'] < 1e-9 and agreement['metrics_rel'] < 1e-9
    compile_row = rows['compiled batch first call, empty cache (compile)']
    assert compile_row['value'] > compile_row['reference'] > 0     # the cache is used
    assert [m['runs'] for m in details['campaign_memory']] == [2, 4]
    assert details['campaign_2_workers']['workers'] == 2
    estimate = rows['100 000-run campaign, paper_waypoints 100 s at 1 ms, 2 workers']
    assert estimate['value'] == pytest.approx(
        1e10 / details['campaign_2_workers']['vehicle_steps_per_s'])


def test_sixdof_item_measures_both_plants_and_both_backends():
    pytest.importorskip('numba')
    sizes = dataclasses.replace(TINY, sixdof_n=2, sixdof_seconds=0.5, sixdof_fallback_n=1,
                                sixdof_fallback_seconds=0.3, sixdof_planar_n=3,
                                sixdof_planar_steps=20, sixdof_rounds=1)
    results = bench.run_bench(['sixdof'], sizes=sizes)
    _check_rows(results, ['sixdof'])
    details = results['details']['sixdof']
    rows = {row['name']: row for row in results['figures']}
    planar = rows['3-DOF batch compiled N=3 (1 thread)']
    assert planar['value'] == details['3dof_compiled']['vehicle_steps_per_s']
    numpy_rate = rows['3-DOF batch numpy N=3']['value']
    for name in ('ros_3d', 'remus_dive_survey'):
        assert details[f'{name}_compiled']['backend'] == 'compiled'
        assert details[f'{name}_fallback']['backend'] == 'fallback'
        assert details[f'{name}_compiled']['steps'] > 0
    sixdof = [row for row in results['figures'] if row['name'].startswith('6-DOF')]
    assert len(sixdof) == 4
    for row in sixdof:
        expected = planar['value'] if 'compiled' in row['name'] else numpy_rate
        assert row['reference'] == expected and row['value'] > 0


def test_ros_items_json_and_ratios():
    results = bench.run_bench(['lockstep', 'realtime', 'recorder'], sizes=TINY)
    _check_rows(results, ['lockstep', 'realtime', 'recorder'])
    live = results['details']['recorder']['live']
    assert live['lost'] == 0 and live['in_file'] == live['published'] == 40
    lockstep = results['details']['lockstep']['events']
    assert lockstep['recorded']['steps'] > 0 and lockstep['recorded']['counts']
    trip = lockstep['round_trip']['round_trips_per_s']
    rows = {row['name']: row for row in results['figures']}
    assert rows['lockstep, recording (events)']['reference'] == trip
    idle = results['details']['realtime']['idle_penalty']
    assert idle['calls'] == 5 and idle['idle_s'] == 0.01
    row = rows['state_to_odometry after 10 ms idle']
    assert (row['value'], row['reference']) == (idle['after_idle_median_us'],
                                                idle['hot_median_us'])


def test_unknown_item_and_cli(tmp_path, capsys):
    with pytest.raises(ValueError, match='unknown benchmark item'):
        bench.run_bench(['nope'], sizes=TINY)
    assert bench.main(['--only', 'nope', '--out', str(tmp_path / 'r.json')]) == 2
    assert capsys.readouterr().err.strip().splitlines()[-1].startswith(
        'bench: error: unknown benchmark item')


def test_profile_writes_a_pyinstrument_call_tree_per_item(tmp_path, capsys):
    profiles = tmp_path / 'profiles'
    # Long enough (tens of ms) for a 1 ms sampling profiler to see each item.
    sizes = dataclasses.replace(TINY, law_calls=3000, offline_seconds=2.0)
    results = bench.run_bench(['law', 'offline'], sizes=sizes, profile_dir=str(profiles))
    assert results['command'].endswith(f'--profile {profiles}')
    assert sorted(p.name for p in profiles.iterdir()) == [
        'law.html', 'law.txt', 'offline.html', 'offline.txt']
    tree = (profiles / 'law.txt').read_text()
    assert 'bench_law' in tree and 'offline' not in tree
    assert 'bench_offline' in (profiles / 'offline.txt').read_text()
    # A path that cannot be a directory: one line, exit status 2.
    blocker = tmp_path / 'file'
    blocker.write_text('')
    assert bench.main(['--only', 'law', '--quick', '--profile', str(blocker),
                       '--out', str(tmp_path / 'r.json')]) == 2
    err = capsys.readouterr().err
    assert err.strip().splitlines()[-1].startswith(
        f'bench: error: cannot write the profile to {blocker}')


def test_load_item_runs_fleets_in_one_and_two_processes():
    results = bench.run_bench(['load'], sizes=TINY)
    _check_rows(results, ['load'])
    runs = results['details']['load']['runs']
    assert [(r['vehicles'], r['processes']) for r in runs] == [(2, 1), (2, 2)]
    for run in runs:
        assert run['steps'] > 0 and 0.0 <= run['missed_fraction'] <= 1.0
    assert set(results['details']['load']['kept']) == {1, 2}


def test_allocator_item_compares_with_and_without_the_allocator():
    results = bench.run_bench(['allocator'], sizes=TINY)
    _check_rows(results, ['allocator'])
    details = results['details']['allocator']
    rows = {row['name']: row for row in results['figures']}
    row = rows['lockstep with the allocator (remus)']
    assert row['value'] == max(d['steps_per_s'] for d in details['lockstep']['remus'])
    assert row['reference'] == max(d['steps_per_s'] for d in details['lockstep']['ideal'])
    assert details['realtime']['remus']['actuators'] == 'remus'
