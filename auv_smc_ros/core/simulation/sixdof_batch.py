"""
The 6-DOF closed loop of :mod:`~auv_smc_ros.core.simulation.sixdof_loop` over N vehicles.

Every vehicle has its own true 6-DOF plant (the +-uncertainty draw of every coefficient, a
constant current) and shares the mission with its depths, the horizontal laws, the diving law,
the timing and the limits. Two backends:

* ``compiled``: the numba kernel of :mod:`~auv_smc_ros.core.simulation.sixdof_kernel` (the
  scalar sources of the plant, the laws, the depth reference and the allocator, compiled; a
  ``prange`` over the vehicles), when numba imports and the run has nothing the kernel does not
  compile (:func:`sixdof_unsupported`);
* the fallback, the single-vehicle loop
  :func:`~auv_smc_ros.core.simulation.sixdof_loop.simulate_sixdof` once per vehicle.

There is no numpy formulation of the 6-DOF batch (the 3-DOF batch's ``numpy`` kernel): the
6-DOF plant, the diving law, the depth reference and the allocator exist as scalar functions
only (one source, compiled for the batch), and a broadcast copy of them would be a second
source of the equations to keep equal to the first; ``kernel: numpy`` runs the fallback.

Both backends give each run's whole :class:`~auv_smc_ros.core.simulation.sixdof_loop.
SixDofTrajectory` (the kernel writes every sample), and the metrics are those of the single
run (:func:`~auv_smc_ros.core.simulation.depth_trajectory.run_metrics`). The kernel runs the
vehicles in groups whose samples fit in :data:`RECORD_BUDGET` bytes, so memory does not grow
with N.
"""

from dataclasses import replace
import math
from typing import Callable, Iterator, List, Optional, Sequence, Tuple

from auv_smc_ros.core.control.command import ActuatorLimits
from auv_smc_ros.core.control.config import ControllerConfig, ControllerType
from auv_smc_ros.core.control.current_observer import clip_speed, CurrentTracker
from auv_smc_ros.core.control.current_observer_scalar import observer_parameters
from auv_smc_ros.core.control.diving import DivingGains
from auv_smc_ros.core.control.diving_scalar import gain_parameters
from auv_smc_ros.core.errors import ConfigError, RunError
from auv_smc_ros.core.guidance.failure import FailureAction
from auv_smc_ros.core.guidance.sigma_rule import event_capacity, rule_parameters
from auv_smc_ros.core.guidance.supervisor import EVENT_KINDS
from auv_smc_ros.core.guidance.waypoints import BALL_TOLERANCE, WaypointEvent
from auv_smc_ros.core.model.currents import ConstantCurrent
from auv_smc_ros.core.model.sixdof import SixDofPlant, STATE_SIZE
from auv_smc_ros.core.model.sixdof_scalar import ACTUATOR_COUNT
from auv_smc_ros.core.model.sixdof_vehicle import SixDofVehicle
from auv_smc_ros.core.simulation.batch_numpy import command_bounds
from auv_smc_ros.core.simulation.compiled import available as compiled_available, Kernel
from auv_smc_ros.core.simulation.depth_trajectory import depth_trajectory, run_metrics
from auv_smc_ros.core.simulation.simulate import substeps
from auv_smc_ros.core.simulation.sixdof_kernel import (C_ACTUATORS, C_AUX, C_INTS, C_STATE,
                                                       C_TAU, EVENT_RECORD, INPUT_NONE,
                                                       INPUT_OBSERVER, INPUT_TRUTH,
                                                       RECORD_COLUMNS, run_kernel, T_DIVERGED,
                                                       T_EVENTS)
from auv_smc_ros.core.simulation.sixdof_loop import (DepthMission, simulate_sixdof,
                                                     SixDofTrajectory)
import numpy as np

#: Largest memory the kernel's samples of one group of vehicles take [bytes].
RECORD_BUDGET = 128 * 2 ** 20


def sixdof_unsupported(controller: ControllerConfig, plants: Sequence[SixDofPlant],
                       current_input: bool) -> Optional[str]:
    """Return why the compiled kernel cannot fly these runs (the feature it lacks), or None."""
    checks = (
        (controller.controller_type is not ControllerType.SMC, 'the ILOS baseline'),
        (any(p.current is not None and not isinstance(p.current, ConstantCurrent)
             for p in plants), 'a time-varying (Gauss-Markov) current'))
    for failed, feature in checks:
        if failed:
            return feature
    return None


def _truth_input(plant: SixDofPlant) -> Callable[[float], Tuple[float, float]]:
    """Return the laws' current input of ``input: truth`` (Scenario.current_input's)."""
    current = plant.current
    if current is None:
        return lambda t: (0.0, 0.0)
    return lambda t: current.velocity(t)[:2]


def _constant(plant: SixDofPlant) -> Tuple[float, float]:
    if plant.current is None:
        return 0.0, 0.0
    return float(plant.current.v_north), float(plant.current.v_east)


class SixDofBatch:
    """
    The runs of one 6-DOF batch (the arguments of :func:`simulate_sixdof`, N plants).

    ``current_input``: each vehicle's laws take its true current (``input: truth``), else the
    horizontal laws the controller's own estimate (its current observer, or none) and the
    diving law none; ``nominal``: the diving law's model (None: each vehicle's own, as in
    :func:`simulate_sixdof`).
    """

    def __init__(self, mission: DepthMission, controller: ControllerConfig,
                 diving: DivingGains, plants: Sequence[SixDofPlant], initial_state,
                 duration: float, control_period: float,
                 integration_step: Optional[float] = None,
                 limits: Optional[ActuatorLimits] = None,
                 nominal: Optional[SixDofVehicle] = None, current_input: bool = False,
                 declared_current: Optional[Tuple[float, float]] = None) -> None:
        self.plants = list(plants)
        if not self.plants:
            raise ConfigError('a batch needs at least one vehicle')
        if len({p.actuators is None for p in self.plants}) != 1:
            raise ConfigError('the vehicles of a 6-DOF batch must all have REMUS actuators or '
                              'none')
        self.mission, self.controller, self.diving = mission, controller, diving
        self.initial = np.array(np.broadcast_to(np.asarray(initial_state, dtype=float),
                                                (len(self.plants), STATE_SIZE)))
        if not np.all(np.isfinite(self.initial)):
            raise ConfigError('initial_state must be finite')
        self.duration, self.control_period = float(duration), float(control_period)
        self.integration_step = integration_step
        self.n_sub = substeps(control_period, control_period if integration_step is None
                              else integration_step)
        self.rows = int(round(duration / control_period)) + 1
        self.limits, self.nominal = limits, nominal
        self.current_input, self.declared = bool(current_input), declared_current

    def single(self, i: int) -> SixDofTrajectory:
        """Return run ``i`` flown by :func:`simulate_sixdof` (the fallback backend)."""
        plant = self.plants[i]
        return simulate_sixdof(self.mission, self.controller, self.diving, plant,
                               self.initial[i], self.duration, self.control_period,
                               self.integration_step, limits=self.limits,
                               nominal=self.nominal,
                               current_input=_truth_input(plant) if self.current_input
                               else None, declared_current=self.declared)

    def _arguments(self, members: Sequence[int], record, events, status) -> tuple:
        """Return the kernel's arguments for the vehicles ``members``."""
        controller, mission = self.controller, self.mission
        station = mission.station
        final = controller if not station.loiters else replace(controller, dp=replace(
            controller.dp, steerage_speed=max(controller.dp.steerage_speed, station.speed)))
        loiter = replace(controller, waypoint=replace(controller.waypoint, u_d=station.speed))
        plants = [self.plants[i] for i in members]
        vehicles = np.array([p.vehicle.coefficients for p in plants], dtype=float)
        nominals = vehicles.copy() if self.nominal is None else np.tile(
            np.asarray(self.nominal.coefficients, dtype=float), (len(plants), 1))
        acts = np.array([p.actuators.coefficients if p.actuators is not None
                         else (0.0,) * ACTUATOR_COUNT for p in plants], dtype=float)
        plant_current = np.array([_constant(p) for p in plants], dtype=float).reshape(-1, 2)
        law_current = np.zeros_like(plant_current)
        if self.current_input:
            top = controller.current.max_speed
            law_current = np.array([clip_speed(vn, ve, top) for vn, ve in plant_current],
                                   dtype=float).reshape(-1, 2)
        points = np.asarray(mission.mission.waypoints, dtype=float)
        declared = (0.0, 0.0) if self.declared is None else \
            (float(self.declared[0]), float(self.declared[1]))
        radius = float(mission.mission.final_radius)
        law_input = INPUT_TRUTH if self.current_input else \
            INPUT_OBSERVER if CurrentTracker(controller).enabled else INPUT_NONE
        return (vehicles, np.ascontiguousarray(self.initial[list(members)]), nominals, acts,
                controller.law_parameters, final.law_parameters, loiter.law_parameters,
                gain_parameters(self.diving),
                (float(mission.glide.max_slope), float(mission.glide.blend)),
                (1.0 if station.loiters else 0.0, float(station.radius),
                 float(station.aim_distance), 1.0 if station.clockwise else 0.0),
                np.ascontiguousarray(points[:, 0]), np.ascontiguousarray(points[:, 1]),
                np.array(mission.depths, dtype=float), rule_parameters(mission.mission), radius,
                radius + BALL_TOLERANCE,
                tuple(float(b) for b in command_bounds(controller, self.limits)),
                self.rows - 1, self.control_period, int(self.n_sub), plant_current,
                law_current, law_input, observer_parameters(controller),
                mission.mission.on_failure is FailureAction.SURFACE, declared,
                plants[0].actuators is not None,
                record, events, status)

    def group_size(self) -> int:
        """Return how many vehicles one kernel call flies (:data:`RECORD_BUDGET`)."""
        per_vehicle = self.rows * RECORD_COLUMNS * 8
        return max(1, min(len(self.plants), RECORD_BUDGET // per_vehicle))

    def compiled(self, threads: Optional[int] = None,
                 interpreted: bool = False) -> Iterator[SixDofTrajectory]:
        """Yield every run's trajectory from the kernel, in order (group by group)."""
        size = self.group_size()
        capacity = 16 + 8 * event_capacity(self.mission.mission.n)
        for first in range(0, len(self.plants), size):
            members = list(range(first, min(first + size, len(self.plants))))
            record = np.full((len(members), self.rows, RECORD_COLUMNS), np.nan)
            events = np.zeros((len(members), capacity, EVENT_RECORD))
            status = np.zeros((len(members), 2))
            run_kernel(self._arguments(members, record, events, status), threads, interpreted)
            for g, i in enumerate(members):
                yield self._trajectory(i, record[g], events[g], status[g])

    def _trajectory(self, i: int, rec: np.ndarray, events: np.ndarray,
                    status: np.ndarray) -> SixDofTrajectory:
        """Return run ``i``'s trajectory from its kernel record (RunError if it diverged)."""
        if not math.isnan(status[T_DIVERGED]):
            raise RunError(f'the 6-DOF integration diverged at t = {status[T_DIVERGED]:g} s '
                           f'(vehicle {i} of the batch)')
        count = int(status[T_EVENTS])
        if count > events.shape[0]:
            raise RunError(f'vehicle {i} of the batch had {count} way-point events, more than '
                           f'the kernel keeps ({events.shape[0]})')
        found = tuple(WaypointEvent(float(e[3]), int(e[1]), EVENT_KINDS[int(e[0])], float(e[2]))
                      for e in events[:count])
        ints = rec[:, C_INTS:C_INTS + 4].astype(np.int64)
        aux = rec[:, C_AUX:C_AUX + 9]
        actuators = None if self.plants[i].actuators is None else \
            rec[:, C_ACTUATORS:C_ACTUATORS + 12].copy()
        start = (float(self.initial[i, 0]), float(self.initial[i, 1]), float(self.initial[i, 2]))
        return SixDofTrajectory(
            np.arange(self.rows) * self.control_period, rec[:, C_STATE:C_STATE + 12].copy(),
            rec[:, C_TAU:C_TAU + 3].copy(), ints[:, 0].copy(), ints[:, 1].copy(),
            ints[:, 2].copy(), aux[:, 0].copy(), aux[:, 1].copy(), aux[:, 2].copy(),
            aux[:, 3].copy(), aux[:, 4].copy(), self.mission, start, self.control_period,
            found, aux[:, 5:9].copy(), ints[:, 3].copy(), actuators,
            float(self.diving.max_moment))

    def backend(self, kernel=None) -> str:
        """Return ``compiled`` or ``fallback``: what :meth:`trajectories` runs for ``kernel``."""
        chosen = Kernel.parse(kernel)
        if chosen is Kernel.NUMPY or (chosen is Kernel.AUTO and not compiled_available()):
            return 'fallback'
        if chosen is Kernel.COMPILED and not compiled_available():
            raise ConfigError('kernel compiled needs numba (pip install numba, or the package '
                              'extra auv_smc_ros[compiled]); kernel auto or numpy runs '
                              'without it')
        why = sixdof_unsupported(self.controller, self.plants, self.current_input)
        return 'fallback' if why is not None else 'compiled'

    def trajectories(self, kernel=None,
                     threads: Optional[int] = None) -> Iterator[SixDofTrajectory]:
        """Yield every run's trajectory, in order, from the backend of :meth:`backend`."""
        if self.backend(kernel) == 'compiled':
            yield from self.compiled(threads)
        else:
            for i in range(len(self.plants)):
                yield self.single(i)

    def metrics(self, kernel=None, threads: Optional[int] = None) -> List[dict]:
        """Return the metrics of every run (those ``simulate`` writes for a 6-DOF run)."""
        return [run_metrics(depth_trajectory(run))
                for run in self.trajectories(kernel, threads)]


__all__ = ['RECORD_BUDGET', 'sixdof_unsupported', 'SixDofBatch']
