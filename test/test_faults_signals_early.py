"""
Issue 23: a stop signal in the first second and a half of a node executable ends it quietly.

``ros2 run`` starts the console scripts of setup.py, which call nodes/entry_points.py: its
handlers are installed before the node's modules import, so SIGINT or SIGTERM during the
imports (about 1 s, more on a loaded machine) ends the process with status 0 and nothing on
its output, where SIGINT printed a KeyboardInterrupt traceback out of an import and SIGTERM
killed the process (status -15). Each process here is started as the console script starts it
(``python -c`` with the script's two lines).

Only the interpreter's own start-up comes before the handlers: a signal then ends the process
as Python does (killed by it, nothing printed; or, for SIGINT, a KeyboardInterrupt traceback
with no line of this package). :func:`_verdict` tells those apart from a stop during our code.
"""

import importlib.metadata
import os
from pathlib import Path
import random
import signal
import subprocess
import sys
import time

from auv_smc_ros.nodes.entry_points import MANAGED, NODES
import pytest

ROOT = Path(__file__).resolve().parents[1]
EXECUTABLES = sorted(list(NODES) + list(MANAGED))
#: Delays from the start of the process to the signal [s] (the brief: 0 to 1.5 s).
DELAYS = (0.0, 0.1, 0.25, 0.5, 0.75, 1.0, 1.5)
#: Mapped into the process once its modules import (numpy's core or rclpy's extension).
IMPORTING = ('_multiarray_umath', '_rclpy_pybind11')
#: Files of the package that run before the handlers: the console script's import of them.
BEFORE_HANDLERS = ('auv_smc_ros/__init__.py', 'auv_smc_ros/nodes/__init__.py',
                   'auv_smc_ros/nodes/entry_points.py')


def popen_as_from_a_terminal(*args, **kwargs) -> subprocess.Popen:
    """
    Start a process with SIGINT at its default disposition, as a shell in a terminal does.

    A pytest run in the background of a non-interactive shell (``make test &``) inherits
    SIGINT ignored, and an ignored disposition survives exec: a child's SIGINT before its
    handlers exist would be lost, not a stop. Python's own handler in this process is reset to
    the default by exec, so it is put in place for the start.
    """
    ignored = signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    if ignored:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        return subprocess.Popen(*args, **kwargs)
    finally:
        if ignored:
            signal.signal(signal.SIGINT, signal.SIG_IGN)


def _start(name: str, log: Path) -> subprocess.Popen:
    """Start executable ``name`` as its console script does (in the log's directory)."""
    code = (f'import sys; from auv_smc_ros.nodes.entry_points import {name}; '
            f'sys.exit({name}())')
    with open(log, 'w') as out:
        return popen_as_from_a_terminal(
            [sys.executable, '-c', code, '--ros-args', '-r',
             f'__node:=early_{name}_{os.getpid()}_{log.stem}'],
            stdout=out, stderr=subprocess.STDOUT, cwd=str(log.parent))


def _importing(process: subprocess.Popen) -> bool:
    try:
        maps = Path(f'/proc/{process.pid}/maps').read_text()
    except OSError:
        return False
    return any(name in maps for name in IMPORTING)


def _verdict(code, text: str, number: int) -> str:
    """Return ``clean`` (exit 0, no traceback), ``python`` (before any code of ours) or why not."""
    lines = [line for line in text.splitlines() if line.strip()]
    bad = [line for line in lines if 'Traceback' in line or 'KeyboardInterrupt' in line
           or 'internal error' in line or 'Exception ignored' in line]
    if code == 0 and not bad:
        return 'clean'
    if code == -number and not lines:
        return 'python'     # killed by the signal's default action before our handlers
    frames = [line.split('"')[1] for line in lines if line.lstrip().startswith('File "')]
    if number == signal.SIGINT and code != 0 and lines and lines[-1] == 'KeyboardInterrupt' \
            and not any(_after_handlers(frame) for frame in frames):
        # The interpreter's start-up (site, the editable install's finder, the standard
        # library) or the console script's import of the entry points module took the
        # KeyboardInterrupt: before the handlers existed.
        return 'python'
    return f'exit {code}: ' + ' | '.join(lines[-6:])


def _after_handlers(frame: str) -> bool:
    """Tell whether a traceback frame's file runs only once the handlers exist."""
    if frame.endswith(BEFORE_HANDLERS) or frame.startswith('<'):
        return False
    if 'auv_smc_ros/' in frame:
        return True     # the node's modules
    return 'site-packages' in frame and '__editable__' not in frame   # numpy, rclpy, ...


def _stop_all(processes, number: int, timeout_s: float = 60.0):
    codes = []
    for process in processes:
        try:
            codes.append(process.wait(timeout=timeout_s))
        except subprocess.TimeoutExpired:
            process.kill()
            codes.append(process.wait())
    return codes


@pytest.mark.parametrize('number', [signal.SIGTERM, signal.SIGINT], ids=['SIGTERM', 'SIGINT'])
@pytest.mark.parametrize('name', ['supervisor', 'managed_supervisor'])
def test_a_signal_from_0_to_1_5_s_after_the_start_is_a_quiet_stop(name, number, tmp_path):
    logs = [tmp_path / f'{name}_{i}.log' for i in range(len(DELAYS))]
    start = time.monotonic()
    processes = [_start(name, log) for log in logs]
    pending = sorted(zip(DELAYS, processes), key=lambda item: item[0])
    for delay, process in pending:
        time.sleep(max(0.0, start + delay - time.monotonic()))
        process.send_signal(number)
    codes = _stop_all(processes, number)
    verdicts = [_verdict(code, log.read_text(), number) for code, log in zip(codes, logs)]
    assert all(v in ('clean', 'python') for v in verdicts), list(zip(DELAYS, verdicts))
    # Once the handlers exist, every later signal is a clean stop (the interpreter's start-up
    # takes tens of milliseconds, over 0.5 s with seven starting at once at load 24).
    first = verdicts.index('clean')
    assert verdicts[first:] == ['clean'] * (len(DELAYS) - first), list(zip(DELAYS, verdicts))


@pytest.mark.parametrize('number', [signal.SIGTERM, signal.SIGINT], ids=['SIGTERM', 'SIGINT'])
def test_every_executable_stopped_while_its_modules_import_exits_0(number, tmp_path):
    # The signal comes once numpy is mapped (the modules import) and up to 0.1 s later (seeded).
    rng = random.Random(23 + number)
    logs = {name: tmp_path / f'{name}.log' for name in EXECUTABLES}
    processes = {name: _start(name, log) for name, log in logs.items()}
    deadline = time.monotonic() + 60.0
    signalled = {}
    while len(signalled) < len(processes) and time.monotonic() < deadline:
        for name, process in processes.items():
            if name not in signalled and _importing(process):
                signalled[name] = time.monotonic() + rng.uniform(0.0, 0.1)
        for name, when in signalled.items():
            if when is not None and time.monotonic() >= when:
                processes[name].send_signal(number)
                signalled[name] = None
        time.sleep(0.002)
    for name, when in list(signalled.items()):
        if when is not None:
            time.sleep(max(0.0, when - time.monotonic()))
            processes[name].send_signal(number)
    assert set(signalled) == set(processes), 'some never imported numpy'
    codes = _stop_all(list(processes.values()), number)
    verdicts = {name: _verdict(code, logs[name].read_text(), number)
                for name, code in zip(processes, codes)}
    assert all(v == 'clean' for v in verdicts.values()), verdicts


def test_the_console_scripts_are_the_entry_points():
    scripts = {entry.name: entry.value
               for entry in importlib.metadata.entry_points(group='console_scripts')
               if entry.value.startswith('auv_smc_ros.')}
    assert scripts == {name: f'auv_smc_ros.nodes.entry_points:{name}' for name in EXECUTABLES}


def test_the_module_form_runs_an_executable_by_name():
    done = subprocess.run([sys.executable, '-m', 'auv_smc_ros.nodes.entry_points', 'allocator',
                           '--help'], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and 'ros2 run auv_smc_ros allocator' in done.stdout
    done = subprocess.run([sys.executable, '-m', 'auv_smc_ros.nodes.entry_points', 'nothing'],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and 'usage:' in done.stderr
