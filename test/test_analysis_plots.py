"""The plot command: trajectory CSV and MCAP bag -> RunData -> the paper's figures."""

import dataclasses
import json
from pathlib import Path
import struct
import subprocess
import sys

from auv_smc_ros.analysis.plots import FIGURES, make_figures, plot_run, SWITCH_LABEL
from auv_smc_ros.analysis.rundata import IDLE, load_run, RunData, RunDataError
from auv_smc_ros.bag.writer import McapBagWriter
from auv_smc_ros.commands import main
from auv_smc_ros.core.scenario import load_scenario
from auv_smc_ros.core.simulation.metrics import switch_times
from auv_smc_ros.nodes.conversions import (
    ns_to_time, points_to_path, state_to_odometry, wrench_command)
import numpy as np
import pytest
from rclpy.serialization import serialize_message

REPO = Path(__file__).resolve().parents[1]
PNG_MAGIC = b'\x89PNG\r\n\x1a\n'
TIME_SERIES = {'velocities': {'u': 4, 'v': 5, 'r': 6}, 'controls': {'tau_u': 7, 'tau_r': 8},
               'error_coordinates': {'e': 9, 'beta': 10}}


def _png_size(path: Path):
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC, f'{path} is not a PNG'
    assert data[12:16] == b'IHDR'
    return struct.unpack('>II', data[16:24])


def _check_pngs(files, out: Path):
    assert [Path(f) for f in files] == [out / f'{name}.png' for name in FIGURES]
    for path in files:
        width, height = _png_size(Path(path))
        assert 400 <= width <= 3000 and 400 <= height <= 3000, (path, width, height)
        assert Path(path).stat().st_size > 10_000


def _lines(fig):
    return [line for ax in fig.axes for line in ax.get_lines()]


def _series(fig):
    return {str(line.get_label()): np.asarray(line.get_xydata())
            for line in _lines(fig) if not str(line.get_label()).startswith('_')}


def _switch_lines(fig, ax_index=0):
    lines = [ln for ln in fig.axes[ax_index].get_lines() if ln.get_label() == SWITCH_LABEL]
    return sorted(float(ln.get_xdata()[0]) for ln in lines)


def _check_figures_equal_table(run: RunData, table: np.ndarray, switches):
    """Check that the figures' lines hold exactly the table's columns (NaN where it has)."""
    figures = make_figures(run)
    path = _series(figures['path'])
    # A chart: east (y of the NED frame) right, north (x) up.
    np.testing.assert_array_equal(path['path'], table[:, [2, 1]])
    np.testing.assert_array_equal(path['start'], table[:1, [2, 1]])
    for name, columns in TIME_SERIES.items():
        series = _series(figures[name])
        assert set(series) == set(columns)
        for label, column in columns.items():
            np.testing.assert_allclose(series[label][:, 0], table[:, 0], rtol=0, atol=1e-12)
            np.testing.assert_allclose(series[label][:, 1], table[:, column], rtol=0,
                                       atol=1e-9, equal_nan=True)
        for ax_index in range(len(columns)):
            np.testing.assert_allclose(_switch_lines(figures[name], ax_index),
                                       sorted(set(switches)), atol=1e-12)
    return figures


@pytest.fixture(scope='module')
def waypoint_run(tmp_path_factory):
    """Return a short way-point run written by ``simulate --trajectory`` and its metrics."""
    out = tmp_path_factory.mktemp('run')
    csv, metrics = out / 'wp.csv', out / 'wp.json'
    assert main(['simulate', '--scenario', 'paper_waypoints', '--duration', '20',
                 '--control-period', '0.01', '--trajectory', str(csv),
                 '--json', str(metrics)]) == 1     # 20 s: NOT reached, the outputs written
    return csv, json.loads(metrics.read_text()), np.loadtxt(csv, delimiter=',', skiprows=1)


def test_plot_command_on_a_trajectory_csv(waypoint_run, tmp_path, capsys):
    csv, metrics, table = waypoint_run
    assert len(metrics['switch_times']) >= 2
    out = tmp_path / 'plots'
    assert main(['plot', str(csv), '--out', str(out)]) == 0
    printed = capsys.readouterr().out.split()
    _check_pngs(printed, out)

    run = load_run(csv)
    visited = int(table[:, 11].max()) + 1
    mission = load_scenario('paper_waypoints').mission
    np.testing.assert_allclose(run.waypoints, mission.waypoints[:visited], atol=1e-6)
    np.testing.assert_allclose(run.switch_times(), metrics['switch_times'], atol=1e-12)
    figures = _check_figures_equal_table(run, table, metrics['switch_times'])
    circles = figures['path'].axes[0].patches
    assert [tuple(c.center) for c in circles] == [(p[1], p[0]) for p in run.waypoints]
    assert [c.radius for c in circles] == [1.0] * (visited - 1) + [0.5]
    assert figures['path'].axes[0].get_xlabel() == 'east [m] (y in odom_ned)'
    assert figures['path'].axes[0].get_ylabel() == 'north [m] (x in odom_ned)'
    # The axes are named from the frame: an ENU run (REP-105 odom) is x east, y north, and
    # is drawn as it is (east right, north up).
    enu_figure = make_figures(dataclasses.replace(run, frame_id='odom'))['path']
    enu = enu_figure.axes[0]
    assert (enu.get_xlabel(), enu.get_ylabel()) == ('east [m] (x in odom)',
                                                    'north [m] (y in odom)')
    np.testing.assert_array_equal(_series(enu_figure)['path'], table[:, 1:3])
    assert figures['controls'].axes[1].get_ylabel() == 'tau_r [N m]'

    result = plot_run(run, tmp_path / 'api')
    _check_pngs(result.files, tmp_path / 'api')
    for name, columns in TIME_SERIES.items():
        for label, column in columns.items():
            np.testing.assert_array_equal(result.series[name][label][:, 1], table[:, column])


def test_scenario_option_gives_the_whole_mission(waypoint_run, tmp_path):
    csv, _, table = waypoint_run
    assert main(['plot', str(csv), '--out', str(tmp_path), '--scenario', 'paper_waypoints',
                 '--final-radius', '0.75']) == 0
    mission = load_scenario('paper_waypoints').mission
    run = load_run(csv, waypoints=mission.waypoints, final_radius=0.75)
    circles = make_figures(run)['path'].axes[0].patches
    assert len(circles) == mission.n
    assert circles[-1].radius == 0.75 and circles[0].radius == 1.0


def _write_bag(path: Path, trajectory, namespace='/auv', idle_tail=2, extra_namespace=None):
    """Record a simulated run as the nodes would: odom, the plan it triggers, the answer."""
    t_ns = np.round(trajectory.t * 1e9).astype(np.int64)
    mission = trajectory.mission
    with McapBagWriter(path, flush_period_s=None) as bag:
        for space in [namespace] + ([extra_namespace] if extra_namespace else []):
            bag.add_topic(f'{space}/odom', 'nav_msgs/msg/Odometry')
            bag.add_topic(f'{space}/wrench_cmd', 'geometry_msgs/msg/WrenchStamped')
            bag.add_topic(f'{space}/plan', 'nav_msgs/msg/Path')
        bag.add_topic('/diagnostics_like/odom_count', 'geometry_msgs/msg/WrenchStamped')
        sigma_prev = None
        for k, stamp in enumerate(t_ns):
            stamp = int(stamp)
            odom = serialize_message(state_to_odometry(trajectory.state[k], stamp))
            bag.write(f'{namespace}/odom', odom, stamp)
            if extra_namespace:
                bag.write(f'{extra_namespace}/odom', odom, stamp)
            if trajectory.sigma[k] != sigma_prev:
                sigma_prev = trajectory.sigma[k]
                plan = points_to_path(mission.remaining(int(sigma_prev)), stamp)
                bag.write(f'{namespace}/plan', serialize_message(plan), stamp + 1)
            wrench = wrench_command(*trajectory.tau[k], ns_to_time(stamp))
            bag.write(f'{namespace}/wrench_cmd', serialize_message(wrench), stamp + 2)
        step = int(round(trajectory.control_period * 1e9))
        stamp = int(t_ns[-1]) + step
        bag.write(f'{namespace}/plan', serialize_message(points_to_path([], stamp)), stamp)
        for i in range(idle_tail):
            odom = state_to_odometry(trajectory.state[-1], stamp + i * step)
            bag.write(f'{namespace}/odom', serialize_message(odom), stamp + i * step)
    return path


@pytest.fixture(scope='module')
def bag_run(tmp_path_factory):
    """Return a bag of a short way-point run under /auv and the trajectory it records."""
    scenario = load_scenario('paper_waypoints').with_overrides(
        duration=12.0, control_period=0.01, integration_step=0.01)
    trajectory = scenario.run()
    path = _write_bag(tmp_path_factory.mktemp('bag') / 'run.mcap', trajectory)
    return path, trajectory


def test_bag_gives_the_same_run_as_the_simulation(bag_run, tmp_path, capsys):
    path, trajectory = bag_run
    run = load_run(path)
    count = trajectory.t.size
    np.testing.assert_allclose(run.t[:count], trajectory.t, atol=1e-9)
    np.testing.assert_allclose(run.state[:count], trajectory.state, atol=1e-12)
    np.testing.assert_array_equal(run.tau[:count], trajectory.tau)
    np.testing.assert_array_equal(run.sigma[:count], trajectory.sigma)
    np.testing.assert_allclose(run.e[:count], trajectory.e, atol=1e-12)
    np.testing.assert_allclose(run.beta[:count], trajectory.beta, atol=1e-12)
    np.testing.assert_array_equal(run.waypoints, trajectory.mission.waypoints)
    # After the empty plan the vehicle is idle: no way-point, no error coordinates, no command.
    assert np.all(run.sigma[count:] == IDLE) and run.sigma.size == count + 2
    assert np.all(np.isnan(run.e[count:])) and np.all(np.isnan(run.tau[count:]))
    switches = switch_times(trajectory.t, trajectory.sigma)
    assert len(switches) >= 2
    np.testing.assert_allclose(run.switch_times(), switches, atol=1e-9)

    out = tmp_path / 'plots'
    assert main(['plot', str(path), '--out', str(out), '--final-radius', '0.5']) == 0
    _check_pngs(capsys.readouterr().out.split(), out)
    table = np.column_stack((run.t, run.state, run.tau, run.e, run.beta, run.sigma))
    _check_figures_equal_table(run, table, switches)


def test_bag_with_several_vehicles_needs_a_namespace(tmp_path, capsys):
    scenario = load_scenario('paper_dp').with_overrides(duration=0.05, control_period=0.01,
                                                        integration_step=0.01)
    path = _write_bag(tmp_path / 'two.mcap', scenario.run(), extra_namespace='/other')
    with pytest.raises(RunDataError, match='several namespaces'):
        load_run(path)
    assert load_run(path, namespace='auv').sigma[0] == 0
    assert load_run(path, namespace='/other').sigma[0] == IDLE  # no plan there
    assert main(['plot', str(path), '--out', str(tmp_path / 'p')]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'choose one with --namespace' in err


def _bad_runs(tmp: Path):
    (tmp / 'cols.csv').write_text('time,x,y\n0,1,2\n')
    (tmp / 'text.csv').write_text('time,x,y,psi,u,v,r,tau_u,tau_r,e,beta,sigma\n'
                                  '0,1,2,3,4,5,6,7,8,9,10,zero\n')
    (tmp / 'empty.csv').write_text('time,x,y,psi,u,v,r,tau_u,tau_r,e,beta,sigma\n')
    (tmp / 'binary.dat').write_bytes(bytes(range(256)) * 4)
    (tmp / 'fake.mcap').write_text('time,x\n')
    (tmp / 'cut.mcap').write_bytes(b'\x89MCAP0\r\n' + b'\x00' * 5)
    return {'missing.csv': 'no such file', 'cols.csv': 'missing column(s) psi',
            'text.csv': 'non-numeric', 'empty.csv': 'no rows',
            'binary.dat': 'neither a trajectory CSV nor an MCAP bag',
            'fake.mcap': 'not an MCAP file', 'cut.mcap': 'cut.mcap'}


def test_bad_runs_are_one_line_errors(tmp_path, capsys):
    for name, expected in _bad_runs(tmp_path).items():
        assert main(['plot', str(tmp_path / name), '--out', str(tmp_path / 'out')]) == 2, name
        err = capsys.readouterr().err
        assert err.startswith('plot: error: ') and err.count('\n') == 1, (name, err)
        assert expected in err, (name, err)
        assert 'Traceback' not in err
    assert not (tmp_path / 'out').exists()


def test_bad_run_exit_status_from_the_shell(tmp_path):
    (tmp_path / 'cols.csv').write_text('a,b\n1,2\n')
    proc = subprocess.run([sys.executable, '-m', 'auv_smc_ros', 'plot', str(tmp_path / 'cols.csv'),
                           '--out', str(tmp_path / 'o')], capture_output=True, text=True,
                          cwd=REPO, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.count('\n') == 1 and 'missing column(s)' in proc.stderr


def test_run_data_is_read_only_and_copies_its_inputs():
    t = np.arange(3.0)
    state = np.zeros((3, 6))
    run = RunData(t, state, np.zeros((3, 2)), np.ones(3), np.zeros(3), np.zeros(3, int),
                  [[1.0, 2.0]])
    state[0, 0] = 5.0
    assert run.state[0, 0] == 0.0
    with pytest.raises(ValueError):
        run.state[0, 0] = 1.0
    with pytest.raises(RunDataError, match='tau has shape'):
        RunData(t, state, np.zeros((2, 2)), np.ones(3), np.zeros(3), np.zeros(3, int), [])


def test_heading_is_a_compass_and_switches_are_numbered(waypoint_run):
    csv, metrics, table = waypoint_run
    run = load_run(csv)
    figure = make_figures(run)['heading_speed']
    series = _series(figure)
    heading = series['heading'][:, 1]
    expected = np.mod(np.degrees(table[:, 3]), 360.0)
    finite = np.isfinite(heading)
    np.testing.assert_allclose(heading[finite], expected[finite], atol=1e-9)
    assert np.all(np.abs(np.diff(heading[finite])) < 180.0) or not np.all(finite)
    np.testing.assert_allclose(series['speed over ground'][:, 1],
                               np.hypot(table[:, 4], table[:, 5]), atol=1e-12)
    # Each switch line carries the number of the way-point that became current.
    numbers = [text.get_text().strip() for text in figure.axes[0].texts]
    assert numbers == [str(int(table[np.searchsorted(table[:, 0], t), 11]) + 1)
                       for t in metrics['switch_times']]
    assert 'way-point switch' in figure.axes[0].get_title(loc='left')
    # ENU yaw is from east, counter-clockwise: the compass is 90 deg minus it.
    enu = dataclasses.replace(run, frame_id='odom')
    enu_heading = _series(make_figures(enu)['heading_speed'])['heading'][:, 1]
    ok = np.isfinite(enu_heading)
    np.testing.assert_allclose(enu_heading[ok], np.mod(90.0 - np.degrees(table[ok, 3]), 360.0),
                               atol=1e-9)


def test_every_goal_of_a_run_is_drawn():
    from auv_smc_ros.core.runlog import PlanLog
    first = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    second = np.array([[20.0, 5.0], [30.0, 5.0]])
    aimed = np.vstack(([[10.5, 0.2]], first[1:]))      # a fly-over aim point leads the rest
    log = PlanLog([(0, first), (5, first[1:]), (7, aimed), (9, first[2:]), (20, second),
                   (30, second[1:]), (40, np.empty((0, 2))), (50, first)])
    assert [stamp for stamp, _ in log.goals()] == [0, 20, 50]
    t = np.linspace(0.0, 10.0, 11)
    state = np.zeros((11, 6))
    run = RunData(t, state, np.zeros((11, 2)), np.zeros(11), np.zeros(11), np.zeros(11),
                  first, goals=((0.0, first), (4.0, second)))
    series = _series(make_figures(run)['path'])
    np.testing.assert_array_equal(series['goal 2 (t = 4.0 s)'], second[:, ::-1])


def test_the_path_on_latitude_longitude_axes(waypoint_run, tmp_path):
    from auv_smc_ros.core.guidance.geodetic import Datum, to_geodetic
    csv, _, table = waypoint_run
    datum = Datum(41.5241, -70.6711)
    assert main(['plot', str(csv), '--out', str(tmp_path), '--datum', '41.5241',
                 '-70.6711']) == 0
    figure = make_figures(load_run(csv), datum)['path']
    geodetic = to_geodetic(table[:, 1:3], datum)
    np.testing.assert_allclose(_series(figure)['path'], geodetic[:, ::-1], atol=1e-12)
    ax = figure.axes[0]
    assert (ax.get_xlabel(), ax.get_ylabel()) == ('longitude [deg]', 'latitude [deg]')
    assert ax.get_aspect() == pytest.approx(1.0 / np.cos(np.radians(41.5241)))
    assert main(['plot', str(csv), '--out', str(tmp_path / 'bad'), '--datum', 'nan',
                 '0']) == 2


def test_a_6dof_run_gets_depth_png_from_its_trajectory_csv(tmp_path, capsys):
    # ros_3d for 20 s (ideal actuators: tau_q) and the dive survey's first 40 s (REMUS
    # actuators: the stern planes), each through simulate --trajectory and plot.
    for name, duration, actuated in (('ros_3d', '20', False), ('remus_dive_survey', '40', True)):
        csv, out = tmp_path / f'{name}.csv', tmp_path / name
        assert main(['simulate', '--scenario', name, '--duration', duration,
                     '--trajectory', str(csv)]) == 1   # NOT reached in 20 / 40 s
        assert main(['plot', str(csv), '--out', str(out), '--scenario', name]) == 0
        printed = [Path(p) for p in capsys.readouterr().out.split() if p.endswith('.png')]
        assert printed[-1] == out / 'depth.png' and printed[:5] == [out / f'{n}.png'
                                                                    for n in FIGURES]
        width, height = _png_size(out / 'depth.png')
        assert 600 <= width <= 3000 and 600 <= height <= 3000
        header = csv.read_text().splitlines()[0].split(',')
        table = np.loadtxt(csv, delimiter=',', skiprows=1)
        column = {c: table[:, header.index(c)] for c in header}
        run = load_run(csv, waypoints=load_scenario(name).mission.waypoints)
        series = _series(make_figures(run)['depth'])
        np.testing.assert_array_equal(series['z'][:, 1], column['z'])
        np.testing.assert_array_equal(series['z_ref'][:, 1], column['z_ref'])
        np.testing.assert_allclose(series['pitch theta'][:, 1], np.degrees(column['theta']))
        np.testing.assert_array_equal(series['path depth'][:, 1], column['z'])
        distance = np.concatenate(([0.0], np.cumsum(np.hypot(np.diff(column['x']),
                                                             np.diff(column['y'])))))
        np.testing.assert_allclose(series['path depth'][:, 0], distance)
        if actuated:
            np.testing.assert_allclose(series['stern'][:, 1], np.degrees(column['stern']))
            assert 'tau_q' not in series
        else:
            np.testing.assert_array_equal(series['tau_q'][:, 1], column['tau_q'])
            passed = series['way-point depth (where passed)']
            assert passed[:, 1].tolist() == [2.0, 2.25, 2.5][:len(passed)] and len(passed) >= 2
