"""
What a robustness campaign gives: the runs of each cell and their summary.

A :class:`CaseResult` is one cell's runs (kept chunk by chunk in the campaign's store,
:mod:`auv_smc_ros.analysis.campaign_store`) and their summary: the success rate and the median
and worst (largest) of :data:`SUMMARY_METRICS` (:func:`summarize`, :func:`summarize_table`),
with the cross-track, navigation and plant mismatch figures when the runs have them; a
:class:`CampaignResult` is every cell with the campaign's settings. :func:`json_clean` writes
non-finite numbers as null, as the plan and the report store them.
"""

from dataclasses import dataclass
import math
from typing import List, Mapping, Sequence, Tuple

from auv_smc_ros.analysis.campaign_cells import CampaignConfig
from auv_smc_ros.analysis.campaign_depth import depth_summary
from auv_smc_ros.analysis.campaign_mismatch import mismatch_summary
from auv_smc_ros.analysis.campaign_store import ChunkKey
from auv_smc_ros.analysis.current_sweep import cross_track_summary_flat
from auv_smc_ros.analysis.run_table import concat_tables, RATIOS, RunTable
import numpy as np

#: Metrics summarised by median and worst (largest), with their units.
SUMMARY_METRICS = {'time_to_ball': 's', 'final_distance': 'm', 'tv_tau_u': 'N',
                   'tv_tau_r': 'N m', 'control_energy': 'N^2 s'}


@dataclass(frozen=True)
class CaseResult:
    """The runs of one cell (mission and disturbance case); the runs stay in the store."""

    mission: str
    case: str
    seeds: Sequence[int]        #: the uncertainty seeds, in run order
    compute_time: float         #: [s] the chunks' simulation time, added up over the workers
    summary: dict
    labels: Mapping[str, str]
    _chunks: Tuple[ChunkKey, ...]
    _store: object

    def table(self) -> RunTable:
        """Return the cell's runs in seed order (read from the store)."""
        return concat_tables(self.chunk_tables())

    def chunk_tables(self):
        """Yield the cell's runs chunk by chunk, in seed order (one chunk in memory)."""
        for key in self._chunks:
            yield self._store.get(key)

    def column(self, name: str) -> np.ndarray:
        """Return one per-run column of the cell (the chunks read one at a time)."""
        parts = [np.asarray(table[name]) for table in self.chunk_tables()]
        return np.concatenate(parts) if parts else np.array([])

    @property
    def metrics(self) -> List[dict]:
        """Return the cell's runs as metrics dicts (with their ``seed``), in seed order."""
        return self.table().metrics()


@dataclass(frozen=True)
class CampaignResult:
    """Every cell of a campaign and its settings."""

    config: CampaignConfig
    cases: Tuple[CaseResult, ...]
    wall_time: float           #: [s] of the whole campaign (this session)
    runner: str = 'this process'
    resumed_chunks: int = 0    #: chunks found done in the output directory


def _as_float(value) -> float:
    return math.inf if value is None else float(value)


def _summary_of(reached: np.ndarray, values: Mapping[str, np.ndarray]) -> dict:
    count = int(reached.size)
    hits = int(np.count_nonzero(reached))
    out = {'runs': count, 'reached': hits,
           'success_rate': hits / count if count else math.nan,
           'never_in_ball': int(np.count_nonzero(np.isinf(values['time_to_ball'])))}
    for name in SUMMARY_METRICS:
        column = values[name]
        out[name] = {'median': float(np.median(column)) if count else math.nan,
                     'worst': float(np.max(column)) if count else math.nan}
    return out


def summarize(metrics: Sequence[dict]) -> dict:
    """
    Summarise per-run metrics.

    Parameters
    ----------
    metrics : sequence of dict
        Per-run metrics of :func:`~auv_smc_ros.core.simulation.metrics.compute_metrics`.

    Returns
    -------
    dict
        ``runs``, ``reached`` (count), ``success_rate`` (fraction), ``never_in_ball`` (count)
        and for each of :data:`SUMMARY_METRICS` a mapping ``{'median': ..., 'worst': ...}``
        (worst = largest; a missing time to ball counts as +inf).

    """
    reached = np.array([bool(m['reached']) for m in metrics], dtype=bool)
    return _summary_of(reached, {name: np.array([_as_float(m[name]) for m in metrics])
                                 for name in SUMMARY_METRICS})


def summarize_table(table: RunTable) -> dict:
    """
    :func:`summarize` of a :class:`~auv_smc_ros.analysis.run_table.RunTable` (same numbers).

    Plus the cross-track figures of :func:`~auv_smc_ros.analysis.current_sweep.
    cross_track_summary_flat` when the runs have legs, the navigation figures and the plant
    mismatch figures (:func:`~auv_smc_ros.analysis.campaign_mismatch.mismatch_summary`) and on
    the 6-DOF plant the depth figures (:func:`~auv_smc_ros.analysis.campaign_depth.
    depth_summary`).
    """
    values = {name: np.array(table[name], dtype=float) for name in SUMMARY_METRICS}
    values['time_to_ball'] = np.where(np.isnan(values['time_to_ball']), math.inf,
                                      values['time_to_ball'])
    summary = _summary_of(np.asarray(table['reached']), values)
    summary.update(cross_track_summary_flat(table['cross_track_max'],
                                            table['cross_track_max_counts']))
    summary.update(navigation_summary(table))
    summary.update(mismatch_summary(table))
    summary.update(depth_summary(table))
    return summary


#: The navigation figures of a cell: the issue-15 hold test is >= 90 % of the last 30 s.
HOLD_TARGET = 0.9


def navigation_summary(table: RunTable) -> dict:
    """
    Return the navigation figures of a cell's runs (empty without chattering ratios).

    ``held`` (count: final true distance within eps_n + 0.5 m), ``holding`` (count: also
    within it for >= :data:`HOLD_TARGET` of the last 30 s), ``visited`` (count: the true
    position entered every intermediate ball), ``reached_held`` (count: visited, none missed,
    not failed, and held), and for each of
    :data:`~auv_smc_ros.analysis.run_table.RATIOS` ``{'median', 'worst'}``.
    """
    ratios = {name: np.asarray(table[name], dtype=float) for name in RATIOS}
    if not len(table) or np.all(np.isnan(ratios['tv_ratio_u'])):
        return {}
    held = np.asarray(table['held'], dtype=bool)
    out = {'held': int(held.sum()),
           'holding': int(np.count_nonzero(held & (np.asarray(table['hold_fraction'])
                                                   >= HOLD_TARGET))),
           'visited': int(np.count_nonzero(table['visited'])),
           'reached_held': int(np.count_nonzero(table['reached_held']))}
    for name, values in ratios.items():
        out[name] = {'median': float(np.nanmedian(values)), 'worst': float(np.nanmax(values))}
    return out


def _json_number(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def json_clean(data):
    """Return ``data`` (nested dicts, lists, tuples) with non-finite floats as None (null)."""
    if isinstance(data, dict):
        return {k: json_clean(v) for k, v in data.items()}
    if isinstance(data, (list, tuple)):
        return [json_clean(v) for v in data]
    return _json_number(data)


__all__ = ['CampaignResult', 'CaseResult', 'HOLD_TARGET', 'json_clean', 'navigation_summary',
           'summarize', 'summarize_table', 'SUMMARY_METRICS']
