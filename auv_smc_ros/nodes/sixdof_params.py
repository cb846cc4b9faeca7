"""
The 6-DOF plant's parameters (``plant: 6dof``).

Shared by the simulator, the controller, the supervisor and the allocator:

* ``plant``: ``3dof`` (the default: the paper's horizontal plant, every node as before) or
  ``6dof`` (:mod:`~auv_smc_ros.core.model.sixdof`: odometry with depth, roll, pitch and six
  velocities, the diving law's pitch moment on ``wrench_cmd``'s torque.y, the stern planes);
* ``depth``: the scenario's ``depth`` section as a YAML (or JSON) mapping in one string
  (:func:`~auv_smc_ros.core.scenario.depth.parse_depth`: the 6-DOF vehicle and stern planes,
  the initial depth, the glide, the diving law's gains, the depth envelope, the station
  keeping), ``''`` for its defaults (``config/remus100_6dof.yaml``). Read-only: the vehicle is
  built once. The harness passes the scenario's own (:func:`depth_parameter`).
"""

import json
from pathlib import Path
from typing import Any, Dict, List, Optional

from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.model.sixdof import PlantKind
from auv_smc_ros.core.scenario.depth import depth_to_mapping, DepthSettings, parse_depth
from auv_smc_ros.nodes.params import ParamSpec
import yaml


def sixdof_specs() -> List[ParamSpec]:
    """Return the ``plant`` and ``depth`` parameters."""
    return [
        ParamSpec('plant', PlantKind.THREE_DOF.value, "the plant: 3dof (the paper's, in the "
                  'plane) or 6dof (depth, roll and pitch; the diving law on torque.y)',
                  read_only=True),
        ParamSpec('depth', '', "plant 6dof: the scenario's depth section as a YAML mapping "
                  '(model, initial_depth, glide, diving, envelope, station); empty: the '
                  'defaults (config/remus100_6dof.yaml)', read_only=True),
    ]


def plant_kind(values: Dict[str, Any]) -> PlantKind:
    """Return the ``plant`` parameter (ValueError naming it and the value)."""
    try:
        return PlantKind.parse(values['plant'])
    except ConfigError as err:
        raise ValueError(str(err)) from None


def depth_settings(values: Dict[str, Any]) -> Optional[DepthSettings]:
    """Return the parsed ``depth`` parameter with ``plant: 6dof`` (None with 3dof)."""
    if plant_kind(values) is not PlantKind.SIX_DOF:
        return None
    text = str(values['depth']).strip()
    try:
        data = yaml.safe_load(text) if text else {}
    except yaml.YAMLError as err:
        raise ValueError(f'depth must be a YAML mapping, got {text[:60]!r} '
                         f'({str(err).splitlines()[0]})') from None
    if data is None:
        data = {}
    try:
        return parse_depth(data, 'parameter depth', Path.cwd())
    except ConfigError as err:
        raise ValueError(str(err)) from None


def depth_parameter(settings: DepthSettings, initial_depth: float) -> str:
    """Return the ``depth`` parameter of a scenario's section (its initial depth resolved)."""
    mapping = depth_to_mapping(settings)
    mapping['initial_depth'] = float(initial_depth)
    return json.dumps(mapping)


__all__ = ['depth_parameter', 'depth_settings', 'plant_kind', 'sixdof_specs']
