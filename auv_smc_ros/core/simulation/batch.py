"""
The closed loop of :mod:`~auv_smc_ros.core.simulation.simulate`, vectorised over N vehicles.

Monte Carlo.

Every vehicle has its own true parameters (e.g. one uncertainty seed each) and shares the
mission, the controller and the disturbance case. Two implementations: the compiled kernel of
:mod:`~auv_smc_ros.core.simulation.batch_kernel` (numba, the scalar laws and the sigma rule the
single-vehicle loop and the nodes run), used when numba imports and every feature of the run is
compiled, and the numpy formulation of :mod:`~auv_smc_ros.core.simulation.batch_numpy` (the laws
and the plant broadcast over the vehicle axis), the fallback; ``kernel`` chooses
(:func:`simulate_batch`).
Metrics are accumulated on line, so memory does not grow with the run length; the full samples
can be kept for small N (``record=True``).
"""

from dataclasses import fields
from typing import Optional, Sequence

from auv_smc_ros.core.control.command import ActuatorLimits
from auv_smc_ros.core.control.config import ControllerConfig, ControllerType, CurrentInput
from auv_smc_ros.core.control.current_observer import clip_speed, CurrentTracker
from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.estimation.adaptation import AdaptationConfig
from auv_smc_ros.core.estimation.navigation import NavigationConfig, uses_odometry
from auv_smc_ros.core.guidance.waypoints import BALL_TOLERANCE, Mission
from auv_smc_ros.core.model.actuators import RemusActuators
from auv_smc_ros.core.model.currents import GaussMarkovCurrent, StackedCurrents
from auv_smc_ros.core.model.vehicle import PlantParams, STATE_SIZE, VehicleParams
from auv_smc_ros.core.simulation.batch_kernel import (constant_currents, disturbance_table,
                                                      simulate_compiled)
from auv_smc_ros.core.simulation.batch_metrics import BatchResult
from auv_smc_ros.core.simulation.batch_numpy import command_bounds, NumpyBatch, RECORD_BYTES
from auv_smc_ros.core.simulation.compiled import available as compiled_available, Kernel
from auv_smc_ros.core.simulation.metrics import HOLD_MARGIN, HOLD_WINDOW
from auv_smc_ros.core.simulation.simulate import check_trajectory_memory, substeps
import numpy as np


def stack_vehicles(vehicles: Sequence[VehicleParams]) -> VehicleParams:
    """One VehicleParams whose fields are arrays of shape (N,), one entry per vehicle."""
    if not vehicles:
        raise ConfigError('a batch needs at least one vehicle')
    kind = type(vehicles[0])     # VehicleParams, or a TrueVehicle (core/model/true_plant.py)
    if any(type(v) is not kind for v in vehicles):
        raise ConfigError('the vehicles of a batch must be of one kind (one plant mismatch)')
    values = {}
    for f in fields(kind):
        column = np.array([float(getattr(v, f.name)) for v in vehicles])
        values[f.name] = column if f.name != 'length' else float(column[0])
    return kind(**values)


def simulate_batch(mission: Mission, controller: ControllerConfig,
                   vehicles: Sequence[VehicleParams], disturbance, initial_state,
                   duration: float, control_period: float,
                   integration_step: Optional[float] = None, record: bool = False,
                   limits: Optional[ActuatorLimits] = None, currents=None,
                   navigation: Optional[NavigationConfig] = None,
                   run_seeds: Optional[Sequence[int]] = None,
                   current_input: bool = False,
                   actuators: Optional[RemusActuators] = None,
                   declared_current=None, kernel=None,
                   threads: Optional[int] = None,
                   adaptation: Optional[AdaptationConfig] = None) -> BatchResult:
    """
    Run N closed loops side by side.

    Parameters
    ----------
    mission, controller
        Shared by every vehicle.
    vehicles : sequence of VehicleParams
        The true plant of each vehicle (N entries).
    disturbance : callable or None
        ``d(t, x)`` broadcasting over (N, 6).
    initial_state : array_like, shape (6,) or (N, 6)
        Initial states.
    duration, control_period, integration_step : float
        As in :func:`~auv_smc_ros.core.simulation.simulate.simulate` [s].
    record : bool
        Keep every sample (memory K * N * 9 floats).
    limits : ActuatorLimits, optional
        Actuator limits shared by every vehicle: the commands are clipped to them and to the
        default bound :func:`~auv_smc_ros.core.bounds.command_bound`, as
        :func:`~auv_smc_ros.core.simulation.simulate.simulate` clips them (the same values; the
        batch has no zero-wrench guard for a non-finite command and does not hold a state that
        leaves the bounds).
    currents : current object or sequence of them, optional
        The physical current (:mod:`auv_smc_ros.core.model.currents`): one shared by every vehicle,
        or one per vehicle (None entries: still water), each exactly as in the single run.
    navigation : NavigationConfig, optional
        The odometry's error model and timing, as in
        :func:`~auv_smc_ros.core.simulation.simulate.simulate`: the supervisor and the laws read
        the held odometry, the plant and the metrics the true state.
    run_seeds : sequence of int, optional
        Each vehicle's run seed for the navigation noise (default 0 for all).
    current_input : bool
        Give each controller its vehicle's true current (``controller.current.input:
        truth``) instead of its estimate.
    actuators : RemusActuators, optional
        Drive every plant through the REMUS propeller and rudder, the allocator inverting the
        model at each vehicle's measured velocity, as
        :func:`~auv_smc_ros.core.simulation.simulate.simulate` does (bit for bit).
    declared_current : (float, float), optional
        The current (V_north, V_east) [m/s] the allocator assumes (default: none).
    kernel : str or Kernel, optional
        ``auto`` (default; ``AUV_SMC_KERNEL`` when None): the compiled kernel of
        :mod:`~auv_smc_ros.core.simulation.batch_kernel` when numba imports and every feature of
        the run is compiled (:func:`compiled_unsupported`), else this numpy formulation;
        ``compiled``: the compiled kernel, ConfigError without numba, the numpy formulation for a
        feature it does not compile; ``numpy``: this formulation.
    threads : int, optional
        Threads of the compiled kernel (None: numba's default, every core).
    adaptation : AdaptationConfig, optional
        With ``actuators``: the allocator's in-flight effectiveness estimates, as
        :func:`~auv_smc_ros.core.simulation.simulate.simulate` (bit for bit).

    Returns
    -------
    BatchResult

    """
    n_sub = substeps(control_period, control_period if integration_step is None
                     else integration_step)
    true = stack_vehicles(list(vehicles))
    count = len(vehicles)
    if isinstance(currents, (list, tuple)):
        if len(currents) != count:
            raise ConfigError(f'currents has {len(currents)} entries for {count} vehicles')
        currents = None if all(c is None for c in currents) else StackedCurrents(currents)
    plant = PlantParams(true, disturbance, currents)
    # Column-major state: x[:, j] (what the laws and the plant read) is contiguous. A copy of
    # its own, as the RK4 updates it in place.
    x = np.array(np.broadcast_to(np.asarray(initial_state, dtype=float),
                                 (count, STATE_SIZE)), order='F')
    steps = int(round(duration / control_period))
    compiled = _compiled_inputs(Kernel.parse(kernel), mission, controller, disturbance,
                                currents, count, navigation, record, actuators, current_input,
                                true)
    if compiled is not None:
        parts, plant_current, law_current = compiled
        return BatchResult(simulate_compiled(
            mission, controller.law_parameters, true, x, parts, plant_current, law_current,
            steps, control_period, n_sub, command_bounds(controller, limits),
            mission.final_radius + BALL_TOLERANCE, mission.final_radius + HOLD_MARGIN,
            steps * control_period - HOLD_WINDOW, threads))
    if record:
        check_trajectory_memory(duration, control_period, count, RECORD_BYTES)
    return NumpyBatch(mission, controller, plant, x, steps, control_period, n_sub, record,
                      limits, navigation, run_seeds, current_input, actuators,
                      declared_current, adaptation).run()


def compiled_unsupported(mission: Mission, controller: ControllerConfig, disturbance=None,
                         currents=None, navigation: Optional[NavigationConfig] = None,
                         record: bool = False, actuators: Optional[RemusActuators] = None,
                         current_input: bool = False, vehicle=None) -> Optional[str]:
    """
    Return why the compiled kernel cannot run a batch (the feature it lacks), or None.

    The features the kernel compiles are listed in
    :mod:`~auv_smc_ros.core.simulation.batch_kernel`; each one it does not is named here, and the
    batch runs its numpy formulation for it.
    """
    checks = (
        (controller.controller_type is not ControllerType.SMC, 'the ILOS baseline'),
        (uses_odometry(navigation, controller, mission),
         'the navigation model, the estimator or the windowed ball test'),
        (CurrentTracker(controller).enabled and not current_input, 'the current observer'),
        (actuators is not None, 'the REMUS actuators'),
        (vehicle is not None and vehicle.extended, 'a true vehicle of another structure'),
        (record, 'recorded samples'),
        (disturbance_table(disturbance) is None, 'a disturbance other than the built-in ones'),
        (constant_currents(currents, 1 if currents is None or not hasattr(currents, 'currents')
                           else len(currents.currents)) is None,
         'a time-varying (Gauss-Markov) current'))
    for failed, feature in checks:
        if failed:
            return feature
    return None


def _compiled_inputs(kernel: Kernel, mission, controller, disturbance, currents, count,
                     navigation, record, actuators, current_input, vehicle=None):
    """Return the compiled kernel's disturbance and currents, or None (numpy runs the batch)."""
    if kernel is Kernel.NUMPY or (kernel is Kernel.AUTO and not compiled_available()):
        return None
    if compiled_unsupported(mission, controller, disturbance, currents, navigation, record,
                            actuators, current_input, vehicle) is not None:
        return None
    plant_current = constant_currents(currents, count)
    law_current = None
    if current_input:
        # The true current as the laws' input (clipped to the declared largest), per vehicle.
        max_speed = controller.current.max_speed
        law_current = np.array([clip_speed(vn, ve, max_speed) for vn, ve in plant_current[0]],
                               dtype=float).reshape(count, 2)
    return disturbance_table(disturbance), plant_current, law_current


def simulate_scenarios(scenarios: Sequence, record: bool = False,
                       kernel=None) -> BatchResult:
    """
    Batch of scenarios that differ only in their plant (true vehicle and physical current).

    Vehicle ``i`` has ``scenarios[i].plant()``: exactly the plant of that scenario's single
    run (uncertainty seed, current, Gauss-Markov seed). Mission, controller, disturbance case,
    the paper-model current, initial state, timing and limits are those of ``scenarios[0]``
    and must be the same in every scenario.
    """
    scenarios = list(scenarios)
    if not scenarios:
        raise ConfigError('a batch needs at least one scenario')
    first = scenarios[0]
    shared = ('mission', 'controller', 'initial_state', 'duration', 'control_period',
              'integration_step', 'disturbance', 'limits', 'actuators', 'actuator_model',
              'navigation', 'adaptation')
    for scenario in scenarios[1:]:
        for name in shared:
            if getattr(scenario, name) != getattr(first, name):
                raise ConfigError(f'the scenarios of a batch must share {name}')
    plants = [s.plant() for s in scenarios]
    disturbance = plants[0].disturbance
    if any(p.disturbance != disturbance for p in plants[1:]):
        raise ConfigError('the scenarios of a batch must share the disturbance (and a paper-'
                          'model current)')
    return simulate_batch(first.mission, first.controller, [p.vehicle for p in plants],
                          disturbance, first.initial_state, first.duration,
                          first.control_period, first.integration_step, record=record,
                          limits=first.limits, currents=[p.current for p in plants],
                          navigation=first.navigation, run_seeds=[s.seed for s in scenarios],
                          current_input=first.controller.current.input is CurrentInput.TRUTH,
                          actuators=first.remus, declared_current=first.declared_current(),
                          kernel=kernel, adaptation=first.adaptation_config())


def simulate_scenario_seeds(scenario, seeds: Sequence[int], record: bool = False,
                            disturbance=None, kernel=None,
                            threads: Optional[int] = None) -> BatchResult:
    """
    Batch of one :class:`~auv_smc_ros.core.scenario.Scenario` over uncertainty seeds.

    Vehicle ``i`` is ``scenario.with_overrides(seed=seeds[i]).true_vehicle()``, exactly the
    plant of the single run for that seed (with the scenario's physical current, if any).
    """
    scenario.planar_only('the 3-DOF batch (the 6-DOF one: core/scenario/depth_batch.py)')
    vehicles = [scenario.with_overrides(seed=int(s)).true_vehicle() for s in seeds]
    plant = scenario.plant()
    if disturbance is None:
        disturbance = plant.disturbance
    currents = plant.current
    if isinstance(currents, GaussMarkovCurrent):
        # One realisation object per vehicle (the same draw): each keeps its own knots.
        currents = [scenario.plant().current for _ in seeds]
    return simulate_batch(scenario.mission, scenario.controller, vehicles, disturbance,
                          scenario.initial_state, scenario.duration, scenario.control_period,
                          scenario.integration_step, record=record, limits=scenario.limits,
                          currents=currents, navigation=scenario.navigation,
                          run_seeds=[int(s) for s in seeds],
                          current_input=scenario.controller.current.input is CurrentInput.TRUTH,
                          actuators=scenario.remus, declared_current=scenario.declared_current(),
                          kernel=kernel, threads=threads,
                          adaptation=scenario.adaptation_config())
