"""
The ``controller`` section of a scenario, and the controller node's ROS parameters.

A scenario's ``controller`` mapping (``dp``, ``waypoint``, ``bounds``, ``lemma1``,
``fbar_form``, ``estimator``, ``current``, ``controller_type``, ``ilos``) is validated into a
:class:`~auv_smc_ros.core.control.config.ControllerConfig`; the same nesting, flattened with
dots (``dp.k``, ``bounds.D1``, ...), gives the controller node's parameter names.
"""

from typing import Any, Mapping

from auv_smc_ros.core.control.config import (ControllerConfig, ControllerType,
                                             CurrentCompensation, DPGains, FbarForm,
                                             WaypointGains)
from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.estimation.estimator import ESTIMATOR_NUMBERS, EstimatorConfig
from auv_smc_ros.core.guidance.los import ILOS_GAIN_NAMES, IlosGains
from auv_smc_ros.core.model.vehicle import VehicleParams
from auv_smc_ros.core.scenario.sections import flatten, Section, unflatten

DP_GAIN_NAMES = ('k', 'c1', 'c2', 'W1', 'W2', 'phi', 'settle', 'turn_rate', 'steerage_speed',
                 'steerage_current')
CURRENT_NUMBER_NAMES = ('bandwidth', 'damping', 'max_speed', 'bound_speed')
WAYPOINT_GAIN_NAMES = ('u_d', 'c', 'W1', 'W2', 'phi', 'turn_rate')


def parse_controller(data: Any, vehicle: VehicleParams, source: str = '<controller>',
                     where: str = 'controller') -> ControllerConfig:
    """
    Validate a scenario's ``controller`` mapping (dp, waypoint, bounds, lemma1, ..., current).

    The same nesting, flattened with dots (``dp.k``, ``bounds.D1``, ...), gives the controller
    node's ROS parameter names (:func:`controller_to_parameters`).
    """
    c = Section(source, where, data)
    d, w, b, lem = c.section('dp'), c.section('waypoint'), c.section('bounds'), \
        c.section('lemma1')
    dp = DPGains(**{k: d.number(k, getattr(DPGains, k)) for k in DP_GAIN_NAMES})
    wp = WaypointGains(**{k: w.number(k, getattr(WaypointGains, k))
                          for k in WAYPOINT_GAIN_NAMES})
    form = c.get('fbar_form', 'chain')
    try:
        form = FbarForm(form)
    except ValueError:
        raise ConfigError(f'{source}: {c.name("fbar_form")} must be "chain" or "paper", '
                          f'got {form!r}') from None
    cur = c.section('current')
    defaults = CurrentCompensation()
    numbers = {k: cur.number(k, getattr(defaults, k)) for k in CURRENT_NUMBER_NAMES}
    try:
        current = CurrentCompensation(
            estimator=cur.get('estimator', defaults.estimator.value),
            input=cur.get('input', defaults.input.value),
            wrench=cur.get('wrench', defaults.wrench.value), **numbers)
    except ConfigError as err:
        raise ConfigError(f'{source}: {c.name("")}{err}' if where else f'{source}: {err}') \
            from None
    ilos_section = c.section('ilos')
    gains = {k: ilos_section.number(k, getattr(IlosGains, k)) for k in ILOS_GAIN_NAMES}
    try:
        ilos = IlosGains(**gains)
    except ConfigError as err:
        raise ConfigError(f'{source}: {c.name("")}{err}' if where else f'{source}: {err}') \
            from None
    kind = c.get('controller_type', 'smc')
    try:
        kind = ControllerType(kind)
    except ValueError:
        raise ConfigError(f'{source}: {c.name("controller_type")} must be "smc" or "ilos", '
                          f'got {kind!r}') from None
    controller = ControllerConfig(
        vehicle=vehicle, dp=dp, waypoint=wp,
        D1=b.number('D1', 0.2), D2=b.number('D2', 0.2), D3=b.number('D3', 0.2),
        K1=lem.number('K1', 0.3), K2=lem.number('K2', 0.3),
        lemma1_radius=lem.number('radius', 1e-6), lemma1_blend=lem.number('blend', 0.0),
        fbar_form=form, current=current, estimator=_estimator(c.section('estimator')),
        controller_type=kind, ilos=ilos)
    for section in (d, w, b, lem, cur, ilos_section, c):
        section.finish()
    return controller


def _estimator(section: Section) -> EstimatorConfig:
    """Validate the controller's optional ``estimator`` mapping."""
    flags = {}
    for name in ('enabled', 'current_model', 'innovation_gate'):
        flags[name] = section.get(name, False)
        if not isinstance(flags[name], bool):
            raise ConfigError(f'{section.source}: {section.name(name)} must be true or false, '
                              f'got {flags[name]!r}')
    sigma = section.get('innovation_sigma', list(EstimatorConfig.innovation_sigma))
    try:
        config = EstimatorConfig(flags.pop('enabled'), innovation_sigma=sigma, **flags,
                                 **{name: section.number(name, getattr(EstimatorConfig, name))
                                    for name in ESTIMATOR_NUMBERS})
    except ConfigError as err:
        raise ConfigError(f'{section.source}: {err}') from None
    section.finish()
    return config


def controller_to_mapping(config: ControllerConfig) -> dict:
    """Return the nested ``controller`` mapping of a scenario file for ``config``."""
    return {
        'dp': {k: float(getattr(config.dp, k)) for k in DP_GAIN_NAMES},
        'waypoint': {k: float(getattr(config.waypoint, k)) for k in WAYPOINT_GAIN_NAMES},
        'bounds': {'D1': float(config.D1), 'D2': float(config.D2), 'D3': float(config.D3)},
        'lemma1': {'K1': float(config.K1), 'K2': float(config.K2),
                   'radius': float(config.lemma1_radius), 'blend': float(config.lemma1_blend)},
        'fbar_form': config.fbar_form.value,
        'estimator': config.estimator.as_mapping(),
        'current': {'estimator': config.current.estimator.value,
                    **{k: float(getattr(config.current, k)) for k in CURRENT_NUMBER_NAMES},
                    'input': config.current.input.value,
                    'wrench': config.current.wrench.value},
        'controller_type': config.controller_type.value,
        'ilos': {k: float(getattr(config.ilos, k)) for k in ILOS_GAIN_NAMES},
    }


def controller_to_parameters(config: ControllerConfig) -> dict:
    """Return the controller node's ROS parameters (dotted names) for ``config``."""
    params = flatten(controller_to_mapping(config))
    params.update(flatten({'vehicle': config.vehicle.as_dict()}))
    return params


def controller_from_parameters(params: Mapping, source: str = 'parameters') -> ControllerConfig:
    """Build a ControllerConfig from dotted parameter names (``dp.k``, ``vehicle.m``, ...)."""
    nested = unflatten(params)
    vehicle = VehicleParams.from_mapping(nested.pop('vehicle', {}), source=f'{source}: vehicle')
    return parse_controller(nested, vehicle, source, where='')


__all__ = ['controller_from_parameters', 'controller_to_mapping', 'controller_to_parameters',
           'CURRENT_NUMBER_NAMES', 'DP_GAIN_NAMES', 'parse_controller', 'WAYPOINT_GAIN_NAMES']
