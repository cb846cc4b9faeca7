"""
Campaigns on runners (this process, a process pool, a Dask LocalCluster on loopback).

The same seeds give the same runs bit for bit whatever the runner, the workers and the
chunking; a killed worker loses nothing and counts nothing twice; an unreachable scheduler, a
chunk that keeps killing its workers and a full disk end in one line with exit status 1,
keeping the chunks written, and ``--resume`` finishes the campaign.
"""

import errno
import os
from pathlib import Path
import signal
import socket
import sys

from auv_smc_ros.analysis import campaign as campaign_module
from auv_smc_ros.analysis import campaign_store, executors
from auv_smc_ros.analysis.campaign import run_campaign
from auv_smc_ros.analysis.campaign_cells import CampaignConfig
from auv_smc_ros.analysis.campaign_report import write_report
from auv_smc_ros.analysis.campaign_store import CHUNK_DIR, PLAN_NAME
from auv_smc_ros.analysis.executors import DaskRunner, ExecutorError, PoolRunner
from auv_smc_ros.analysis.run_table import (concat_tables, RunTable, table_from_bytes,
                                            table_from_metrics, table_to_bytes)
from auv_smc_ros.commands import main
from auv_smc_ros.core.errors import ConfigError, InputError
from auv_smc_ros.core.scenario import load_scenario
from auv_smc_ros.core.scenario.files import config_dir
import numpy as np
import pytest

distributed = pytest.importorskip('distributed')
pd = pytest.importorskip('pandas')

#: A short DP mission that some runs finish: 2 s of 10 ms control (200 samples a run).
FAST = ['--duration', '2', '--control-period', '0.01']


@pytest.fixture(scope='module')
def near_dp(tmp_path_factory):
    """Return a DP scenario file with a near target (some runs reach it)."""
    text = (config_dir() / 'scenarios' / 'paper_dp.yaml').read_text()
    text = text.replace('name: paper_dp', 'name: near_dp')
    text = text.replace('waypoints: [[8.0, 10.0]]', 'waypoints: [[1.0, 0.5]]')
    text = text.replace('phi: 0.001}', 'phi: 0.05}')
    path = tmp_path_factory.mktemp('scenario') / 'near_dp.yaml'
    path.write_text(text)
    return path


def _config(near_dp, **changes) -> CampaignConfig:
    values = {'scenarios': (load_scenario(near_dp),), 'cases': ('none', 'case1'), 'runs': 4,
              'seed': 5, 'duration': 2.0, 'control_period': 0.01, 'chunk': 4}
    values.update(changes)
    return CampaignConfig(**values)


def _tables(result):
    return [case.table() for case in result.cases]


@pytest.fixture(scope='module')
def reference(near_dp):
    """Each cell's runs in one batch, in this process."""
    return _tables(run_campaign(_config(near_dp)))


@pytest.fixture(scope='module')
def local_cluster():
    """Start a Dask LocalCluster of two worker processes on 127.0.0.1 (for several tests)."""
    runner = DaskRunner(workers=2)
    yield runner
    runner.close()


def test_the_runs_do_not_depend_on_runner_workers_or_chunking(near_dp, reference,
                                                              local_cluster, tmp_path):
    assert reference[0] != reference[1]            # the cases differ: the check can fail
    assert len(reference[0]) == 4 and list(reference[0]['seed']) == list(range(5, 9))
    runs = {
        'chunks of 3 and 1, this process': run_campaign(_config(near_dp, chunk=3)),
        'chunks of 2, a pool of 2': run_campaign(_config(near_dp, chunk=2), runner=PoolRunner(2)),
        'chunks of 1, Dask': run_campaign(_config(near_dp, chunk=1), runner=local_cluster,
                                          out_dir=tmp_path / 'dask'),
    }
    for name, result in runs.items():
        assert _tables(result) == reference, name
        assert result.cases[0].summary == run_campaign(_config(near_dp)).cases[0].summary
    # The cluster's per-run file, read by pandas, holds the same numbers.
    write_report(runs['chunks of 1, Dask'], tmp_path / 'dask')
    frame = pd.read_parquet(tmp_path / 'dask' / 'runs.parquet')
    assert list(frame['case'].astype(str)) == ['none'] * 4 + ['case1'] * 4
    expected = concat_tables(reference)
    for name in ('seed', 'final_distance', 'control_energy', 'tv_tau_r', 'samples'):
        assert frame[name].to_numpy().tobytes() == expected[name].tobytes(), name
    times = expected['time_to_ball']
    assert frame['time_to_ball'].isna().to_numpy().tolist() == np.isnan(times).tolist()
    assert [list(s) for s in frame['switch_times']] == [[] for _ in range(8)]


def test_navigation_noise_does_not_depend_on_the_chunking(near_dp):
    config = _config(near_dp, cases=('case2',), navigation='high', runs=4)
    whole = _tables(run_campaign(config))
    assert _tables(run_campaign(_config(near_dp, cases=('case2',), navigation='high', runs=4,
                                        chunk=1))) == whole
    assert whole != _tables(run_campaign(_config(near_dp, cases=('case2',), runs=4)))


def test_the_local_cluster_listens_on_loopback_only(local_cluster):
    psutil = pytest.importorskip('psutil')
    client = local_cluster.client
    assert client.scheduler.address.startswith('tcp://127.0.0.1:')
    workers = client.scheduler_info(n_workers=-1)['workers']
    assert len(workers) == 2 and all(a.startswith('tcp://127.0.0.1:') for a in workers)
    pids = set(local_cluster.worker_pids().values()) | {os.getpid()}
    pids |= {p.pid for pid in list(pids) for p in psutil.Process(pid).parents()
             if 'python' in p.name().lower() and p.pid != os.getppid()}
    listening = [c.laddr for pid in pids for c in psutil.Process(pid).net_connections('inet')
                 if c.status == psutil.CONN_LISTEN]
    assert listening, 'no server found: the check would pass vacuously'
    assert {address.ip for address in listening} == {'127.0.0.1'}, listening


def _kill_the_first_worker_on_seed_9(task):
    """Run a chunk; the first worker given the chunk of seed 9 kills itself mid-chunk."""
    marker = Path(os.environ['AUV_SMC_ROS_TEST_KILL_MARKER'])
    if task.seeds[0] == 9:
        try:
            with open(marker, 'x') as out:     # only the first: the retry runs it
                out.write(str(os.getpid()))
        except FileExistsError:
            pass
        else:
            os.kill(os.getpid(), signal.SIGKILL)
    from auv_smc_ros.analysis.campaign import run_chunk
    return run_chunk(task)


def test_a_worker_killed_mid_campaign_loses_nothing(near_dp, tmp_path, monkeypatch):
    # A worker dies while it flies a chunk (it kills itself on the chunk of seed 9, the first
    # time: deterministic, where killing a worker seen busy from the progress callback raced
    # with the results coming back in a batch). The chunk is run again elsewhere: the tables
    # equal one chunk's, every run counted once.
    import cloudpickle
    config = _config(near_dp, cases=('none',), runs=8, chunk=1, duration=10.0)
    expected = _tables(run_campaign(_config(near_dp, cases=('none',), runs=8, chunk=8,
                                            duration=10.0)))
    marker = tmp_path / 'killed.pid'
    monkeypatch.setenv('AUV_SMC_ROS_TEST_KILL_MARKER', str(marker))
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    monkeypatch.setattr(campaign_module, 'run_chunk', _kill_the_first_worker_on_seed_9)
    runner = DaskRunner(workers=2)
    try:
        before = runner.worker_pids()
        seen = []
        result = run_campaign(config, progress=lambda done, total, label: seen.append(done),
                              runner=runner)
        after = runner.worker_pids()
    finally:
        runner.close()
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    killed = int(marker.read_text())
    assert killed in before.values() and killed not in after.values()
    assert _tables(result) == expected
    # Every run counted once: one progress step per chunk, each run in the table once.
    assert seen == list(range(9))
    assert sorted(result.cases[0].table()['seed']) == list(range(5, 13))


def _kill_the_chunk_of_seed_7(task):
    """Run a chunk, but kill the worker on the chunk that starts at seed 7."""
    if task.seeds[0] == 7:
        os.kill(os.getpid(), signal.SIGKILL)
    from auv_smc_ros.analysis.campaign import run_chunk
    return run_chunk(task)


def test_a_chunk_that_keeps_killing_workers_is_one_line_and_resume_finishes(
        near_dp, reference, tmp_path, monkeypatch, capsys):
    import cloudpickle
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    monkeypatch.setattr(campaign_module, 'run_chunk', _kill_the_chunk_of_seed_7)
    monkeypatch.setattr(executors, 'ALLOWED_FAILURES', 1)
    argv = ['campaign', '--scenario', str(near_dp), '--runs', '4', '--seed', '5',
            '--disturbances', 'none,case1', '--chunk', '2', '--out', str(tmp_path)] + FAST
    try:
        assert main(argv + ['--workers', '2', '--quiet']) == 1
    finally:
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and err.startswith('campaign: error: chunk ') and \
        'killed every worker' in err, err
    written = sorted(p.name for p in (tmp_path / CHUNK_DIR).iterdir())
    assert 'c000_00001.npz' not in written and 'c001_00001.npz' not in written
    assert not any(name.endswith('.tmp') for name in written)
    monkeypatch.undo()
    assert main(argv + ['--resume', '--executor', 'pool']) == 0
    _assert_report_equals_reference(tmp_path, reference)


def _assert_report_equals_reference(out: Path, reference):
    frame = pd.read_parquet(out / 'runs.parquet')
    expected = concat_tables(reference)
    for name in ('seed', 'reached', 'final_distance', 'tv_tau_u', 'control_energy'):
        assert frame[name].to_numpy().tobytes() == expected[name].tobytes(), name
    assert len((out / 'runs.csv').read_text().splitlines()) == 1 + len(expected)


def test_an_unreachable_scheduler_is_one_line_and_exit_1(near_dp, tmp_path, monkeypatch, capsys):
    with socket.socket() as sock:            # a free loopback port: nobody listens there
        sock.bind(('127.0.0.1', 0))
        port = sock.getsockname()[1]
    monkeypatch.setattr(executors, 'CONNECT_TIMEOUT', 1.0)
    monkeypatch.setenv('DASK_SCHEDULER_ADDRESS', f'tcp://127.0.0.1:{port}')
    assert main(['campaign', '--scenario', str(near_dp), '--runs', '2', '--out',
                 str(tmp_path / 'c'), '--quiet'] + FAST) == 1
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and err.startswith(
        f'campaign: error: cannot reach the Dask scheduler at tcp://127.0.0.1:{port}: '), err


def test_a_full_disk_is_one_line_keeps_the_chunks_and_resume_finishes(
        near_dp, reference, tmp_path, monkeypatch, capsys):
    calls = []
    real_fsync = os.fsync

    def fsync_fills_the_disk(fd):
        calls.append(fd)
        if len(calls) == 4:                   # the plan, two chunks, then the disk is full
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real_fsync(fd)

    monkeypatch.setattr(campaign_store.os, 'fsync', fsync_fills_the_disk)
    argv = ['campaign', '--scenario', str(near_dp), '--runs', '4', '--seed', '5',
            '--disturbances', 'none,case1', '--chunk', '2', '--out', str(tmp_path),
            '--quiet'] + FAST
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'no space left on the device (2 chunks kept; --resume' \
        in err, err
    assert sorted(p.name for p in (tmp_path / CHUNK_DIR).iterdir()) == ['c000_00000.npz',
                                                                        'c000_00001.npz']
    monkeypatch.undo()
    ran = []
    real_run_chunk = campaign_module.run_chunk
    monkeypatch.setattr(campaign_module, 'run_chunk',
                        lambda task: ran.append(task.seeds) or real_run_chunk(task))
    assert main(argv + ['--resume']) == 0
    assert len(ran) == 2                      # the two chunks written were not run again
    _assert_report_equals_reference(tmp_path, reference)


def test_resume_reruns_missing_and_unreadable_chunks_only(near_dp, reference, tmp_path,
                                                          monkeypatch):
    config = _config(near_dp, chunk=2)
    run_campaign(config, out_dir=tmp_path)
    chunks = tmp_path / CHUNK_DIR
    (chunks / 'c000_00001.npz').unlink()
    data = (chunks / 'c001_00001.npz').read_bytes()
    (chunks / 'c001_00001.npz').write_bytes(data[:len(data) // 2])   # a damaged file
    ran, progress = [], []
    real_run_chunk = campaign_module.run_chunk
    monkeypatch.setattr(campaign_module, 'run_chunk',
                        lambda task: ran.append(task.seeds) or real_run_chunk(task))
    result = run_campaign(config, out_dir=tmp_path, resume=True,
                          progress=lambda done, total, label: progress.append(done))
    assert sorted(ran) == [(7, 8), (7, 8)]
    assert progress == [4, 6, 8] and result.resumed_chunks == 2
    assert _tables(result) == reference


def test_resume_refuses_another_campaign_and_a_rerun_needs_resume(near_dp, tmp_path, capsys):
    argv = ['campaign', '--scenario', str(near_dp), '--runs', '2', '--disturbances', 'none',
            '--out', str(tmp_path), '--quiet'] + FAST
    assert main(argv) == 0
    capsys.readouterr()
    assert main(argv) == 2
    assert 'already holds a campaign: add --resume' in capsys.readouterr().err
    assert main(argv + ['--resume', '--seed', '1']) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'holds another campaign (seed differs)' in err, err
    assert main(argv + ['--resume', '--uncertainty', '0.1']) == 2
    assert '(cells[0].scenario.uncertainty.fraction differs)' in capsys.readouterr().err
    assert main(argv + ['--resume']) == 0       # the same campaign: report rewritten
    assert (tmp_path / PLAN_NAME).is_file()


def test_a_pool_worker_that_dies_once_is_replaced_and_one_that_keeps_dying_stops(tmp_path):
    marker = tmp_path / 'died'
    tasks = [(i, (i, str(marker))) for i in range(6)]
    results = dict(PoolRunner(2).run(_square_but_die_once_on_3, tasks))
    assert results == {i: i * i for i in range(6)} and marker.exists()
    with pytest.raises(ExecutorError, match='a worker process died 2 times'):
        dict(PoolRunner(1, allowed_failures=1).run(_die_on_3, [(i, i) for i in range(4)]))


def _square_but_die_once_on_3(argument):
    value, marker = argument
    if value == 3 and not os.path.exists(marker):
        Path(marker).touch()
        os.kill(os.getpid(), signal.SIGKILL)
    return value * value


def _die_on_3(value):
    if value == 3:
        os.kill(os.getpid(), signal.SIGKILL)
    return value


def test_without_dask_or_pyarrow_the_pool_runs_and_csv_is_written(near_dp, reference,
                                                                  tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, 'distributed', None)     # import distributed fails
    monkeypatch.setitem(sys.modules, 'pyarrow', None)
    assert not executors.dask_available()
    config = _config(near_dp, workers=2, chunk=3)
    assert isinstance(campaign_module.make_runner(config), PoolRunner)
    result = run_campaign(config)
    assert result.runner == 'a pool of 2 local processes' and _tables(result) == reference
    files = write_report(result, tmp_path)
    assert 'runs.parquet' not in {p.name for p in files} and (tmp_path / 'runs.csv').is_file()
    with pytest.raises(InputError, match='Dask is not installed'):
        DaskRunner('tcp://127.0.0.1:1')


def test_run_table_round_trips_and_checks_its_columns():
    metrics = [{'reached': True, 'time_to_ball': 3.5, 'dp_engaged_time': None,
                'final_distance': 0.1, 'final_speed': 0.0, 'max_abs_tau_u': 1.0,
                'max_abs_tau_r': 2.0, 'tv_tau_u': 3.0, 'tv_tau_r': 4.0, 'control_energy': 5.0,
                'duration': 6.0, 'samples': 7, 'switch_times': [1.0, 2.5],
                'missed_waypoints': [], 'goal_failed': False, 'goal_failed_time': None,
                'cross_track_max': [0.25, None], 'held': True, 'hold_fraction': 1.0,
                'visited': True, 'reached_held': True,
                'tv_ratio_u': 2.0, 'tv_ratio_r': 3.0, 'energy_ratio': 1.5, 'peak_ratio_u': 1.0,
                'peak_ratio_r': 1.25},
               {'reached': False, 'time_to_ball': None, 'dp_engaged_time': 2.0,
                'final_distance': 9.0, 'final_speed': 1.0, 'max_abs_tau_u': 1.0,
                'max_abs_tau_r': 2.0, 'tv_tau_u': 3.0, 'tv_tau_r': 4.0, 'control_energy': 5.0,
                'duration': 6.0, 'samples': 7, 'switch_times': [],
                'missed_waypoints': [1, 3], 'goal_failed': True, 'goal_failed_time': 4.5,
                'cross_track_max': [], 'held': False, 'hold_fraction': 0.25,
                'visited': False, 'reached_held': False,
                'tv_ratio_u': None, 'tv_ratio_r': None, 'energy_ratio': None,
                'peak_ratio_u': None, 'peak_ratio_r': None}]
    table = table_from_metrics([3, 4], metrics)
    back = table.metrics()
    assert [{k: v for k, v in m.items() if k != 'seed'} for m in back] == metrics
    assert table_from_bytes(table_to_bytes(table)) == table
    with pytest.raises(ConfigError, match='x.npz: not a run table'):
        table_from_bytes(b'garbage', 'x.npz')
    with pytest.raises(ConfigError, match='switch_times_counts'):
        RunTable(dict(table.columns, switch_times_counts=[1, 0]))
