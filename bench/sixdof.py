"""
Item ``sixdof`` of the bench (issue 21): the 6-DOF batch beside the 3-DOF one, in one run.

``sixdof``
    vehicle-steps per second of the 6-DOF batch (:mod:`auv_smc_ros.core.simulation.sixdof_batch`)
    with its compiled kernel (``core/simulation/sixdof_kernel.py``, numba, one thread) and with
    its fallback, the single-vehicle loop ``simulate_sixdof`` per vehicle (there is no numpy
    formulation of the 6-DOF batch, its docstring says why), for ``ros_3d`` (ideal actuators,
    100 Hz) and ``remus_dive_survey`` (REMUS propeller, rudder and stern planes, 50 Hz), +-20 %
    on every 6-DOF coefficient; beside them the 3-DOF batch (paper_waypoints, 1 ms, +-20 %,
    case 1) compiled on one thread and in its numpy formulation. All six are measured in this
    one process in alternating rounds (the best round of each), so a load on the shared machine
    hits them alike; each kernel is compiled (or loaded from numba's cache) before the rounds.
    The 6-DOF figures take each run's trajectory as the batch returns it (every sample written),
    not the metrics computed from it. The reference of a 6-DOF figure is the 3-DOF figure of the
    same backend (compiled against compiled, fallback against numpy): the ratio says what the
    six degrees of freedom, the diving law, the allocator and the record cost per step.
"""

import time
from typing import Dict, List, Tuple

from batch import batch_worker
from measure import Figure, Sizes

#: The 6-DOF missions timed: (scenario, what its row says).
MISSIONS = (('ros_3d', 'ros_3d, ideal actuators, 100 Hz'),
            ('remus_dive_survey', 'remus_dive_survey, REMUS actuators, 50 Hz'))


def sixdof_rate(name: str, count: int, seconds: float, kernel: str) -> Dict[str, float]:
    """Time the 6-DOF batch of ``count`` vehicles over ``seconds`` of a mission."""
    from auv_smc_ros.core.scenario import load_scenario
    from auv_smc_ros.core.scenario.depth_batch import sixdof_seed_batch
    scenario = load_scenario(name).with_overrides(uncertainty=0.2, duration=float(seconds))
    batch = sixdof_seed_batch(scenario.feasibility()[0], list(range(1, count + 1)))
    steps = batch.rows - 1
    started = time.perf_counter()
    for _ in batch.trajectories(kernel, threads=1):
        pass
    wall = time.perf_counter() - started
    return {'n': count, 'steps': steps, 'wall_s': wall, 'backend': batch.backend(kernel),
            'vehicle_steps_per_s': count * steps / wall}


def _rates(sizes: Sizes) -> Dict[str, dict]:
    """Return the best of ``sizes.sixdof_rounds`` alternating rounds of each figure."""
    work = {'3dof_compiled': lambda: batch_worker(sizes.sixdof_planar_n,
                                                  sizes.sixdof_planar_steps, 'compiled', 1),
            '3dof_numpy': lambda: batch_worker(sizes.sixdof_planar_n,
                                               sizes.sixdof_planar_steps, 'numpy', 1)}
    for name, _ in MISSIONS:
        work[f'{name}_compiled'] = (lambda n=name: sixdof_rate(
            n, sizes.sixdof_n, sizes.sixdof_seconds, 'compiled'))
        work[f'{name}_fallback'] = (lambda n=name: sixdof_rate(
            n, sizes.sixdof_fallback_n, sizes.sixdof_fallback_seconds, 'numpy'))
    batch_worker(1, 1, 'compiled', 1)                       # compile or load the caches
    for name, _ in MISSIONS:
        sixdof_rate(name, 1, 0.1, 'compiled')
    best: Dict[str, dict] = {}
    for _ in range(sizes.sixdof_rounds):
        for key, run in work.items():
            result = run()
            if key not in best or result['vehicle_steps_per_s'] > \
                    best[key]['vehicle_steps_per_s']:
                best[key] = result
    return best


def bench_sixdof(sizes: Sizes) -> Tuple[List[Figure], dict]:
    """6-DOF vehicle-steps/s, compiled and fallback, beside the 3-DOF batch's."""
    best = _rates(sizes)
    planar = {kind: best[f'3dof_{kind}']['vehicle_steps_per_s'] for kind in ('compiled', 'numpy')}
    figures = [Figure('sixdof', f'3-DOF batch compiled N={sizes.sixdof_planar_n} (1 thread)',
                      planar['compiled'], 'vehicle-steps/s'),
               Figure('sixdof', f'3-DOF batch numpy N={sizes.sixdof_planar_n}',
                      planar['numpy'], 'vehicle-steps/s')]
    for name, label in MISSIONS:
        run = best[f'{name}_compiled']
        figures.append(Figure('sixdof', f'6-DOF batch compiled N={run["n"]} (1 thread), {label}',
                              run['vehicle_steps_per_s'], 'vehicle-steps/s',
                              planar['compiled'], '3-DOF batch compiled'))
        run = best[f'{name}_fallback']
        figures.append(Figure('sixdof', f'6-DOF batch fallback (simulate_sixdof per vehicle) '
                              f'N={run["n"]}, {label}', run['vehicle_steps_per_s'],
                              'vehicle-steps/s', planar['numpy'], '3-DOF batch numpy'))
    return figures, best


__all__ = ['bench_sixdof', 'MISSIONS', 'sixdof_rate']
