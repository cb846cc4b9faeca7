"""
A 6-DOF scenario over uncertainty seeds, flown by one 6-DOF batch (core/simulation/sixdof_batch).

Run ``i`` of :func:`sixdof_seed_batch` is the single run
:func:`~auv_smc_ros.core.scenario.depth.run_sixdof` of ``scenario.with_overrides(seed=seeds[i])``:
the true vehicle drawn within the scenario's uncertainty from that seed, the scenario's current,
actuators, mission depths, glide, station keeping, diving gains, limits and current input (the
test of ``test/test_core_sixdof_batch.py`` flies both). :func:`sixdof_seed_metrics` gives each
run's metrics (the ``simulate`` metrics JSON, the depth figures included), as the campaign takes
them from the 3-DOF batch.
"""

from typing import List, Optional, Sequence

from auv_smc_ros.core.control.config import CurrentInput
from auv_smc_ros.core.scenario.depth import initial_depth, mission_depths, sixdof_plant
from auv_smc_ros.core.simulation.sixdof_batch import SixDofBatch
from auv_smc_ros.core.simulation.sixdof_loop import DepthMission


def sixdof_seed_batch(scenario, seeds: Sequence[int]) -> SixDofBatch:
    """Return the batch of a 6-DOF ``scenario`` over the uncertainty ``seeds`` (docstring)."""
    settings = scenario.depth
    plants = [sixdof_plant(scenario.with_overrides(seed=int(s))) for s in seeds]
    x, y, psi, u, v, r = scenario.initial_state
    initial = (x, y, initial_depth(scenario), 0.0, 0.0, psi, u, v, 0.0, 0.0, 0.0, r)
    mission = DepthMission(scenario.mission, mission_depths(scenario), settings.glide,
                           settings.station)
    return SixDofBatch(mission, scenario.controller, settings.diving_gains, plants, initial,
                       scenario.duration, scenario.control_period, scenario.integration_step,
                       limits=scenario.limits, nominal=settings.vehicle,
                       current_input=scenario.controller.current.input is CurrentInput.TRUTH,
                       declared_current=scenario.declared_current())


def sixdof_seed_metrics(scenario, seeds: Sequence[int], kernel=None,
                        threads: Optional[int] = None) -> List[dict]:
    """Return the metrics of every run of :func:`sixdof_seed_batch`, in seed order."""
    return sixdof_seed_batch(scenario, seeds).metrics(kernel, threads)


__all__ = ['sixdof_seed_batch', 'sixdof_seed_metrics']
