"""
A scenario as the parameters of the nodes that fly it (the one mapping, used by the harness).

:func:`node_parameters` gives each node's parameters the way a launch file would set them, so
what the harness starts is what ``ros2 run ... --ros-args --params-file`` with the same values
would start. The scenario's ``control_period`` becomes the simulator's ``step_period`` (its
odometry and command period) here and nowhere else. Pure Python: no rclpy.
"""

from typing import Dict

from auv_smc_ros.core.control.config import CurrentInput
from auv_smc_ros.core.model.currents import current_parameters
from auv_smc_ros.core.model.sixdof import PlantKind
from auv_smc_ros.core.scenario import Scenario
from auv_smc_ros.core.scenario.controller import controller_to_parameters
from auv_smc_ros.core.scenario.depth import initial_depth, mission_depths
from auv_smc_ros.core.scenario.sections import flatten, miss_rule_to_mapping
from auv_smc_ros.nodes.actuator_io import actuator_parameters
from auv_smc_ros.nodes.sixdof_params import depth_parameter

#: Default /clock period of a simulator driven by the harness [s of sim time]: the nodes'
#: clocks (timers, the odometry timeout) need no more, and the recorder and the metrics take
#: the sim time from the simulator and the messages' stamps.
CLOCK_PERIOD = 0.1

#: The nodes of one vehicle, in the order the harness creates them.
NODES = ('simulator', 'supervisor', 'controller')


def plant_parameters(scenario: Scenario) -> Dict[str, object]:
    """Return every node's ``plant`` and ``depth`` (the 6-DOF plant's section; '' in 3-DOF)."""
    if scenario.plant_kind is not PlantKind.SIX_DOF:
        return {'plant': PlantKind.THREE_DOF.value, 'depth': ''}
    return {'plant': PlantKind.SIX_DOF.value,
            'depth': depth_parameter(scenario.depth, initial_depth(scenario))}


def simulator_parameters(scenario: Scenario, mode: str, real_time_factor: float = 1.0,
                         clock_period: float = CLOCK_PERIOD) -> Dict[str, object]:
    """Return the simulator node's parameters for ``scenario`` in ``mode`` (lockstep/realtime)."""
    params: Dict[str, object] = {f'vehicle.{k}': v for k, v in scenario.vehicle.as_dict().items()}
    params.update({
        'uncertainty': float(scenario.uncertainty), 'seed': int(scenario.seed),
        'disturbance': scenario.disturbance.value,
        'initial_state': [float(v) for v in scenario.initial_state],
        'step_period': float(scenario.control_period),
        'integration_step': float(scenario.integration_step),
        'mode': str(mode), 'real_time_factor': float(real_time_factor),
        'duration': float(scenario.duration), 'publish_clock': True, 'autostart': False,
        'clock_period': float(clock_period),
    })
    params.update(current_parameters(scenario.current, scenario.current_model,
                                     scenario.current_variation))
    # controller.current.input truth: an ideal water-track sensor, the simulator's true current
    # on the controller's current_input (the harness remaps it; published before each odometry)
    params['publish_current'] = scenario.controller.current.input is CurrentInput.TRUTH
    params.update({f'navigation.{k}': v for k, v in scenario.navigation.as_mapping().items()})
    params['actuators'] = scenario.actuators.value
    params.update(actuator_parameters(scenario.actuator_model))
    params.update(plant_parameters(scenario))
    return params


def controller_parameters(scenario: Scenario, lockstep: bool) -> Dict[str, object]:
    """
    Return the controller node's parameters: gains, final radius, limits, plan waiting.

    With the navigation model active, the controller runs on the simulator's control ticks
    (its own rate between odometry samples) instead of answering each odometry.
    """
    params = controller_to_parameters(scenario.controller)
    params.update({'final_radius': scenario.mission.final_radius, 'wait_for_plan': bool(lockstep),
                   'control_trigger': 'tick' if scenario.navigation.active else 'odom'})
    params.update(scenario.limits.as_node_parameters())   # inf: none (0: the vehicle's)
    if scenario.remus is not None:
        # The actuators the allocator inverts: the observer's with current.wrench actuators.
        params.update(actuator_parameters(scenario.actuator_model))
    else:
        params['current.wrench'] = 'command'   # ideal actuators exert the command, as offline
    params.update(plant_parameters(scenario))
    if scenario.navigation.active:
        # The declared odometry rate: slower odometry is reported on /diagnostics.
        params['odom_rate'] = float(scenario.navigation.rate or 1.0 / scenario.control_period)
    return params


def supervisor_parameters(scenario: Scenario, lockstep: bool,
                          send_mission: bool = True) -> Dict[str, object]:
    """Return the supervisor node's parameters (the mission unless ``send_mission`` is False)."""
    six = scenario.plant_kind is PlantKind.SIX_DOF
    return {
        **plant_parameters(scenario),
        'waypoint_depths': [float(z) for z in mission_depths(scenario)]
        if six and send_mission else [],
        'waypoints': [float(v) for v in scenario.mission.waypoints.ravel()]
        if send_mission else [],
        'acceptance_radius': scenario.mission.acceptance_radius,
        'final_radius': scenario.mission.final_radius,
        'ball_window': scenario.mission.ball_window,
        'ball_margin': scenario.mission.ball_margin,
        'passing': scenario.mission.passing.value,
        'on_failure': scenario.mission.on_failure.value,
        'publish_every_update': bool(lockstep),
        **miss_rule_to_mapping(scenario.mission.rule),
        **envelope_parameters(scenario),
        **datum_parameters(scenario),
    }


def datum_parameters(scenario: Scenario) -> Dict[str, float]:
    """Return the supervisor's ``datum.*`` of a geodetic scenario (``mission.datum``); or none."""
    if scenario.datum is None:
        return {}
    return {f'datum.{key}': float(value) for key, value in scenario.datum.as_mapping().items()}


def envelope_parameters(scenario: Scenario) -> Dict[str, object]:
    """Return the supervisor's feasibility parameters: the policy, the envelope, the current."""
    envelope = scenario.envelope()
    return {
        'infeasible': scenario.infeasible.value,
        'envelope.transit_speed': envelope.transit_speed,
        'envelope.turning_radius': envelope.turning_radius,
        'envelope.advance': envelope.advance,
        'envelope.transfer': envelope.transfer,
        'envelope.final_speed': envelope.final_speed,
        'envelope.final_turning_radius': envelope.final_turning_radius,
        'envelope.final_advance': envelope.final_advance,
        'envelope.final_transfer': envelope.final_transfer,
        'envelope.stopping_distance': envelope.stopping_distance,
        'envelope.max_speed': 0.0 if envelope.max_speed == float('inf') else envelope.max_speed,
        'declared_current': [] if scenario.current is None
        else [float(v) for v in scenario.current],
    }


def node_parameters(scenario: Scenario, mode: str, *, real_time_factor: float = 1.0,
                    send_mission: bool = True, clock_period: float = CLOCK_PERIOD,
                    namespace: str = '',
                    frame_convention: str = 'ned') -> Dict[str, Dict[str, object]]:
    """
    Return the parameters of every node of one vehicle flying ``scenario``.

    Parameters
    ----------
    scenario : Scenario
        The mission, controller, plant and timing.
    mode : str
        ``lockstep`` or ``realtime`` (the simulator's stepping; lockstep also makes the
        supervisor publish a plan per odometry and the controller wait for it).
    real_time_factor : float
        Realtime mode: simulated seconds per wall second.
    send_mission : bool
        Give the supervisor the scenario's way-points (otherwise it waits for a goal).
    clock_period : float
        The simulator's /clock period [s of sim time].
    namespace : str
        The vehicle's namespace: in lockstep the odometry subscriptions of the controller and
        the supervisor are made reliable (``qos_overrides.<ns>/odom.subscription.reliability``;
        their default is best effort, for foreign odometry publishers), so no sample is lost.
    frame_convention : str
        ``ned`` or ``enu``: the ``frame_convention`` of every node.

    Returns
    -------
    dict
        ``{'simulator': {...}, 'supervisor': {...}, 'controller': {...}}`` (parameter name to
        value), and ``'allocator'`` with ``actuators: remus``.

    """
    lockstep = str(mode) == 'lockstep'
    params = {
        'simulator': simulator_parameters(scenario, mode, real_time_factor, clock_period),
        'supervisor': supervisor_parameters(scenario, lockstep, send_mission),
        'controller': controller_parameters(scenario, lockstep),
    }
    odom = f'{namespace.rstrip("/")}/odom' if namespace.strip('/') else '/odom'
    if not odom.startswith('/'):
        odom = '/' + odom
    for name, node in params.items():
        node['frame_convention'] = str(frame_convention)
    if str(frame_convention) == 'enu' and params['supervisor']['waypoints']:
        # The supervisor's goals are in its frame (ENU: x east, y north); the scenario's NED.
        flat = params['supervisor']['waypoints']
        params['supervisor']['waypoints'] = [v for north, east in zip(flat[0::2], flat[1::2])
                                             for v in (east, north)]
    for name, node in params.items():
        if lockstep and name in ('supervisor', 'controller'):
            node[f'qos_overrides.{odom}.subscription.reliability'] = 'reliable'
    if scenario.remus is not None:
        # The allocator (NED only: the harness refuses actuators: remus with enu).
        params['allocator'] = allocator_parameters(scenario)
    return params


def allocator_parameters(scenario: Scenario) -> Dict[str, object]:
    """Return the allocator node's parameters: the actuator model and the declared current."""
    params: Dict[str, object] = dict(actuator_parameters(scenario.actuator_model))
    params['declared_current'] = [] if scenario.current is None \
        else [float(v) for v in scenario.current]
    params['adaptation'] = 'on' if scenario.adaptation_config().enabled else 'off'
    params.update(flatten({'vehicle': scenario.controller.vehicle.as_dict()}))
    params.update(plant_parameters(scenario))
    return params


__all__ = ['allocator_parameters', 'CLOCK_PERIOD', 'controller_parameters',
           'datum_parameters', 'envelope_parameters', 'node_parameters', 'NODES',
           'plant_parameters', 'simulator_parameters', 'supervisor_parameters']
