"""
The controller's parameters and their validation: the laws' gains, the trigger, the inputs.

:func:`controller_specs` declares every parameter (default, description, range; the core's
sections ``dp``, ``waypoint``, ``bounds``, ``lemma1``, ``vehicle``, ``current``, ``estimator``
and ``ilos`` through :func:`~auv_smc_ros.core.scenario.controller.controller_to_parameters`);
:class:`ControllerSettings` turns a set of values into the validated settings the node runs
with, or raises ValueError naming the parameter and the value (the node then refuses the
change and keeps the settings in force).
"""

import math
from typing import Any, Dict, List

from auv_smc_ros.core.control.command import CRUISE_SPEED, node_limits, vehicle_limits
from auv_smc_ros.core.control.config import ControllerConfig
from auv_smc_ros.core.scenario.controller import (controller_from_parameters,
                                                  controller_to_parameters)
from auv_smc_ros.nodes.actuator_io import actuator_specs, actuators_from_parameters
from auv_smc_ros.nodes.boundary import frame_specs, frames_from_values
from auv_smc_ros.nodes.params import ParamSpec
from auv_smc_ros.nodes.sixdof_params import depth_settings, sixdof_specs

#: Values of ``control_trigger``.
TRIGGER_ODOM = 'odom'
TRIGGER_TICK = 'tick'
TRIGGER_TIMER = 'timer'
#: Triggers under which the odometry only corrects the state (the commands come on a clock).
CLOCKED_TRIGGERS = (TRIGGER_TICK, TRIGGER_TIMER)

_DESCRIPTIONS = {
    'dp.k': 'slope k of the tanh surge reference, eq. (15) [1/m]',
    'dp.c1': 'DP surge speed far from the goal c1, eq. (15) [m/s]',
    'dp.c2': 'DP bearing surface slope c2, eq. (16) [1/s]',
    'dp.W1': 'DP surge reaching gain W1, eq. (17) [m/s^2]',
    'dp.W2': 'DP yaw reaching gain W2, eq. (18) [rad/s^2]',
    'dp.phi': 'DP boundary layer phi of sat(), eq. (36)',
    'dp.turn_rate': 'envelope-aware DP bearing surface: largest bearing rate it asks for '
                    '[rad/s]; 0: the (16) of the paper',
    'dp.steerage_speed': 'DP for a fin-steered vehicle: least surge speed outside the ball, '
                         'stop and hold the heading inside [m/s]; 0: the law of the paper',
    'dp.steerage_current': 'fin-steered DP: share [0, 1] of the estimated current along the '
                           'hull added to the steerage speed (1: held through the water)',
    'waypoint.u_d': 'transit surge speed u_d, eq. (45) [m/s]',
    'waypoint.c': 'transit bearing surface slope c, eq. (46) [1/s]',
    'waypoint.W1': 'transit surge reaching gain W1_bar, eq. (47) [m/s^2]',
    'waypoint.W2': 'transit yaw reaching gain W2_bar, eq. (48) [rad/s^2]',
    'waypoint.phi': 'transit boundary layer phi, eq. (36)',
    'waypoint.turn_rate': 'envelope-aware transit bearing surface: largest bearing rate it '
                          'asks for [rad/s]; 0: the (46) of the paper',
    'bounds.D1': 'bound D1 on |d1| [m/s^2]',
    'bounds.D2': 'bound D2 on |d2| [m/s^2]',
    'bounds.D3': 'bound D3 on |d3| [rad/s^2]',
    'lemma1.K1': 'Lemma-1 surge gain K1 > D1, eq. (9) [m/s^2]',
    'lemma1.K2': 'Lemma-1 yaw gain K2 > D3, eq. (10) [rad/s^2]',
    'lemma1.radius': 'below this distance the e = 0 branch (Lemma 1) is used [m]',
    'lemma1.blend': 'width of the band above lemma1.radius where the commands blend from Lemma '
                    '1 to the law [m]; 0: switch (the paper)',
    'dp.settle': 'margin inside eps where the DP surge reference settles [m]; 0: on the eps '
                 'circle (the paper)',
    'estimator.enabled': 'read a state estimate (model prediction between odometry samples, '
                         'corrections at each sample) instead of the odometry as it comes',
    'estimator.position_time': 'estimator: correction time constant of x, y [s]',
    'estimator.heading_time': 'estimator: correction time constant of psi [s]',
    'estimator.velocity_time': 'estimator: correction time constant of u, v [s]',
    'estimator.yaw_rate_time': 'estimator: correction time constant of r [s]',
    'estimator.bias_time': 'estimator: time constant of the acceleration bias [s]; 0: none',
    'estimator.history': 'estimator: how far back estimates are kept for delayed odometry [s]',
    'estimator.current_model': 'estimator: predict with the model of relative motion in the '
                               'current the laws use (their estimate or input); false: still '
                               'water',
    'estimator.innovation_gate': 'estimator: shorten the time constants of a channel whose '
                                 'innovations exceed their expected size (online adaptation)',
    'estimator.innovation_sigma': 'estimator: expected 1-sigma odometry noise of heading '
                                  '[rad], u, v [m/s], r [rad/s] (the innovation gate)',
    'fbar_form': 'beta-double-dot model: chain (corrected, PAPER_NOTES erratum 1) or paper',
    'current.estimator': 'current estimate when no input is fresh: observer (on the odometry '
                         'and the commands) or none (the paper laws)',
    'current.bandwidth': 'observer natural frequency omega [rad/s], (0, 10]',
    'current.damping': 'observer damping ratio zeta [-], (0, 5]',
    'current.max_speed': 'declared largest current [m/s], (0, 3]: estimates and inputs are '
                         'clipped to it',
    'current.bound_speed': 'current [m/s], [0, 3], whose model error the bounds D1..D3 must '
                           'cover on top of bounds.D*; 0: none',
    'controller_type': 'smc (the paper sliding-mode laws) or ilos (the baseline: integral LOS '
                       'guidance with PID heading and speed, core/guidance/los.py)',
    'ilos.lookahead': 'ILOS lookahead distance Delta [m], > 0',
    'ilos.kappa': 'ILOS integral gain kappa [-], >= 0',
    'ilos.heading_kp': 'baseline heading proportional gain [N m/rad]',
    'ilos.heading_kd': 'baseline yaw-rate damping gain [N m s/rad]',
    'ilos.heading_ki': 'baseline heading integral gain [N m/(rad s)]',
    'ilos.surge_kp': 'baseline surge-speed proportional gain [N s/m]',
    'ilos.surge_ki': 'baseline surge-speed integral gain [N/m]',
    'ilos.heading_integral_limit': 'baseline heading integral clamp [rad s], > 0',
    'ilos.surge_integral_limit': 'baseline surge-speed integral clamp [m], > 0',
    'current.input': 'offline and harness runs only: truth feeds the true current to '
                     'current_input; none',
    'current.wrench': 'forces the current observer predicts with: command (tau_u as commanded) '
                      'or actuators (what the model of the propeller and rudder in actuators.* '
                      'exerts: allocation, lag, servo)',
    'vehicle.m': 'nominal mass [kg]',
    'vehicle.Iz': 'nominal yaw inertia [kg m^2]',
    'vehicle.X_udot': 'nominal surge added mass [kg]',
    'vehicle.Y_vdot': 'nominal sway added mass [kg]',
    'vehicle.N_rdot': 'nominal yaw added inertia [kg m^2]',
    'vehicle.X_u': 'nominal linear surge damping [kg/s]',
    'vehicle.Y_v': 'nominal linear sway damping [kg/s]',
    'vehicle.N_r': 'nominal linear yaw damping [kg m^2/s]',
    'vehicle.length': 'vehicle length [m]',
}


def controller_specs(defaults: ControllerConfig = ControllerConfig()) -> List[ParamSpec]:
    """Return the controller's parameters with their defaults, descriptions and ranges."""
    values = controller_to_parameters(defaults)
    specs = []
    for name, value in values.items():
        low, high = (None, None)
        if isinstance(value, list):
            pass    # estimator.innovation_sigma: each entry validated by the core
        elif name.split('.')[0] in ('dp', 'waypoint', 'bounds', 'lemma1', 'estimator', 'ilos'):
            low, high = 0.0, 1e6
        elif name in ('current.bandwidth', 'current.damping', 'current.max_speed',
                      'current.bound_speed'):
            low, high = 0.0, {'current.bandwidth': 10.0, 'current.damping': 5.0}.get(name, 3.0)
        specs.append(ParamSpec(name, value, _DESCRIPTIONS[name], low, high))
    specs += [
        ParamSpec('final_radius', 0.5, 'radius eps of the DP goal neighbourhood, eq. (14) [m]; '
                  "match the supervisor's final_radius", 0.0, 1e6),
        ParamSpec('odom_timeout', 0.5, 'odometry older than this [s, node clock] stops the '
                  'vehicle: zero wrench and ERROR diagnostics', 0.0, 3600.0),
        ParamSpec('wait_for_plan', False, 'lockstep: answer odometry only once the plan '
                  'stamped with the same time has arrived (the harness sets it)'),
        ParamSpec('diagnostics_period', 1.0, 'period of /diagnostics [s, node clock]',
                  0.0, 3600.0),
        ParamSpec('max_stamp_jump', 5.0, 'odometry stamped more than this ahead of the last '
                  'accepted one is rejected [s]', 0.0, 1e9),
        # No descriptor range: .inf (no limit) must stay settable.
        ParamSpec('max_surge_force', 0.0, 'actuator limit on |tau_u| [N]; 0: the limit of the '
                  'vehicle, the thrust of its propeller at actuators.propeller.max_rpm at rest '
                  '(105 N for the REMUS 100); .inf: none'),
        ParamSpec('max_yaw_torque', 0.0, 'actuator limit on |tau_r| [N m]; 0: the limit of the '
                  'vehicle, the yaw moment of its rudder at actuators.rudder.max_angle_deg at '
                  'cruise_speed (3.62 N m for the REMUS 100 at 1.5 m/s); .inf: none'),
        ParamSpec('cruise_speed', CRUISE_SPEED, 'speed at which the yaw authority of the rudder '
                  'sets the default max_yaw_torque [m/s]', 0.01, 50.0),
        ParamSpec('command_deadline', 0.0, 'a command going out later than this after its '
                  'instant (node clock minus its stamp) missed its deadline: counted and '
                  'reported (WARN) on /diagnostics [s]; 0: one period of what triggers the '
                  'commands (odometry or ticks, measured; 1/control_rate for timer)',
                  0.0, 3600.0),
        ParamSpec('max_odom_age', 0.5, 'control_trigger odom: odometry older than this on '
                  'arrival (node clock minus its stamp) is stale: not answered (the command '
                  'in force holds; odom_timeout then stops the vehicle), counted and reported '
                  '[s]; 0: no check', 0.0, 3600.0),
        ParamSpec('odom_rate', 0.0, 'declared odometry rate [Hz] the controller is tuned for; '
                  'slower odometry is reported (WARN) on /diagnostics with the measured rate; '
                  '0: not declared', 0.0, 1e6),
        ParamSpec('control_trigger', TRIGGER_ODOM, 'what a command answers: odom (every '
                  'odometry message), tick (every control_tick: the controller runs at the '
                  'control rate between odometry samples) or timer (its own timer at '
                  'control_rate on the node clock, for a stack without control ticks)',
                  read_only=True),
        ParamSpec('control_rate', 100.0, 'control_trigger timer: commands per second on the '
                  'node clock (use_sim_time honoured) [Hz]', 0.0, 10000.0, read_only=True),
        ParamSpec('current_input_timeout', 1.0, 'a current_input older than this [s, node '
                  'clock] is dropped (WARN) and the estimate used again', 0.0, 3600.0),
        ParamSpec('wrench_unstamped_topic', '', 'also publish every command as an unstamped '
                  'geometry_msgs/Wrench on this topic (e.g. thruster_manager/input, as '
                  "uuv_simulator's thruster manager takes it); empty: off", read_only=True),
    ] + frame_specs('earth frame of odom, plan and current_input (others are refused)',
                    'expected child_frame_id of odom; frame of wrench_cmd')
    # The vehicle's actuators (config/remus100_actuators.yaml): its default limits.
    return specs + actuator_specs() + sixdof_specs()


class ControllerSettings:
    """Validated controller parameters: the core config plus the node's own settings."""

    def __init__(self, values: Dict[str, Any]) -> None:
        core = {k: v for k, v in values.items()
                if k.split('.')[0] in ('dp', 'waypoint', 'bounds', 'lemma1', 'vehicle',
                                       'current', 'estimator', 'ilos')
                or k in ('fbar_form', 'controller_type')}
        self.config = controller_from_parameters(core, source='controller parameters')
        self.final_radius = _positive(values, 'final_radius')
        self.odom_timeout = _positive(values, 'odom_timeout')
        self.diagnostics_period = _positive(values, 'diagnostics_period')
        self.max_stamp_jump = _positive(values, 'max_stamp_jump')
        self.wait_for_plan = bool(values['wait_for_plan'])
        #: the vehicle's actuators: its default limits, and with current.wrench actuators
        #: the model the current observer predicts the exerted wrench with
        self.actuators = actuators_from_parameters(values, 'controller parameters')
        self.vehicle_limits = vehicle_limits(self.actuators, float(values['cruise_speed']))
        self.limits = node_limits(values['max_surge_force'], values['max_yaw_torque'],
                                  self.vehicle_limits)
        self.command_deadline = float(values['command_deadline'])
        self.max_odom_age = float(values['max_odom_age'])
        for name in ('command_deadline', 'max_odom_age', 'cruise_speed'):
            if not math.isfinite(float(values[name])) or float(values[name]) < 0.0:
                raise ValueError(f'{name} must be a finite number >= 0, got {values[name]!r}')
        self.odom_rate = float(values['odom_rate'])
        if not math.isfinite(self.odom_rate) or self.odom_rate < 0:
            raise ValueError(f'odom_rate must be a finite number >= 0 (0: not declared), got '
                             f'{values["odom_rate"]!r}')
        self.control_trigger = str(values['control_trigger'])
        self.wrench_unstamped_topic = str(values['wrench_unstamped_topic'])
        self.frames = frames_from_values(values)
        if self.control_trigger not in (TRIGGER_ODOM,) + CLOCKED_TRIGGERS:
            raise ValueError(f'control_trigger must be "{TRIGGER_ODOM}", "{TRIGGER_TICK}" or '
                             f'"{TRIGGER_TIMER}", got {self.control_trigger!r}')
        self.control_rate = _positive(values, 'control_rate')
        self.current_input_timeout = _positive(values, 'current_input_timeout')
        self.frame_id = self.frames.world
        # plant 6dof: the diving law's gains, the glide, the station keeping, the nominal model.
        self.depth = depth_settings(values)
        if self.depth is not None and self.control_trigger != TRIGGER_ODOM:
            raise ValueError(f'plant 6dof: control_trigger must be "{TRIGGER_ODOM}" (the '
                             f'navigation model is not simulated on it yet), got '
                             f'{self.control_trigger!r}')
        if self.depth is not None and self.config.estimator.enabled:
            raise ValueError('plant 6dof: estimator.enabled must be false (the estimator is '
                             'the 3-DOF model)')


def _positive(values: Dict[str, Any], name: str) -> float:
    value = float(values[name])
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(f'{name} must be a finite number > 0, got {values[name]!r}')
    return value
