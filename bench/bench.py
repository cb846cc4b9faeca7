"""
Benchmarks of issue 6: the core laws, the offline loop, the batch, the ROS pipeline, the recorder.

``make bench``, or ``.venv/bin/python bench/bench.py [--quick] [--out bench/results.json]
[--only NAME,...] [--profile DIR]``, prints one table (figure, value, unit, reference, ratio,
target, met?) and writes the figures as JSON; ``--profile`` also writes a pyinstrument
profile of each item.
The machines this runs on are shared and noisy, so every figure is measured in the same run as
a reference figure and the table shows the ratio value / reference, which drifts less than the
absolute value. The items (``--only`` names, in the order they run) live in modules of bench/
by subject; each module's docstring says what its items measure, against what, and the target:

``law``, ``current`` (``law.py``)
    one call of the control laws against one of the plant model; what a current costs in the
    law, the observer, the plant and the batch.
``offline``, ``batch`` (``batch.py``)
    the single-vehicle offline loop against the plant alone; the numpy batch at several N and a
    500-run campaign against the single-vehicle loop.
``scale`` (``scale.py``)
    the compiled batch against a compiled reference (``compiled_reference.py``), compiling,
    the campaign on two workers against one, its memory, the 100 000-run estimate.
``sixdof`` (``sixdof.py``)
    the 6-DOF batch (issue 21), compiled and its fallback, beside the 3-DOF batch compiled and
    numpy, side by side in one process.
``lockstep`` (``lockstep.py``)
    steps per second through the nodes, with and without recording, against a raw rclpy round
    trip.
``realtime`` (``realtime.py``)
    command latency and missed periods at 100 Hz; a call's cost after an idle period.
``allocator`` (``allocator.py``)
    lockstep and real time with the allocator in the loop against ideal actuators.
``load`` (``load.py``)
    vehicles per process kept in real time (fleets of ``fleet.py``), in one and two processes.
``recorder`` (``recorder.py``)
    the MCAP writer alone, and a live recorder node that may lose no message.
``realtime_load`` (``realtime_load.py``, ``realtime_stack.py``, ``realtime_stops.py``)
    the three-process real-time stack beside two CPU hogs at real-time factors 1 and 2:
    NavigateToPose goals reached, command age p99, missed deadlines, the largest command and
    yaw rate against the vehicle's bounds and the offline run, SIGTERM stops.

``measure.py`` holds what the items share (:class:`Sizes`, :class:`Figure`, timed calls, a
subprocess that returns JSON) and ``ros_setup.py`` the ROS set-up of the ROS items; this
module runs the items and prints the table.
"""

import argparse
import contextlib
from dataclasses import fields
import datetime
import json
import math
import os
from pathlib import Path
import platform
import sys
import time
from typing import Dict, List, Optional, Sequence

from allocator import bench_allocator
from batch import bench_batch, bench_offline
from law import bench_current, bench_law
from load import bench_load
from lockstep import bench_lockstep
from measure import Figure, Sizes
import numpy as np
from realtime import bench_realtime
from realtime_load import bench_realtime_load
from recorder import bench_recorder
from scale import bench_scale
from sixdof import bench_sixdof

#: The items in the order they run.
ITEMS = ('law', 'current', 'offline', 'batch', 'scale', 'sixdof', 'lockstep', 'realtime',
         'allocator', 'load', 'recorder', 'realtime_load')
#: Default output file.
DEFAULT_OUT = Path('bench') / 'results.json'


def run_bench(only: Optional[Sequence[str]] = None, quick: bool = False,
              sizes: Optional[Sizes] = None, progress=None,
              profile_dir: Optional[str] = None) -> dict:
    """
    Run the items (all, or ``only``) and return the results (what ``results.json`` holds).

    Parameters
    ----------
    only : sequence of str, optional
        Names of :data:`ITEMS` to run.
    quick : bool
        Use :meth:`Sizes.quick` (ignored when ``sizes`` is given).
    sizes : Sizes, optional
        Explicit sizes (the tests use tiny ones).
    progress : callable, optional
        ``progress(text)`` before each item.
    profile_dir : str, optional
        Profile each item with pyinstrument (a statistical profiler, 1 ms samples) and write
        ``<item>.txt`` (the call tree) and ``<item>.html`` there. The batch item runs its
        sizes in subprocesses, which the profile does not see (its campaign runs in-process
        with one worker and is seen); the figures of a profiled run carry the profiler's
        overhead, so profile and measure in separate runs.

    Returns
    -------
    dict
        ``figures`` (the table rows, ratio included), ``details`` per item, and the set-up.

    """
    names = list(ITEMS if not only else only)
    unknown = sorted(set(names) - set(ITEMS))
    if unknown:
        raise ValueError(f'unknown benchmark item(s) {unknown}; expected some of {list(ITEMS)}')
    if sizes is None:
        sizes = Sizes.quick() if quick else Sizes()
    figures: List[Figure] = []
    details: Dict[str, dict] = {}
    timings: Dict[str, float] = {}
    single_rate = None
    for name in ITEMS:
        if name not in names:
            continue
        if progress is not None:
            progress(name)
        started = time.perf_counter()
        with _profiled(profile_dir, name):
            if name == 'batch':
                rows, info = bench_batch(sizes, single_rate)
            else:
                rows, info = BENCHES[name](sizes)
        if name == 'offline':
            single_rate = info['closed_loop_steps_per_s']
        figures.extend(rows)
        details[name] = info
        timings[name] = time.perf_counter() - started
    return {
        'command': 'python bench/bench.py' + (' --quick' if quick else '')
                   + (f' --only {",".join(names)}' if only else '')
                   + (f' --profile {profile_dir}' if profile_dir else ''),
        'quick': bool(quick),
        'date': datetime.datetime.now(datetime.timezone.utc).isoformat(timespec='seconds'),
        'machine': {'python': platform.python_version(), 'platform': platform.platform(),
                    'cpus': os.cpu_count(), 'numpy': np.__version__,
                    'rmw': os.environ.get('RMW_IMPLEMENTATION', '')},
        'sizes': {f.name: getattr(sizes, f.name) for f in fields(sizes)},
        'item_wall_s': timings,
        'figures': [f.as_dict() for f in figures],
        'details': details,
    }


@contextlib.contextmanager
def _profiled(directory: Optional[str], name: str):
    """Profile the block with pyinstrument into ``directory``/``name``.txt and .html (or not)."""
    if directory is None:
        yield
        return
    from pyinstrument import Profiler
    Path(directory).mkdir(parents=True, exist_ok=True)
    profiler = Profiler(interval=0.001)
    profiler.start()
    try:
        yield
    finally:
        profiler.stop()
        base = Path(directory) / name
        base.with_suffix('.txt').write_text(
            profiler.output_text(unicode=False, color=False, show_all=False), encoding='utf-8')
        profiler.write_html(str(base.with_suffix('.html')))


BENCHES = {'law': bench_law, 'current': bench_current, 'offline': bench_offline,
           'scale': bench_scale, 'sixdof': bench_sixdof,
           'lockstep': bench_lockstep,
           'realtime': bench_realtime, 'allocator': bench_allocator, 'load': bench_load,
           'recorder': bench_recorder, 'realtime_load': bench_realtime_load}


def _fmt(value) -> str:
    if value is None:
        return ''
    if isinstance(value, bool):
        return 'yes' if value else 'NO'
    value = float(value)
    if not math.isfinite(value):
        return str(value)
    if value == 0:
        return '0'
    if abs(value) >= 1e5:
        return f'{value:.3g}'
    if abs(value) >= 100:
        return f'{value:.0f}'
    if abs(value) >= 1:
        return f'{value:.3g}' if abs(value) < 10 else f'{value:.1f}'
    return f'{value:.3g}'


def format_table(results: dict) -> str:
    """Format the figures as one markdown table (figure, value, unit, reference, ratio, ...)."""
    header = ('figure', 'value', 'unit', 'reference', 'ratio', 'target', 'met?')
    rows = []
    for f in results['figures']:
        name = f['name'] + (f' ({f["note"]})' if f.get('note') else '')
        reference = ''
        if f['reference'] is not None:
            reference = f'{_fmt(f["reference"])} ({f["reference_name"]})'
        ratio = '' if f['ratio'] is None else f'{f["ratio"]:.3g}'
        rows.append((name, _fmt(f['value']), f['unit'], reference, ratio, f['target'],
                     _fmt(f['met'])))
    widths = [max(len(str(r[i])) for r in rows + [header]) for i in range(len(header))]

    def line(cells) -> str:
        return '| ' + ' | '.join(str(c).ljust(w) for c, w in zip(cells, widths)) + ' |'
    out = [line(header), '|' + '|'.join('-' * (w + 2) for w in widths) + '|']
    out.extend(line(r) for r in rows)
    return '\n'.join(out)


def main(argv: Optional[List[str]] = None) -> int:
    """Run the benchmarks, print the table and write the JSON file (``make bench``)."""
    parser = argparse.ArgumentParser(
        prog='bench/bench.py', description='Benchmarks of the core, the batch, the ROS pipeline '
        'and the recorder (one table, JSON file).')
    parser.add_argument('--quick', action='store_true',
                        help='smaller sizes (about a minute); the campaign is extrapolated')
    parser.add_argument('--out', default=str(DEFAULT_OUT), metavar='FILE.json',
                        help=f'results file (default {DEFAULT_OUT})')
    parser.add_argument('--only', metavar='NAME,...',
                        help=f'run only these items: {",".join(ITEMS)}')
    parser.add_argument('--profile', metavar='DIR',
                        help='profile each item with pyinstrument; write DIR/<item>.txt and '
                             '.html (profile and measure in separate runs)')
    args = parser.parse_args(argv)
    only = [s.strip() for s in args.only.split(',') if s.strip()] if args.only else None
    try:
        results = run_bench(only, args.quick, progress=lambda name: print(
            f'bench: {name} ...', file=sys.stderr, flush=True), profile_dir=args.profile)
    except ValueError as err:
        print(f'bench: error: {err}', file=sys.stderr)
        return 2
    except OSError as err:
        print(f'bench: error: cannot write the profile to {args.profile}: '
              f'{err.strerror or err}', file=sys.stderr)
        return 2
    print(format_table(results))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=2) + '\n', encoding='utf-8')
    print(f'wrote {out}', file=sys.stderr)
    return 0


__all__ = ['Figure', 'format_table', 'ITEMS', 'main', 'run_bench', 'Sizes']

if __name__ == '__main__':
    sys.exit(main())
