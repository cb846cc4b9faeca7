"""
The simulator's parameters and their validation: the plant, the stepping, the navigation model.

:func:`simulator_specs` declares every parameter (default, description, range);
:class:`SimulatorSettings` turns a set of values into the validated settings the node steps
with, or raises ValueError naming the parameter and the value (the node then refuses the
change and keeps the settings in force).
"""

from dataclasses import fields
import math
from typing import Any, Dict, List

from auv_smc_ros.core.bounds import check_state, command_bound
from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.estimation.navigation import NavigationConfig
from auv_smc_ros.core.model.actuators import ActuatedPlant, ActuatorKind
from auv_smc_ros.core.model.currents import (current_from_parameters, CurrentModel,
                                             MAX_CURRENT_SPEED)
from auv_smc_ros.core.model.disturbances import DisturbanceCase, make_disturbance
from auv_smc_ros.core.model.sixdof import SixDofPlant
from auv_smc_ros.core.model.sixdof_actuators import SixDofActuators
from auv_smc_ros.core.model.vehicle import PlantParams, VehicleParams
from auv_smc_ros.core.simulation.simulate import substeps
from auv_smc_ros.nodes.actuator_io import (actuator_specs, actuators_from_parameters,
                                           PROPELLER_JOINT, RUDDER_JOINT, STERN_JOINT)
from auv_smc_ros.nodes.boundary import frame_specs, frames_from_values
from auv_smc_ros.nodes.params import ParamSpec
from auv_smc_ros.nodes.sixdof_params import depth_settings, sixdof_specs
import numpy as np

#: Values of ``mode``.
LOCKSTEP = 'lockstep'
REALTIME = 'realtime'
_VEHICLE = VehicleParams()


class SimulatorSettings:
    """Validated simulator parameters: the plant and the stepping."""

    def __init__(self, values: Dict[str, Any]) -> None:
        vehicle = VehicleParams.from_mapping(
            {k.split('.', 1)[1]: v for k, v in values.items() if k.startswith('vehicle.')},
            source='simulator parameters: vehicle')
        self.uncertainty = float(values['uncertainty'])
        self.seed = int(values['seed'])
        self.true_vehicle = vehicle.perturbed(self.uncertainty, self.seed)
        self.disturbance = DisturbanceCase.parse(values['disturbance'])
        self.current_spec = current_from_parameters(values)
        spec = self.current_spec
        self.current = None if spec is None else (spec.speed, spec.direction)
        if spec is not None and spec.model is CurrentModel.PAPER:
            self.plant = PlantParams(self.true_vehicle,
                                     make_disturbance(self.disturbance, self.current))
        else:
            self.plant = PlantParams(self.true_vehicle, make_disturbance(self.disturbance),
                                     None if spec is None else spec.plant_current())
        self.publish_current = bool(values['publish_current'])
        self.step_period = float(values['step_period'])
        self.integration_step = float(values['integration_step'])
        self.substeps = substeps(self.step_period, self.integration_step)
        self.step_ns = int(round(self.step_period * 1e9))
        if abs(self.step_ns * 1e-9 - self.step_period) > 1e-12:
            raise ValueError(f'step_period must be a whole number of nanoseconds, got '
                             f'{self.step_period!r}')
        initial = [float(v) for v in values['initial_state']]
        if len(initial) != 6 or not all(math.isfinite(v) for v in initial):
            raise ValueError(f'initial_state must be 6 finite numbers [x, y, psi, u, v, r], got '
                             f'{initial!r}')
        problem = check_state(initial, [f'initial_state.{n}' for n in 'x y psi u v r'.split()])
        if problem is not None:
            raise ValueError(str(problem))
        self.initial_state = np.array(initial)
        self.wrench_bound = command_bound(self.true_vehicle)
        self.mode = str(values['mode'])
        if self.mode not in (LOCKSTEP, REALTIME):
            raise ValueError(f'mode must be "{LOCKSTEP}" or "{REALTIME}", got {self.mode!r}')
        self.real_time_factor = float(values['real_time_factor'])
        if not math.isfinite(self.real_time_factor) or self.real_time_factor <= 0:
            raise ValueError(f'real_time_factor must be > 0, got {self.real_time_factor!r}')
        self.duration = float(values['duration'])
        if not math.isfinite(self.duration) or self.duration < 0:
            raise ValueError(f'duration must be >= 0 (0: run until stopped), got '
                             f'{self.duration!r}')
        self.publish_clock = bool(values['publish_clock'])
        self.publish_tf = bool(values['publish_tf'])
        self.tf_ns = int(round(float(values['tf_period']) * 1e9))
        if not 0 <= self.tf_ns < 3600 * 10 ** 9:
            raise ValueError(f'tf_period must be in [0, 3600] s, got {values["tf_period"]!r}')
        self.clock_period = float(values['clock_period'])
        if not math.isfinite(self.clock_period) or self.clock_period < 0:
            raise ValueError(f'clock_period must be >= 0 (0: every step), got '
                             f'{self.clock_period!r}')
        self.clock_ns = int(round(self.clock_period * 1e9))
        self.autostart = bool(values['autostart'])
        self.max_command_age = _seconds(values, 'max_command_age')
        self.command_timeout = _seconds(values, 'command_timeout')
        self.diagnostics_period = float(values['diagnostics_period'])
        if not (math.isfinite(self.diagnostics_period) and self.diagnostics_period > 0):
            raise ValueError(f'diagnostics_period must be a finite number > 0, got '
                             f'{self.diagnostics_period!r}')
        self.frames = frames_from_values(values)
        self.frame_id, self.child_frame_id = self.frames.world, self.frames.body
        self.actuators = ActuatorKind.parse(values['actuators'])
        self.actuator_model = actuators_from_parameters(values, 'simulator parameters')
        self.actuated_plant = ActuatedPlant(self.plant, self.actuator_model)
        self.joint_names = (str(values['propeller_joint']), str(values['rudder_joint']))
        nav = {f.name: values[f'navigation.{f.name}'] for f in fields(NavigationConfig)}
        try:
            self.navigation = NavigationConfig(**nav)
            self.navigation.timing(self.step_period)
        except ConfigError as err:
            raise ValueError(str(err)) from None
        self._sixdof(values, spec)

    def _sixdof(self, values: Dict[str, Any], spec) -> None:
        """Build the 6-DOF plant of ``plant: 6dof`` (``sixdof`` None with the 3-DOF plant)."""
        self.depth = depth_settings(values)
        self.sixdof: Any = None
        if self.depth is None:
            return
        if self.navigation.active:
            raise ValueError('plant 6dof: the navigation model is not simulated on it yet '
                             '(navigation.* off)')
        if self.disturbance is not DisturbanceCase.NONE:
            raise ValueError(f'plant 6dof: the disturbance case {self.disturbance.value} is '
                             'not modelled on it (disturbance: none)')
        if spec is not None and spec.model is CurrentModel.PAPER:
            raise ValueError('plant 6dof: its current is physical (current_model: physical)')
        actuators = None
        if self.actuators is ActuatorKind.REMUS:
            actuators = SixDofActuators(self.actuator_model, self.depth.stern_planes)
            self.joint_names += (str(values['stern_joint']),)
        self.sixdof = SixDofPlant(self.depth.vehicle.perturbed(self.uncertainty, self.seed),
                                  None if spec is None else spec.plant_current(), actuators)
        x, y, psi, u, v, r = self.initial_state.tolist()
        depth = self.depth.initial_depth or 0.0
        self.initial_state = np.array([x, y, depth, 0.0, 0.0, psi, u, v, 0.0, 0.0, 0.0, r])
        # tau_q is held to the yaw torque's bound (the REMUS's pitch and yaw inertias alike).
        self.wrench_bound = (self.wrench_bound[0], self.wrench_bound[1], self.wrench_bound[1])


def _seconds(values: Dict[str, Any], name: str) -> float:
    value = float(values[name])
    if not math.isfinite(value) or value < 0.0:
        raise ValueError(f'{name} must be a finite number of seconds >= 0, got '
                         f'{values[name]!r}')
    return value


def _actuator_specs() -> List[ParamSpec]:
    return [ParamSpec('actuators', ActuatorKind.IDEAL.value, 'what the plant takes: ideal '
                      '(wrench_cmd: tau_u, tau_r) or remus (actuator_cmd: propeller speed and '
                      'rudder angle through the actuators.* model)'),
            ParamSpec('propeller_joint', PROPELLER_JOINT, 'remus: joint name of the propeller '
                      'in actuator_cmd and actuator_states'),
            ParamSpec('rudder_joint', RUDDER_JOINT, 'remus: joint name of the rudder'),
            ParamSpec('stern_joint', STERN_JOINT, 'remus on plant 6dof: joint name of the stern '
                      'planes')] + actuator_specs()


def simulator_specs() -> List[ParamSpec]:
    """Return the simulator's parameters."""
    specs = [ParamSpec(f'vehicle.{name}', float(value), f'true plant {name} (before '
                       'uncertainty), see config/remus100.yaml')
             for name, value in _VEHICLE.as_dict().items()]
    specs += [
        ParamSpec('uncertainty', 0.0, 'plant parameters drawn within +-uncertainty (0.2 = 20 %)',
                  0.0, 0.99),
        ParamSpec('seed', 0, 'seed of the uncertainty draw', 0, 2 ** 31 - 1),
        ParamSpec('disturbance', 'none', 'disturbance case: none, case1, case2, case3 '
                  '(eqs. 37-39)'),
        ParamSpec('current', [], 'earth-fixed current [speed m/s, direction it flows towards, '
                  f'deg from north], speed 0 to {MAX_CURRENT_SPEED} m/s; [] for none; settable '
                  'at run time (also by the set_current topic)'),
        ParamSpec('current_model', 'physical', 'physical: hydrodynamics on the water-relative '
                  "velocity (Fossen); paper: Remark 6's added acceleration"),
        ParamSpec('current_variation.enabled', False, 'vary the current: first-order '
                  'Gauss-Markov on speed and direction (physical model)'),
        ParamSpec('current_variation.speed_sigma', 0.05, 'stationary std of the speed [m/s]',
                  0.0, MAX_CURRENT_SPEED),
        ParamSpec('current_variation.speed_time_constant', 300.0, 'correlation time of the '
                  'speed [s]', 1e-3, 1e9),
        ParamSpec('current_variation.speed_deviation', 0.1, 'largest deviation of the speed '
                  'from the mean [m/s]', 0.0, MAX_CURRENT_SPEED),
        ParamSpec('current_variation.direction_sigma', 10.0, 'stationary std of the direction '
                  '[deg]', 0.0, 360.0),
        ParamSpec('current_variation.direction_time_constant', 300.0, 'correlation time of the '
                  'direction [s]', 1e-3, 1e9),
        ParamSpec('current_variation.direction_deviation', 30.0, 'largest deviation of the '
                  'direction from the mean [deg]', 0.0, 180.0),
        ParamSpec('current_variation.sample_period', 1.0, 'time between Gauss-Markov knots '
                  '(linear in between) [s]', 1e-3, 1e6),
        ParamSpec('current_variation.seed', 0, 'seed of the Gauss-Markov draw', 0, 2 ** 31 - 1),
        ParamSpec('publish_current', False, 'publish the true current on true_current '
                  '(geometry_msgs/TwistStamped, earth frame) with every odometry'),
        ParamSpec('initial_state', [0.0] * 6, 'initial [x, y, psi, u, v, r] [m, m, rad, m/s, '
                  'm/s, rad/s] (plant 6dof: at depth.initial_depth, level, w = p = q = 0)'),
        ParamSpec('step_period', 0.01, 'control/odometry period [s]', 1e-6, 10.0),
        ParamSpec('integration_step', 0.01, 'RK4 step, a divisor of step_period [s]', 1e-6, 10.0),
        ParamSpec('mode', LOCKSTEP, 'lockstep (wait for each command) or realtime (timer)'),
        ParamSpec('real_time_factor', 1.0, 'realtime: simulated seconds per wall second',
                  1e-3, 1e3),
        ParamSpec('duration', 0.0, 'stop stepping once sim time reaches this [s]; 0: never',
                  0.0, 1e9),
        ParamSpec('publish_clock', True, 'publish /clock (this node is the time source)'),
        ParamSpec('publish_tf', True, 'publish the true pose on /tf (odom -> base_link, ENU/FLU, '
                  'every tf_period; needs tf2_msgs); false for a stack whose own EKF publishes '
                  'that edge (the static odom -> odom_ned, base_link -> base_link_frd links '
                  'on /tf_static go out either way); settable at run time'),
        ParamSpec('tf_period', 0.05, 'sim time between /tf transforms [s]; 0: every step',
                  0.0, 3600.0),
        ParamSpec('clock_period', 0.0, 'publish /clock at most every clock_period of sim time '
                  '[s] (as ros2 bag play --clock HZ); 0: with every odometry', 0.0, 3600.0),
        ParamSpec('autostart', True, 'start stepping at once (the harness starts it itself)'),
        ParamSpec('diagnostics_period', 1.0, 'period of /diagnostics [s of sim time]: steps, '
                  'missed and skipped control periods, real-time ratio, faults', 0.0, 3600.0),
        ParamSpec('max_command_age', 0.25, 'realtime: a command that arrives after its step '
                  'is applied from the next step if it answers a state at most this old and is '
                  'newer than the command in force; older: dropped (stale) [s of sim time]',
                  0.0, 3600.0),
        ParamSpec('command_timeout', 0.5, 'realtime: no new command for this long [s of sim '
                  'time] zeroes the command held (as a thruster driver stops), with an ERROR '
                  'on /diagnostics; 0: hold for ever', 0.0, 3600.0),
    ]
    # Read-only: the noise model is built once, at start-up.
    specs += [ParamSpec(f'navigation.{name}', default, _NAVIGATION_DESCRIPTIONS[name], *bounds,
                        read_only=True)
              for name, default, bounds in _navigation_defaults()]
    specs += frame_specs('world frame of the odometry pose and of the current vectors',
                         'body frame of the odometry twist and of wrench_cmd')
    return specs + _actuator_specs() + sixdof_specs()


_NAVIGATION_DESCRIPTIONS = {
    'position_noise': 'odometry: white position noise, standard deviation per axis [m]',
    'position_drift': 'odometry: Gauss-Markov position drift, stationary std per axis [m]',
    'drift_time': 'odometry: correlation time of the position drift [s]',
    'velocity_noise': 'odometry: white noise on u and v [m/s]',
    'heading_noise_deg': 'odometry: white heading noise [deg]',
    'yaw_rate_noise_deg': 'odometry: white yaw-rate noise [deg/s]',
    'rate': 'odometry rate [Hz], at most 1/step_period and dividing it; 0: every step',
    'latency': 'odometry: delay from sample to delivery [s] (stamped with the sample time)',
    'dropout': 'odometry: probability that a sample is lost, in [0, 1)',
    'seed': 'seed of the odometry noise (with seed, the uncertainty seed)',
    'level': 'name of the navigation preset the values came from (reports only)',
}


def _navigation_defaults():
    defaults = NavigationConfig()
    for f in fields(NavigationConfig):
        value = getattr(defaults, f.name)
        bounds = {'seed': (0, 2 ** 31 - 1), 'dropout': (0.0, 1.0)}.get(
            f.name, (0.0, 1e6) if isinstance(value, float) else (None, None))
        yield f.name, value, bounds
