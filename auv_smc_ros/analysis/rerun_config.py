"""
Where a re-run's controller configuration comes from: a scenario, a parameter file, the bag.

In this order (:func:`controller_source`): ``--scenario`` (its controller,
``mission.final_radius`` and ``actuator_limits``), ``--params-file`` (the controller node's ROS
parameter file, read by :func:`load_params_file`, ``max_surge_force`` and ``max_yaw_torque``
included, read as the node reads them: 0 the vehicle's limits from the file's ``actuators.*``
and ``cruise_speed``, ``.inf`` none; a file that sets neither takes the limits the bag's
record says the controller ran with, else the node's default, the vehicle's), or the bag's
MCAP metadata record ``auv_smc_ros`` whose key ``scenario_yaml`` holds
the scenario (:func:`auv_smc_ros.core.runlog.run_metadata`, written by the harness with the
limits the controller ran with). ``dp_radius`` overrides the final radius.
"""

from dataclasses import dataclass
import math
from pathlib import Path
from typing import Any, Dict, Mapping, Optional, Tuple

from auv_smc_ros.core.control.command import (ActuatorLimits, CRUISE_SPEED, LIMIT_NAMES,
                                              node_limits, vehicle_limits)
from auv_smc_ros.core.errors import ConfigError, InputError
from auv_smc_ros.core.model.sixdof import PlantKind
from auv_smc_ros.core.resources import load_yaml
from auv_smc_ros.core.runlog import METADATA_NAME, scenario_from_metadata
from auv_smc_ros.core.scenario import load_scenario
from auv_smc_ros.core.scenario.controller import controller_from_parameters
from auv_smc_ros.core.scenario.sections import flatten
from auv_smc_ros.nodes.actuator_io import actuators_from_parameters

#: The sections of the controller's parameters (what :func:`load_params_file` keeps, with
#: the actuator limits ``max_surge_force`` and ``max_yaw_torque`` and what sets their
#: default: :data:`LIMIT_SOURCES`).
CONTROLLER_SECTIONS = ('dp', 'waypoint', 'bounds', 'lemma1', 'vehicle', 'fbar_form', 'current',
                       'ilos', 'controller_type')
#: The parameters behind the node's default limits: the actuators and the cruise speed.
LIMIT_SOURCES = ('actuators', 'cruise_speed')


class RerunError(InputError):
    """The bag or the options cannot be used for a re-run (exit status 2)."""


@dataclass(frozen=True)
class ControllerSource:
    """A controller configuration, its final radius and where both came from."""

    config: Any
    final_radius: float
    origin: str
    limits: Any = None    #: ActuatorLimits; None: no limits
    #: RemusActuators of a scenario flown through them (the current observer's model with
    #: current.wrench actuators); None: ideal actuators, or a parameter file
    actuators: Any = None


def _matches_node(key: str, node_name: str) -> bool:
    key = str(key)
    return key == '/**' or key.strip('/').split('/')[-1] == node_name


def load_params_file(path, node_name: str = 'controller') -> Tuple[dict, Optional[float]]:
    """
    Read the controller's parameters from a ROS 2 parameter file.

    Parameters
    ----------
    path : str or os.PathLike
        YAML of the form ``controller: {ros__parameters: {...}}`` (or ``/**``, ``/ns/controller``)
        with dotted (``dp.k: 1.0``) or nested (``dp: {k: 1.0}``) names; entries of every
        matching node apply in file order.
    node_name : str
        The controller node's name.

    Returns
    -------
    tuple
        The dotted controller parameters (sections dp, waypoint, bounds, lemma1, vehicle and
        fbar_form, and the actuator limits ``max_surge_force``, ``max_yaw_torque``; other
        parameters such as ``use_sim_time`` are left out) and ``final_radius`` (None when
        absent).

    Raises
    ------
    RerunError
        If the file cannot be read or holds no ``ros__parameters`` for the node.

    """
    path = Path(path)
    try:
        data = load_yaml(path, what='parameter file')   # a regular file, within the limits
    except ConfigError as error:
        raise RerunError(f'parameter file {error}') from None
    if not isinstance(data, Mapping):
        raise RerunError(f'{path}: not a ROS 2 parameter file (expected a mapping of nodes)')
    params: Dict[str, Any] = {}
    found = False
    for key, value in data.items():
        if not _matches_node(key, node_name):
            continue
        params_of_node = value.get('ros__parameters') if isinstance(value, Mapping) else 0
        if not isinstance(params_of_node, (Mapping, type(None))):
            raise RerunError(f'{path}: {key}: expected "ros__parameters:" with a mapping')
        found = True
        params.update(flatten(value.get('ros__parameters') or {}))
    if not found:
        raise RerunError(f'{path}: no "{node_name}:" or "/**:" with ros__parameters')
    final_radius = params.pop('final_radius', None)
    if final_radius is not None:
        if isinstance(final_radius, bool) or not isinstance(final_radius, (int, float)):
            raise RerunError(f'{path}: final_radius must be a number, got {final_radius!r}')
        final_radius = float(final_radius)
    kept = {k: v for k, v in params.items()
            if k.split('.')[0] in CONTROLLER_SECTIONS + LIMIT_SOURCES or k in LIMIT_NAMES}
    return kept, final_radius


def node_file_limits(params: Dict[str, Any], path, recorded=None) -> ActuatorLimits:
    """
    Return the limits a controller node started with these parameters ran with.

    ``params`` holds the file's ``max_surge_force``, ``max_yaw_torque``, ``actuators.*`` and
    ``cruise_speed`` (others are ignored): 0 the vehicle's limit, ``.inf`` none. A file that
    sets neither limit takes the ``recorded`` scenario's (what the harness recorded that the
    controller ran with), when there is one. Raises ConfigError naming the file.
    """
    given = {name: params[name] for name in LIMIT_NAMES if name in params}
    for name, value in given.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f'{path}: {name} must be >= 0 (a number; 0: the limit of the '
                              f'vehicle, .inf: none), got {value!r}')
    if not given and recorded is not None:
        return recorded.limits
    try:
        vehicle = vehicle_limits(
            actuators_from_parameters(params, str(path)),
            float(params.get('cruise_speed', CRUISE_SPEED)))
        return node_limits(given.get('max_surge_force', 0.0),
                           given.get('max_yaw_torque', 0.0), vehicle)
    except (ConfigError, TypeError, ValueError) as error:
        raise ConfigError(f'{path}: {error}') from None


def controller_source(*, scenario: Optional[str] = None, params_file=None,
                      metadata: Optional[Mapping[str, Mapping[str, str]]] = None,
                      dp_radius: Optional[float] = None, bag_name: str = 'bag',
                      node_name: str = 'controller') -> ControllerSource:
    """
    Choose the controller configuration of a re-run (see the module notes for the order).

    Raises
    ------
    RerunError
        If no source is available, or the final radius is unknown or not > 0.
    auv_smc_ros.core.errors.ConfigError
        If a scenario or the parameters are not valid.

    """
    recorded = scenario_from_metadata(metadata or {}, bag_name)
    if recorded is not None and recorded.plant_kind is PlantKind.SIX_DOF:
        raise RerunError(f'{bag_name}: the run flew plant 6dof (scenario {recorded.name!r}); '
                         'rerun replays the 3-DOF controller only for now (plot draws the bag, '
                         'mission flies it again)')
    if scenario is not None:
        chosen = load_scenario(scenario)
        config, radius, origin = chosen.controller, chosen.mission.final_radius, \
            f'scenario {scenario}'
        limits, actuators = chosen.limits, chosen.remus
    elif params_file is not None:
        params, radius = load_params_file(params_file, node_name)
        limits = node_file_limits(params, params_file, recorded)
        config = controller_from_parameters(
            {k: v for k, v in params.items() if k.split('.')[0] in CONTROLLER_SECTIONS},
            source=str(params_file))
        origin = f'parameter file {params_file}'
        actuators = None
        if radius is None and recorded is not None:
            radius = recorded.mission.final_radius
    elif recorded is not None:
        config, radius = recorded.controller, recorded.mission.final_radius
        origin = f"the bag's scenario {recorded.name!r}"
        limits, actuators = recorded.limits, recorded.remus
    else:
        raise RerunError(f'{bag_name}: no controller configuration: the bag has no '
                         f'{METADATA_NAME!r} metadata record; pass --scenario or --params-file')
    if dp_radius is not None:
        radius = dp_radius
    if radius is None:
        raise RerunError(f'final radius unknown: {origin} has no final_radius; pass --dp-radius')
    if not (math.isfinite(radius) and radius > 0):
        raise RerunError(f'final radius must be a finite number > 0, got {radius!r}')
    return ControllerSource(config, float(radius), origin, limits, actuators)
