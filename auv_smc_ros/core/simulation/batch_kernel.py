"""
The compiled batch (issue 14): one loop per vehicle, ``prange`` over the vehicles (numba).

:func:`run_vehicles` is the closed loop of
:func:`~auv_smc_ros.core.simulation.batch.simulate_batch`, one vehicle at a time
(:func:`fly_vehicle`): the way-point supervisor (the transition (43), fly-by or fly-over
passing, the miss rule and the failed goal: the functions of
:mod:`~auv_smc_ros.core.guidance.sigma_rule` that
:class:`~auv_smc_ros.core.guidance.supervisor.WaypointSupervisor` runs), the way-point law
(45)-(48) and on the last leg the DP law (14)-(18) with Lemma 1, which are the functions of
:mod:`~auv_smc_ros.core.control.scalar_laws` the nodes and the offline loop run, the command
bound, RK4 of the plant of :mod:`~auv_smc_ros.core.model.scalar_plant` and the on-line metrics of
the batch (switch times, DP engagement, time to the final ball, largest command, total
variation, energy, cross-track error per leg, hold samples, the balls the true position
entered). :mod:`~auv_smc_ros.core.simulation.compiled` compiles it and everything it calls from
this source; :func:`simulate_compiled` packs the inputs and unpacks the metrics into the
dictionaries of ``simulate_batch``.

Compiled (:func:`~auv_smc_ros.core.simulation.batch.compiled_unsupported` names what is not): the
SMC laws in every form of :class:`~auv_smc_ros.core.control.smc.ControllerConfig` (chain or printed
f_bar, envelope-aware surfaces, fin-steered DP, the Lemma-1 blend, the current allowance of the
bounds) on the exact state, without a current estimate or with the true current as the laws'
input; per-vehicle true parameters; disturbance cases 1-3 and Remark-6 currents; constant
physical currents; actuator limits; the whole supervisor (capture line, slip radius, failed
approaches and the failed goal, the ball margin, fly-over way-points). The numpy batch runs the
rest: the navigation model, the estimator, the windowed ball test, the current observer, the
ILOS baseline, the REMUS actuators, Gauss-Markov currents, recorded trajectories and
user-defined disturbances.

Agreement: run as plain Python this kernel gives the numpy batch's numbers bit for bit (a test).
Compiled, numba's ``tanh`` and ``arctan2`` come from the C library, which differs from numpy's
SIMD kernels in the last bit for some inputs; the discrete outcomes (switches, missed points,
failed goals, reached, held) agree on the tested runs, transit figures to about 1e-14, and the
chattering totals of a DP hold (total variation, energy) to :data:`CHATTER_TOLERANCE` (the
sliding mode in its boundary layer amplifies a last-bit difference).
"""

import math
from typing import List, Optional, Tuple

from auv_smc_ros.core.control.scalar_laws import clip, dp_law, hypot, waypoint_law
from auv_smc_ros.core.guidance.sigma_rule import (E_GOAL_FAILED, E_MISSED, E_REACHED,
                                                  event_capacity, EVENT_FIELDS, R_ACCEPT,
                                                  rule_parameters, S_AIM_X, S_AIM_Y, S_AIMING,
                                                  S_FAILED, S_SIGMA, start, STATE_SIZE, update)
from auv_smc_ros.core.model.currents import ConstantCurrent, StackedCurrents
from auv_smc_ros.core.model.disturbances import OceanCurrent, Pulse, Sinusoidal, Sum
from auv_smc_ros.core.model.scalar_plant import OCEAN, PULSE, rk4_step, SINUSOID, VEHICLE_COLUMNS
from auv_smc_ros.core.simulation.compiled import compiled_namespace, launch, set_threads
import numpy as np

#: Documented agreement with the numpy batch, relative: positions, distances, times and transit
#: figures (largest command, cross-track error) ...
RELATIVE_TOLERANCE = 1e-6
#: ... and the chattering totals (total variation, energy) of a DP hold.
CHATTER_TOLERANCE = 2e-2

#: Columns of the per-vehicle scalar results.
(M_BALL, M_ENGAGED, M_MAX_U, M_MAX_R, M_TV_U, M_TV_R, M_ENERGY, M_HELD, M_SIGMA, M_SWITCHES,
 M_WINDOW, M_MISSES, M_FAILED, M_VISITED, M_TURNS) = range(15)
METRIC_COUNT = 15

#: Relative margin of the squared-distance screens (core/simulation/batch.py's).
SCREEN_MARGIN = 1e-6

prange = range


def _leg_distance(px, py, ax, ay, bx, by):
    """Distance of (px, py) from the segment (a, b) (core/simulation/metrics.py leg_distance)."""
    dx, dy = bx - ax, by - ay
    length2 = dx * dx + dy * dy
    along = ((px - ax) * dx + (py - ay) * dy) / (length2 if length2 > 0.0 else 1.0)
    along = clip(along, 0.0, 1.0)
    return hypot(px - (ax + along * dx), py - (ay + along * dy))


def _farther(dx, dy, radius, screen2):
    """Tell ``hypot(dx, dy) > radius``; the squared sum against ``screen2`` skips most hypots."""
    squared = dx * dx + dy * dy
    if squared > screen2:
        return True
    return hypot(dx, dy) > radius


def _supervise(rs, t, px, py, xs, ys, rule, events, i, switches, misses, switches_out,
               missed_out):
    """
    Run the supervisor of vehicle ``i`` at ``t`` (the rule of core/guidance/sigma_rule.py).

    Writes the switch times and the indices of the missed points of the sample's events;
    returns the new counts of both and whether the goal failed at this sample.
    """
    count = update(rs, px, py, xs, ys, rule, events)
    goal_failed = False
    for k in range(count):
        kind = int(events[k * EVENT_FIELDS])
        if kind == E_REACHED or kind == E_MISSED:
            switches_out[i, switches] = t
            switches += 1
            if kind == E_MISSED:
                missed_out[i, misses] = events[k * EVENT_FIELDS + 1]
                misses += 1
        elif kind == E_GOAL_FAILED:
            goal_failed = True
    return switches, misses, goal_failed


def _command(x, rs, xs, ys, final_radius, law, has_law_current, ln, le, bound_u, bound_r):
    """
    Return the bounded command for the supervisor state ``rs``: DP at p_n, else way-point law.

    The way-point law steers for the current point or, while one is set, its fly-over aim
    point; a failed goal holds (zero wrench).
    """
    if rs[S_FAILED] != 0.0:
        return 0.0, 0.0
    last = xs.shape[0] - 1
    sigma = int(rs[S_SIGMA])
    if sigma >= last:
        out = dp_law(x[0], x[1], x[2], x[3], x[4], x[5], xs[last], ys[last], final_radius,
                     law, has_law_current, ln, le)
    else:
        tx, ty = xs[sigma], ys[sigma]
        if rs[S_AIMING] != 0.0:
            tx, ty = rs[S_AIM_X], rs[S_AIM_Y]
        out = waypoint_law(x[0], x[1], x[2], x[3], x[4], x[5], tx, ty, law, has_law_current,
                           ln, le)
    return clip(out[0], -bound_u, bound_u), clip(out[1], -bound_r, bound_r)


def entry_switch(px, py, old, sigma, xs, ys, radius, entered, all_entered):
    """
    Whether every intermediate ball passed so far was entered, at a sample sigma changed.

    The way-points ``old`` .. ``sigma`` - 1 (not p_n) count as entered when the true position
    (px, py) is within ``radius`` of them now, or, for ``old``, was while it was current
    (``entered``). Returns the new ``all_entered`` (the numpy batch's figure too).
    """
    for j in range(old, min(sigma, xs.shape[0] - 1)):
        inside = entered if j == old else False
        inside = inside or hypot(px - xs[j], py - ys[j]) <= radius
        all_entered = all_entered and inside
    return all_entered


def _close_leg(i, leg, run_max, run_sum2, run_samples, worst_out, sum2_out, samples_out):
    """Add the running cross-track figures of vehicle ``i`` to those of ``leg``."""
    if run_samples > 0.0:
        worst = worst_out[i, leg]
        worst_out[i, leg] = run_max if worst != worst else max(worst, run_max)
        sum2_out[i, leg] += run_sum2
        samples_out[i, leg] += run_samples


def fly_vehicle(i, vehicles, initial, law, xs, ys, rule, track_entry, final_radius, ball,
                hold_radius, hold_from, bound_u, bound_r, steps, control_period, substeps,
                parts, plant_current, has_plant_current, law_current, has_law_current,
                state_out, metrics_out, switches_out, missed_out, worst_out, sum2_out,
                samples_out):
    """Run the closed loop of vehicle ``i`` (:func:`run_vehicles`' arguments)."""
    n_points = xs.shape[0]
    last = n_points - 1
    fx, fy = xs[last], ys[last]
    acceptance = rule[R_ACCEPT]
    h = control_period / substeps
    # Squared radii a little larger than the exact tests': hypot and the squared sum agree
    # within a few ulp, so a point outside a screen is outside the exact test too.
    accept2 = (acceptance * (1.0 + SCREEN_MARGIN)) ** 2
    ball2 = (ball * (1.0 + SCREEN_MARGIN)) ** 2
    hold2 = (hold_radius * (1.0 + SCREEN_MARGIN)) ** 2
    q = vehicles[i]
    cn, ce = plant_current[i, 0], plant_current[i, 1]
    ln, le = law_current[i, 0], law_current[i, 1]
    x = (initial[i, 0], initial[i, 1], initial[i, 2], initial[i, 3], initial[i, 4],
         initial[i, 5])
    for leg in range(n_points):
        worst_out[i, leg] = math.nan
        sum2_out[i, leg] = 0.0
        samples_out[i, leg] = 0.0
        switches_out[i, leg] = math.nan
        missed_out[i, leg] = -1.0
    rs = np.empty(STATE_SIZE)
    start(rs, 0)
    events = np.empty(EVENT_FIELDS * event_capacity(n_points))
    sigma = switches = misses = 0
    failed = False
    failed_time = engaged = in_ball = math.nan
    entered, all_entered = False, True
    max_u = max_r = tv_u = tv_r = energy = held = window = prev_u = prev_r = 0.0
    run_max, run_sum2, run_samples = -math.inf, 0.0, 0.0
    turned = most_turned = 0.0      # metrics.waypoint_turns
    prev_psi = x[2]
    ax, ay, bx, by = initial[i, 0], initial[i, 1], xs[0], ys[0]
    for k in range(steps + 1):
        t = k * control_period
        old = sigma
        switches, misses, goal_failed = _supervise(rs, t, x[0], x[1], xs, ys, rule, events, i,
                                                   switches, misses, switches_out,
                                                   missed_out)
        sigma = int(rs[S_SIGMA])
        if goal_failed:
            failed, failed_time = True, t
        turn = (x[2] - prev_psi + math.pi) % (2.0 * math.pi) - math.pi
        turned = 0.0 if sigma != old else turned + (math.pi if turn == -math.pi else turn)
        most_turned = max(most_turned, abs(turned))
        prev_psi = x[2]
        if sigma != old or goal_failed:
            _close_leg(i, old, run_max, run_sum2, run_samples, worst_out, sum2_out,
                       samples_out)
            run_max, run_sum2, run_samples = -math.inf, 0.0, 0.0
            leg = min(sigma, last)
            if leg > 0:
                ax, ay = xs[leg - 1], ys[leg - 1]
            bx, by = xs[leg], ys[leg]
        if track_entry:
            if sigma != old:
                all_entered = entry_switch(x[0], x[1], old, sigma, xs, ys, acceptance,
                                           entered, all_entered)
                entered = False
            if sigma < last:
                entered = entered or hypot(x[0] - xs[sigma], x[1] - ys[sigma]) <= acceptance
        if sigma >= last and not failed and engaged != engaged:
            engaged = t
        tau_u, tau_r = _command(x, rs, xs, ys, final_radius, law, has_law_current, ln, le,
                                bound_u, bound_r)
        # Cross-track error on the current leg, outside the balls of both ends.
        if (not failed and _farther(x[0] - ax, x[1] - ay, acceptance, accept2)
                and _farther(x[0] - bx, x[1] - by, acceptance, accept2)):
            d = _leg_distance(x[0], x[1], ax, ay, bx, by)
            run_max = max(run_max, d)
            run_sum2 += d * d
            run_samples += 1.0
        if in_ball != in_ball and not _farther(x[0] - fx, x[1] - fy, ball, ball2):
            in_ball = t
        max_u = max(max_u, abs(tau_u))
        max_r = max(max_r, abs(tau_r))
        if k > 0:
            tv_u += abs(tau_u - prev_u)
            tv_r += abs(tau_r - prev_r)
        energy += (tau_u * tau_u + tau_r * tau_r) * control_period
        if t >= hold_from:
            window += 1.0
            if not _farther(x[0] - fx, x[1] - fy, hold_radius, hold2):
                held += 1.0
        prev_u, prev_r = tau_u, tau_r
        if k < steps:
            for j in range(substeps):
                x = rk4_step(t + j * h, x, tau_u, tau_r, h, q, cn, ce, has_plant_current, parts)
    if not failed:
        _close_leg(i, sigma, run_max, run_sum2, run_samples, worst_out, sum2_out, samples_out)
    for j in range(6):
        state_out[i, j] = x[j]
    if track_entry:
        visited = all_entered if sigma >= last else (all_entered and sigma == last - 1
                                                     and entered)
    else:
        # The exact state without a ball margin: a ball is entered when it is not missed.
        visited = sigma >= last and misses == 0
    metrics = (in_ball, engaged, max_u, max_r, tv_u, tv_r, energy, held, float(sigma),
               float(switches), window, float(misses), failed_time, 1.0 if visited else 0.0,
               most_turned)
    for j in range(METRIC_COUNT):
        metrics_out[i, j] = metrics[j]


def run_vehicles(vehicles, initial, law, xs, ys, rule, track_entry, final_radius, ball,
                 hold_radius, hold_from, bound_u, bound_r, steps, control_period, substeps,
                 parts, plant_current, has_plant_current, law_current, has_law_current,
                 state_out, metrics_out, switches_out, missed_out, worst_out, sum2_out,
                 samples_out):
    """
    Run every vehicle's closed loop; write its results into the ``*_out`` arrays.

    Parameters
    ----------
    vehicles : ndarray (N, 12)
        True vehicle rows (:data:`~auv_smc_ros.core.model.scalar_plant.VEHICLE_COLUMNS`).
    initial : ndarray (N, 6)
        Initial states.
    law : tuple
        :func:`~auv_smc_ros.core.control.scalar_laws.law_parameters` of the controller.
    xs, ys : ndarray (n,)
        The mission's way-points [m].
    rule : tuple
        :func:`~auv_smc_ros.core.guidance.sigma_rule.rule_parameters` of the mission.
    track_entry : bool
        Whether the supervisor records the entry into eps_i (ball margin, fly-over): the
        ``visited`` figure then follows the true position into the balls.
    final_radius : float
        eps_n [m] (the DP law's).
    ball : float
        Radius of the final ball of the metrics [m].
    hold_radius, hold_from : float
        The hold figures: radius [m] and start [s] of the window.
    bound_u, bound_r : float
        Command bounds [N, N m].
    steps, control_period, substeps
        Control periods, their length [s] and RK4 steps per period.
    parts : ndarray (K, 4)
        The disturbance table of :mod:`~auv_smc_ros.core.model.scalar_plant`.
    plant_current, law_current : ndarray (N, 2)
        Constant physical current, and the laws' current input, per vehicle [m/s].
    has_plant_current, has_law_current : bool
        Whether there is a physical current (else still water) and a current input (else the
        laws' still-water model).
    state_out, metrics_out, switches_out, missed_out, worst_out, sum2_out, samples_out
        (N, 6) final states, (N, METRIC_COUNT) scalars, (N, n) switch times and indices of the
        missed points, and per leg the largest cross-track error (NaN: none), its sum of
        squares and sample count.

    """
    for i in prange(vehicles.shape[0]):
        fly_vehicle(i, vehicles, initial, law, xs, ys, rule, track_entry, final_radius, ball,
                    hold_radius, hold_from, bound_u, bound_r, steps, control_period, substeps,
                    parts, plant_current, has_plant_current, law_current, has_law_current,
                    state_out, metrics_out, switches_out, missed_out, worst_out, sum2_out,
                    samples_out)


def disturbance_table(disturbance) -> Optional[np.ndarray]:
    """Return the parts table of a built-in disturbance (no rows: none), None if not built in."""
    if disturbance is None:
        return np.zeros((0, 4))
    parts = disturbance.parts if isinstance(disturbance, Sum) else (disturbance,)
    rows = []
    for part in parts:
        if type(part) is OceanCurrent:
            rows.append((OCEAN, part.v_north, part.v_east, 0.0))
        elif type(part) is Sinusoidal:
            rows.append((SINUSOID, part.amplitude, 0.0, 0.0))
        elif type(part) is Pulse:
            rows.append((PULSE, part.amplitude, part.t_on, part.t_off))
        else:
            return None
    return np.array(rows, dtype=float).reshape(-1, 4)


def constant_currents(currents, count: int) -> Optional[Tuple[np.ndarray, bool]]:
    """
    Return the physical current per vehicle (N, 2) [m/s] and whether there is one at all.

    None when some current varies in time (Gauss-Markov: the numpy batch).
    """
    if currents is None:
        return np.zeros((count, 2)), False
    if isinstance(currents, ConstantCurrent):
        return np.tile([currents.v_north, currents.v_east], (count, 1)), True
    if isinstance(currents, StackedCurrents) and all(
            c is None or isinstance(c, ConstantCurrent) for c in currents.currents):
        return np.array([(0.0, 0.0) if c is None else (c.v_north, c.v_east)
                         for c in currents.currents], dtype=float).reshape(count, 2), True
    return None


def simulate_compiled(mission, law: tuple, true_vehicle, initial: np.ndarray, parts: np.ndarray,
                      plant_current: Tuple[np.ndarray, bool],
                      law_current: Optional[np.ndarray], steps: int, control_period: float,
                      substeps: int, bounds: Tuple[float, float], ball: float,
                      hold_radius: float, hold_from: float,
                      threads: Optional[int] = None, interpreted: bool = False) -> List[dict]:
    """
    Run the compiled kernel and return the metrics of ``simulate_batch``, one dict a vehicle.

    ``true_vehicle``: the stacked VehicleParams (fields (N,)); ``law_current``: the laws'
    current input per vehicle (N, 2) [m/s], None: no estimate; ``threads``: of ``prange``
    (None: numba's default, all cores); ``interpreted``: run this source in plain Python (slow:
    the tests' check that it is the numpy batch bit for bit, with or without numba).
    """
    run = run_vehicles if interpreted else compiled_namespace(__name__)['run_vehicles']
    count = initial.shape[0]
    vehicles = np.ascontiguousarray(np.column_stack(
        [np.broadcast_to(np.asarray(getattr(true_vehicle, name), dtype=float), (count,))
         for name in VEHICLE_COLUMNS]))
    n = mission.n
    state = np.empty((count, 6))
    scalars = np.empty((count, METRIC_COUNT))
    switch_times, missed, worst, sum2, samples = (np.empty((count, n)) for _ in range(5))
    has_law_current = law_current is not None
    law_current = np.zeros((count, 2)) if law_current is None else law_current
    if not interpreted:
        set_threads(threads)
    points = np.asarray(mission.waypoints, dtype=float)
    args = (vehicles, np.ascontiguousarray(initial, dtype=float), law,
            np.ascontiguousarray(points[:, 0]), np.ascontiguousarray(points[:, 1]),
            rule_parameters(mission), bool(mission.tracks_entry), float(mission.final_radius),
            float(ball), float(hold_radius), float(hold_from), float(bounds[0]),
            float(bounds[1]), int(steps), float(control_period), int(substeps), parts,
            np.ascontiguousarray(plant_current[0], dtype=float), bool(plant_current[1]),
            np.ascontiguousarray(law_current, dtype=float), has_law_current, state, scalars,
            switch_times, missed, worst, sum2, samples)
    if interpreted:
        run(*args)
    else:
        launch(run, *args)
    final = mission.waypoints[-1]
    distance = np.hypot(state[:, 0] - final[0], state[:, 1] - final[1])
    speed = np.hypot(state[:, 3], state[:, 4])
    rows = steps + 1
    metrics = []
    for i in range(count):
        sigma, switches = int(scalars[i, M_SIGMA]), int(scalars[i, M_SWITCHES])
        in_ball, engaged = scalars[i, M_BALL], scalars[i, M_ENGAGED]
        misses, failed = int(scalars[i, M_MISSES]), not np.isnan(scalars[i, M_FAILED])
        visited = bool(scalars[i, M_VISITED])
        metrics.append({
            'switch_times': [float(t) for t in switch_times[i, :switches]],
            'dp_engaged_time': None if np.isnan(engaged) else float(engaged),
            'time_to_ball': None if np.isnan(in_ball) else float(in_ball),
            'final_distance': float(distance[i]),
            'final_speed': float(speed[i]),
            'max_abs_tau_u': float(scalars[i, M_MAX_U]),
            'max_abs_tau_r': float(scalars[i, M_MAX_R]),
            'tv_tau_u': float(scalars[i, M_TV_U]),
            'tv_tau_r': float(scalars[i, M_TV_R]),
            'control_energy': float(scalars[i, M_ENERGY]),
            'duration': float(steps * control_period),
            'samples': rows,
            'missed_waypoints': [int(j) for j in missed[i, :misses]],
            'goal_failed': failed,
            'goal_failed_time': float(scalars[i, M_FAILED]) if failed else None,
            'cross_track_max': [None if v != v else float(v) for v in worst[i]],
            'cross_track_rms': [float(np.sqrt(s / c)) if c else None
                                for s, c in zip(sum2[i], samples[i])],
            'reached': bool(sigma >= n - 1 and not misses and not failed
                            and distance[i] <= ball),
            'held': bool(distance[i] <= hold_radius),
            'visited': visited,
            'reached_held': bool(sigma >= n - 1 and visited and not misses and not failed
                                 and distance[i] <= hold_radius),
            'hold_fraction': float(scalars[i, M_HELD] / scalars[i, M_WINDOW]),
            'waypoint_turns': float(scalars[i, M_TURNS]) / (2.0 * np.pi),
        })
    return metrics


#: The functions :mod:`auv_smc_ros.core.simulation.compiled` compiles; PARALLEL: with ``prange``.
COMPILED = ('_leg_distance', '_farther', '_supervise', '_command', 'entry_switch', '_close_leg',
            'fly_vehicle', 'run_vehicles')
PARALLEL = ('run_vehicles',)
#: Compiled inline into the kernel.
INLINE = ('_farther', '_leg_distance', '_supervise', '_command', 'entry_switch', '_close_leg',
          'fly_vehicle')
