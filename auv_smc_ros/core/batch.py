"""
The closed loop of :mod:`auv_smc_ros.core.simulate`, vectorised over N vehicles (Monte Carlo).

Every vehicle has its own true parameters (e.g. one uncertainty seed each) and shares the
mission, the controller and the disturbance case. The same core functions run here as in the
single-vehicle loop and the ROS nodes: the laws and the plant broadcast over the vehicle axis.
Metrics are accumulated on line, so memory does not grow with the run length; the full samples
can be kept for small N (``record=True``).
"""

from dataclasses import dataclass, fields
from typing import List, Optional, Sequence

from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.integrate import rk4_step
from auv_smc_ros.core.metrics import BALL_TOLERANCE
from auv_smc_ros.core.simulate import substeps
from auv_smc_ros.core.smc import ControllerConfig, dp_control, waypoint_control
from auv_smc_ros.core.vehicle import dynamics, PlantParams, STATE_SIZE, VehicleParams
from auv_smc_ros.core.waypoints import advance_batch, Mission
import numpy as np


def stack_vehicles(vehicles: Sequence[VehicleParams]) -> VehicleParams:
    """One VehicleParams whose fields are arrays of shape (N,), one entry per vehicle."""
    if not vehicles:
        raise ConfigError('a batch needs at least one vehicle')
    values = {}
    for f in fields(VehicleParams):
        column = np.array([float(getattr(v, f.name)) for v in vehicles])
        values[f.name] = column if f.name != 'length' else float(column[0])
    return VehicleParams(**values)


@dataclass(frozen=True)
class BatchResult:
    """Per-vehicle metrics (same keys as :func:`~auv_smc_ros.core.metrics.compute_metrics`)."""

    metrics: List[dict]
    t: Optional[np.ndarray] = None        #: (K,) when recorded
    state: Optional[np.ndarray] = None    #: (K, N, 6) when recorded
    tau: Optional[np.ndarray] = None      #: (K, N, 2) when recorded
    sigma: Optional[np.ndarray] = None    #: (K, N) when recorded


def simulate_batch(mission: Mission, controller: ControllerConfig,
                   vehicles: Sequence[VehicleParams], disturbance, initial_state,
                   duration: float, control_period: float,
                   integration_step: Optional[float] = None, record: bool = False) -> BatchResult:
    """
    Run N closed loops side by side.

    Parameters
    ----------
    mission, controller
        Shared by every vehicle.
    vehicles : sequence of VehicleParams
        The true plant of each vehicle (N entries).
    disturbance : callable or None
        ``d(t, x)`` broadcasting over (N, 6).
    initial_state : array_like, shape (6,) or (N, 6)
        Initial states.
    duration, control_period, integration_step : float
        As in :func:`~auv_smc_ros.core.simulate.simulate` [s].
    record : bool
        Keep every sample (memory K * N * 9 floats).

    Returns
    -------
    BatchResult

    """
    n_sub = substeps(control_period, control_period if integration_step is None
                     else integration_step)
    h = control_period / n_sub
    true = stack_vehicles(list(vehicles))
    count = len(vehicles)
    plant = PlantParams(true, disturbance)
    # Column-major state: x[:, j] (what the laws and the plant read) is contiguous.
    x = np.asfortranarray(np.broadcast_to(np.asarray(initial_state, dtype=float),
                                          (count, STATE_SIZE)))
    steps = int(round(duration / control_period))
    rows = steps + 1
    last = mission.n - 1
    final = mission.waypoints[-1]
    ball = mission.final_radius + BALL_TOLERANCE
    sigma = np.zeros(count, dtype=np.int64)
    switches = [[] for _ in range(count)]
    engaged = np.full(count, np.nan)
    in_ball = np.full(count, np.nan)
    max_tau = np.zeros((count, 2))
    tv = np.zeros((count, 2))
    energy = np.zeros(count)
    prev_tau = None
    monotone = np.ones(count, dtype=bool)
    logs = None
    if record:
        logs = (np.empty((rows, count, STATE_SIZE)), np.empty((rows, count, 2)),
                np.empty((rows, count), dtype=np.int64))
    tau = np.zeros((count, 2))
    all_engaged = all_in_ball = False
    for k in range(rows):
        t = k * control_period
        new_sigma = advance_batch(x[:, :2], sigma, mission)
        changed = np.flatnonzero(new_sigma != sigma)
        for i in changed:
            switches[i].extend([t] * int(new_sigma[i] - sigma[i]))
        monotone &= new_sigma >= sigma
        sigma = new_sigma
        targets = mission.waypoints[sigma]
        final_leg = sigma >= last
        tau = np.empty((count, 2), order='F')
        if np.all(final_leg):
            out = dp_control(x, targets, mission.final_radius, controller)
            tau[:, 0], tau[:, 1] = out.tau_u, out.tau_r
        elif not np.any(final_leg):
            out = waypoint_control(x, targets, controller)
            tau[:, 0], tau[:, 1] = out.tau_u, out.tau_r
        else:
            dp = dp_control(x, targets, mission.final_radius, controller)
            wp = waypoint_control(x, targets, controller)
            tau[:, 0] = np.where(final_leg, dp.tau_u, wp.tau_u)
            tau[:, 1] = np.where(final_leg, dp.tau_r, wp.tau_r)
        if not all_engaged:
            engaged[np.isnan(engaged) & final_leg] = t
            all_engaged = not np.isnan(engaged).any()
        distance = np.hypot(x[:, 0] - final[0], x[:, 1] - final[1])
        if not all_in_ball:
            in_ball[np.isnan(in_ball) & (distance <= ball)] = t
            all_in_ball = not np.isnan(in_ball).any()
        np.maximum(max_tau, np.abs(tau), out=max_tau)
        if prev_tau is not None:
            tv += np.abs(tau - prev_tau)
        prev_tau = tau
        energy += (tau[:, 0] ** 2 + tau[:, 1] ** 2) * control_period
        if logs is not None:
            logs[0][k], logs[1][k], logs[2][k] = x, tau, sigma
        if k < steps:
            for i in range(n_sub):
                x = rk4_step(dynamics, t + i * h, x, tau, h, plant)
    distance = np.hypot(x[:, 0] - final[0], x[:, 1] - final[1])
    speed = np.hypot(x[:, 3], x[:, 4])
    metrics = []
    for i in range(count):
        reached = bool(monotone[i] and sigma[i] >= last and distance[i] <= ball)
        metrics.append({
            'switch_times': switches[i],
            'dp_engaged_time': None if np.isnan(engaged[i]) else float(engaged[i]),
            'time_to_ball': None if np.isnan(in_ball[i]) else float(in_ball[i]),
            'final_distance': float(distance[i]),
            'final_speed': float(speed[i]),
            'max_abs_tau_u': float(max_tau[i, 0]),
            'max_abs_tau_r': float(max_tau[i, 1]),
            'tv_tau_u': float(tv[i, 0]),
            'tv_tau_r': float(tv[i, 1]),
            'control_energy': float(energy[i]),
            'duration': float(steps * control_period),
            'samples': rows,
            'reached': reached,
        })
    if logs is None:
        return BatchResult(metrics)
    return BatchResult(metrics, np.arange(rows) * control_period, logs[0], logs[1], logs[2])


def simulate_scenario_seeds(scenario, seeds: Sequence[int], record: bool = False,
                            disturbance=None) -> BatchResult:
    """
    Batch of one :class:`~auv_smc_ros.core.scenario.Scenario` over uncertainty seeds.

    Vehicle ``i`` is ``scenario.with_overrides(seed=seeds[i]).true_vehicle()``, exactly the
    plant of the single run for that seed.
    """
    vehicles = [scenario.with_overrides(seed=int(s)).true_vehicle() for s in seeds]
    if disturbance is None:
        disturbance = scenario.plant().disturbance
    return simulate_batch(scenario.mission, scenario.controller, vehicles, disturbance,
                          scenario.initial_state, scenario.duration, scenario.control_period,
                          scenario.integration_step, record=record)
