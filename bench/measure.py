"""
What every benchmark item shares: the sizes, the table's rows, timed calls, a JSON subprocess.

The items (``law.py``, ``batch.py``, ``scale.py``, ``sixdof.py``, ``lockstep.py``,
``realtime.py``, ``allocator.py``, ``load.py``, ``recorder.py``, ``realtime_load.py``) return
their rows as :class:`Figure` and read how much work to do from :class:`Sizes`; ``bench.py``
runs them and prints the table.
"""

from dataclasses import dataclass, fields
import json
import math
import os
from pathlib import Path
import subprocess
import sys
import time
from typing import Callable, Dict, Optional, Sequence

import numpy as np

#: A 100 Hz control period [s].
PERIOD_100HZ = 0.01
#: The bench/ directory: a subprocess puts it on its path to import an item's worker.
BENCH_DIR = Path(__file__).resolve().parent


@dataclass(frozen=True)
class Sizes:
    """How much work each item does (the full run, :meth:`quick`, or tiny sizes in tests)."""

    law_calls: int = 20000
    current_vehicles: int = 500            #: batch of the current item (ros_waypoints, 100 Hz)
    current_seconds: float = 20.0          #: its simulated time [s]
    offline_seconds: float = 20.0          #: sim time of the 1 ms offline loop [s]
    batch_sizes: tuple = (1, 100, 1000, 10000)
    batch_vehicle_steps: int = 3_000_000   #: work per batch size, within the step limits below
    batch_min_steps: int = 200
    batch_max_steps: int = 20000
    campaign_runs: int = 500
    campaign_seconds: Optional[float] = None   #: None: the mission's 100 s
    campaign_workers: int = 2
    scale_n: int = 1000                    #: vehicles of the compiled-reference comparison
    scale_steps: int = 3000                #: its control steps (1 ms)
    scale_rounds: int = 3                  #: alternating rounds of kernel vs reference
    scale_campaign_runs: int = 2000        #: runs of the 1- vs 2-worker campaign
    scale_campaign_seconds: float = 20.0   #: its simulated time [s] (one chunk per worker)
    scale_memory_runs: tuple = (2000, 20000)   #: campaign sizes of the memory comparison
    scale_memory_seconds: float = 0.05     #: their simulated time [s]
    lockstep_seconds: float = 20.0
    lockstep_repeats: int = 3
    executors: tuple = ('events', 'single')
    round_trips: int = 5000
    realtime_seconds: float = 60.0
    allocator_realtime_seconds: float = 20.0   #: each real-time run of the ``allocator`` item
    idle_calls: int = 300
    load_vehicles: tuple = (1, 5, 10, 15, 25, 50)   #: fleet sizes of the ``load`` item
    load_seconds: float = 10.0             #: wall time each fleet runs (after a 1 s warm-up)
    recorder_messages: int = 100000
    recorder_live_messages: int = 20000
    recorder_burst: int = 50
    realtime_load_goals: int = 20          #: NavigateToPose goals per real-time factor
    realtime_load_stops: int = 50          #: SIGTERM stops in all (split over the factors)
    realtime_load_factors: tuple = (1.0, 2.0)
    realtime_load_hogs: int = 2            #: busy-loop processes beside the stack
    sixdof_n: int = 64                     #: vehicles of the 6-DOF compiled batch
    sixdof_seconds: float = 60.0           #: its simulated time of each mission [s]
    sixdof_fallback_n: int = 2             #: vehicles of the 6-DOF fallback (single loops)
    sixdof_fallback_seconds: float = 20.0  #: its simulated time [s]
    sixdof_planar_n: int = 1000            #: vehicles of the 3-DOF batch beside them
    sixdof_planar_steps: int = 1000        #: its control steps (1 ms)
    sixdof_rounds: int = 3                 #: alternating rounds (the best of each)

    @classmethod
    def quick(cls) -> 'Sizes':
        """Return the sizes of ``--quick`` (about a minute)."""
        return cls(law_calls=5000, current_vehicles=200, current_seconds=5.0,
                   offline_seconds=5.0, batch_vehicle_steps=600_000,
                   batch_min_steps=50, batch_max_steps=3000, campaign_seconds=10.0,
                   scale_steps=1000, scale_rounds=1, scale_campaign_runs=2000,
                   scale_campaign_seconds=2.0,
                   scale_memory_runs=(1000, 5000),
                   lockstep_seconds=10.0, lockstep_repeats=1,
                   round_trips=2000, realtime_seconds=10.0, allocator_realtime_seconds=5.0,
                   load_vehicles=(1, 5, 10, 20),
                   load_seconds=5.0, recorder_messages=20000,
                   recorder_live_messages=5000, realtime_load_goals=4,
                   realtime_load_stops=6, sixdof_n=16, sixdof_seconds=20.0,
                   sixdof_fallback_n=1, sixdof_fallback_seconds=5.0, sixdof_planar_n=200,
                   sixdof_rounds=1)


@dataclass
class Figure:
    """One row of the table."""

    item: str
    name: str
    value: float
    unit: str
    reference: Optional[float] = None
    reference_name: str = ''
    target: str = ''
    met: Optional[bool] = None
    note: str = ''

    @property
    def ratio(self) -> Optional[float]:
        """Return value / reference (None without a reference)."""
        if self.reference is None or not self.reference or not math.isfinite(self.reference):
            return None
        return self.value / self.reference

    def as_dict(self) -> dict:
        """Return the row as JSON-ready data (the ratio included)."""
        data = {f.name: getattr(self, f.name) for f in fields(self)}
        data['ratio'] = self.ratio
        return data


def _percentiles(samples_s: Sequence[float]) -> Dict[str, float]:
    values = np.asarray(samples_s, dtype=float) * 1e6
    return {'median_us': float(np.median(values)), 'p99_us': float(np.percentile(values, 99)),
            'max_us': float(values.max()), 'mean_us': float(values.mean())}


def time_calls(call: Callable[[], object], count: int) -> Dict[str, float]:
    """Time ``count`` calls one by one (perf_counter_ns); return median, p99, max, mean [us]."""
    for _ in range(min(200, count)):
        call()
    clock = time.perf_counter_ns
    samples = np.empty(count)
    for i in range(count):
        start = clock()
        call()
        samples[i] = clock() - start
    return _percentiles(samples * 1e-9)


def json_subprocess(code: str, what: str, env: Optional[dict] = None) -> dict:
    """
    Run ``code`` in a fresh interpreter and return the JSON line it prints last.

    The interpreter has bench/ on its path and ``json`` and ``sys`` imported; ``env`` is added
    to this process's environment; ``what`` names the run in the error if it fails.
    """
    prefix = f'import json, sys; sys.path.insert(0, {str(BENCH_DIR)!r}); '
    done = subprocess.run([sys.executable, '-c', prefix + code], capture_output=True, text=True,
                          check=False, env=dict(os.environ, **(env or {})))
    if done.returncode != 0:
        raise RuntimeError(f'{what} failed: {done.stderr.strip()[-500:]}')
    return json.loads(done.stdout.strip().splitlines()[-1])
