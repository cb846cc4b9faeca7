"""
The cells of a robustness campaign: what to run (:class:`CampaignConfig`) and its cells.

A campaign is missions (scenarios) x disturbance cases, and optionally x currents of a sweep
(:mod:`auv_smc_ros.analysis.current_sweep`), x navigation levels, x controller types and x
plant mismatch families (:mod:`auv_smc_ros.core.model.mismatch`); each
combination is a :class:`Cell`: its labels (the report's columns) and the scenario its runs
fly, with the campaign's overrides (uncertainty, current, timing, limits, actuators,
navigation, tuning, feasibility policy) applied and its mission through the feasibility check.
:class:`CampaignConfig` validates every option before any run (:class:`CampaignError`, one
line) and says where the chunks run (:class:`Executor`). The runs themselves are
:mod:`auv_smc_ros.analysis.campaign`.
"""

from dataclasses import dataclass, replace
from enum import Enum
import re
from typing import Dict, List, Mapping, Optional, Tuple

from auv_smc_ros.analysis.current_sweep import CurrentCell
from auv_smc_ros.analysis.executors import dask_available
from auv_smc_ros.core.control.command import LIMIT_NAMES
from auv_smc_ros.core.control.config import ControllerType
from auv_smc_ros.core.control.tuning import Tuning
from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.estimation.adaptation import Adaptation
from auv_smc_ros.core.estimation.navigation import NavigationLevel
from auv_smc_ros.core.model.currents import CurrentModel, GaussMarkov
from auv_smc_ros.core.model.disturbances import DisturbanceCase, make_disturbance
from auv_smc_ros.core.model.mismatch import PlantMismatch
from auv_smc_ros.core.model.sixdof import PlantKind
from auv_smc_ros.core.resources import check_memory, ResourceLimitError
from auv_smc_ros.core.scenario import Scenario
from auv_smc_ros.core.simulation.compiled import available as compiled_available, Kernel
import numpy as np

#: Scenarios of ``--mission``.
MISSIONS = {'dp': ('paper_dp',), 'waypoints': ('paper_waypoints',),
            'both': ('paper_dp', 'paper_waypoints'),
            'ros': ('ros_dp', 'ros_waypoints'),     # 100 Hz, physical currents, observer
            'depth': ('ros_3d', 'remus_dive_survey')}   # the 6-DOF missions (issue 21)
#: Largest number of vehicles in one batch. The numpy batch's cost per vehicle-step falls with
#: the batch size up to about a thousand vehicles (the per-step overhead of the array calls is
#: shared); a chunk is then a few seconds to a minute of work: fine-grained enough to spread
#: over workers and to lose little when a worker dies. Memory per vehicle is a few kB.
DEFAULT_CHUNK = 1000
#: A Dask scheduler address: SCHEME://HOST:PORT (tcp, tls, ucx, ...; HOST may be [IPv6]).
_SCHEDULER = re.compile(r'^[a-z][a-z0-9+.-]*://(\[[0-9a-fA-F:.]+\]|[^:/\s]+):(?P<port>\d{1,5})$')
#: Largest number of worker processes.
MAX_WORKERS = 256
#: Memory a run's result takes while the campaign runs (its metrics and table row) [bytes].
RUN_RESULT_BYTES = 4096


class Executor(Enum):
    """Where the chunks run (``--executor``)."""

    AUTO = 'auto'      #: Dask when a scheduler is given, or for workers > 1 when it is installed
    POOL = 'pool'      #: this process (1 worker) or a local process pool
    DASK = 'dask'      #: a Dask cluster (the scheduler given, else a LocalCluster)


class CampaignError(ConfigError):
    """A campaign option is invalid (one line)."""


@dataclass(frozen=True)
class CampaignConfig:
    """
    What to run.

    Parameters
    ----------
    scenarios : sequence of Scenario
        The missions, with their own timing (overridden below when given).
    cases : sequence of DisturbanceCase
        Disturbance cases of eqs. (37)-(39), or none.
    runs : int
        Uncertainty draws per mission and case.
    uncertainty : float
        Fraction of the +-uniform parameter draw (0.2 = +-20 %).
    seed : int
        Seed of run 0; run i uses ``seed + i``.
    current : (float, float), optional
        Current of every case: speed [m/s], direction it flows towards [deg from north].
    current_model : str, optional
        ``physical`` or ``paper`` (default: each scenario's ``current_model``).
    current_variation_seed : int, optional
        Vary the current (Gauss-Markov, the scenario's ``current_variation`` settings or the
        defaults); run i uses the Gauss-Markov seed ``current_variation_seed + i``.
    current_compensation : tuple of (name, value)
        Overrides of the controllers' ``current`` settings (``estimator``, ``input``,
        ``bound_speed``, ...).
    current_cells : tuple of CurrentCell
        A current sweep (instead of ``current``): every mission and case runs in each cell; a
        varying cell uses the Gauss-Markov seeds ``current_variation_seed + i`` (default 0).
    controllers : tuple of str
        Controller types to compare (``smc``, ``ilos``): every cell runs with each, labelled
        ``controller``; empty: each scenario's own.
    control_period, duration : float, optional
        Overrides of the scenarios' T_c [s] and duration [s].
    max_surge_force, max_yaw_torque : float, optional
        Overrides of the scenarios' actuator limits [N], [N m] (0: none); the commands of
        every run are clipped to them.
    actuators : str, optional
        Override of the scenarios' actuators: ``ideal`` or ``remus``.
    infeasible : str, optional
        Override of the scenarios' feasibility policy: ``refuse``, ``warn`` or ``adapt``.
    navigation : str, optional
        Override of the scenarios' navigation model: a level of
        :data:`~auv_smc_ros.core.estimation.navigation.NAVIGATION_LEVELS` (run i's noise is seeded
        with its seed, as ``simulate --navigation LEVEL --seed S+i``).
    navigation_levels : tuple of str
        Navigation levels as a campaign dimension (instead of ``navigation``): every mission
        and case runs at each, labelled ``navigation``.
    tuning : str, optional
        Override of the scenarios' ``tuning`` (``none`` or ``navigation``: the design chosen
        against each cell's navigation accuracy).
    adaptation : str, optional
        Override of the scenarios' ``adaptation`` (auto, on, off: online adaptation).
    plant_mismatch : tuple of str
        Plant mismatch families as a campaign dimension (labelled ``plant_mismatch``): every
        cell runs with each family's true plant (run i: the family's draw for seed + i, with
        the +-uncertainty draw under it); empty: each scenario's own.
    workers : int
        Worker processes on this machine (1: run in this process), when no scheduler is given.
    chunk : int
        Largest number of vehicles per batch (one task).
    scheduler : str, optional
        Address of a Dask scheduler (``tcp://HOST:PORT``): run the chunks on its cluster.
    executor : Executor or str
        ``auto`` (default), ``pool`` or ``dask`` (see :class:`Executor`).
    kernel : str, optional
        The batch kernel (:class:`~auv_smc_ros.core.simulation.compiled.Kernel`; None: the variable
        ``AUV_SMC_KERNEL``, else auto): ``auto`` (the
        compiled kernel when numba imports, the numpy batch for the features it does not
        compile), ``compiled`` (an error without numba) or ``numpy``. Each worker runs it on
        one thread (``--workers`` is the number of cores used). The results agree within the
        documented tolerance (core/simulation/batch_kernel.py) and are not part of the fingerprint.
        On the 6-DOF plant: the kernel of core/simulation/sixdof_kernel.py, or (numpy, or a
        feature it does not compile) the single-vehicle loop.
    plant : str, optional
        Override of the scenarios' plant: ``3dof`` or ``6dof`` (the 6-DOF REMUS with the
        diving law, issue 21; planar way-points at the scenario's ``depth.planar_depth``; only
        the disturbance case ``none``).

    """

    scenarios: Tuple[Scenario, ...]
    cases: Tuple[DisturbanceCase, ...] = tuple(DisturbanceCase)
    runs: int = 500
    uncertainty: float = 0.2
    seed: int = 0
    current: Optional[Tuple[float, float]] = None
    current_model: Optional[str] = None
    current_variation_seed: Optional[int] = None
    current_compensation: Tuple[Tuple[str, object], ...] = ()
    current_cells: Tuple[CurrentCell, ...] = ()
    controllers: Tuple[str, ...] = ()
    control_period: Optional[float] = None
    duration: Optional[float] = None
    max_surge_force: Optional[float] = None
    max_yaw_torque: Optional[float] = None
    navigation: Optional[str] = None
    actuators: Optional[str] = None
    navigation_levels: Tuple[str, ...] = ()
    tuning: Optional[str] = None
    infeasible: Optional[str] = None
    plant_mismatch: Tuple[str, ...] = ()
    adaptation: Optional[str] = None
    workers: int = 1
    chunk: int = DEFAULT_CHUNK
    scheduler: Optional[str] = None
    executor: Executor = Executor.AUTO
    kernel: Optional[str] = None
    plant: Optional[str] = None

    def __post_init__(self) -> None:
        """Validate counts and store tuples."""
        try:
            kernel = Kernel.parse(self.kernel)
        except ConfigError as err:
            raise CampaignError(str(err)) from None
        if kernel is Kernel.COMPILED and not compiled_available():
            raise CampaignError('kernel compiled needs numba (pip install numba, or the '
                                'extra auv_smc_ros[compiled]); kernel auto or numpy runs '
                                'without it')
        object.__setattr__(self, 'kernel', kernel.value)
        object.__setattr__(self, 'scenarios', tuple(self.scenarios))
        object.__setattr__(self, 'cases', tuple(DisturbanceCase.parse(c) for c in self.cases))
        self._check_plant()
        if not self.scenarios or not self.cases:
            raise CampaignError('a campaign needs at least one scenario and one case')
        for name in ('runs', 'workers', 'chunk'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise CampaignError(f'{name} must be an integer >= 1, got {value!r}')
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or \
                not 0 <= self.seed <= 2 ** 63 - 1 - self.runs:
            raise CampaignError(f'seed must be an integer >= 0 (and seed + runs < 2**63), got '
                                f'{self.seed!r}')
        if self.workers > MAX_WORKERS:
            raise CampaignError(f'workers must be at most {MAX_WORKERS}, got {self.workers!r}')
        try:
            object.__setattr__(self, 'plant_mismatch', tuple(
                PlantMismatch.parse(f).value for f in self.plant_mismatch))
        except ConfigError as err:
            raise CampaignError(str(err)) from None
        total = self.runs * len(self.scenarios) * len(self.cases) * max(
            1, len(self.plant_mismatch))
        try:
            check_memory(f'a campaign of {total} runs (the results of every run are kept)',
                         total, RUN_RESULT_BYTES, items='runs')
        except ResourceLimitError as err:
            raise CampaignError(str(err)) from None
        if self.current is not None:
            make_disturbance('none', self.current)
        if self.current_model is not None:
            CurrentModel.parse(self.current_model, 'current_model')
        seed = self.current_variation_seed
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
            raise CampaignError(f'current_variation_seed must be an integer >= 0, got {seed!r}')
        object.__setattr__(self, 'current_cells', tuple(self.current_cells))
        object.__setattr__(self, 'navigation_levels', tuple(
            NavigationLevel.parse(level).value for level in self.navigation_levels))
        if self.navigation_levels and self.navigation is not None:
            raise CampaignError('give either a navigation level or navigation levels, not both')
        if self.tuning is not None:
            Tuning.parse(self.tuning)
        if self.adaptation is not None:
            Adaptation.parse(self.adaptation)
        try:
            object.__setattr__(self, 'controllers',
                               tuple(ControllerType(str(c)).value for c in self.controllers))
        except ValueError:
            raise CampaignError(f'controllers must be among '
                                f'{[t.value for t in ControllerType]}, got '
                                f'{list(self.controllers)!r}') from None
        if self.current_cells and self.current is not None:
            raise CampaignError('give either a current or a current sweep (--current-speed), '
                                'not both')
        try:
            object.__setattr__(self, 'executor', Executor(self.executor))
        except ValueError:
            raise CampaignError(f'executor must be one of auto, pool, dask, got '
                                f'{self.executor!r}') from None
        if self.scheduler is not None:
            match = _SCHEDULER.match(self.scheduler) if isinstance(self.scheduler, str) \
                else None
            if match is None or not 0 < int(match.group('port')) < 65536:
                raise CampaignError(f'scheduler must be an address like tcp://HOST:PORT, got '
                                    f'{self.scheduler!r}')
            if self.executor is Executor.POOL:
                raise CampaignError('executor pool cannot use a scheduler (it runs on this '
                                    'machine)')

    def _check_plant(self) -> None:
        """Check ``plant`` and that a 6-DOF scenario runs without the paper's disturbances."""
        if self.plant is not None:
            try:
                object.__setattr__(self, 'plant', PlantKind.parse(self.plant).value)
            except ConfigError as err:
                raise CampaignError(str(err)) from None
        sixdof = [s.name for s in self.scenarios if (self.plant or s.plant_kind.value)
                  == PlantKind.SIX_DOF.value]
        cases = [c.value for c in self.cases if c is not DisturbanceCase.NONE]
        if sixdof and cases:
            raise CampaignError(f'plant 6dof ({", ".join(sixdof)}): the disturbance cases '
                                f'{", ".join(cases)} are not modelled on it (--disturbances '
                                'none; a current is)')

    def scenario_for(self, scenario: Scenario, case: DisturbanceCase,
                     cell: Optional[CurrentCell] = None,
                     navigation: Optional[str] = None,
                     controller_type: Optional[str] = None,
                     plant_mismatch: Optional[str] = None) -> Scenario:
        """Return the scenario of one cell (mission, case, current, level, controller, family)."""
        if controller_type is not None:
            scenario = scenario.with_overrides(controller=replace(
                scenario.controller, controller_type=ControllerType(controller_type)))
        changes = {'disturbance': case, 'uncertainty': float(self.uncertainty)}
        if self.current is not None:
            changes['current'] = tuple(float(c) for c in self.current)
        if self.current_model is not None:
            changes['current_model'] = self.current_model
        if cell is not None:
            changes['current'] = (cell.speed, cell.direction)
            changes['current_variation'] = None
            if cell.varying:
                changes['current_variation'] = replace(
                    scenario.current_variation or GaussMarkov(),
                    seed=self.current_variation_seed or 0)
        elif self.current_variation_seed is not None:
            changes['current_variation'] = replace(
                scenario.current_variation or GaussMarkov(), seed=self.current_variation_seed)
        if self.current_compensation:
            try:
                changes['controller'] = replace(scenario.controller, current=replace(
                    scenario.controller.current, **dict(self.current_compensation)))
            except ConfigError as err:
                raise CampaignError(f'invalid option: {err}') from None
        if self.duration is not None:
            changes['duration'] = float(self.duration)
        if self.control_period is not None:
            changes.update(timing_overrides(scenario, self.control_period))
        if self.tuning is not None:
            changes['tuning'] = self.tuning
        if navigation is not None or self.navigation is not None:
            changes['navigation'] = navigation or self.navigation
        if self.actuators is not None:
            changes['actuators'] = self.actuators
        if self.infeasible is not None:
            changes['infeasible'] = self.infeasible
        if plant_mismatch is not None:
            changes['plant_mismatch'] = plant_mismatch
        if self.plant is not None:
            changes['plant_kind'] = self.plant
        if self.adaptation is not None:
            changes['adaptation'] = self.adaptation
        try:
            limits = {name: getattr(self, name) for name in LIMIT_NAMES
                      if getattr(self, name) is not None}
            if limits:
                changes['limits'] = replace(scenario.limits, **limits)
            cell = scenario.with_overrides(**changes)
        except ConfigError as err:
            raise CampaignError(f'invalid option: {err}') from None
        # The feasibility check of simulate (refused: InfeasibleMissionError, one line per
        # way-point; adapt: the enlarged balls are the cell's mission).
        return cell.feasibility()[0]

    @property
    def seeds(self) -> List[int]:
        """Return the uncertainty seeds, one per run."""
        return [self.seed + i for i in range(self.runs)]

    def cells(self) -> List['Cell']:
        """Return every cell of the campaign (mission x case x current x ...), in report order."""
        return [Cell({'mission': s.name, 'case': case.value,
                      **({} if current is None else current.labels),
                      **({} if level is None else {'navigation': level}),
                      **({} if kind is None else {'controller': kind}),
                      **({} if family is None else {'plant_mismatch': family})},
                     self.scenario_for(s, case, current, level, kind, family))
                for s in self.scenarios for case in self.cases
                for current in (self.current_cells or (None,))
                for level in (self.navigation_levels or (None,))
                for kind in (self.controllers or (None,))
                for family in (self.plant_mismatch or (None,))]

    def uses_dask(self) -> bool:
        """Tell whether the chunks run on a Dask cluster (see :class:`Executor`)."""
        if self.scheduler is not None or self.executor is Executor.DASK:
            return True
        return self.executor is Executor.AUTO and self.workers > 1 and dask_available()


def timing_overrides(scenario: Scenario, control_period: float) -> Dict[str, float]:
    """Return control period and integration step as ``simulate --control-period`` sets them."""
    if not (np.isfinite(control_period) and control_period > 0):
        raise CampaignError(f'invalid option: control_period must be > 0, got {control_period!r}')
    step = min(scenario.integration_step, control_period)
    if (control_period / step) % 1 > 1e-9:
        step = control_period
    return {'control_period': float(control_period), 'integration_step': float(step)}


@dataclass(frozen=True)
class Cell:
    """One mission and case of a campaign: its labels (report columns) and its scenario."""

    labels: Mapping[str, str]
    scenario: Scenario

    @property
    def label(self) -> str:
        """Return the labels as one string (``paper_dp case1``)."""
        return ' '.join(str(v) for v in self.labels.values())


__all__ = ['CampaignConfig', 'CampaignError', 'Cell', 'DEFAULT_CHUNK', 'Executor', 'MAX_WORKERS',
           'MISSIONS', 'RUN_RESULT_BYTES', 'timing_overrides']
