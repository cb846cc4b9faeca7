"""
The depth figures of a 6-DOF campaign cell and issue 21's targets, judged per cell.

A 6-DOF run carries the :data:`~auv_smc_ros.analysis.run_table.DEPTH` figures; per cell
:func:`depth_summary` gives for each of them the median and the worst value over the runs
(worst: the largest, the least for the shallowest depth after the dive; a run without the
figure, e.g. no level leg, does not count) and the runs within the target, and the runs that met
every target (``all_targets``: reached and within each). :func:`depth_table` is the report's
table, the targets judged: a cell meets the issue when its success and its ``all_targets`` are
both at least :data:`RATE_TARGET`.

The targets (issue 21, as ``tools/depth_study.py`` judges them): depth error RMS on level legs
<= 0.15 m, overshoot at level-off <= 0.5 m, |pitch| <= 30 deg, |roll| <= 10 deg, never above
0.5 m depth after the dive (before the final climb).
"""

import math
from typing import List, Sequence

from auv_smc_ros.analysis.run_table import DEPTH, RunTable
import numpy as np

#: name -> (worst is the largest (max) or the least (min), the target, the report's heading).
DEPTH_TARGETS = {
    'depth_rms_level': (max, 0.15, 'depth RMS level legs [m]'),
    'level_off_overshoot': (max, 0.5, 'overshoot at level-off [m]'),
    'max_abs_pitch_deg': (max, 30.0, 'max abs pitch [deg]'),
    'max_abs_roll_deg': (max, 10.0, 'max abs roll [deg]'),
    'shallowest_after_dive': (min, 0.5, 'least depth after the dive [m]'),
}
#: Reported without a target: the share of instants the stern planes (tau_q) saturated.
SATURATION = 'pitch_saturated_fraction'
#: The issue's success rate: >= 99 % of the runs.
RATE_TARGET = 0.99


def _within(name: str, values: np.ndarray) -> np.ndarray:
    """Tell per run whether it is within the target (a missing figure is)."""
    pick, limit, _ = DEPTH_TARGETS[name]
    inside = values <= limit if pick is max else values >= limit
    return inside | np.isnan(values)


def depth_summary(table: RunTable) -> dict:
    """Return ``{'depth': {...}}`` for a cell of 6-DOF runs, ``{}`` for the 3-DOF plant."""
    columns = {name: np.asarray(table[name], dtype=float) for name in DEPTH}
    if not len(table) or all(np.all(np.isnan(v)) for v in columns.values()):
        return {}
    figures = {}
    met = np.asarray(table['reached'], dtype=bool).copy()
    for name in DEPTH:
        values = columns[name]
        known = values[~np.isnan(values)]
        entry = {'median': float(np.median(known)) if known.size else None}
        if name in DEPTH_TARGETS:
            pick, limit, _ = DEPTH_TARGETS[name]
            entry['worst'] = float(pick(known)) if known.size else None
            entry['target'] = limit
            inside = _within(name, values)
            entry['within'] = int(np.count_nonzero(inside))
            met &= inside
        else:
            entry['worst'] = float(np.max(known)) if known.size else None
        figures[name] = entry
    figures['all_targets'] = int(np.count_nonzero(met))
    return {'depth': figures}


def _cell(entry: dict, runs: int) -> str:
    if entry['worst'] is None:
        return 'n/a'
    text = f'{entry["median"]:.3g} / {entry["worst"]:.3g}'
    if 'within' in entry:
        text += f' ({entry["within"]}/{runs})'
    return text


def meets_issue(summary: dict) -> bool:
    """Tell whether a cell meets issue 21: success and all targets in >= :data:`RATE_TARGET`."""
    runs = summary['runs']
    depth = summary.get('depth')
    if not runs or depth is None:
        return False
    return (summary['reached'] >= math.ceil(RATE_TARGET * runs - 1e-9)
            and depth['all_targets'] >= math.ceil(RATE_TARGET * runs - 1e-9))


def depth_table(cases: Sequence) -> List[str]:
    """Return the report's lines of the depth figures (none when no cell has them)."""
    rows = [c for c in cases if 'depth' in c.summary]
    if not rows:
        return []
    names = tuple(DEPTH_TARGETS) + (SATURATION,)
    heads = [f'{head} {"<=" if pick is max else ">="} {limit:g}'
             for pick, limit, head in DEPTH_TARGETS.values()] + ['stern-plane saturation [-]']
    extra = [name for name in rows[0].labels if name not in ('mission', 'case')]
    lines = ['', '## Depth (6-DOF plant, issue 21)', '',
             'Median / worst over the runs (worst: the largest; the least for the depth after '
             'the dive), and in brackets the runs within the target; "all targets": reached and '
             f'within every target; "issue 21": success and all targets in >= '
             f'{100 * RATE_TARGET:g} % of the runs.', '',
             '| mission |' + ''.join(f' {name} |' for name in extra) + ' success | '
             + ' | '.join(heads) + ' | all targets | issue 21 |',
             '|---|' + '---|' * len(extra) + '---|' + '---|' * len(heads) + '---|---|']
    for c in rows:
        s, depth = c.summary, c.summary['depth']
        runs = s['runs']
        labels = ''.join(f' {c.labels.get(name, "")} |' for name in extra)
        cells = [_cell(depth[name], runs) for name in names]
        lines.append(f'| {c.mission} |{labels} {s["reached"]}/{runs} | ' + ' | '.join(cells)
                     + f' | {depth["all_targets"]}/{runs} | '
                     + ('met' if meets_issue(s) else 'NOT met') + ' |')
    return lines


__all__ = ['DEPTH_TARGETS', 'depth_summary', 'depth_table', 'meets_issue', 'RATE_TARGET',
           'SATURATION']
