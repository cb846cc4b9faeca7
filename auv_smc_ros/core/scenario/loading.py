"""
Loading and serialising a scenario: a file's mapping -> :class:`Scenario` -> the same mapping.

:func:`parse_scenario` validates the mapping of a scenario file (the format in
:mod:`auv_smc_ros.core.scenario`), :func:`scenario_to_mapping` writes one that parses back into
the same scenario (the run log keeps it, :mod:`auv_smc_ros.core.runlog`), and
:func:`load_scenario` reads a file by name or path. Every error names the file, the field and
the value.
"""

from pathlib import Path
from typing import Any, Optional, Tuple, Union

from auv_smc_ros.core.control.tuning import Tuning
from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.estimation.adaptation import Adaptation
from auv_smc_ros.core.estimation.navigation import parse_navigation
from auv_smc_ros.core.guidance.failure import FailureAction
from auv_smc_ros.core.guidance.feasibility import InfeasiblePolicy
from auv_smc_ros.core.guidance.geodetic import Datum, to_geodetic, to_local
from auv_smc_ros.core.guidance.waypoints import Mission
from auv_smc_ros.core.model.actuators import ActuatorKind
from auv_smc_ros.core.model.currents import CurrentModel, GaussMarkov
from auv_smc_ros.core.model.disturbances import DisturbanceCase
from auv_smc_ros.core.model.mismatch import PlantMismatch
from auv_smc_ros.core.model.sixdof import PlantKind
from auv_smc_ros.core.scenario.controller import controller_to_mapping, parse_controller
from auv_smc_ros.core.scenario.depth import depth_to_mapping, DepthSettings, parse_depth
from auv_smc_ros.core.scenario.files import (read_yaml, resolve_actuator_model, resolve_vehicle,
                                             scenario_path)
from auv_smc_ros.core.scenario.scenario import Scenario
from auv_smc_ros.core.scenario.sections import (miss_rule_to_mapping, parse_initial_state,
                                                parse_limits, parse_miss_rule, parse_waypoints,
                                                Section)
import numpy as np


def scenario_to_mapping(scenario: Scenario) -> dict:
    """
    Return a scenario-file mapping that :func:`parse_scenario` turns back into ``scenario``.

    The ``depth`` section is written for a 6-DOF scenario, or when it differs from the defaults;
    ``plant``, ``plant_mismatch`` and ``mission.on_failure`` only when set (the mappings of
    the 3-DOF scenarios without a family, and so the run logs and campaign fingerprints, are
    as before).
    """
    waypoints = scenario.mission.waypoints.tolist()
    if scenario.depths is not None:
        waypoints = [[x, y, z] for (x, y), z in zip(waypoints, scenario.depths)]
    # A geodetic mission is written as one (its way-points back in latitude and longitude).
    points = {'waypoints': waypoints} if scenario.datum is None else {
        'datum': scenario.datum.as_mapping(),
        'geodetic_waypoints': to_geodetic(scenario.mission.waypoints, scenario.datum).tolist()}
    on_failure = {} if scenario.mission.on_failure is FailureAction.HOLD \
        else {'on_failure': scenario.mission.on_failure.value}
    mismatch = {} if scenario.plant_mismatch is PlantMismatch.NONE \
        else {'plant_mismatch': scenario.plant_mismatch.value}
    mapping = {
        'name': scenario.name,
        'description': scenario.description,
        'vehicle': scenario.vehicle.as_dict(),
        'mission': {**points,
                    'acceptance_radius': scenario.mission.acceptance_radius,
                    'final_radius': scenario.mission.final_radius,
                    'ball_window': scenario.mission.ball_window,
                    'ball_margin': scenario.mission.ball_margin,
                    'passing': scenario.mission.passing.value,
                    **miss_rule_to_mapping(scenario.mission.rule), **on_failure},
        'controller': controller_to_mapping(scenario.controller),
        'simulation': {'duration': float(scenario.duration),
                       'control_period': float(scenario.control_period),
                       'integration_step': float(scenario.integration_step),
                       'initial_state': [float(v) for v in scenario.initial_state]},
        'disturbance': {'case': scenario.disturbance.value,
                        'current': None if scenario.current is None
                        else [float(v) for v in scenario.current],
                        'current_model': scenario.current_model.value,
                        'current_variation': None if scenario.current_variation is None
                        else scenario.current_variation.as_dict()},
        'uncertainty': {'fraction': float(scenario.uncertainty), 'seed': int(scenario.seed)},
        'actuator_limits': scenario.limits.as_parameters(),
        'navigation': scenario.navigation.as_mapping(),
        'actuators': scenario.actuators.value,
        'actuator_model': scenario.actuator_model.as_mapping(),
        'tuning': scenario.tuning.value,
        'infeasible': scenario.infeasible.value,
        **mismatch,
        **({} if scenario.adaptation is Adaptation.AUTO
           else {'adaptation': scenario.adaptation.value}),
    }
    if scenario.plant_kind is PlantKind.SIX_DOF:
        mapping['plant'] = scenario.plant_kind.value
    if scenario.plant_kind is PlantKind.SIX_DOF or scenario.depth != DepthSettings():
        mapping['depth'] = depth_to_mapping(scenario.depth)
    return mapping


def _disturbance(top: Section) -> dict:
    """Read the ``disturbance`` section: the Scenario fields of the case and the current."""
    dist = top.section('disturbance')
    case = DisturbanceCase.parse(dist.get('case', 'none'))
    current = dist.get('current')
    if current is not None:
        if not isinstance(current, (list, tuple)) or len(current) != 2 or any(
                isinstance(c, bool) or not isinstance(c, (int, float)) for c in current):
            raise ConfigError(f'disturbance.current must be [speed, direction_deg] '
                              f'numbers, got {current!r}')
        current = (float(current[0]), float(current[1]))
    current_model = CurrentModel.parse(dist.get('current_model', 'physical'),
                                       'disturbance.current_model')
    variation = dist.get('current_variation')
    if variation is not None:
        variation = GaussMarkov.from_mapping(variation, 'disturbance.current_variation')
    dist.finish()
    return {'disturbance': case, 'current': current, 'current_model': current_model,
            'current_variation': variation}


def mission_waypoints(mission: Section, source: str) -> Tuple[np.ndarray, Optional[Datum]]:
    """
    Return the mission's way-points in the local NED frame [m] and its datum (or None).

    The way-points are (n, 2), or (n, 3) with depths.

    ``waypoints: [[x, y], ...]`` (or ``[[x, y, z], ...]``) are local already;
    ``geodetic_waypoints: [[lat, lon], ...]``
    [deg] with ``datum: {latitude, longitude[, altitude]}`` are converted about the datum
    (:mod:`~auv_smc_ros.core.guidance.geodetic`). One of the two, not both.
    """
    local, geodetic = mission.get('waypoints'), mission.get('geodetic_waypoints')
    datum = mission.get('datum')
    if geodetic is None:
        if datum is not None:
            raise ConfigError(f'{source}: mission.datum is given without '
                              'mission.geodetic_waypoints')
        return parse_waypoints(local, source), None
    if local is not None:
        raise ConfigError(f'{source}: mission has both waypoints and geodetic_waypoints; give '
                          'one')
    if datum is None:
        raise ConfigError(f'{source}: mission.geodetic_waypoints need mission.datum '
                          '{latitude, longitude} (the origin of the local NED frame)')
    where = f'{source}: mission.geodetic_waypoints'
    datum = Datum.from_mapping(datum, f'{source}: mission.datum')
    points = to_local(geodetic, datum, where)
    if points.shape[1] != 2:
        raise ConfigError(f'{where}: give [latitude, longitude] (the missions are planar)')
    return parse_waypoints(points.tolist(), source), datum


def parse_scenario(data: Any, source: str = '<scenario>', base: Optional[Path] = None) -> Scenario:
    """Validate a scenario mapping (as loaded from YAML) into a :class:`Scenario`."""
    base = Path('.') if base is None else base
    top = Section(source, '', data)
    name = top.get('name', Path(source).stem)
    description = top.get('description', '') or ''
    vehicle = resolve_vehicle(top.get('vehicle'), source, base)
    try:
        m = top.section('mission')
        points, datum = mission_waypoints(m, source)
        mission = Mission(points[:, :2],
                          m.number('acceptance_radius', 1.0), m.number('final_radius', 0.5),
                          parse_miss_rule(m), m.number('ball_window', 0.0),
                          m.number('ball_margin', 0.0), m.get('passing', 'fly_by'),
                          m.get('on_failure', 'hold'))
        m.finish()
        controller = parse_controller(top.get('controller'), vehicle, source)
        s = top.section('simulation')
        control_period = s.number('control_period', 0.001)
        timing = {'duration': s.number('duration', 60.0), 'control_period': control_period,
                  'integration_step': s.number('integration_step', control_period),
                  'initial_state': parse_initial_state(s.get('initial_state'), source)}
        s.finish()
        disturbance = _disturbance(top)
        unc = top.section('uncertainty')
        fraction, seed = unc.number('fraction', 0.0), unc.integer('seed', 0)
        unc.finish()
        limits = parse_limits(top.get('actuator_limits'), source)
        navigation = parse_navigation(top.get('navigation'), source)
        actuators = ActuatorKind.parse(top.get('actuators', 'ideal'))
        actuator_model = resolve_actuator_model(top.get('actuator_model'), source, base)
        tuning = Tuning.parse(top.get('tuning', 'none'))
        infeasible = InfeasiblePolicy.parse(top.get('infeasible', 'refuse'))
        mismatch = PlantMismatch.parse(top.get('plant_mismatch', 'none'))
        adaptation = Adaptation.parse(top.get('adaptation', 'auto'))
        plant = PlantKind.parse(top.get('plant', PlantKind.THREE_DOF.value))
        depth = parse_depth(top.get('depth'), source, base)
        top.finish()
        return Scenario(name=str(name), description=str(description), mission=mission,
                        controller=controller, vehicle=vehicle, uncertainty=fraction,
                        seed=seed, limits=limits, navigation=navigation, actuators=actuators,
                        actuator_model=actuator_model, tuning=tuning, infeasible=infeasible,
                        plant_mismatch=mismatch, plant_kind=plant, depth=depth, datum=datum,
                        adaptation=adaptation,
                        depths=None if points.shape[1] == 2 else tuple(points[:, 2].tolist()),
                        **disturbance, **timing)
    except ConfigError as err:
        message = str(err)
        raise ConfigError(message if message.startswith(source) else f'{source}: {message}') \
            from None


def load_scenario(name_or_path: Union[str, Path]) -> Scenario:
    """Load and validate a scenario by name or path."""
    path = scenario_path(name_or_path)
    return parse_scenario(read_yaml(path), source=str(path), base=path.parent)


__all__ = ['load_scenario', 'parse_scenario', 'scenario_to_mapping']
