"""
The Scenario type: one closed-loop experiment, validated, and what follows from it.

A :class:`Scenario` is the mission, the controller, the vehicle (nominal, and the plant drawn
within its uncertainty and, with a ``plant_mismatch`` family, changed in structure:
:mod:`~auv_smc_ros.core.model.mismatch`), the timing, the disturbance and current, the
navigation, the actuators and the feasibility policy of one run. It validates itself when
built (every error names the field and the value), and gives the plant, the current input, the
envelope and the feasibility check of its mission, and the offline run. Files become scenarios in
:mod:`~auv_smc_ros.core.scenario.loading`.
"""

from dataclasses import dataclass, field, replace
from typing import List, Optional, Tuple

from auv_smc_ros.core.bounds import check_state
from auv_smc_ros.core.control.command import ActuatorLimits
from auv_smc_ros.core.control.config import ControllerConfig, CurrentInput
from auv_smc_ros.core.control.tuning import tune_for_navigation, Tuning
from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.estimation.adaptation import Adaptation, AdaptationConfig
from auv_smc_ros.core.estimation.navigation import navigation_preset, NavigationConfig
from auv_smc_ros.core.guidance.depth_envelope import apply_depth_policy
from auv_smc_ros.core.guidance.feasibility import (apply_policy, check_mission, Envelope,
                                                   InfeasibleMissionError, InfeasiblePolicy,
                                                   vehicle_envelope)
from auv_smc_ros.core.guidance.geodetic import Datum
from auv_smc_ros.core.guidance.waypoints import Mission
from auv_smc_ros.core.model.actuators import ActuatorKind, RemusActuators
from auv_smc_ros.core.model.currents import CurrentModel, CurrentSpec, GaussMarkov
from auv_smc_ros.core.model.disturbances import DisturbanceCase, make_disturbance
from auv_smc_ros.core.model.mismatch import (describe, draw_latency, draw_vehicle,
                                             PlantMismatch)
from auv_smc_ros.core.model.sixdof import PlantKind
from auv_smc_ros.core.model.vehicle import PlantParams, STATE_NAMES, VehicleParams
from auv_smc_ros.core.scenario.depth import (check_sixdof, DepthSettings, mission_depths,
                                             run_sixdof, sixdof_problems)
from auv_smc_ros.core.simulation.simulate import (check_trajectory_memory, simulate, substeps,
                                                  Trajectory)
import numpy as np

#: Range of a scenario's control period [s] (the simulator node's ``step_period``).
MIN_CONTROL_PERIOD, MAX_CONTROL_PERIOD = 1e-6, 10.0


@dataclass(frozen=True)
class Scenario:
    """A complete closed-loop experiment: mission, controller, plant, timing, disturbances."""

    name: str
    mission: Mission
    controller: ControllerConfig
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    initial_state: Tuple[float, ...] = (0.0,) * 6
    duration: float = 60.0
    control_period: float = 0.001
    integration_step: float = 0.001
    disturbance: DisturbanceCase = DisturbanceCase.NONE
    current: Optional[Tuple[float, float]] = None
    uncertainty: float = 0.0
    seed: int = 0
    description: str = ''
    limits: ActuatorLimits = field(default_factory=ActuatorLimits)
    current_model: CurrentModel = CurrentModel.PHYSICAL
    current_variation: Optional[GaussMarkov] = None
    navigation: NavigationConfig = field(default_factory=NavigationConfig)
    actuators: ActuatorKind = ActuatorKind.IDEAL
    actuator_model: RemusActuators = field(default_factory=RemusActuators)
    tuning: Tuning = Tuning.NONE
    infeasible: InfeasiblePolicy = InfeasiblePolicy.REFUSE
    plant_mismatch: PlantMismatch = PlantMismatch.NONE
    #: which plant: the paper's 3-DOF one, or the 6-DOF one (a file's ``plant``)
    plant_kind: PlantKind = PlantKind.THREE_DOF
    #: the way-points' depths [m] (a 3-D mission, ``[x, y, z]``); None: a planar mission
    depths: Optional[Tuple[float, ...]] = None
    depth: DepthSettings = field(default_factory=DepthSettings)
    #: the origin of the mission's local NED frame on WGS-84 (a file's ``mission.datum``, with
    #: ``geodetic_waypoints``); None: a local mission. The supervisor takes it as its datum.
    datum: Optional[Datum] = None
    #: online adaptation (:class:`~auv_smc_ros.core.estimation.adaptation.Adaptation`)
    adaptation: Adaptation = Adaptation.AUTO

    def __post_init__(self) -> None:
        """
        Validate timing, initial state, uncertainty, the current, navigation and memory.

        With ``tuning: navigation`` the controller and the mission's ball window are replaced
        by :func:`~auv_smc_ros.core.control.tuning.tune_for_navigation` of the navigation section
        (the declared accuracy); tuning is idempotent, so copies keep the same design.
        """
        object.__setattr__(self, 'actuators', ActuatorKind.parse(self.actuators))
        object.__setattr__(self, 'infeasible', InfeasiblePolicy.parse(self.infeasible))
        object.__setattr__(self, 'plant_mismatch', PlantMismatch.parse(self.plant_mismatch))
        object.__setattr__(self, 'adaptation', Adaptation.parse(self.adaptation))
        if self.plant_mismatch.needs_remus and self.actuators is not ActuatorKind.REMUS:
            raise ConfigError(f'plant_mismatch {self.plant_mismatch.value} changes the REMUS '
                              'propeller and rudder time constants; the ideal actuators have '
                              'none (actuators: remus)')
        object.__setattr__(self, 'plant_kind', PlantKind.parse(self.plant_kind))
        if self.datum is not None and not isinstance(self.datum, Datum):
            raise ConfigError(f'datum must be a Datum (latitude, longitude, altitude), got '
                              f'{self.datum!r}')
        if self.depths is not None:
            object.__setattr__(self, 'depths', tuple(float(z) for z in self.depths))
            if len(self.depths) != self.mission.n:
                raise ConfigError(f'mission: {len(self.depths)} depths for {self.mission.n} '
                                  'way-points')
        if not isinstance(self.actuator_model, RemusActuators):
            raise ConfigError(f'actuator_model must be a RemusActuators, got '
                              f'{self.actuator_model!r}')
        substeps(self.control_period, self.integration_step)
        if not MIN_CONTROL_PERIOD <= self.control_period <= MAX_CONTROL_PERIOD:
            raise ConfigError(f'simulation.control_period must be from {MIN_CONTROL_PERIOD:g} '
                              f'to {MAX_CONTROL_PERIOD:g} s (the range of the simulator node), '
                              f'got {self.control_period!r}')
        self.navigation.timing(self.control_period)
        object.__setattr__(self, 'tuning', Tuning.parse(self.tuning))
        if self.tuning is Tuning.NAVIGATION:
            controller, mission = tune_for_navigation(self.controller, self.mission,
                                                      self.navigation, self.control_period,
                                                      self.declared_current())
            object.__setattr__(self, 'controller', controller)
            object.__setattr__(self, 'mission', mission)
        gate = self.adaptation.estimator(self.tuning is Tuning.NAVIGATION)
        if self.controller.estimator.innovation_gate != gate:
            object.__setattr__(self, 'controller', replace(
                self.controller, estimator=replace(self.controller.estimator,
                                                   innovation_gate=gate)))
        if not (np.isfinite(self.duration) and self.duration > 0):
            raise ConfigError(f'simulation.duration must be > 0, got {self.duration!r}')
        if self.duration < self.control_period:
            raise ConfigError(f'simulation.duration ({self.duration!r} s) must be at least one '
                              f'control period ({self.control_period!r} s)')
        check_trajectory_memory(self.duration, self.control_period)
        problem = check_state(self.initial_state,
                              [f'simulation.initial_state.{n}' for n in STATE_NAMES])
        if problem is not None:
            raise ConfigError(str(problem))
        if not 0.0 <= self.uncertainty < 1.0:
            raise ConfigError(f'uncertainty.fraction must be in [0, 1), '
                              f'got {self.uncertainty!r}')
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) \
                or not 0 <= int(self.seed) < 2 ** 63:
            raise ConfigError(f'uncertainty.seed must be an integer in [0, 2**63), '
                              f'got {self.seed!r}')
        object.__setattr__(self, 'current_model', CurrentModel.parse(
            self.current_model, 'disturbance.current_model'))
        if self.current is not None:
            if len(self.current) != 2:
                raise ConfigError('disturbance.current must be [speed, direction_deg], '
                                  f'got {self.current!r}')
            self.current_spec()
        elif self.current_variation is not None:
            raise ConfigError('disturbance.current_variation needs a disturbance.current '
                              '(its mean speed and direction)')
        check_sixdof(self)

    def current_spec(self) -> Optional[CurrentSpec]:
        """Return the validated current (speed, direction, model, variation), or None."""
        if self.current is None:
            return None
        speed, direction = self.current
        try:
            return CurrentSpec(speed, direction, self.current_model, self.current_variation)
        except ConfigError as err:
            raise ConfigError(f'disturbance.{err}') from None

    def declared_current(self) -> Optional[Tuple[float, float]]:
        """
        Return the current the allocator and the feasibility check assume, (V_north, V_east).

        The scenario's declared mean current (speed and direction; its Gauss-Markov variation
        is not known in advance), or None in still water.
        """
        if self.current is None:
            return None
        speed, direction = (float(v) for v in self.current)
        angle = np.deg2rad(direction)
        return (speed * float(np.cos(angle)), speed * float(np.sin(angle)))

    def adaptation_config(self) -> AdaptationConfig:
        """
        Return the allocator's online adaptation: enabled with REMUS actuators, unless off.

        :class:`~auv_smc_ros.core.estimation.adaptation.Adaptation` (``adaptation``).
        """
        return AdaptationConfig(enabled=self.adaptation.allocator(self.remus is not None))

    @property
    def remus(self) -> Optional[RemusActuators]:
        """Return the actuator model when the plant takes rpm and rudder angle, else None."""
        return self.actuator_model if self.actuators is ActuatorKind.REMUS else None

    def true_vehicle(self) -> VehicleParams:
        """
        Return the plant's vehicle: nominal, or drawn within +-uncertainty for ``seed``.

        With a ``plant_mismatch`` family, that vehicle changed by the family's draw for
        ``seed`` (:func:`~auv_smc_ros.core.model.mismatch.draw_vehicle`): what the plant flies,
        never what the controller, the allocator or the feasibility check use.
        """
        return draw_vehicle(self.plant_mismatch, self.vehicle.perturbed(self.uncertainty,
                                                                        self.seed), self.seed)

    def mismatch_changes(self) -> dict:
        """Return what the ``plant_mismatch`` family changes in this run (name: true value)."""
        return describe(self.plant_mismatch, self.vehicle.perturbed(self.uncertainty, self.seed),
                        self.seed)

    def run_navigation(self) -> NavigationConfig:
        """
        Return the odometry the run flies with: the navigation section, plus a family's latency.

        The ``latency`` family adds its draw for ``seed``
        (:func:`~auv_smc_ros.core.model.mismatch.draw_latency`) to the declared latency; the
        design (``tuning: navigation``) stays chosen for the declared navigation.
        """
        added = draw_latency(self.plant_mismatch, self.seed)
        if not added:
            return self.navigation
        return replace(self.navigation, latency=self.navigation.latency + added)

    def plant(self) -> PlantParams:
        """
        Return the true vehicle, the disturbance and the current of the plant.

        With ``current_model`` paper the current is Remark 6's added acceleration (part of the
        disturbance); with physical it is the plant's water velocity
        (:func:`auv_smc_ros.core.model.vehicle.dynamics`).
        """
        spec = self.current_spec()
        if spec is not None and spec.model is CurrentModel.PAPER:
            return PlantParams(self.true_vehicle(),
                               make_disturbance(self.disturbance, self.current))
        return PlantParams(self.true_vehicle(), make_disturbance(self.disturbance),
                           None if spec is None else spec.plant_current())

    def with_overrides(self, **changes) -> 'Scenario':
        """Return a copy with some fields replaced (``disturbance``, ``uncertainty``, ...)."""
        if 'disturbance' in changes:
            changes['disturbance'] = DisturbanceCase.parse(changes['disturbance'])
        if 'current_model' in changes:
            changes['current_model'] = CurrentModel.parse(changes['current_model'],
                                                          'current_model')
        if 'actuators' in changes:
            changes['actuators'] = ActuatorKind.parse(changes['actuators'])
        if 'tuning' in changes:
            changes['tuning'] = Tuning.parse(changes['tuning'])
        if 'infeasible' in changes:
            changes['infeasible'] = InfeasiblePolicy.parse(changes['infeasible'])
        if 'plant_mismatch' in changes:
            changes['plant_mismatch'] = PlantMismatch.parse(changes['plant_mismatch'])
        if 'plant_kind' in changes:
            changes['plant_kind'] = PlantKind.parse(changes['plant_kind'])
        if 'adaptation' in changes:
            changes['adaptation'] = Adaptation.parse(changes['adaptation'])
        if 'navigation' in changes and not isinstance(changes['navigation'], NavigationConfig):
            # A level name: its preset, keeping the scenario's noise seed.
            changes['navigation'] = navigation_preset(changes['navigation'],
                                                      self.navigation.seed)
        return replace(self, **changes)

    def planar_only(self, what: str) -> 'Scenario':
        """
        Return the scenario, or refuse it in one line when it needs the 6-DOF plant.

        ``what`` names the user that flies the 3-DOF plant only (the nodes, the batch).
        """
        if self.plant_kind is PlantKind.SIX_DOF:
            raise ConfigError(f'scenario {self.name}: plant 6dof is flown by simulate, mission '
                              f'and campaign; {what} flies the 3-DOF plant (plant: 3dof, '
                              '--plant 3dof for a planar mission)')
        return self

    def current_input(self, plant: PlantParams):
        """
        Return the controller's current input ``t -> (V_north, V_east)``, or None.

        With ``controller.current.input: truth``, the plant's true physical current (zero for
        still water or the paper's model): an ideal water-track sensor.
        """
        if self.controller.current.input is not CurrentInput.TRUTH:
            return None
        current = plant.current
        if current is None:
            return lambda t: (0.0, 0.0)
        return lambda t: current.velocity(t)[:2]

    def envelope(self) -> Envelope:
        """Return what the vehicle can do: turning radii, stopping distance, top speed."""
        return vehicle_envelope(self.vehicle, self.controller, self.remus, self.limits)

    def feasibility(self) -> Tuple['Scenario', List[str]]:
        """
        Check the mission against the vehicle's envelope and apply the ``infeasible`` policy.

        Returns the scenario to fly (its mission enlarged, and on the 6-DOF plant its depths
        changed, with ``adapt``) and the lines to report (one per offending way-point, the
        depth problems of :func:`~auv_smc_ros.core.scenario.depth.sixdof_problems` after the
        horizontal ones); raises
        :class:`~auv_smc_ros.core.guidance.feasibility.InfeasibleMissionError` with ``refuse``
        (:mod:`auv_smc_ros.core.guidance.feasibility`).
        """
        problems = check_mission(self.mission, self.envelope(), self.initial_state[:3],
                                 self.declared_current())
        what = f'scenario {self.name}'
        try:
            mission, lines = apply_policy(self.mission, problems, self.infeasible, what)
        except InfeasibleMissionError as err:   # with the depth problems too (6-DOF)
            raise InfeasibleMissionError(str(err), err.details + tuple(
                p.line() for p in sixdof_problems(self))) from None
        scenario = self if mission is self.mission else replace(self, mission=mission)
        depth_problems = sixdof_problems(scenario)
        if depth_problems:
            depths, more = apply_depth_policy(mission_depths(scenario), depth_problems,
                                              self.infeasible, what)
            lines = lines + more
            if depths != scenario.depths and self.infeasible is InfeasiblePolicy.ADAPT:
                scenario = replace(scenario, depths=depths)
        return scenario, lines

    def run(self) -> Trajectory:
        """
        Simulate offline (:func:`auv_smc_ros.core.simulation.simulate.simulate`).

        The 6-DOF plant: :func:`~auv_smc_ros.core.scenario.depth.run_sixdof`, a DepthTrajectory.

        The mission first goes through :meth:`feasibility` (refused: InfeasibleMissionError).
        """
        scenario, _ = self.feasibility()
        if scenario is not self:
            return scenario.run()
        if self.plant_kind is PlantKind.SIX_DOF:
            return run_sixdof(self)     # a DepthTrajectory (the Trajectory's columns and more)
        plant = self.plant()
        return simulate(self.mission, self.controller, plant, self.initial_state,
                        self.duration, self.control_period, self.integration_step,
                        limits=self.limits, navigation=self.run_navigation(), run_seed=self.seed,
                        current_input=self.current_input(plant),
                        actuators=self.remus, declared_current=self.declared_current(),
                        adaptation=self.adaptation_config())


__all__ = ['MAX_CONTROL_PERIOD', 'MIN_CONTROL_PERIOD', 'Scenario']
