"""
The report of a robustness campaign: JSON, markdown, per-run tables, figures, progress line.

:func:`write_report` writes ``campaign.json`` (:func:`report_data`), ``campaign.md``
(:func:`report_markdown`: one row per cell, the cross-track and navigation tables),
``runs.csv`` and ``runs.parquet`` (one chunk in memory at a time), a histogram figure per cell
(:func:`histogram_figure`), the commands of the navigation levels (:func:`command_figures`) and
the polar figures of a current sweep. :class:`ProgressBar` is the campaign's progress line on
a terminal or a log.
"""

import json
import math
from pathlib import Path
import sys
import time
from typing import List, Optional, Sequence

from auv_smc_ros.analysis.campaign_depth import depth_table
from auv_smc_ros.analysis.campaign_mismatch import batch_kernel, mismatch_table
from auv_smc_ros.analysis.campaign_results import (CampaignResult, CaseResult, json_clean,
                                                   SUMMARY_METRICS)
from auv_smc_ros.analysis.current_sweep import cross_track_table, MAX_HISTOGRAMS, polar_figure
from auv_smc_ros.analysis.run_table import (CSV_HEADER, csv_rows, parquet_available,
                                            ParquetWriter, RATIOS, RunTable)
from auv_smc_ros.core.errors import RunError
import numpy as np


class CampaignReportError(RunError):
    """The report cannot be written (full disk, permissions): exit status 1."""


def report_data(result: CampaignResult) -> dict:
    """Return the content of ``campaign.json`` (infinite values as null)."""
    cfg = result.config
    first = cfg.current_cells[0] if cfg.current_cells else None
    scenarios = {s.name: cfg.scenario_for(s, cfg.cases[0], first) for s in cfg.scenarios}
    settings = {
        'runs': cfg.runs, 'uncertainty': cfg.uncertainty, 'seed': cfg.seed,
        'seeds': [cfg.seed, cfg.seed + cfg.runs - 1], 'workers': cfg.workers,
        'chunk': cfg.chunk, 'runner': result.runner, 'resumed_chunks': result.resumed_chunks,
        'current': None if cfg.current is None else list(cfg.current),
        'current_model': cfg.current_model,
        'current_variation_seed': cfg.current_variation_seed,
        'current_cells': [[c.speed, c.direction, c.varying] for c in cfg.current_cells],
        'current_compensation': dict(cfg.current_compensation),
        'cases': [c.value for c in cfg.cases],
        'plant_mismatch': list(cfg.plant_mismatch),
        'scenarios': {name: {'duration': s.duration, 'control_period': s.control_period,
                             'integration_step': s.integration_step,
                             'waypoints': s.mission.waypoints.tolist(),
                             'final_radius': s.mission.final_radius,
                             'actuator_limits': s.limits.as_parameters(),
                             'navigation': s.navigation.as_mapping(),
                             'actuators': s.actuators.value, 'plant': s.plant_kind.value}
                      for name, s in scenarios.items()},
    }
    cases = [dict(c.labels, compute_time_s=c.compute_time, **c.summary) for c in result.cases]
    return json_clean({'settings': settings, 'wall_time_s': result.wall_time, 'results': cases})


def _fmt(value, digits=3) -> str:
    if value is None or (isinstance(value, float) and math.isinf(value)):
        return 'never'
    return f'{value:.{digits}g}' if abs(value) >= 1000 else f'{value:.{digits}f}'


def report_markdown(result: CampaignResult) -> str:
    """Return the content of ``campaign.md``: settings and one table row per mission and case."""
    cfg = result.config
    extra = [name for name in (result.cases[0].labels if result.cases else {})
             if name not in ('mission', 'case')]
    current = 'none'
    if cfg.current_cells:
        speeds = sorted({c.speed for c in cfg.current_cells})
        current = (f'a sweep of {len(cfg.current_cells)} currents (speeds '
                   f'{", ".join(f"{s:g}" for s in speeds)} m/s'
                   + (', the Gauss-Markov varying ones seeded from '
                      f'{cfg.current_variation_seed or 0}'
                      if any(c.varying for c in cfg.current_cells) else '') + ')')
    elif cfg.current is not None:
        current = f'{cfg.current[0]:g} m/s towards {cfg.current[1]:g} deg'
        if cfg.current_model is not None:
            current += f' ({cfg.current_model} model)'
        if cfg.current_variation_seed is not None:
            current += f', Gauss-Markov seeds from {cfg.current_variation_seed}'
    navigation = cfg.navigation or ', '.join(cfg.navigation_levels) or 'as in the scenarios'
    if cfg.tuning is not None:
        navigation += f' (tuning: {cfg.tuning})'
    families = (f', plant mismatch families {", ".join(cfg.plant_mismatch)} (each with the '
                'uncertainty on top)') if cfg.plant_mismatch else ''
    lines = [
        '# Robustness campaign', '',
        f'{cfg.runs} runs per mission and case, plant parameters uniform within '
        f'+-{100 * cfg.uncertainty:g} %, seeds {cfg.seed}..{cfg.seed + cfg.runs - 1}, '
        f'current: {current}, navigation: {navigation}{families}, '
        f'run on {result.runner}, wall time {result.wall_time:.1f} s'
        + (f' (resumed: {result.resumed_chunks} chunks were done)' if result.resumed_chunks
           else '') + '.', '',
        'Median / worst (largest) over the runs; "never" = the final ball was not entered.', '',
        '| mission | case |' + ''.join(f' {name} |' for name in extra)
        + ' success | time to ball [s] | final distance [m] | TV tau_u [N] '
        '| TV tau_r [N m] | energy [N^2 s] | cross-track [m] | compute [s] |',
        '|---|---|' + '---|' * len(extra) + '---|---|---|---|---|---|---|---|',
    ]
    for c in result.cases:
        s = c.summary
        cells = [f'{_fmt(s[name]["median"])} / {_fmt(s[name]["worst"])}'
                 for name in SUMMARY_METRICS]
        xte = s.get('cross_track')
        cells.append('-' if not xte or xte['median'] is None
                     else f'{_fmt(xte["median"])} / {_fmt(xte["worst"])}')
        labels = ''.join(f' {c.labels.get(name, "")} |' for name in extra)
        lines.append(f'| {c.mission} | {c.case} |{labels} {100 * s["success_rate"]:.1f} % '
                     f'({s["reached"]}/{s["runs"]}) | ' + ' | '.join(cells)
                     + f' | {c.compute_time:.1f} |')
    lines += cross_track_table(result.cases)
    lines += navigation_table(result.cases)
    lines += depth_table(result.cases)
    if cfg.plant_mismatch:
        lines += mismatch_table(result.cases, {cell.label: batch_kernel(cell.scenario,
                                                                        cfg.kernel)
                                               for cell in cfg.cells()})
    return '\n'.join(lines) + '\n'


def navigation_table(cases: Sequence[CaseResult]) -> List[str]:
    """
    Return the markdown lines of the navigation figures (none when no cell has them).

    Per cell: success (the strict ball test), the true position in every intermediate ball,
    reached (those, and the final true distance within eps_n + 0.5 m), held (that final
    test), holding (and >= 90 % of the last 30 s), and the chattering ratios to the same runs
    on the exact state, median / worst.
    """
    rows = [c for c in cases if 'tv_ratio_u' in c.summary]
    if not rows:
        return []
    extra = [name for name in rows[0].labels if name not in ('mission', 'case')]
    lines = ['', '## On a navigation solution: chattering beside success', '',
             'Ratios to the same run (plant, seed, design) on the exact state, median / worst; '
             'success: the strict test (eps_n + 0.05 m); true balls: the true position entered '
             'every intermediate ball (eps_i) while it was current; held: the final true '
             'distance within eps_n + 0.5 m; reached (nav.): true balls, none missed, not '
             'failed, and held; holding: held also for >= 90 % of the last 30 s.', '',
             '| mission | case |' + ''.join(f' {n} |' for n in extra)
             + ' success | true balls | reached (nav.) | held | holding | TV x tau_u '
             '| TV x tau_r | energy x | peak x tau_u | peak x tau_r |',
             '|---|---|' + '---|' * len(extra) + '---|---|---|---|---|---|---|---|---|---|']
    for c in rows:
        s = c.summary
        runs = s['runs']
        cells = [f'{_fmt(s[name]["median"], 2)} / {_fmt(s[name]["worst"], 2)}'
                 for name in RATIOS]
        labels = ''.join(f' {c.labels.get(name, "")} |' for name in extra)
        lines.append(f'| {c.mission} | {c.case} |{labels} {100 * s["success_rate"]:.1f} % | '
                     f'{100 * s["visited"] / runs:.1f} % | '
                     f'{100 * s["reached_held"] / runs:.1f} % | '
                     f'{100 * s["held"] / runs:.1f} % | {100 * s["holding"] / runs:.1f} % | '
                     + ' | '.join(cells) + ' |')
    return lines


def histogram_figure(case: CaseResult, table: Optional[RunTable] = None):
    """Histograms of time to ball, final distance, chattering and energy of one case."""
    from matplotlib.figure import Figure
    from matplotlib.ticker import MaxNLocator
    fig = Figure(figsize=(12, 7), layout='constrained')
    axes = fig.subplots(2, 3).ravel()
    for ax, (name, unit) in zip(axes, SUMMARY_METRICS.items()):
        values = np.array(case.column(name) if table is None else table[name], dtype=float)
        finite = values[np.isfinite(values)]
        bins = min(40, max(5, finite.size // 10)) if finite.size else 1
        if finite.size and not np.isfinite(np.ptp(finite) / bins):
            bins = 1   # a range too wide for finite bins (degenerate runs)
        try:
            ax.hist(finite, bins=bins, color='C0')
        except ValueError:   # numpy cannot bin this range: say so instead of drawing
            ax.text(0.5, 0.5, 'range too wide to bin', ha='center', transform=ax.transAxes)
        if not finite.size:
            ax.text(0.5, 0.5, 'no finite value', ha='center', transform=ax.transAxes)
        # Readable ticks: at most five on x (long numbers in scientific notation), whole runs.
        ax.xaxis.set_major_locator(MaxNLocator(5))
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
        ax.ticklabel_format(axis='x', style='sci', scilimits=(-3, 4), useOffset=False)
        missing = values.size - finite.size
        title = name if not missing else f'{name} ({missing} never)'
        ax.set_title(title, fontsize='medium')
        ax.set_xlabel(f'{name} [{unit}]')
        ax.set_ylabel('runs')
    s = case.summary
    axes[-1].axis('off')
    axes[-1].text(0.05, 0.5, f'{case.mission}, {case.case}\n{s["runs"]} runs\nsuccess '
                  f'{100 * s["success_rate"]:.1f} %', fontsize='large', va='center')
    return fig


def command_figures(result: CampaignResult, out: Path) -> List[Path]:
    """
    Write ``commands_MISSION_LEVEL.png`` for each mission and navigation level of a campaign.

    The first run (the campaign's seed) of the first case, three times: the scenario's design
    on the exact state and on the odometry, and the design tuned for the level
    (:mod:`~auv_smc_ros.analysis.navigation_plots`).
    """
    from auv_smc_ros.analysis.navigation_plots import command_figure, command_runs
    cfg = result.config
    files = []
    for base in cfg.scenarios:
        for level in cfg.navigation_levels:
            # The scenario's own design (as loaded), with the campaign's plant and timing.
            scenario = cfg.scenario_for(base, cfg.cases[0], None, level).with_overrides(
                seed=cfg.seed, tuning='none', controller=base.controller, mission=base.mission)
            runs = command_runs(scenario, level)
            path = out / f'commands_{base.name}_{level}.png'
            command_figure(runs, f'{base.name}, {cfg.cases[0].value}, navigation {level}, '
                                 f'seed {cfg.seed}').savefig(path, dpi=90, format='png')
            files.append(path)
    return files


def write_report(result: CampaignResult, out_dir) -> List[Path]:
    """
    Write the report: ``campaign.json``, ``campaign.md``, ``runs.csv``, ``runs.parquet``, plots.

    The plots: a histogram figure per cell (up to
    :data:`~auv_smc_ros.analysis.current_sweep.MAX_HISTOGRAMS` cells) and, for a current
    sweep, ``polar_MISSION.png`` (:func:`~auv_smc_ros.analysis.current_sweep.polar_figure`).

    ``runs.parquet`` (the per-run columns of :mod:`~auv_smc_ros.analysis.run_table`, one row
    group per chunk, with the cell's label columns) needs pyarrow and is left out without it.
    One chunk's runs are in memory at a time (the histograms read one column of a cell).

    Parameters
    ----------
    result : CampaignResult
        The campaign.
    out_dir : str or Path
        Directory, created if missing.

    Returns
    -------
    list of Path
        The files written.

    """
    out = Path(out_dir)
    labels = list(result.cases[0].labels) if result.cases else ['mission', 'case']
    try:
        out.mkdir(parents=True, exist_ok=True)
        files = [out / 'campaign.json', out / 'campaign.md', out / 'runs.csv']
        files[0].write_text(json.dumps(report_data(result), indent=2) + '\n', encoding='utf-8')
        files[1].write_text(report_markdown(result), encoding='utf-8')
        parquet = None
        if parquet_available():
            files.append(out / 'runs.parquet')
            parquet = ParquetWriter(files[-1], labels)
        with open(files[2], 'w', encoding='utf-8') as csv:
            csv.write(','.join(labels) + ',' + CSV_HEADER + '\n')
            for case in result.cases:
                # Chunk by chunk: one chunk's runs in memory (a row group each in Parquet).
                prefix = ''.join(f'{v},' for v in case.labels.values())
                for table in case.chunk_tables():
                    for row in csv_rows(table, prefix):
                        csv.write(row + '\n')
                    if parquet is not None:
                        parquet.write(table, case.labels)
                if len(result.cases) <= MAX_HISTOGRAMS:
                    name = '_'.join(str(v) for v in case.labels.values())
                    path = out / f'hist_{name}.png'
                    histogram_figure(case).savefig(path, dpi=90, format='png')
                    files.append(path)
        if parquet is not None:
            parquet.close()
        files += command_figures(result, out)
        for mission in dict.fromkeys(c.mission for c in result.cases):
            fig = polar_figure(result.cases, mission, result.config.runs,
                               result.config.uncertainty)
            if fig is not None:
                files.append(out / f'polar_{mission}.png')
                fig.savefig(files[-1], dpi=100, format='png')
    except OSError as err:
        raise CampaignReportError(f'cannot write the report in {out}: '
                                  f'{err.strerror or err}') from None
    return files


#: What compiling the batch kernel takes the first time [s]: 21 s measured on a quiet 2-core
#: machine (README, "Scale"); a loaded one takes several times that.
COMPILE_SECONDS = 21.0


def kernel_compile_note(kernel: str) -> Optional[str]:
    """
    Return a line saying the batch kernel is compiled first (its cache is cold), or None.

    None for the numpy kernel, without numba, or when the on-disk cache already holds the
    compiled kernel (numba's ``*.nbi`` index files in
    :func:`~auv_smc_ros.core.simulation.compiled.cache_directory`).
    """
    from auv_smc_ros.core.simulation.compiled import available, cache_directory, Kernel
    if Kernel.parse(kernel) is Kernel.NUMPY or not available():
        return None
    directory = cache_directory()
    if directory is not None and any(Path(directory).glob('*.nbi')):
        return None
    where = f'then cached in {directory}' if directory else 'no writable cache: every run'
    return (f'compiling the batch kernel first, once in each worker: ~{COMPILE_SECONDS:.0f} s '
            f'on a quiet 2-core machine, longer under load ({where})')


class ProgressBar:
    """
    A one-line progress bar on a stream: runs done, rate, time left.

    On a terminal the line is redrawn; on another stream (a log) a line is written per update,
    at most one every ``interval`` seconds. The rate and the time left are measured from the
    first chunk that completes, not from the start: the first chunk of each worker also pays
    for starting it and for compiling the kernel, and an estimate that counted them would say
    "~899 s left" for a campaign of a few minutes. Until a second update, the line says so.
    """

    def __init__(self, stream=None, width: int = 30, interval: float = 2.0) -> None:
        self.stream = sys.stderr if stream is None else stream
        self.width = width
        self.interval = interval
        self.start = time.perf_counter()
        self.began = self.start
        self.first: Optional[int] = None
        self.counted: Optional[tuple] = None
        self.shown = -math.inf
        self.tty = bool(getattr(self.stream, 'isatty', lambda: False)())

    def announce(self, runs: int, runner: str, dashboard: Optional[str] = None,
                 kernel: Optional[str] = None) -> None:
        """
        Write where the campaign runs (its dashboard) on a line of its own.

        With ``kernel`` (the campaign's batch kernel), a second line when it will be compiled
        first (:func:`kernel_compile_note`).
        """
        link = f', dashboard {dashboard}' if dashboard else ''
        self.stream.write(f'campaign: {runs} runs on {runner}{link}\n')
        note = None if kernel is None else kernel_compile_note(kernel)
        if note:
            self.stream.write(f'campaign: {note}\n')
        self.stream.flush()

    def __call__(self, done: int, total: int, label: str) -> None:
        """Show ``done`` of ``total`` runs, the rate since the first chunk and the time left."""
        now = time.perf_counter()
        if self.first is None:
            self.first, self.began = done, now
        elif done > self.first and self.counted is None:
            self.counted = (done, now)         # the first chunk is in: measure from here
        base_done, base_time = self.counted or (done, now)
        fresh = done - base_done
        rate = fresh / (now - base_time) if now > base_time and fresh > 0 else 0.0
        filled = int(self.width * done / total) if total else self.width
        if rate > 0 and done < total:
            eta = f', ~{(total - done) / rate:.0f} s left'
        elif done < total and fresh == 0:
            eta = ', first chunks (start-up, compilation)'
        else:
            eta = ''
        text = (f'campaign [{"#" * filled}{"." * (self.width - filled)}] {done}/{total} runs, '
                f'{rate:.0f} runs/s, {now - self.began:.0f} s{eta} {label}'.rstrip())
        final = done >= total
        if not final and now - self.shown < (0.2 if self.tty else self.interval):
            return
        self.shown = now
        if self.tty:
            self.stream.write('\r' + text + ('\n' if final else ''))
        elif done > self.first or final:
            self.stream.write(text + '\n')
        self.stream.flush()


__all__ = ['CampaignReportError', 'command_figures', 'COMPILE_SECONDS', 'histogram_figure',
           'kernel_compile_note', 'navigation_table', 'ProgressBar', 'report_data',
           'report_markdown', 'write_report']
