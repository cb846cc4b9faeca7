"""
Per-run campaign results as columns: one numpy array per metric, one entry per run.

A chunk of a campaign comes back from a worker as a :class:`RunTable` (compact to send and to
keep: about 120 bytes a run), is stored as one ``.npz`` file (:func:`table_to_bytes`, numpy's own
format, no pickle), and the campaign's ``runs.parquet`` is written from the tables
(:func:`write_parquet`, with pyarrow when it is installed). A missing time (the final ball never
entered, the DP law never engaged) is NaN here and null in Parquet.

Columns (units): ``seed``; ``reached``, ``goal_failed`` (bool); ``time_to_ball``,
``dp_engaged_time``, ``goal_failed_time`` [s]; ``final_distance`` [m]; ``final_speed`` [m/s];
``max_abs_tau_u``, ``tv_tau_u`` [N]; ``max_abs_tau_r``, ``tv_tau_r`` [N m]; ``control_energy``
[N^2 s]; ``duration`` [s]; ``samples``; on a navigation solution (issue 15) ``held``,
``visited``, ``reached_held`` (bool) and ``hold_fraction``
(:func:`~auv_smc_ros.core.simulation.metrics.compute_metrics`), and the chattering ratios to the
same run on the exact state ``tv_ratio_u``, ``tv_ratio_r``, ``energy_ratio``, ``peak_ratio_u``,
``peak_ratio_r`` (NaN for a run without a navigation model); with a plant mismatch family
(issue 22) the ratios to the same run on the nominal plant ``mismatch_tv_ratio_u``,
``mismatch_tv_ratio_r``, ``mismatch_energy_ratio`` and that run's success ``nominal_reached``
(1 or 0; all NaN without a family, and in tables written before them); ``waypoint_turns``
(the most a run turned while one way-point was its target [turns]; NaN in tables written
before it); and two lists per
run, the way-point switch times [s]
(``switch_times``) and the indices of the way-points given up (``missed_waypoints``), and the
largest cross-track error of each leg [m] (``cross_track_max``, NaN for a leg not flown), each
kept flat with one count per run (``switch_times_counts``, ...), a list column in Parquet.
"""

import io
from typing import Dict, Iterable, List, Mapping, Optional, Sequence
import zipfile

from auv_smc_ros.core.errors import ConfigError
import numpy as np

#: Float columns whose value may be missing (NaN here, None in a metrics dict, null in Parquet).
OPTIONAL_TIMES = ('time_to_ball', 'dp_engaged_time', 'goal_failed_time')
#: The chattering of a run on a navigation solution over the same run on the exact state
#: (issue 15); NaN (None in a metrics dict) for a run without a navigation model.
RATIOS = ('tv_ratio_u', 'tv_ratio_r', 'energy_ratio', 'peak_ratio_u', 'peak_ratio_r')
#: A run of a plant mismatch family against the same run (seed, design) on the nominal plant:
#: chattering and energy ratios and the nominal run's success (1.0 / 0.0); NaN (None in a
#: metrics dict) without a family, and when a table written before them is read.
MISMATCH = ('mismatch_tv_ratio_u', 'mismatch_tv_ratio_r', 'mismatch_energy_ratio',
            'nominal_reached')
#: The depth figures of a 6-DOF run (issue 21, :mod:`~auv_smc_ros.core.simulation.sixdof_metrics`):
#: depth error RMS on level legs [m], overshoot at level-off [m], largest |pitch| and |roll|
#: [deg], the share of instants the pitch moment (stern planes) saturated, the least depth after
#: the dive [m]; NaN (absent from a metrics dict) on the 3-DOF plant or when not defined (no
#: level leg, no level-off), and in tables written before them.
DEPTH = ('depth_rms_level', 'level_off_overshoot', 'max_abs_pitch_deg', 'max_abs_roll_deg',
         'pitch_saturated_fraction', 'shallowest_after_dive')
#: Float columns a table written before them lacks (NaN there, absent from its metrics dicts):
#: the most a run turned while one way-point was its target [turns] (issue 22).
LATER = ('waypoint_turns',)
#: Float columns, always present.
FLOATS = ('final_distance', 'final_speed', 'max_abs_tau_u', 'max_abs_tau_r', 'tv_tau_u',
          'tv_tau_r', 'control_energy', 'duration', 'hold_fraction')
#: Boolean columns.
FLAGS = ('reached', 'goal_failed', 'held', 'visited', 'reached_held')
#: List columns (a variable number of values per run) and their element types.
LISTS = {'switch_times': np.float64, 'missed_waypoints': np.int64,
         'cross_track_max': np.float64}
#: Per-run columns in file order.
RUN_COLUMNS = (('seed',) + FLAGS + OPTIONAL_TIMES + FLOATS + RATIOS + MISMATCH + DEPTH
               + LATER + ('samples',) + tuple(LISTS))
_DTYPES = dict({'seed': np.int64, 'samples': np.int64},
               **{name: np.bool_ for name in FLAGS},
               **{name: np.float64 for name in OPTIONAL_TIMES + FLOATS + RATIOS + MISMATCH
                  + DEPTH + LATER},
               **LISTS,
               **{f'{name}_counts': np.int64 for name in LISTS})


class RunTable:
    """
    Columns of per-run metrics (read-only arrays of equal length, plus the flat switch times).

    Parameters
    ----------
    columns : mapping of str to array_like
        Every name of ``_DTYPES``; a list column ``NAME`` has ``NAME_counts.sum()`` entries;
        the :data:`MISMATCH` and :data:`DEPTH` columns may be absent (NaN).

    """

    def __init__(self, columns: Mapping[str, np.ndarray]) -> None:
        missing = sorted(set(_DTYPES) - set(columns) - set(MISMATCH) - set(DEPTH + LATER))
        if missing:
            raise ConfigError(f'run table: missing column(s) {", ".join(missing)}')
        runs = np.size(columns['seed'])
        self._columns: Dict[str, np.ndarray] = {}
        for name, dtype in _DTYPES.items():
            value = columns[name] if name in columns else np.full(runs, np.nan)
            array = np.array(value, dtype=dtype).reshape(-1)
            array.setflags(write=False)
            self._columns[name] = array
        count = self._columns['seed'].size
        for name, array in self._columns.items():
            if name not in LISTS and array.size != count:
                raise ConfigError(f'run table: column {name} has {array.size} entries for '
                                  f'{count} runs')
        for name in LISTS:
            counts = self._columns[f'{name}_counts']
            if np.any(counts < 0) or counts.sum() != self._columns[name].size:
                raise ConfigError(f'run table: {name}_counts do not add up to the {name}')

    def __len__(self) -> int:
        """Return the number of runs."""
        return int(self._columns['seed'].size)

    def __getitem__(self, name: str) -> np.ndarray:
        """Return one column (read-only)."""
        return self._columns[name]

    def __eq__(self, other) -> bool:
        """Tell whether two tables hold the same numbers bit for bit (NaN equal to NaN)."""
        if not isinstance(other, RunTable):
            return NotImplemented
        return all(a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
                   for a, b in ((self[n], other[n]) for n in _DTYPES))

    @property
    def columns(self) -> Dict[str, np.ndarray]:
        """Return every column by name (the list columns flat, with their ``_counts``)."""
        return dict(self._columns)

    def lists(self, name: str) -> List[np.ndarray]:
        """Return each run's values of the list column ``name``."""
        ends = np.cumsum(self[f'{name}_counts'])
        return np.split(self[name], ends[:-1]) if len(self) else []

    def metrics(self) -> List[dict]:
        """
        Return the runs as the metrics dicts of :func:`~auv_smc_ros.core.simulation.metrics`.

        With the :data:`MISMATCH` figures of a run of a plant mismatch family (absent
        otherwise).
        """
        out = []
        lists = {name: self.lists(name) for name in LISTS}
        for i in range(len(self)):
            row = {'seed': int(self['seed'][i]), 'samples': int(self['samples'][i])}
            row.update({name: bool(self[name][i]) for name in FLAGS})
            row.update({name: values[i].tolist() for name, values in lists.items()})
            row['cross_track_max'] = [None if v != v else v for v in row['cross_track_max']]
            for name in OPTIONAL_TIMES + RATIOS:
                value = float(self[name][i])
                row[name] = None if np.isnan(value) else value
            row.update({name: float(self[name][i]) for name in MISMATCH + DEPTH + LATER
                        if not np.isnan(self[name][i])})   # a family's, a 6-DOF run's
            for name in FLOATS:
                row[name] = float(self[name][i])
            out.append(row)
        return out


def table_from_metrics(seeds: Sequence[int], metrics: Sequence[Mapping]) -> RunTable:
    """Return the table of runs ``seeds`` with their metrics dicts (same order)."""
    if len(seeds) != len(metrics):
        raise ConfigError(f'run table: {len(seeds)} seeds for {len(metrics)} runs')
    columns = {'seed': list(seeds), 'samples': [int(m['samples']) for m in metrics]}
    for name in FLAGS:
        columns[name] = [bool(m[name]) for m in metrics]
    for name in LISTS:
        values = [m.get(name) or [] for m in metrics]
        columns[f'{name}_counts'] = [len(v) for v in values]
        columns[name] = [np.nan if x is None else x for v in values for x in v]
    for name in OPTIONAL_TIMES:
        columns[name] = [np.nan if m[name] is None else float(m[name]) for m in metrics]
    for name in RATIOS + MISMATCH + DEPTH + LATER:
        columns[name] = [np.nan if m.get(name) is None else float(m[name]) for m in metrics]
    for name in FLOATS:
        columns[name] = [float(m[name]) for m in metrics]
    return RunTable(columns)


def concat_tables(tables: Iterable[RunTable]) -> RunTable:
    """Return the runs of ``tables`` one after the other."""
    tables = list(tables)
    if not tables:
        return RunTable({name: [] for name in _DTYPES})
    return RunTable({name: np.concatenate([t[name] for t in tables]) for name in _DTYPES})


def table_to_bytes(table: RunTable) -> bytes:
    """Return the table as an uncompressed ``.npz`` file (no pickled objects)."""
    buffer = io.BytesIO()
    np.savez(buffer, **table.columns)
    return buffer.getvalue()


def table_from_bytes(data: bytes, source: str = '<chunk>') -> RunTable:
    """
    Read a table written by :func:`table_to_bytes`.

    Raises
    ------
    ConfigError
        If the data is not such a file (truncated, another format, a column missing).

    """
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as npz:
            return RunTable({name: npz[name] for name in npz.files})
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as err:
        raise ConfigError(f'{source}: not a run table: {err}') from None


def parquet_available() -> bool:
    """Tell whether pyarrow (the ``campaign`` extra) is installed."""
    try:
        import pyarrow  # noqa: F401
        import pyarrow.parquet  # noqa: F401
    except ImportError:
        return False
    return True


def arrow_table(table: RunTable, labels: Optional[Mapping[str, str]] = None):
    """
    Return the runs as a ``pyarrow.Table``: the label columns first, then :data:`RUN_COLUMNS`.

    Parameters
    ----------
    table : RunTable
        The runs.
    labels : mapping of str to str, optional
        Columns with one value for every run (e.g. ``mission`` and ``case``).

    """
    import pyarrow as pa
    count = len(table)
    arrays, names = [], []
    for name, value in (labels or {}).items():
        arrays.append(pa.array([value] * count, type=pa.string()).dictionary_encode())
        names.append(name)
    for name in RUN_COLUMNS:
        if name in LISTS:
            offsets = np.concatenate([[0], np.cumsum(table[f'{name}_counts'])]).astype(np.int32)
            arrays.append(pa.ListArray.from_arrays(pa.array(offsets), pa.array(table[name])))
        elif name in OPTIONAL_TIMES + RATIOS + MISMATCH + LATER:
            values = table[name]
            arrays.append(pa.array(values, mask=np.isnan(values)))
        else:
            arrays.append(pa.array(table[name]))
        names.append(name)
    return pa.Table.from_arrays(arrays, names=names)


class ParquetWriter:
    """``runs.parquet``, written one block of runs (a row group) at a time."""

    def __init__(self, path, label_names: Sequence[str]) -> None:
        import pyarrow.parquet as pq
        self.path = path
        self._schema = arrow_table(concat_tables([]), {n: '' for n in label_names}).schema
        self._writer = pq.ParquetWriter(str(path), self._schema)

    def write(self, table: RunTable, labels: Mapping[str, str]) -> None:
        """Append the runs of ``table`` with their label columns."""
        self._writer.write_table(arrow_table(table, labels).cast(self._schema))

    def close(self) -> None:
        """Finish the file (its footer)."""
        self._writer.close()


def csv_rows(table: RunTable, prefix: str) -> Iterable[str]:
    """Return the lines of ``runs.csv`` for a table, each starting with ``prefix``."""
    columns = ('reached', 'time_to_ball', 'final_distance', 'final_speed', 'tv_tau_u',
               'tv_tau_r', 'control_energy', 'max_abs_tau_u', 'max_abs_tau_r',
               'dp_engaged_time', 'held', 'hold_fraction') + RATIOS \
        + ('visited', 'reached_held') + MISMATCH + LATER
    legs = table.lists('cross_track_max')   # the largest of a run's legs: cross_track
    for i in range(len(table)):
        values = []
        for name in columns:
            value = table[name][i]
            if name in FLAGS:
                values.append(str(int(value)))
            else:
                values.append('' if np.isnan(value) else repr(float(value)))
        finite = legs[i][np.isfinite(legs[i])]
        values.append(repr(float(finite.max())) if finite.size else '')
        yield f'{prefix}{int(table["seed"][i])},' + ','.join(values)


#: The header of ``runs.csv`` after the label columns.
CSV_HEADER = ('seed,reached,time_to_ball,final_distance,final_speed,tv_tau_u,tv_tau_r,'
              'control_energy,max_abs_tau_u,max_abs_tau_r,dp_engaged_time,held,hold_fraction,'
              + ','.join(RATIOS) + ',visited,reached_held,' + ','.join(MISMATCH + LATER)
              + ',cross_track')

__all__ = ['arrow_table', 'concat_tables', 'CSV_HEADER', 'csv_rows', 'DEPTH', 'FLAGS', 'FLOATS',
           'LATER', 'LISTS', 'MISMATCH', 'OPTIONAL_TIMES', 'parquet_available', 'ParquetWriter',
           'RATIOS', 'RUN_COLUMNS', 'RunTable', 'table_from_bytes', 'table_from_metrics',
           'table_to_bytes']
