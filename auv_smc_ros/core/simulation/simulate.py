"""
Closed-loop offline simulation: control period, integration step, zero-order hold.

The loop at every control instant t_k = k T_c is, in this order (the lockstep order of the ROS
nodes): the supervisor updates sigma from the measured position (42)-(44); the controller
updates its current estimate (:mod:`auv_smc_ros.core.control.current_observer`, from the
measurement and the command applied since the previous one) and computes (tau_u, tau_r) for the
remaining way-points with it, or with a current input when it has one (clipped to the
actuator limits, when given, and to the default bound
:func:`~auv_smc_ros.core.bounds.command_bound`, as the controller node clips them); the plant
integrates with RK4 over [t_k, t_k + T_c] in sub-steps of h with the command held constant (a
step that would leave the valid state range of :mod:`~auv_smc_ros.core.bounds` keeps the
state, as the simulator node does: :func:`checked_plant_step`).

With an active navigation model (:mod:`auv_smc_ros.core.estimation.navigation`) "measured" is the
odometry: the samples delivered at t_k (none, one, or more after a latency change) go to the
supervisor in stamp order, each updating sigma as the supervisor node does on each odometry
message, and to the controller's estimator (:mod:`auv_smc_ros.core.estimation.estimator`: predicted
to t_k with the command held since t_k-1, then corrected by each sample; disabled, it holds the
latest sample); the laws read its estimate (a zero wrench before the first sample); the current
observer takes each new sample once, at its stamp, with the command last applied. The same
path runs when the controller's estimator is on or the ball test has a window, with the exact
state as the samples. The plant, the logged state and every metric are the
true state. Without one, the measurement is the true state at every control instant.

Once the supervisor has declared the goal failed the plan is empty and the command a zero
wrench (with the REMUS actuators: 0 rpm, the rudder neutral), whatever ``mission.on_failure``
says: on this plant ``surface`` (no thrust, no yaw moment) is the same command as ``hold``
(:mod:`~auv_smc_ros.core.guidance.failure`).
"""

from dataclasses import dataclass
from typing import Callable, Optional, Tuple

from auv_smc_ros.core.bounds import check_state, command_bound
from auv_smc_ros.core.control.command import (ActuatorLimits, control_for_plan, hold_output,
                                              limit_command)
from auv_smc_ros.core.control.config import ControllerConfig
from auv_smc_ros.core.control.current_observer import clip_speed, CurrentTracker
from auv_smc_ros.core.control.smc import ControlMode
from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.estimation.adaptation import AdaptationConfig, EffectivenessEstimator
from auv_smc_ros.core.estimation.estimator import StateEstimator
from auv_smc_ros.core.estimation.navigation import NavigationConfig, NavigationModel, uses_odometry
from auv_smc_ros.core.guidance.los import IlosTracker
from auv_smc_ros.core.guidance.supervisor import trajectory_sigma, WaypointSupervisor
from auv_smc_ros.core.guidance.waypoints import Mission, WaypointEvent
from auv_smc_ros.core.model.actuators import (actuated_step, ActuatedPlant, actuator_wrench,
                                              allocate_for_state, initial_actuator_state,
                                              RemusActuators)
from auv_smc_ros.core.model.integrate import rk4_step
from auv_smc_ros.core.model.vehicle import (dynamics, PlantParams, STATE_SIZE,
                                            water_relative_velocity)
from auv_smc_ros.core.resources import check_memory
import numpy as np

TRAJECTORY_COLUMNS = ('time', 'x', 'y', 'psi', 'u', 'v', 'r', 'tau_u', 'tau_r', 'e', 'beta',
                      'sigma')
#: Columns of :attr:`Trajectory.actuators` (rpm, rad, N, N m; ``*_saturated`` 0 or 1).
ACTUATOR_COLUMNS = ('rpm_cmd', 'rudder_cmd', 'rpm', 'rudder', 'X_actuators', 'N_actuators',
                    'rpm_saturated', 'rudder_saturated')

#: Bytes :func:`simulate` keeps per sample: time, state (6), tau (2), e, beta, S1, S2 (float64)
#: and sigma, mode (int64).
TRAJECTORY_SAMPLE_BYTES = 8 * (1 + 6 + 2 + 4 + 2)


def check_trajectory_memory(duration: float, control_period: float, vehicles: int = 1,
                            sample_bytes: int = TRAJECTORY_SAMPLE_BYTES) -> None:
    """
    Refuse a run whose samples would exceed the memory budget, before allocating them.

    Raises :class:`~auv_smc_ros.core.resources.ResourceLimitError` naming the duration, the
    control period and the memory needed (``duration 1e+12 s at control_period 0.01 s needs
    10.7 PiB ...``).
    """
    samples = float(duration) / float(control_period) + 1.0
    what = f'duration {float(duration):g} s at control_period {float(control_period):g} s'
    if vehicles != 1:
        what += f' for {vehicles} vehicles'
    check_memory(what, samples * vehicles, sample_bytes)


def substeps(control_period: float, integration_step: float) -> int:
    """Return the number of integration sub-steps per control period (must divide it to 1e-9)."""
    if not (np.isfinite(control_period) and control_period > 0):
        raise ConfigError(f'control_period must be > 0, got {control_period!r}')
    if not (np.isfinite(integration_step) and integration_step > 0):
        raise ConfigError(f'integration_step must be > 0, got {integration_step!r}')
    if integration_step > control_period * (1 + 1e-12):
        raise ConfigError(f'integration_step ({integration_step!r} s) must not exceed '
                          f'control_period ({control_period!r} s)')
    count = int(round(control_period / integration_step))
    if abs(count * integration_step - control_period) > 1e-9 * control_period:
        raise ConfigError(f'control_period ({control_period!r} s) must be a whole multiple of '
                          f'integration_step ({integration_step!r} s)')
    return count


def plant_step(t: float, x: np.ndarray, tau: np.ndarray, control_period: float,
               n_substeps: int, plant: PlantParams) -> np.ndarray:
    """Advance the plant over one control period with the command held (zero-order hold)."""
    h = control_period / n_substeps
    for i in range(n_substeps):
        x = rk4_step(dynamics, t + i * h, x, tau, h, plant)
    return x


def checked_plant_step(t: float, x: np.ndarray, tau: np.ndarray, control_period: float,
                       n_substeps: int, plant: PlantParams) -> Tuple[np.ndarray, Optional[str]]:
    """
    :func:`plant_step` that never returns a state beyond :mod:`~auv_smc_ros.core.bounds`.

    Returns ``(new_state, None)``, or ``(x, reason)`` when the integration failed (a math
    domain error, an overflow) or its result is not finite or beyond
    :data:`~auv_smc_ros.core.bounds.STATE_BOUNDS`: the state is then the last good one, ``x``
    (a copy). Results are those of :func:`plant_step` otherwise, bit for bit.
    """
    try:
        with np.errstate(all='ignore'):
            new = plant_step(t, x, tau, control_period, n_substeps, plant)
    except (ValueError, OverflowError, ZeroDivisionError) as err:
        return np.array(x, dtype=float), f'the plant integration failed ({err})'
    problem = check_state(new)
    if problem is not None:
        return np.array(x, dtype=float), f'the step would leave the valid state range: {problem}'
    return new, None


def checked_actuated_step(t: float, xa: np.ndarray, command: np.ndarray,
                          control_period: float, n_substeps: int,
                          plant: ActuatedPlant) -> Tuple[np.ndarray, Optional[str]]:
    """:func:`checked_plant_step` of the actuated plant ``[x .. r, n, delta]``."""
    try:
        with np.errstate(all='ignore'):
            new = actuated_step(t, xa, command, control_period, n_substeps, plant)
    except (ValueError, OverflowError, ZeroDivisionError) as err:
        return np.array(xa, dtype=float), f'the plant integration failed ({err})'
    problem = check_state(new[:STATE_SIZE])
    if problem is None and not np.all(np.isfinite(new)):
        problem = f'non-finite actuator state {new[STATE_SIZE:].tolist()}'
    if problem is not None:
        return np.array(xa, dtype=float), f'the step would leave the valid state range: {problem}'
    return new, None


@dataclass(frozen=True)
class Trajectory:
    """Sampled closed-loop run; row k is the control instant t_k (arrays of length K)."""

    t: np.ndarray          #: time [s]
    state: np.ndarray      #: (K, 6) [x, y, psi, u, v, r]
    tau: np.ndarray        #: (K, 2) command applied over [t_k, t_k+1) [N, N m]
    e: np.ndarray          #: distance to the point steered for (way-point or fly-over aim) [m]
    beta: np.ndarray       #: bearing of that point [rad]
    sigma: np.ndarray      #: current way-point index (0-based); n once the goal has failed
    mode: np.ndarray       #: ControlMode values
    s1: np.ndarray         #: surge sliding variable
    s2: np.ndarray         #: bearing sliding variable
    mission: Mission
    control_period: float
    #: (K, 6) odometry the controller held at t_k (NaN before the first); None: the true state
    measured: Optional[np.ndarray] = None
    events: Tuple[WaypointEvent, ...] = ()   #: way-points reached, missed, failed approaches
    #: (K, 8) with ``actuators: remus`` (:data:`ACTUATOR_COLUMNS`): the allocator's commands,
    #: the actual propeller speed and rudder angle at t_k, and what the actuators exert
    #: there (surge force, yaw moment); None with ideal actuators
    actuators: Optional[np.ndarray] = None
    #: (K, 6) the state the laws read at t_k (the estimator's, or the held odometry)
    estimate: Optional[np.ndarray] = None
    #: (K, 2) the thrust and rudder effectiveness estimated at t_k (online adaptation; the
    #: allocator inverts with them, the rudder's capped: AdaptationConfig.max_boost); None
    #: without
    gains: Optional[np.ndarray] = None

    @property
    def columns(self) -> Tuple[str, ...]:
        """Column names of :meth:`table`: :data:`TRAJECTORY_COLUMNS` (+ the actuators')."""
        return TRAJECTORY_COLUMNS + (() if self.actuators is None else ACTUATOR_COLUMNS)

    def table(self) -> np.ndarray:
        """Rows of :attr:`columns`."""
        parts = [self.t, self.state, self.tau, self.e, self.beta, self.sigma]
        if self.actuators is not None:
            parts.append(self.actuators)
        return np.column_stack(parts)

    def to_csv(self, path) -> None:
        """Write the trajectory as CSV with a header of :attr:`columns`."""
        np.savetxt(path, self.table(), delimiter=',', header=','.join(self.columns),
                   comments='', fmt='%.10g')


def simulate(mission: Mission, controller: ControllerConfig, plant: PlantParams,
             initial_state, duration: float, control_period: float,
             integration_step: Optional[float] = None,
             limits: Optional[ActuatorLimits] = None,
             navigation: Optional[NavigationConfig] = None, run_seed: int = 0,
             current_input: Optional[Callable[[float], Tuple[float, float]]] = None,
             actuators: Optional[RemusActuators] = None,
             declared_current=None,
             adaptation: Optional[AdaptationConfig] = None) -> Trajectory:
    """
    Run the closed loop for ``duration`` seconds.

    Parameters
    ----------
    mission : Mission
        Way-points and radii (a single point is a DP mission).
    controller : ControllerConfig
        Gains and the nominal model the controller uses.
    plant : PlantParams
        The true vehicle (possibly perturbed) and its disturbance.
    initial_state : array_like, shape (6,)
        ``[x, y, psi, u, v, r]`` at t = 0.
    duration : float
        Simulated time [s].
    control_period : float
        T_c [s]; the command is held over each period.
    integration_step : float, optional
        RK4 step h [s], a divisor of T_c (default T_c).
    limits : ActuatorLimits, optional
        Actuator limits (default none). Each command goes through
        :func:`~auv_smc_ros.core.validation.limit_command` (clipping to the limits and to the
        default bound of the nominal vehicle, and a zero wrench for a non-finite one), the
        controller node's path.
    navigation : NavigationConfig, optional
        The odometry's error model and timing (default, or inactive: the true state at every
        control instant).
    run_seed : int
        The run's seed (the scenario's uncertainty seed), with ``navigation.seed`` the seed of
        the noise.
    current_input : callable, optional
        ``current_input(t) -> (V_north, V_east)`` [m/s]: a current the controller is given
        (the node's ``current_input`` topic, e.g. a DVL water-track), used instead of its own
        estimate (clipped to ``controller.current.max_speed``). Default: the estimate.
    actuators : RemusActuators, optional
        Drive the plant through the REMUS propeller and rudder (``actuators: remus``): the
        command (tau_u, tau_r) goes through the allocator's
        :func:`~auv_smc_ros.core.model.actuators.allocate_for_state` at the measured velocity and
        the declared current, and the plant, augmented with the propeller speed and rudder
        angle, integrates those. The propeller starts stopped, the rudder neutral. Before the
        first odometry (navigation) the commands are zero rpm and a neutral rudder.
    declared_current : (float, float), optional
        The current ``(V_north, V_east)`` [m/s] the allocator assumes (default: none).
    adaptation : AdaptationConfig, optional
        With ``actuators`` and enabled: the allocator estimates the rudder's and propeller's
        effectiveness in flight (:mod:`~auv_smc_ros.core.estimation.adaptation`, from the
        state it allocates at and the set-points it sent) and inverts the model with them.

    Returns
    -------
    Trajectory
        Samples at t_k = k T_c, k = 0 .. round(duration / T_c); ``tau`` is the command
        applied (after clipping); ``events`` the supervisor's (missed way-points, failed
        approaches; once the goal has failed the plan is empty and the command zero).

    """
    n_sub = substeps(control_period, control_period if integration_step is None
                     else integration_step)
    x = np.array(initial_state, dtype=float).reshape(STATE_SIZE)
    problem = check_state(x)
    if problem is not None:
        raise ConfigError(f'initial_state: {problem}')
    if not (np.isfinite(duration) and duration > 0):
        raise ConfigError(f'duration must be > 0, got {duration!r}')
    check_trajectory_memory(duration, control_period)
    steps = int(round(duration / control_period))
    log = _Log(steps + 1, control_period)
    supervisor = WaypointSupervisor(mission)
    law = _Command(mission, controller, limits, current_input, actuators)
    odometry = _Odometry(navigation, controller, control_period, run_seed, steps + 1) \
        if uses_odometry(navigation, controller, mission) else None
    drive = None if actuators is None else _Actuated(plant, actuators, declared_current, x,
                                                     steps + 1, controller, adaptation,
                                                     control_period)
    tau = np.zeros(2)
    for k in range(steps + 1):
        t = log.t[k]
        if odometry is None:
            sigma = trajectory_sigma(supervisor.update(t, x[:2]), supervisor)
            z, z_time, observed = x, t, x
        else:
            z, z_time = odometry.sense(k, x, tau, law.applied_current, supervisor)
            sigma = trajectory_sigma(supervisor.sigma, supervisor)
            observed = odometry.held
        out, tau = law.command(t, x, z, z_time, observed, tau, supervisor.plan)
        log.write(k, x, tau, out, sigma)
        if drive is not None:
            x = drive.step(k, t, x, tau, z, steps, control_period, n_sub)
        elif k < steps:
            x, _ = checked_plant_step(t, x, tau, control_period, n_sub, plant)
    return Trajectory(log.t, log.state, log.tau, log.aux[:, 0].copy(), log.aux[:, 1].copy(),
                      log.sigma, log.mode, log.aux[:, 2].copy(), log.aux[:, 3].copy(), mission,
                      float(control_period), None if odometry is None else odometry.measured,
                      tuple(supervisor.events), None if drive is None else drive.log,
                      None if odometry is None else odometry.estimate,
                      None if drive is None else drive.gains)


class _Log:
    """The samples of :func:`simulate`: row k is the control instant t_k."""

    def __init__(self, rows: int, control_period: float) -> None:
        self.t = np.arange(rows) * control_period
        self.state = np.empty((rows, STATE_SIZE))
        self.tau = np.empty((rows, 2))
        self.aux = np.empty((rows, 4))
        self.sigma = np.empty(rows, dtype=np.int64)
        self.mode = np.empty(rows, dtype=np.int64)

    def write(self, k: int, x: np.ndarray, tau: np.ndarray, out, sigma: int) -> None:
        """Keep sample ``k``: the state, the command applied, the law's output, sigma."""
        self.state[k] = x
        self.tau[k] = tau
        self.aux[k] = (out.e, out.beta, out.s1, out.s2)
        self.sigma[k] = sigma
        self.mode[k] = int(out.mode)


class _Command:
    """The controller node's path: the current estimate, the laws, the command bound."""

    def __init__(self, mission: Mission, controller: ControllerConfig,
                 limits: Optional[ActuatorLimits],
                 current_input: Optional[Callable[[float], Tuple[float, float]]],
                 actuators: Optional[RemusActuators] = None) -> None:
        self.mission, self.controller, self.current_input = mission, controller, current_input
        self.limits = ActuatorLimits() if limits is None else limits
        self.bound = command_bound(controller.vehicle)
        self.tracker = CurrentTracker(controller, actuators)
        self.baseline = IlosTracker(controller)     # used with controller_type: ilos
        self.applied_current = None   # the current the laws used with tau (the estimator's)

    def command(self, t: float, x: np.ndarray, z: Optional[np.ndarray], z_time,
                observed: np.ndarray, tau: np.ndarray, plan: np.ndarray) -> tuple:
        """Return the laws' output and the bounded command for the state ``z`` (None: hold)."""
        if z is None:
            out = hold_output(x)
        else:
            # The current observer takes each new odometry sample once (the laws read the
            # estimate, which moves at every step).
            current = self.tracker.update(observed, z_time, tau)
            if self.current_input is not None:
                current = clip_speed(*self.current_input(t), self.controller.current.max_speed)
            out = control_for_plan(z, plan, self.mission.final_radius, self.controller,
                                   current, self.baseline, z_time)
            self.applied_current = current
        command = limit_command(out.tau_u, out.tau_r, self.limits, out, self.bound)
        return out, np.array((command.tau_u, command.tau_r), dtype=float)


class _Odometry:
    """
    The odometry path: the navigation model's samples and the controller's estimator.

    The exact state at every step when the model is inactive but the controller estimates or
    the ball test has a window; the estimator disabled: the latest sample held.
    """

    def __init__(self, navigation: Optional[NavigationConfig], controller: ControllerConfig,
                 control_period: float, run_seed: int, rows: int) -> None:
        self.nav = NavigationModel(navigation or NavigationConfig(), control_period, [run_seed])
        self.estimator = StateEstimator(controller.estimator, controller.vehicle)
        self.control_period = control_period
        self.step_ns = int(round(control_period * 1e9))
        self.measured = np.full((rows, STATE_SIZE), np.nan)
        self.estimate = np.full((rows, STATE_SIZE), np.nan)
        self.held, self.held_time = None, None

    def sense(self, k: int, x: np.ndarray, tau: np.ndarray, applied_current,
              supervisor: WaypointSupervisor) -> tuple:
        """
        Deliver the samples of t_k to the supervisor and the estimator; return (z, its time).

        The estimator is predicted to t_k with the command held since t_k-1 (and the current
        the laws used with it), then corrected by each sample; z is None before the first.
        """
        self.estimator.predict(k * self.step_ns, tau, applied_current)
        for sample in self.nav.step(k, x):
            if sample.valid[0]:
                self.held = sample.state[0]
                self.held_time = sample.stamp_step * self.control_period
                supervisor.update(self.held_time, self.held[:2])
                self.estimator.correct(sample.stamp_step * self.step_ns, sample.state)
        z = self.estimator.state[0] if self.estimator.has_sample[0] else None
        if self.held is not None:
            self.measured[k] = self.held
            self.estimate[k] = z
        return z, self.held_time


class _Actuated:
    """The plant driven through the REMUS propeller and rudder (``actuators: remus``)."""

    def __init__(self, plant: PlantParams, actuators: RemusActuators, declared_current,
                 x: np.ndarray, rows: int, controller: ControllerConfig,
                 adaptation: Optional[AdaptationConfig], control_period: float) -> None:
        self.actuators, self.declared_current = actuators, declared_current
        self.adaptation = None
        if adaptation is not None and adaptation.enabled:
            self.adaptation = EffectivenessEstimator(adaptation, controller.vehicle, actuators)
        self.step_ns = int(round(control_period * 1e9))
        #: (K, 2) the thrust and rudder gains the allocator used at t_k (adaptation only)
        self.gains = None if self.adaptation is None else np.ones((rows, 2))
        self.plant = plant
        self.actuated = ActuatedPlant(plant, actuators)
        self.xa = initial_actuator_state(x)
        self.log = np.empty((rows, len(ACTUATOR_COLUMNS)))

    def step(self, k: int, t: float, x: np.ndarray, tau: np.ndarray, z: Optional[np.ndarray],
             steps: int, control_period: float, n_sub: int) -> np.ndarray:
        """Allocate ``tau`` at the measured ``z``, log sample k, integrate; return the state."""
        actuators, xa = self.actuators, self.xa
        adaptation = self.adaptation
        if z is None:
            setpoint = (0.0, 0.0, False, False)    # no odometry: stopped, neutral
        else:
            gains = None
            if adaptation is not None:
                adaptation.update(k * self.step_ns, z, self.declared_current)
                gains = adaptation.gains_of(0)
                self.gains[k] = adaptation.estimates_of(0)[:2]
            alloc = allocate_for_state(float(tau[0]), float(tau[1]), z, actuators,
                                       self.declared_current, gains)
            setpoint = (alloc.rpm, alloc.rudder, alloc.rpm_saturated, alloc.rudder_saturated)
        if adaptation is not None:
            adaptation.applied(setpoint[0], setpoint[1])
        u_r, v_r, r = water_relative_velocity(t, x, self.plant)
        exerted = actuator_wrench(xa[6], xa[7], u_r, v_r, r, actuators, self.plant.vehicle)
        self.log[k] = (setpoint[0], setpoint[1], xa[6], xa[7], exerted.X, exerted.N,
                       setpoint[2], setpoint[3])
        if k >= steps:
            return x
        self.xa, _ = checked_actuated_step(t, xa, np.array(setpoint[:2], dtype=float),
                                           control_period, n_sub, self.actuated)
        return self.xa[:STATE_SIZE].copy()


__all__ = ['ACTUATOR_COLUMNS', 'check_trajectory_memory', 'checked_actuated_step',
           'checked_plant_step', 'ControlMode', 'plant_step', 'simulate', 'substeps',
           'Trajectory', 'TRAJECTORY_COLUMNS', 'TRAJECTORY_SAMPLE_BYTES']
