"""Figures of merit of a closed-loop run (the metrics JSON of ``simulate`` and ``mission``)."""

import math
from typing import Dict, List, Optional, Sequence

from auv_smc_ros.core.guidance.waypoints import BALL_TOLERANCE, EventKind
import numpy as np

#: On a navigation solution the goal is held when the true position is within eps_n + this
#: [m] (issue 15: the navigation error of the medium level) ...
HOLD_MARGIN = 0.5
#: ... over the last this many seconds of the run [s].
HOLD_WINDOW = 30.0


def switch_times(t: np.ndarray, sigma: np.ndarray) -> list:
    """List the times [s] at which sigma advanced, in order (repeated for multi-index jumps)."""
    steps = np.diff(np.asarray(sigma, dtype=np.int64))
    times = []
    for k in np.flatnonzero(steps > 0):
        times.extend([float(t[k + 1])] * int(steps[k]))
    return times


def closest_approaches(state: np.ndarray, sigma: np.ndarray,
                       waypoints: np.ndarray) -> np.ndarray:
    """
    Return, per intermediate way-point, the TRUE position's closest approach while current [m].

    Way-point j (j < n - 1) is current at sample k when ``sigma[k-1] <= j <= sigma[k]`` (the
    sample at which sigma passed it included; sigma starts at 0). ``sigma`` as the metrics use
    it: the point the goal failed at after a failure. Returns (n - 1,) floats, inf for a
    way-point that was never current.
    """
    state = np.asarray(state, dtype=float)
    sigma = np.asarray(sigma, dtype=np.int64)
    waypoints = np.asarray(waypoints, dtype=float).reshape(-1, 2)
    previous = np.concatenate(([0], sigma[:-1]))
    closest = np.full(max(waypoints.shape[0] - 1, 0), np.inf)
    for j in range(closest.size):
        current = (previous <= j) & (j <= sigma)
        if current.any():
            closest[j] = np.hypot(state[current, 0] - waypoints[j, 0],
                                  state[current, 1] - waypoints[j, 1]).min()
    return closest


def balls_entered(state: np.ndarray, sigma: np.ndarray, waypoints: np.ndarray,
                  acceptance_radius: float) -> np.ndarray:
    """
    Tell, per intermediate way-point, whether the TRUE position entered its ball while current.

    It was entered when its :func:`closest_approaches` is within ``acceptance_radius`` (eps_i).
    On the exact state every REACHED way-point is entered; on a navigation solution the
    supervisor switches on the odometry, and this is the test on the truth (issue 15).
    Returns (n - 1,) bools.
    """
    return closest_approaches(state, sigma, waypoints) <= acceptance_radius


def heading_step(previous, psi):
    """Return ``psi - previous`` wrapped to (-pi, pi] [rad] (floats or arrays, same bits)."""
    wrapped = np.mod(np.asarray(psi, dtype=float) - previous + math.pi, 2.0 * math.pi) - math.pi
    return np.where(wrapped == -math.pi, math.pi, wrapped)


def waypoint_turns(psi: np.ndarray, sigma: np.ndarray) -> float:
    """
    Return the most the vehicle turned while one way-point was its target [turns].

    The heading increments of the samples, summed from each change of sigma (the switch
    sample's own increment starts nothing: the sum restarts at 0 there); the largest absolute
    running sum over the run, over 2 pi. A vehicle that circles a way-point it cannot enter,
    or spins out, turns more than once round; a lawn-mower's corner is a quarter or a half.
    """
    psi = np.asarray(psi, dtype=float)
    sigma = np.asarray(sigma, dtype=np.int64)
    if psi.size < 2:
        return 0.0
    steps = heading_step(psi[:-1], psi[1:])
    switches = np.flatnonzero(sigma[1:] != sigma[:-1])
    peak = 0.0
    for index, segment in enumerate(np.split(steps, switches)):
        values = segment if index == 0 else segment[1:]
        if values.size:
            peak = max(peak, float(np.max(np.abs(np.cumsum(values)))))
    return peak / (2.0 * math.pi)


def total_variation(signal: np.ndarray) -> float:
    """Sum of |signal[k+1] - signal[k]|: the chattering figure [units of the signal]."""
    signal = np.asarray(signal, dtype=float)
    return float(np.abs(np.diff(signal)).sum()) if signal.size > 1 else 0.0


def missed_waypoints(state: np.ndarray, sigma: np.ndarray, waypoints: np.ndarray,
                     acceptance_radius: float) -> List[int]:
    """
    Return the intermediate way-points that sigma passed while the vehicle was outside the ball.

    sigma advances at sample k from the state of sample k; a way-point j it passed there is
    missed when ``hypot(x_k - p_j) > eps_i`` (the test of (43), so a reached point never counts).
    """
    state = np.asarray(state, dtype=float)
    sigma = np.asarray(sigma, dtype=np.int64)
    waypoints = np.asarray(waypoints, dtype=float).reshape(-1, 2)
    last = waypoints.shape[0] - 1
    missed = []
    for k in np.flatnonzero(np.diff(sigma) > 0) + 1:
        for j in range(max(int(sigma[k - 1]), 0), min(int(sigma[k]), last)):
            if np.hypot(state[k, 0] - waypoints[j, 0],
                        state[k, 1] - waypoints[j, 1]) > acceptance_radius:
                missed.append(j)
    return missed


def actuator_summary(rpm_saturated: float, rudder_saturated: float, tau_r2: float,
                     exerted_N2: float, samples: int) -> Dict[str, float]:
    """
    Return the actuator figures of an ``actuators: remus`` run, from sums over its samples.

    ``rpm_saturated_fraction`` and ``rudder_saturated_fraction``: the share of control
    instants at which the allocator clipped the propeller speed or the rudder angle (or had no
    flow over the rudder); ``yaw_demand_rms`` [N m]: RMS of the law's tau_r;
    ``yaw_exerted_rms`` [N m]: RMS of the yaw moment the rudder actually exerted.
    """
    return {'rpm_saturated_fraction': float(rpm_saturated) / samples,
            'rudder_saturated_fraction': float(rudder_saturated) / samples,
            'yaw_demand_rms': math.sqrt(float(tau_r2) / samples),
            'yaw_exerted_rms': math.sqrt(float(exerted_N2) / samples)}


def leg_distance(px, py, ax, ay, bx, by):
    """
    Distance [m] of the points (px, py) from the segments (a, b): the cross-track error.

    Elementwise over arrays (the samples of a run, or the vehicles of a batch at one sample),
    with the same operations either way. A segment of zero length gives the distance to a.
    """
    dx, dy = bx - ax, by - ay
    length2 = dx * dx + dy * dy
    along = ((px - ax) * dx + (py - ay) * dy) / np.where(length2 > 0.0, length2, 1.0)
    along = np.clip(along, 0.0, 1.0)
    return np.hypot(px - (ax + along * dx), py - (ay + along * dy))


def leg_starts(waypoints: np.ndarray, start) -> np.ndarray:
    """Return the start point of each leg: leg i runs from p_i-1 (the start for i = 0) to p_i."""
    waypoints = np.asarray(waypoints, dtype=float).reshape(-1, 2)
    return np.vstack((np.asarray(start, dtype=float).reshape(1, 2), waypoints[:-1]))


def off_ends(px, py, ax, ay, bx, by, radius: float):
    """Tell which points are farther than ``radius`` [m] from both ends of their segment."""
    return (np.hypot(px - ax, py - ay) > radius) & (np.hypot(px - bx, py - by) > radius)


def cross_track(state: np.ndarray, sigma: np.ndarray, waypoints: np.ndarray,
                radius: float = 0.0):
    """
    Largest and RMS cross-track error [m] per leg, over the samples flown on that leg.

    Leg i is the segment from p_i-1 (the initial position for i = 0) to p_i, flown while sigma
    is i, outside the balls of radius ``radius`` (eps_i) around both ends: inside them the
    distance says where the vehicle entered or left a ball, not how it held the leg. Samples
    after a goal failure (sigma = n) count on no leg. A leg without a sample has NaN.
    """
    state = np.asarray(state, dtype=float)
    sigma = np.asarray(sigma, dtype=np.int64)
    waypoints = np.asarray(waypoints, dtype=float).reshape(-1, 2)
    n = waypoints.shape[0]
    starts = leg_starts(waypoints, state[0, :2])
    on_leg = sigma < n
    index = np.where(on_leg, sigma, 0)
    ends = (starts[index, 0], starts[index, 1], waypoints[index, 0], waypoints[index, 1])
    distance = leg_distance(state[:, 0], state[:, 1], *ends)
    on_leg = on_leg & off_ends(state[:, 0], state[:, 1], *ends, radius)
    worst, rms = [], []
    for leg in range(n):
        values = distance[on_leg & (sigma == leg)]
        worst.append(float(values.max()) if values.size else float('nan'))
        # A running sum (the batch's order of additions, so both give the same bits).
        rms.append(float(np.sqrt(np.cumsum(values * values)[-1] / values.size))
                   if values.size else float('nan'))
    return worst, rms


def compute_metrics(t, state, tau, sigma, waypoints, final_radius: float,
                    control_period: float, acceptance_radius: Optional[float] = None,
                    events: Optional[Sequence] = None) -> Dict[str, object]:
    """
    Metrics of a run.

    Parameters
    ----------
    t : ndarray (K,)
        Sample times [s].
    state : ndarray (K, 6)
        ``[x, y, psi, u, v, r]`` samples.
    tau : ndarray (K, 2)
        Commands (tau_u [N], tau_r [N m]) held over each period.
    sigma : ndarray (K,)
        Current way-point index (0-based); ``n`` from the sample at which the goal was
        declared failed (:class:`~auv_smc_ros.core.guidance.waypoints.MissRule`).
    waypoints : ndarray (n, 2)
        The mission's way-points [m].
    final_radius : float
        eps_n [m].
    control_period : float
        T_c [s].
    acceptance_radius : float, optional
        eps_i [m], to tell missed way-points from reached ones from the samples
        (:func:`missed_waypoints`; default: none is missed).
    events : sequence of WaypointEvent, optional
        The supervisor's events; when given, the missed way-points are its MISSED ones (the
        supervisor's own decisions, on the odometry it read, which may be noisy), not
        recomputed from the true state.

    Returns
    -------
    dict
        ``switch_times`` [s], ``dp_engaged_time`` [s] or None, ``time_to_ball`` [s] or None
        (first time the distance to p_n is within eps_n + 0.05 m), ``final_distance`` [m],
        ``final_speed`` sqrt(u^2 + v^2) [m/s], ``max_abs_tau_u`` [N], ``max_abs_tau_r`` [N m],
        ``tv_tau_u`` [N], ``tv_tau_r`` [N m] (total variation), ``control_energy``
        = sum (tau_u^2 + tau_r^2) T_c [N^2 s], ``duration`` [s], ``samples``,
        ``missed_waypoints`` (0-based indices of the way-points given up), ``goal_failed``,
        ``goal_failed_time`` [s] or None, ``cross_track_max`` and ``cross_track_rms`` (per
        leg outside the balls, :func:`cross_track` [m], None for a leg without a sample), and
        ``reached`` (every ball visited in order, none missed, the goal not failed, and the
        final distance within eps_n + 0.05 m at the end);
        ``held`` (the final distance within eps_n + :data:`HOLD_MARGIN`) and ``hold_fraction``
        (the fraction of the samples of the last :data:`HOLD_WINDOW` seconds within it);
        ``visited`` (the true position entered every intermediate ball while it was current,
        :func:`balls_entered` with eps_i; True when ``acceptance_radius`` is not given) and
        ``reached_held`` (visited, none missed, the goal not failed, and held: the way-point
        mission's success on a navigation solution, whose drift the final test allows for
        as the issue's DP target does); ``waypoint_turns`` (:func:`waypoint_turns` [turns]).

    """
    t = np.asarray(t, dtype=float)
    state = np.asarray(state, dtype=float)
    tau = np.asarray(tau, dtype=float)
    sigma = np.asarray(sigma, dtype=np.int64)
    waypoints = np.asarray(waypoints, dtype=float).reshape(-1, 2)
    last = waypoints.shape[0] - 1
    final = waypoints[-1]
    distance = np.hypot(state[:, 0] - final[0], state[:, 1] - final[1])
    failed = np.flatnonzero(sigma > last)
    if failed.size:
        # From the failure on sigma is n (no point current): the point it failed at, for the
        # switches and the engagement of the DP law.
        sigma = sigma.copy()
        sigma[failed] = sigma[failed[0] - 1] if failed[0] else 0
    engaged = np.flatnonzero(sigma >= last)
    if events is not None:
        missed = [e.index for e in events if e.kind is EventKind.MISSED]
    elif acceptance_radius is not None:
        missed = missed_waypoints(state, sigma, waypoints, acceptance_radius)
    else:
        missed = []
    in_ball = np.flatnonzero(distance <= final_radius + BALL_TOLERANCE)
    raw_sigma = np.asarray(sigma, dtype=np.int64).copy()
    if failed.size:
        raw_sigma[failed] = last + 1
    xte_max, xte_rms = cross_track(state, raw_sigma, waypoints,
                                   0.0 if acceptance_radius is None else acceptance_radius)
    final_distance = float(distance[-1])
    visited_all = engaged.size > 0 and bool(np.all(np.diff(sigma) >= 0))
    entered = True if acceptance_radius is None else bool(
        balls_entered(state, sigma, waypoints, acceptance_radius).all())
    held = bool(final_distance <= final_radius + HOLD_MARGIN)
    return {
        'switch_times': switch_times(t, sigma),
        'dp_engaged_time': float(t[engaged[0]]) if engaged.size else None,
        'time_to_ball': float(t[in_ball[0]]) if in_ball.size else None,
        'final_distance': final_distance,
        'final_speed': float(np.hypot(state[-1, 3], state[-1, 4])),
        'max_abs_tau_u': float(np.max(np.abs(tau[:, 0]))),
        'max_abs_tau_r': float(np.max(np.abs(tau[:, 1]))),
        'tv_tau_u': total_variation(tau[:, 0]),
        'tv_tau_r': total_variation(tau[:, 1]),
        'control_energy': float(np.sum(tau[:, 0] ** 2 + tau[:, 1] ** 2) * control_period),
        'duration': float(t[-1] - t[0]),
        'samples': int(t.size),
        'missed_waypoints': missed,
        'goal_failed': bool(failed.size),
        'goal_failed_time': float(t[failed[0]]) if failed.size else None,
        'cross_track_max': _none_for_nan(xte_max),
        'cross_track_rms': _none_for_nan(xte_rms),
        'reached': bool(visited_all and not missed and not failed.size
                        and final_distance <= final_radius + BALL_TOLERANCE),
        'held': held,
        'visited': entered,
        'reached_held': bool(visited_all and entered and not missed and not failed.size
                             and held),
        'hold_fraction': float(np.mean(distance[t >= t[-1] - HOLD_WINDOW]
                                       <= final_radius + HOLD_MARGIN)),
        'waypoint_turns': waypoint_turns(state[:, 2], sigma),
    }


def _none_for_nan(values) -> list:
    return [None if v != v else float(v) for v in values]


def trajectory_metrics(trajectory) -> Dict[str, object]:
    """:func:`compute_metrics` of a :class:`~auv_smc_ros.core.simulation.simulate.Trajectory`."""
    metrics = compute_metrics(trajectory.t, trajectory.state, trajectory.tau, trajectory.sigma,
                              trajectory.mission.waypoints, trajectory.mission.final_radius,
                              trajectory.control_period, trajectory.mission.acceptance_radius,
                              trajectory.events)
    act = getattr(trajectory, 'actuators', None)
    if act is not None:
        # Columns of ACTUATOR_COLUMNS: the allocator's saturation flags, the exerted moment.
        metrics.update(actuator_summary(act[:, 6].sum(), act[:, 7].sum(),
                                        float(np.sum(trajectory.tau[:, 1] ** 2)),
                                        float(np.sum(act[:, 5] ** 2)), act.shape[0]))
    return metrics
