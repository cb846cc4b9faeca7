"""
CLI fuzzer (issue 9): every subcommand, every flag, with generated values.

For each command of ``python -m auv_smc_ros`` the fuzzer takes a fast valid command line and
replaces one flag (or positional argument) at a time with a generated value: numbers at the
extremes (0, -0, -1, 1e+-300, NaN, +-inf, integers beyond int64), wrong types (text, empty),
invalid choices, input files that are missing, empty, random bytes, a directory, a FIFO, larger
than the limits or an alias bomb, and output paths that cannot be written (under a file, in
/proc, a directory, a FIFO). Every run must end within its timeout with exit status 0, 1 or 2;
one that fails prints exactly one ``error:`` line and no traceback, and leaves no partial
output behind. A few cases run as subprocesses: outputs on a full disk (RLIMIT_FSIZE, so
writes fail with EFBIG as on a full file system) and the node executables with bad ROS
arguments. The flags are read from the parsers, so a new flag is fuzzed without a change here.
"""

import argparse
import os
from pathlib import Path
import re
import resource
import signal
import subprocess
import sys

from auv_smc_ros.analysis.identify import fly_standard_trial
from auv_smc_ros.bag.writer import McapBagWriter
from auv_smc_ros.commands import build_parser, main as cli_main
from auv_smc_ros.core.model.vehicle import VehicleParams
from auv_smc_ros.core.runlog import METADATA_NAME, run_metadata
from auv_smc_ros.core.scenario import load_scenario
from auv_smc_ros.nodes.conversions import (ns_to_time, points_to_path, state_to_odometry,
                                           wrench_command)
import pytest
from rclpy.serialization import serialize_message

NS = 10 ** 9
TIMEOUT_S = 30
NUMBERS = ['0', '-0', '-1', 'nan', 'inf', '-inf', '1e300', '-1e300', '1e-300', 'abc', '',
           '99999999999999999999999', '2147483648', '0x10', '1.5']
INTEGERS = ['0', '-1', '-9223372036854775809', '99999999999999999999', '1.5', 'abc', '',
            '1e3', '2147483648']
STRINGS = ['a b', '', '1abc', '/' * 300, 'é', '..', '-x', '~', 'tcp://', 'x:=y']
INPUT_NAMES = {'--scenario', '--params-file', 'run', 'bag'}
OUTPUT_NAMES = {'--json', '--trajectory', '--out', '--bag', '--output'}
#: A fast, valid command line per command ({BAG}, {CSV}, {OUT} are filled in).
BASE = {
    'simulate': ['--scenario', 'ros_dp', '--duration', '0.2'],
    'mission': ['--scenario', 'ros_dp', '--duration', '0.05'],
    'demo': ['--out', '{OUT}/demo', '--scenario', '{MISSING}'],
    'plot': ['{BAG}', '--out', '{OUT}/plots'],
    'campaign': ['--mission', 'dp', '--runs', '2', '--duration', '0.05', '--out',
                 '{OUT}/campaign', '--quiet', '--disturbances', 'none'],
    'replay': ['{BAG}', '--rate', '1000', '--ack-timeout', '0'],
    'rerun': ['{BAG}'],
    'recover': ['{BAG}', '-o', '{OUT}/fixed.mcap'],
    'trial': ['--out', '{OUT}/trial.csv', '--manoeuvres', 'speed_steps', '--speed', '0.5'],
    'identify': ['{TRIAL}', '--out', '{OUT}/vehicle.yaml'],
    # Only refusals are tried: a build (minutes of CMake) is test_interfaces_build's.
    'interfaces': ['build', '--cache', '{OUT}/interfaces'],
}
#: Values tried per flag (the pools rotate across flags, so each value is used somewhere).
PER_FLAG = 3
_ERROR_LINE = re.compile(r'(^|: )error: ')


def harness_bag(path):
    """Write a bag as the harness records one (1 s of ros_dp)."""
    scenario = load_scenario('ros_dp').with_overrides(duration=1.0)
    trajectory = scenario.run()
    with McapBagWriter(path, chunk_size=8 * 1024) as writer:
        for name, type_name in (('odom', 'nav_msgs/msg/Odometry'), ('plan', 'nav_msgs/msg/Path'),
                                ('wrench_cmd', 'geometry_msgs/msg/WrenchStamped')):
            writer.add_topic(f'/{name}', type_name)
        writer.add_metadata(METADATA_NAME, run_metadata(scenario, mode='lockstep'))
        for k, t in enumerate(trajectory.t):
            stamp = int(round(t * NS))
            writer.write('/plan', serialize_message(
                points_to_path(scenario.mission.waypoints, stamp)), stamp)
            writer.write('/odom', serialize_message(
                state_to_odometry(trajectory.state[k], stamp)), stamp)
            writer.write('/wrench_cmd', serialize_message(
                wrench_command(*trajectory.tau[k], ns_to_time(stamp))), stamp)
    return path


@pytest.fixture(scope='module')
def files(tmp_path_factory):
    """Make inputs of every kind, once."""
    where = tmp_path_factory.mktemp('cli_inputs')
    made = {'BAG': harness_bag(where / 'run.mcap'), 'MISSING': where / 'missing.yaml'}
    made['empty'] = where / 'empty.mcap'
    made['empty'].write_bytes(b'')
    made['random'] = where / 'random.mcap'
    made['random'].write_bytes(os.urandom(3000))
    made['fifo'] = where / 'fifo.mcap'
    os.mkfifo(made['fifo'])
    made['directory'] = where / 'adir'
    made['directory'].mkdir()
    made['afile'] = where / 'afile'
    made['afile'].write_text('x')
    made['huge'] = where / 'huge.yaml'
    made['huge'].write_text('# ' + 'x' * (2 << 20) + '\n')
    made['bomb'] = where / 'bomb.yaml'
    made['bomb'].write_text('a0: &a0 [x]\n' + ''.join(
        f'a{i}: &a{i} [' + ', '.join([f'*a{i - 1}'] * 9) + ']\n' for i in range(1, 12)))
    made['no_params'] = where / 'params.yaml'
    made['no_params'].write_text('controller:\n  dp.k: 2.0\n')
    made['csv_bad'] = where / 'bad.csv'
    made['csv_bad'].write_text('time,x\n1,2\n')
    made['TRIAL'] = where / 'trial.csv'
    fly_standard_trial(VehicleParams()).to_csv(made['TRIAL'])
    return made


def input_values(files):
    return [str(files[k]) for k in ('MISSING', 'empty', 'random', 'fifo', 'directory', 'huge',
                                    'bomb', 'no_params', 'csv_bad')] + ['', 'paper_nope']


def output_values(files, out):
    return [str(files['afile'] / 'x.json'), '/proc/no/such/out', str(files['directory']),
            str(files['fifo']), str(out / 'x' / ('y' * 300))]


def fill(args, files, out):
    names = {'BAG': str(files['BAG']), 'OUT': str(out), 'MISSING': str(files['MISSING']),
             'TRIAL': str(files['TRIAL'])}
    return [a.format(**names) for a in args]


def mutate(base, action, value):
    """Return ``base`` with ``action``'s value(s) replaced (or the flag added)."""
    argv = list(base)
    if not action.option_strings:   # the positional argument: the first element
        return [value] + argv[1:]
    flag = action.option_strings[-1]
    values = value if isinstance(value, list) else [value]
    for name in action.option_strings:
        if name in argv:
            i = argv.index(name)
            count = action.nargs if isinstance(action.nargs, int) else 1
            return argv[:i] + [name] + values + argv[i + 1 + count:]
    return argv + [flag] + values


def values_for(action, index, files, out):
    name = action.option_strings[-1] if action.option_strings else action.dest
    if name == '--cache':   # interfaces build: places no build can be made in (fast refusals)
        return [str(files['afile'] / 'cache'), '/proc/no/such/cache', str(files['fifo'])]
    if name in INPUT_NAMES:
        return input_values(files)
    if name in OUTPUT_NAMES:
        return output_values(files, out)
    if action.choices is not None and not isinstance(action.choices, range):
        return ['bogus', '']
    if action.nargs == 2:
        return [['1', 'abc'], ['nan', '0'], ['1e300', '-1e300']]
    if action.nargs in ('+', '*'):
        return [['x:='], [':=y'], ['a b'], ['']]
    kind = getattr(action.type, '__name__', '') if action.type is not None else 'str'
    pool = INTEGERS if kind == 'int' else STRINGS if kind == 'str' else NUMBERS
    return [pool[(index * PER_FLAG + j) % len(pool)] for j in range(PER_FLAG)]


def cases(files, out):
    parser = build_parser()
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    found = []
    for command, sub in commands.choices.items():
        base = fill(BASE[command], files, out)
        for index, action in enumerate(sub._actions):
            if isinstance(action, (argparse._HelpAction, argparse._StoreTrueAction)):
                continue
            if command == 'demo' and action.dest == 'scenario':
                continue   # a valid one would run the whole demo
            for value in values_for(action, index, files, out):
                found.append((command, [command] + mutate(base, action, value)))
    return found


class Timeout(Exception):
    pass


def run_in_process(argv, capfd):
    def alarm(signum, frame):
        raise Timeout(f'{argv} did not end within {TIMEOUT_S} s')

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(TIMEOUT_S)
    try:
        try:
            status = cli_main(argv)
        except SystemExit as exit_:
            status = exit_.code
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    captured = capfd.readouterr()
    return status, captured.out, captured.err


def check(argv, status, out, err, outputs):
    where = ' '.join(argv)
    assert status in (0, 1, 2), f'{where}: exit status {status}\n{err[-2000:]}'
    assert 'Traceback' not in err and 'Traceback' not in out, f'{where}:\n{err[-3000:]}'
    if status == 1 and argv[0] == 'rerun' and 'DIFFERENT' in out:
        return   # a re-run that differs: the report on stdout, not an error
    if status != 0:
        lines = [line for line in err.splitlines()
                 if _ERROR_LINE.search(line) and not line.startswith('[')]
        assert len(lines) == 1, f'{where}: {len(lines)} error lines:\n{err[-2000:]}'
        if status == 1 and argv[0] in ('mission', 'simulate') and 'NOT reached' in lines[0]:
            return   # a run flown but not reached: its outputs are complete and kept
        left = list(outputs.rglob('*')) if outputs.exists() else []
        assert not [p for p in left if p.is_file()], f'{where}: left {left}'


def test_every_command_and_flag_with_generated_values(files, tmp_path, capfd):
    out = tmp_path / 'out'
    all_cases = cases(files, out)
    assert len(all_cases) > 150
    seen, failures = {}, []
    for command, argv in all_cases:
        try:
            status, stdout, stderr = run_in_process(argv, capfd)
            check(argv, status, stdout, stderr, out)
        except (AssertionError, Timeout) as error:
            failures.append(str(error))
            status = None
        seen.setdefault(command, set()).add(status)
        if out.exists():
            for path in sorted(out.rglob('*'), reverse=True):
                path.unlink() if not path.is_dir() else path.rmdir()
    assert not failures, f'{len(failures)} of {len(all_cases)} cases failed:\n' + \
        '\n---\n'.join(failures[:25])
    assert set(seen) == set(BASE)
    # Refusals happen for every command (and the fuzzer is not refusing everything by itself).
    assert all(statuses - {0} for statuses in seen.values()), seen


def _full_disk():
    resource.setrlimit(resource.RLIMIT_FSIZE, (256, 256))
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)   # a write past the limit fails (EFBIG)


@pytest.mark.parametrize('argv, output', [
    (['simulate', '--scenario', 'ros_dp', '--duration', '5', '--json', '{OUT}/m.json'],
     'm.json'),
    (['simulate', '--scenario', 'ros_dp', '--duration', '5', '--trajectory', '{OUT}/t.csv'],
     't.csv'),
    (['recover', '{BAG}', '-o', '{OUT}/fixed.mcap'], 'fixed.mcap'),
    (['plot', '{BAG}', '--out', '{OUT}/plots'], 'plots'),
])
def test_outputs_on_a_full_disk_fail_in_one_line_and_leave_nothing(files, tmp_path, argv,
                                                                   output):
    out = tmp_path / 'full'
    out.mkdir()
    result = subprocess.run([sys.executable, '-m', 'auv_smc_ros'] + fill(argv, files, out),
                            capture_output=True, text=True, timeout=120, preexec_fn=_full_disk)
    assert result.returncode in (1, 2), (result.returncode, result.stderr[-2000:])
    lines = [line for line in result.stderr.splitlines() if _ERROR_LINE.search(line)]
    assert len(lines) == 1 and 'Traceback' not in result.stderr, result.stderr[-2000:]
    assert not [p for p in out.rglob('*') if p.is_file()], list(out.rglob('*'))


@pytest.mark.parametrize('module, args', [
    ('controller', ['--ros-args', '-p', 'dp.k:=abc']),
    ('supervisor', ['--ros-args', '--params-file', '{fifo}']),
    ('simulator', ['--ros-args', '-p']),
    ('controller', ['--ros-args', '-r', 'bad']),
    ('recorder', ['--ros-args', '-p', 'topics:=abc']),
    ('recorder', ['--ros-args', '-p', 'chunk_size:=-5']),
    ('player', ['{BAG}', '--ros-args', '-p']),
    ('player', ['{BAG}', '--start-offset', '1e300']),
    ('supervisor', ['--ros-args', '-p', 'qos_overrides./odom.subscription.depth:=-1']),
    ('simulator', ['--ros-args', '-p', 'qos_overrides./clock.publisher.reliability:=sometimes',
                   '-p', 'qos_overrides./odom.publisher.depth:=0']),
    ('controller', ['--ros-args', '-p', 'qos_overrides./plan.subscription.history:=KEEP_NONE']),
    ('controller', ['--ros-args', '-p', 'qos_overrides./odom.subscription.depth:=9999999999']),
])
def test_node_executables_with_bad_arguments_fail_in_one_line(files, module, args):
    argv = [a.format(fifo=files['fifo'], BAG=files['BAG']) for a in args]
    result = subprocess.run([sys.executable, '-m', f'auv_smc_ros.nodes.{module}'] + argv,
                            capture_output=True, text=True, timeout=60)
    assert result.returncode in (1, 2), (result.returncode, result.stderr[-2000:])
    lines = [line for line in result.stderr.splitlines()
             if _ERROR_LINE.search(line) and not line.startswith('[')]
    assert len(lines) == 1 and 'Traceback' not in result.stderr, result.stderr[-2000:]


def test_the_fuzzer_reads_every_flag(files, tmp_path):
    flags = {argv[0] + ' ' + a for _, argv in cases(files, tmp_path) for a in argv
             if a.startswith('--')}
    assert 'simulate --duration' in flags and 'replay --start-offset' in flags
    assert Path(files['BAG']).is_file()
