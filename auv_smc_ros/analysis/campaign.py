"""
Monte Carlo robustness campaign (sections 3.3 and 4.3): uncertainty draws x disturbance cases.

For each mission (scenario) and disturbance case (a *cell*), ``runs`` vehicles are simulated
with the vectorised batch :func:`~auv_smc_ros.core.simulation.batch.simulate_scenario_seeds`; run
``i`` draws its plant parameters uniformly within +-``uncertainty`` with seed ``seed + i``, so it
is exactly the single run ``simulate --uncertainty F --seed S+i --disturbance CASE``.

The runs of a cell are cut into chunks of at most ``chunk`` runs (one batch each, sized for the
batch kernel: :data:`DEFAULT_CHUNK`). Every chunk of every cell is one task for a runner of
:mod:`auv_smc_ros.analysis.executors` (this process, a local process pool or a Dask cluster);
finished chunks stream back in any order and are stored under their (cell, chunk) key
(:mod:`auv_smc_ros.analysis.campaign_store`), in the output directory when there is one, so an
interrupted campaign resumes where it stopped. Each run's numbers depend only on its seed and its
cell: not on the runner, the number of workers, the chunking or the order, bit for bit.

On the 6-DOF plant (scenarios with ``plant: 6dof``, or ``plant`` of :class:`CampaignConfig`,
issue 21) the runs of a chunk go through the 6-DOF batch
(:mod:`~auv_smc_ros.core.simulation.sixdof_batch`: the compiled kernel, or the single-vehicle
loop), and each run's depth figures go beside its success
(:mod:`~auv_smc_ros.analysis.campaign_depth`, the issue's targets judged in the report).

Per cell the report gives the success rate (fraction of runs with ``reached``) and the median
and worst (largest) time to the final ball [s], final distance [m], chattering (total variation
of tau_u [N] and tau_r [N m]) and control energy [N^2 s], plus the compute time. A run that
never entered the final ball has time to ball +inf (reported as null / ``never``), so the median
and worst time to ball are +inf once enough runs fail. Per-run results go to ``runs.parquet``
(with pyarrow) and ``runs.csv``.

Navigation (issue 15): ``navigation_levels`` multiplies the cells by navigation levels (a
``navigation`` label column); a run on odometry is simulated a second time on the exact state
with the same design, and the chattering ratios (total variation, energy, peak command) of the
two go beside its success (:data:`~auv_smc_ros.analysis.run_table.RATIOS`), with the hold
figures (``held``, ``hold_fraction``); ``commands_MISSION_LEVEL.png`` shows the commands of the
first run with and without noise, of the paper's design and of the tuned one
(:mod:`auv_smc_ros.analysis.navigation_plots`).

Plant mismatch families (issue 22, :mod:`auv_smc_ros.analysis.campaign_mismatch`):
``plant_mismatch`` multiplies the cells by structural families of the true plant; each run of a
family is flown again on the nominal plant, and the ratios of the two go beside its success.

Current sweeps (:mod:`auv_smc_ros.analysis.current_sweep`): ``current_cells`` multiplies the
cells by the currents of the sweep; the report then has their labels as columns, the
cross-track error per leg, and a polar figure per mission.

The cells are :mod:`~auv_smc_ros.analysis.campaign_cells`, the results and their summaries
:mod:`~auv_smc_ros.analysis.campaign_results`, the report
:mod:`~auv_smc_ros.analysis.campaign_report`; this module cuts the cells into chunks and runs
them.

Command: ``python -m auv_smc_ros campaign --mission both --runs 500 --workers 2 --out DIR``.
"""

from dataclasses import dataclass, replace
import hashlib
import json
import math
import time
from typing import Callable, List, Mapping, Optional, Sequence, Tuple

from auv_smc_ros.analysis.campaign_cells import CampaignConfig, Cell
from auv_smc_ros.analysis.campaign_mismatch import (in_seed_order, mismatch_ratios,
                                                    navigation_groups)
from auv_smc_ros.analysis.campaign_results import (CampaignResult, CaseResult, json_clean,
                                                   summarize_table)
from auv_smc_ros.analysis.campaign_store import DirectoryStore, MemoryStore
from auv_smc_ros.analysis.executors import DaskRunner, PoolRunner, SerialRunner
from auv_smc_ros.analysis.run_table import concat_tables, RunTable, table_from_metrics
from auv_smc_ros.core.model.mismatch import PlantMismatch
from auv_smc_ros.core.model.sixdof import PlantKind
from auv_smc_ros.core.scenario import Scenario, scenario_to_mapping
from auv_smc_ros.core.scenario.depth_batch import sixdof_seed_metrics
from auv_smc_ros.core.simulation.batch import simulate_scenario_seeds, simulate_scenarios
import numpy as np


def run_scenarios(scenario: Scenario, seeds: Sequence[int], first_seed: int,
                  kernel: str = 'auto') -> List[dict]:
    """
    Return the metrics of the runs ``seeds`` of one campaign cell.

    The runs go in one batch (the latency family: one per odometry delay).

    Run ``seed`` is ``scenario`` with that uncertainty seed and, when the current varies, the
    Gauss-Markov seed ``current_variation.seed + (seed - first_seed)``: the single run
    ``simulate --uncertainty F --seed S --current-variation G`` of the same numbers.
    ``kernel``: the batch kernel, run on one thread (:class:`CampaignConfig`). A run on
    odometry gets the chattering ratios to the same run on the exact state, a run of a plant
    mismatch family those to the same run on the nominal plant
    (:mod:`~auv_smc_ros.analysis.campaign_mismatch`).
    """
    metrics = _flown_metrics(scenario, seeds, first_seed, kernel)
    if scenario.navigation.active:
        # The same runs and design on the exact state: the reference of the chattering.
        exact = _flown_metrics(scenario.with_overrides(navigation='off'), seeds, first_seed,
                               kernel)
        metrics = [dict(m, **chattering_ratios(m, e)) for m, e in zip(metrics, exact)]
    if scenario.plant_mismatch is not PlantMismatch.NONE:
        nominal = _flown_metrics(scenario.with_overrides(plant_mismatch='none'), seeds,
                                 first_seed, kernel)
        metrics = [dict(m, **mismatch_ratios(m, n)) for m, n in zip(metrics, nominal)]
    return metrics


def _flown_metrics(scenario: Scenario, seeds: Sequence[int], first_seed: int,
                   kernel: str) -> List[dict]:
    """Return the metrics of :func:`run_scenarios` without the ratios (one batch a delay)."""
    return in_seed_order(seeds, [(members, _batch_metrics(flown, members, first_seed, kernel))
                                 for flown, members in navigation_groups(scenario, seeds)])


def _batch_metrics(scenario: Scenario, seeds: Sequence[int], first_seed: int,
                   kernel: str) -> List[dict]:
    """Return the metrics of the runs ``seeds`` of ``scenario``, run in one batch."""
    variation = scenario.current_variation
    if scenario.plant_kind is PlantKind.SIX_DOF:
        # The 6-DOF batch (its own kernel; a varying current runs the single-vehicle loop).
        if variation is None:
            return sixdof_seed_metrics(scenario, list(seeds), kernel=kernel, threads=1)
        return [sixdof_seed_metrics(scenario.with_overrides(current_variation=replace(
            variation, seed=variation.seed + int(s) - first_seed)), [int(s)], kernel)[0]
            for s in seeds]
    if variation is None:
        metrics = simulate_scenario_seeds(scenario, list(seeds), kernel=kernel,
                                          threads=1).metrics
    else:
        scenarios = [scenario.with_overrides(seed=int(s), current_variation=replace(
            variation, seed=variation.seed + int(s) - first_seed)) for s in seeds]
        metrics = simulate_scenarios(scenarios, kernel=kernel).metrics
    return metrics


def chattering_ratios(noisy: Mapping, exact: Mapping) -> dict:
    """Return the ratios of :data:`~auv_smc_ros.analysis.run_table.RATIOS` of two runs."""
    def ratio(key: str) -> float:
        return noisy[key] / exact[key] if exact[key] else math.inf
    return {'tv_ratio_u': ratio('tv_tau_u'), 'tv_ratio_r': ratio('tv_tau_r'),
            'energy_ratio': ratio('control_energy'), 'peak_ratio_u': ratio('max_abs_tau_u'),
            'peak_ratio_r': ratio('max_abs_tau_r')}


@dataclass(frozen=True)
class ChunkTask:
    """One task: the runs ``seeds`` of one cell's scenario (``first_seed``: the campaign's)."""

    scenario: Scenario
    seeds: Tuple[int, ...]
    first_seed: int
    kernel: str = 'auto'


def run_chunk(task: ChunkTask) -> Tuple[RunTable, float]:
    """Run one chunk (on a worker); return its runs and the simulation time [s]."""
    start = time.perf_counter()
    metrics = run_scenarios(task.scenario, task.seeds, task.first_seed, task.kernel)
    return table_from_metrics(task.seeds, metrics), time.perf_counter() - start


def chunk_bounds(runs: int, chunk: int, min_parts: int = 1) -> List[Tuple[int, int]]:
    """
    Cut ``runs`` runs into near-equal chunks of at most ``chunk`` runs, at least ``min_parts``.

    Returns
    -------
    list of (int, int)
        ``(start, stop)`` run indices of each chunk, in order, covering ``0..runs``.

    """
    parts = min(max(int(min_parts), math.ceil(runs / chunk)), runs)
    bounds = np.linspace(0, runs, parts + 1).round().astype(int)
    return [(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:]) if b > a]


def _json(data):
    return json.loads(json.dumps(json_clean(data), sort_keys=True))


def campaign_settings(config: CampaignConfig, cells: Sequence[Cell]) -> dict:
    """
    Return what defines a campaign's numbers (not where or how it runs), as plain JSON.

    Every cell's full scenario (plant, laws, timing, current, navigation, limits), the runs and
    the seeds: two campaigns with equal settings give the same numbers.
    """
    return _json({'runs': config.runs, 'seed': config.seed,
                  'current_variation_seed': config.current_variation_seed,
                  'cells': [{'labels': dict(c.labels),
                             'scenario': scenario_to_mapping(c.scenario)} for c in cells]})


def campaign_plan(config: CampaignConfig, cells: Sequence[Cell], workers: int) -> dict:
    """Return the plan of ``DIR/campaign_plan.json``: settings, fingerprint, chunk layout."""
    settings = campaign_settings(config, cells)
    digest = hashlib.sha256(json.dumps(settings, sort_keys=True).encode()).hexdigest()
    min_parts = math.ceil(max(1, workers) / len(cells))
    return {'format': 1, 'fingerprint': digest[:16], 'settings': settings,
            'chunk': config.chunk,
            'chunks': [list(b) for b in chunk_bounds(config.runs, config.chunk, min_parts)]}


def make_runner(config: CampaignConfig):
    """Return the runner of :mod:`~auv_smc_ros.analysis.executors` that ``config`` asks for."""
    if config.uses_dask():
        return DaskRunner(config.scheduler, config.workers)
    if config.workers > 1:
        return PoolRunner(config.workers)
    return SerialRunner()


ProgressCallback = Callable[[int, int, str], None]


def run_campaign(config: CampaignConfig, progress: Optional[ProgressCallback] = None,
                 out_dir=None, resume: bool = False, runner=None) -> CampaignResult:
    """
    Run every cell of a campaign, chunk by chunk, on a runner.

    Parameters
    ----------
    config : CampaignConfig
        What to run (and, without ``runner``, where: :func:`make_runner`).
    progress : callable, optional
        ``progress(runs_done, runs_total, label)`` once at the start and after each chunk.
    out_dir : str or Path, optional
        Keep the chunks in this directory (resumable); default: in memory.
    resume : bool
        Continue the campaign in ``out_dir``: its finished chunks are not run again.
    runner : optional
        A runner of :mod:`~auv_smc_ros.analysis.executors` (not closed here).

    Returns
    -------
    CampaignResult

    Raises
    ------
    CampaignError
        An invalid option (before any run).
    auv_smc_ros.analysis.campaign_store.PlanMismatchError
        ``resume`` of a directory holding another campaign.
    auv_smc_ros.core.errors.RunError
        The runner or the store failed (the chunks written are kept).

    """
    cells = config.cells()
    store = MemoryStore() if out_dir is None else DirectoryStore(out_dir)
    own_runner = runner is None
    start = time.perf_counter()
    if own_runner:
        runner = make_runner(config)
    try:
        plan = campaign_plan(config, cells, getattr(runner, 'workers', config.workers))
        done = store.start(plan, resume=resume)
        bounds = [tuple(b) for b in store.plan['chunks']]
        keys = [(c, k) for c in range(len(cells)) for k in range(len(bounds))]
        done &= set(keys)
        resumed = len(done)
        total = config.runs * len(cells)
        finished = sum(bounds[k][1] - bounds[k][0] for _, k in done)
        compute = dict.fromkeys(range(len(cells)), 0.0)
        if progress is not None:
            progress(finished, total, '')
        seeds = config.seeds
        tasks = [((plan['fingerprint'], c, k),
                  ChunkTask(cells[c].scenario, tuple(seeds[bounds[k][0]:bounds[k][1]]),
                            config.seed, config.kernel))
                 for c, k in keys if (c, k) not in done]
        for (_, c, k), (table, seconds) in runner.run(run_chunk, tasks):
            if store.put((c, k), table):
                finished += len(table)
                compute[c] += seconds
                if progress is not None:
                    progress(finished, total, cells[c].label)
    finally:
        if own_runner:
            runner.close()
    results = []
    for c, cell in enumerate(cells):
        chunk_keys = tuple((c, k) for k in range(len(bounds)))
        summary = summarize_table(concat_tables(store.get(key) for key in chunk_keys))
        results.append(CaseResult(cell.labels['mission'], cell.labels['case'],
                                  range(config.seed, config.seed + config.runs),
                                  compute[c], summary, dict(cell.labels), chunk_keys, store))
    return CampaignResult(config, tuple(results), time.perf_counter() - start,
                          getattr(runner, 'description', 'this process'), resumed)


__all__ = ['campaign_plan', 'campaign_settings', 'chattering_ratios', 'chunk_bounds',
           'ChunkTask', 'make_runner', 'ProgressCallback', 'run_campaign', 'run_chunk',
           'run_scenarios']
