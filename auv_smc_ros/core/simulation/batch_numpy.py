"""
The numpy formulation of the batch: the closed loop of N vehicles, the laws broadcast.

:class:`NumpyBatch` is :func:`~auv_smc_ros.core.simulation.batch.simulate_batch`'s fallback and
the path of every feature the compiled kernel does not compile: at each control instant, in the
order of :func:`~auv_smc_ros.core.simulation.simulate.simulate`, the supervisor
(:class:`~auv_smc_ros.core.guidance.batch_progress.BatchProgress`) on the true state or on the
odometry samples (the navigation model, the estimator, the windowed ball test), the laws of
:mod:`~auv_smc_ros.core.control.smc` (or the ILOS baseline) over a leading vehicle axis, the
command bound, the on-line metrics (:mod:`~auv_smc_ros.core.simulation.batch_metrics`) and RK4
of the plant, through the REMUS actuators if asked.
"""

import math
from typing import Optional, Sequence

from auv_smc_ros.core.bounds import command_bound
from auv_smc_ros.core.control.command import ActuatorLimits
from auv_smc_ros.core.control.config import ControllerConfig, ControllerType
from auv_smc_ros.core.control.current_observer import clip_speed, CurrentTracker
from auv_smc_ros.core.control.smc import dp_control, waypoint_control
from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.estimation.adaptation import AdaptationConfig, EffectivenessEstimator
from auv_smc_ros.core.estimation.estimator import StateEstimator
from auv_smc_ros.core.estimation.navigation import NavigationConfig, NavigationModel, uses_odometry
from auv_smc_ros.core.guidance.batch_progress import BatchProgress
from auv_smc_ros.core.guidance.los import IlosTracker
from auv_smc_ros.core.guidance.supervisor import WINDOW_GUARD
from auv_smc_ros.core.guidance.waypoints import Mission
from auv_smc_ros.core.model.actuators import (actuated_dynamics, ActuatedPlant, actuator_wrench,
                                              allocate_for_state, initial_actuator_state,
                                              RemusActuators)
from auv_smc_ros.core.model.vehicle import (dynamics, PlantParams, STATE_SIZE,
                                            water_relative_velocity)
from auv_smc_ros.core.simulation.batch_metrics import BatchMetrics, BatchResult
import numpy as np


def command_bounds(controller: ControllerConfig, limits: Optional[ActuatorLimits]) -> tuple:
    """Return the bounds (tau_u, tau_r) of limit_command: the limits and the default bound."""
    limits = ActuatorLimits() if limits is None else limits
    default_bound = command_bound(controller.vehicle)
    return (min(limits.max_surge_force, default_bound[0]),
            min(limits.max_yaw_torque, default_bound[1]))


class Rk4:
    """
    :func:`~auv_smc_ros.core.model.integrate.rk4_step` of the plant with preallocated stages.

    ``model`` is :func:`~auv_smc_ros.core.model.vehicle.dynamics` or, with the REMUS actuators,
    :func:`~auv_smc_ros.core.model.actuators.actuated_dynamics` (any ``f(t, x, u, params, out)``).

    The same floating point operations in the same order (multiplication and addition of two
    operands commute exactly, so ``half * k1 + x`` is ``x + half * k1``), hence bit-identical
    states; but the four stages are written by :func:`dynamics` into arrays kept from step to
    step and ``x`` is updated in place, instead of some twenty temporaries per step.
    """

    def __init__(self, shape: tuple, model=dynamics) -> None:
        stages = [np.empty(shape, order='F') for _ in range(5)]
        self.k1, self.k2, self.k3, self.k4, self.stage = stages
        self.model = model

    def step(self, t: float, x: np.ndarray, u: np.ndarray, dt: float, plant) -> None:
        """Advance ``x`` by one step ``dt`` with ``u`` held, in place."""
        k1, k2, k3, k4, stage = self.k1, self.k2, self.k3, self.k4, self.stage
        dynamics = self.model
        half = 0.5 * dt
        dynamics(t, x, u, plant, out=k1)
        np.multiply(half, k1, out=stage)
        stage += x
        dynamics(t + half, stage, u, plant, out=k2)
        np.multiply(half, k2, out=stage)
        stage += x
        dynamics(t + half, stage, u, plant, out=k3)
        np.multiply(dt, k3, out=stage)
        stage += x
        dynamics(t + dt, stage, u, plant, out=k4)
        # x + (dt / 6) * (((k1 + 2 k2) + 2 k3) + k4)
        k2 *= 2.0
        k1 += k2
        k3 *= 2.0
        k1 += k3
        k1 += k4
        k1 *= dt / 6.0
        x += k1


class BallWindow:
    """
    The supervisor's windowed ball test for N vehicles (``Mission.ball_window``).

    A ring of the last samples' positions and validity; the mean of each vehicle's valid
    samples in the window is summed oldest first, as
    :meth:`~auv_smc_ros.core.guidance.supervisor.WaypointSupervisor.tested_position` sums them.
    """

    def __init__(self, window: float, count: int, sample_period: float) -> None:
        self.window = float(window)
        self.size = int(math.ceil(window / sample_period)) + 2
        self.positions = np.zeros((self.size, count, 2))
        self.valid = np.zeros((self.size, count), dtype=bool)
        self.times = np.full(self.size, -math.inf)
        self.added = 0

    def mean(self, t: float, positions: np.ndarray, valid: np.ndarray) -> np.ndarray:
        """Add the sample at ``t`` and return the windowed mean positions (N, 2)."""
        slot = self.added % self.size
        self.positions[slot] = positions[:, :2]
        self.valid[slot] = valid
        self.times[slot] = t
        self.added += 1
        start = t - self.window + WINDOW_GUARD
        total = np.zeros((positions.shape[0], 2))
        count = np.zeros(positions.shape[0])
        for i in range(max(self.added - self.size, 0), self.added):
            slot = i % self.size
            if self.times[slot] <= start:
                continue
            mask = self.valid[slot]
            total[:, 0] += np.where(mask, self.positions[slot, :, 0], 0.0)
            total[:, 1] += np.where(mask, self.positions[slot, :, 1], 0.0)
            count += mask
        return total / np.maximum(count, 1.0)[:, None]


#: Bytes a recorded sample keeps per vehicle: state, command, sigma.
RECORD_BYTES = 8 * (STATE_SIZE + 2 + 1)


class NumpyBatch:
    """
    N closed loops side by side in numpy (:func:`~.batch.simulate_batch`'s arguments).

    ``plant`` holds the stacked true vehicles; ``x`` the (N, 6) initial states (column-major,
    a copy of the batch's own: the RK4 updates it in place).
    """

    def __init__(self, mission: Mission, controller: ControllerConfig, plant: PlantParams,
                 x: np.ndarray, steps: int, control_period: float, n_sub: int, record: bool,
                 limits: Optional[ActuatorLimits], navigation: Optional[NavigationConfig],
                 run_seeds: Optional[Sequence[int]], current_input: bool,
                 actuators: Optional[RemusActuators], declared_current,
                 adaptation: Optional[AdaptationConfig] = None) -> None:
        count = x.shape[0]
        self.mission, self.controller, self.plant = mission, controller, plant
        self.count, self.steps, self.rows = count, steps, steps + 1
        self.control_period, self.n_sub = control_period, n_sub
        self.current_input, self.actuators = current_input, actuators
        self.declared_current = declared_current
        self.rk4 = Rk4(x.shape)
        self.x = x
        if actuators is not None:
            # The actuated state [x .. r, n, delta]; x is a view of its first six columns, so
            # the in-place RK4 of xa moves x too.
            self.xa = np.asfortranarray(initial_actuator_state(x))
            self.x = self.xa[:, :STATE_SIZE]
            self.rk4 = Rk4(self.xa.shape, actuated_dynamics)
            self.actuated = ActuatedPlant(plant, actuators)
            self.setpoint = np.zeros((count, 2), order='F')
            self.act_sums = {'rpm_saturated': np.zeros(count),
                             'rudder_saturated': np.zeros(count),
                             'tau_r2': np.zeros(count), 'N2': np.zeros(count)}
            self.adaptation = None    # the allocator's effectiveness estimates (as simulate)
            if adaptation is not None and adaptation.enabled:
                self.adaptation = EffectivenessEstimator(adaptation, controller.vehicle,
                                                         actuators, count)
                self.step_ns = int(round(control_period * 1e9))
        self.progress = BatchProgress(mission, count)
        self.logs = None
        if record:
            self.logs = (np.empty((self.rows, count, STATE_SIZE)),
                         np.empty((self.rows, count, 2)),
                         np.empty((self.rows, count), dtype=np.int64))
        # Two command buffers used in turn, so the previous command is kept for the total
        # variation without a copy.
        self.tau = np.empty((count, 2), order='F')
        self.prev_tau = np.zeros((count, 2), order='F')
        self.tracker = CurrentTracker(controller, actuators)
        self.baseline = IlosTracker(controller) \
            if controller.controller_type is ControllerType.ILOS else None
        self.bounds = command_bounds(controller, limits)
        self.nav = None
        if uses_odometry(navigation, controller, mission):
            self._odometry(navigation, run_seeds)
        self.laws = None
        self.applied_current = None   # the current the laws used with prev_tau (estimator)
        # The true position in each ball, where the supervisor does not test the true state.
        self.metrics = BatchMetrics(mission, self.x, steps, control_period,
                                    self.nav is not None or mission.tracks_entry)

    def _odometry(self, navigation: Optional[NavigationConfig],
                  run_seeds: Optional[Sequence[int]]) -> None:
        """Set up the odometry path: the navigation model, the estimator, the ball window."""
        count, control_period = self.count, self.control_period
        seeds = [0] * count if run_seeds is None else [int(s) for s in run_seeds]
        if len(seeds) != count:
            raise ConfigError(f'run_seeds has {len(seeds)} entries for {count} vehicles')
        self.nav = NavigationModel(navigation or NavigationConfig(), control_period, seeds)
        self.held = np.array(self.x, order='F')   # finite until the first sample (masked)
        self.has_sample = np.zeros(count, dtype=bool)
        self.held_time = np.full(count, np.nan)   # the stamp of each held sample (observer)
        self.estimator = StateEstimator(self.controller.estimator, self.controller.vehicle,
                                        count)
        self.step_ns = int(round(control_period * 1e9))
        self.ball_window = None
        if self.mission.ball_window > 0:
            self.ball_window = BallWindow(self.mission.ball_window, count,
                                          self.nav.stride * control_period)

    def _refresh(self, t: float) -> tuple:
        """Record switches, DP engagement and failures at t; return the law masks."""
        progress = self.progress
        self.metrics.switched(t, progress)
        # The targets, the law masks and dp_engaged_time only change with sigma.
        final_leg, failed = progress.final_leg, progress.failed
        return (bool(final_leg.all()), not final_leg.any() and not failed.any(),
                bool(failed.any()))

    def _supervise(self, k: int, t: float) -> None:
        """Run the supervisor on the true state at t_k (the transition (43), the miss rule)."""
        progress, x = self.progress, self.x
        old_sigma = self.metrics.sigma
        # With the paper's rule a screen skips the call when it would change nothing, which
        # is almost every sample.
        if (k == 0 or progress.may_change(x)) and (progress.update(t, x) or self.laws is None):
            self.laws = self._refresh(t)
        if self.metrics.entry is not None:
            self.metrics.entry.sample(x, old_sigma, self.metrics.sigma, progress.targets)

    def _sense(self, k: int, t: float):
        """Take the odometry samples delivered at t_k (estimator, supervisor); return z."""
        progress, estimator, control_period = self.progress, self.estimator, self.control_period
        changed = self.laws is None
        estimator.predict(k * self.step_ns, self.prev_tau, self.applied_current)
        for sample in self.nav.step(k, self.x):
            valid = sample.valid
            if valid.any():
                self.held[valid] = sample.state[valid]
                self.held_time[valid] = sample.stamp_step * control_period
                if self.baseline is not None:   # the single run starts it at this sample
                    self.baseline.restart_where(valid & ~self.has_sample, self.held)
                self.has_sample |= valid
                estimator.correct(sample.stamp_step * self.step_ns, sample.state, valid)
                tested = sample.state
                if self.ball_window is not None:
                    tested = self.ball_window.mean(sample.stamp_step * control_period,
                                                   sample.state, valid)
                # As the single run: the supervisor sees each sample at its stamp.
                changed |= progress.update(sample.stamp_step * control_period, tested, valid)
        old_sigma = self.metrics.sigma
        if changed:
            self.laws = self._refresh(t)
        self.metrics.entry.sample(self.x, old_sigma, self.metrics.sigma, progress.targets)
        z = self.held
        if estimator.state is not None:
            # The laws read the estimate (a vehicle without one: a placeholder, its command is
            # zeroed); the current observer the odometry samples.
            self.has_sample = estimator.has_sample.copy()
            z = np.asfortranarray(np.where(self.has_sample[:, None], estimator.state,
                                           self.held))
        return z

    def _command(self, t: float, z: np.ndarray, z_time, observed: np.ndarray) -> None:
        """Write the bounded commands of the laws into :attr:`tau`."""
        mission, controller, progress, tau = self.mission, self.controller, self.progress, \
            self.tau
        targets = progress.aim   # the way-points, or fly-over aim points
        all_final, none_final, any_failed = self.laws
        # The observer takes each new measurement once, with the command applied since the
        # previous control instant (prev_tau: zero-order hold), as the single run does.
        current = self.tracker.update(observed, z_time, self.prev_tau)
        if self.current_input:
            currents = self.plant.current
            if currents is None:
                current = (0.0, 0.0)
            else:
                current = clip_speed(*currents.velocity(t)[:2], controller.current.max_speed)
        self.applied_current = current
        if self.baseline is not None:
            tau[:, 0], tau[:, 1] = self.baseline.command(z, z_time, targets, progress.final_leg,
                                                         mission.final_radius)
        elif all_final:
            out = dp_control(z, targets, mission.final_radius, controller, current)
            tau[:, 0], tau[:, 1] = out.tau_u, out.tau_r
        elif none_final:
            out = waypoint_control(z, targets, controller, current)
            tau[:, 0], tau[:, 1] = out.tau_u, out.tau_r
        else:
            final_leg = progress.final_leg
            dp = dp_control(z, targets, mission.final_radius, controller, current)
            wp = waypoint_control(z, targets, controller, current)
            tau[:, 0] = np.where(final_leg, dp.tau_u, wp.tau_u)
            tau[:, 1] = np.where(final_leg, dp.tau_r, wp.tau_r)
        if self.nav is not None and not self.has_sample.all():
            tau[~self.has_sample] = 0.0       # no odometry yet: a zero wrench (hold)
        if any_failed:
            tau[progress.failed] = 0.0   # the goal failed: empty plan, zero wrench (hold)
        # limit_command's copysign(limit, tau) for |tau| > limit is what clip gives.
        for channel, bound in enumerate(self.bounds):
            np.clip(tau[:, channel], -bound, bound, out=tau[:, channel])

    def _advance(self, k: int, t: float, z: np.ndarray) -> None:
        """Integrate the plant over [t_k, t_k+1) with the command held (through the actuators)."""
        x, tau, h = self.x, self.tau, self.control_period / self.n_sub
        if self.actuators is not None:
            actuators, setpoint, sums = self.actuators, self.setpoint, self.act_sums
            adaptation, gains = self.adaptation, None
            if adaptation is not None:
                gains = adaptation.update(k * self.step_ns, z, self.declared_current,
                                          None if self.nav is None else self.has_sample)
            alloc = allocate_for_state(tau[:, 0], tau[:, 1], z, actuators,
                                       self.declared_current, gains)
            setpoint[:, 0], setpoint[:, 1] = alloc.rpm, alloc.rudder
            rpm_sat, rudder_sat = alloc.rpm_saturated, alloc.rudder_saturated
            if self.nav is not None and not self.has_sample.all():
                setpoint[~self.has_sample] = 0.0   # no odometry yet: stopped, neutral
                rpm_sat = rpm_sat & self.has_sample
                rudder_sat = rudder_sat & self.has_sample
            if adaptation is not None:
                adaptation.applied(setpoint[:, 0], setpoint[:, 1])
            u_r, v_r, r_w = water_relative_velocity(t, x, self.plant)
            exerted = actuator_wrench(self.xa[:, 6], self.xa[:, 7], u_r, v_r, r_w, actuators,
                                      self.plant.vehicle)
            sums['rpm_saturated'] += rpm_sat
            sums['rudder_saturated'] += rudder_sat
            sums['tau_r2'] += tau[:, 1] * tau[:, 1]
            sums['N2'] += exerted.N * exerted.N
            if k < self.steps:
                for i in range(self.n_sub):
                    self.rk4.step(t + i * h, self.xa, setpoint, h, self.actuated)
        elif k < self.steps:
            for i in range(self.n_sub):
                self.rk4.step(t + i * h, x, tau, h, self.plant)

    def run(self) -> BatchResult:
        """Run the loops to the end; return the metrics (and the samples, if recorded)."""
        x, logs, progress, control_period = self.x, self.logs, self.progress, \
            self.control_period
        for k in range(self.rows):
            t = k * control_period
            if self.nav is None:
                self._supervise(k, t)
                z, z_time, observed = x, t, x
            else:
                z = self._sense(k, t)
                z_time, observed = self.held_time, self.held
            self._command(t, z, z_time, observed)
            self.metrics.sample(k, t, x, self.tau, self.prev_tau)
            if logs is not None:
                logs[0][k], logs[1][k] = x, self.tau
                logs[2][k] = np.where(progress.failed, self.mission.n, self.metrics.sigma)
            self._advance(k, t, z)
            self.tau, self.prev_tau = self.prev_tau, self.tau
        metrics = self.metrics.results(x, progress, self.rows, self.steps,
                                       self.act_sums if self.actuators is not None else None)
        if logs is None:
            return BatchResult(metrics)
        return BatchResult(metrics, np.arange(self.rows) * control_period, *logs)
