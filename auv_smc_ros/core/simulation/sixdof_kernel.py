"""
The compiled 6-DOF batch (issue 21): one closed loop per vehicle, ``prange`` over the vehicles.

:func:`fly_sixdof` is :func:`~auv_smc_ros.core.simulation.sixdof_loop.simulate_sixdof` for one
vehicle written in the scalar sources, step for step in its order: the way-point supervisor
(:mod:`~auv_smc_ros.core.guidance.sigma_rule`, as
:class:`~auv_smc_ros.core.guidance.supervisor.WaypointSupervisor` runs it), the horizontal
state (:func:`~auv_smc_ros.core.model.sixdof_scalar.horizontal`), the paper's way-point and DP
laws (:mod:`~auv_smc_ros.core.control.scalar_laws`, the final laws with the loiter's steerage
speed, the loiter's way-point law towards the aim point of
:func:`~auv_smc_ros.core.guidance.depth_scalar.loiter_aim`) on the current observer's estimate
(:mod:`~auv_smc_ros.core.control.current_observer_scalar`), the true current or none, the
command limits of :func:`~auv_smc_ros.core.control.command.limit_command`, the leg's depth
reference or, loitering, the final leg's glide continued along the arc flown
(:mod:`~auv_smc_ros.core.guidance.depth_scalar`), the diving law
(:func:`~auv_smc_ros.core.control.diving_scalar.diving_moment`, the true current or still
water), a failed goal's ``on_failure: surface`` (zero demands, or
:func:`~auv_smc_ros.core.model.sixdof_allocation.surface_values`), and RK4 of the 6-DOF plant of
:mod:`~auv_smc_ros.core.model.sixdof_scalar`, with ideal actuators or through the allocator
(:func:`~auv_smc_ros.core.model.sixdof_allocation.allocation_values`) and the REMUS propeller,
rudder and stern planes. Every sample is written into a row of :data:`RECORD_COLUMNS` (the
columns of a :class:`~auv_smc_ros.core.simulation.sixdof_loop.SixDofTrajectory`), so the
metrics of a batch run are those of the single run, computed by the same functions.

What it runs: constant (or no) physical currents per vehicle, the true current as the laws'
input (``controller.current.input: truth``), the observer's estimate or no estimate, the SMC
laws, stop or loiter at the goal, hold or surface on a failed goal. What it does not
(:func:`~auv_smc_ros.core.simulation.sixdof_batch.sixdof_unsupported` names it; the batch then
flies the single-vehicle loop): the ILOS baseline, a Gauss-Markov current.

Agreement: run as plain Python (``interpreted``) the kernel gives ``simulate_sixdof``'s
trajectory bit for bit (a test). Compiled, numba takes ``tanh``, ``atan2`` and ``hypot`` from the
C library, which may differ from numpy's and CPython's in the last bit; the tests bound the
difference.
"""

import math

from auv_smc_ros.core.control.current_observer_scalar import (O_V_EAST, O_V_NORTH,
                                                              observer_advance, observer_begin)
from auv_smc_ros.core.control.diving_scalar import diving_moment, MODE_SURFACE
from auv_smc_ros.core.control.scalar_laws import dp_law, waypoint_law
from auv_smc_ros.core.guidance.depth_scalar import (along_track, glide_reference, leg_reference,
                                                    loiter_aim)
from auv_smc_ros.core.guidance.sigma_rule import (event_capacity, EVENT_FIELDS, S_AIM_X,
                                                  S_AIM_Y, S_AIMING, S_FAILED, S_SIGMA, start,
                                                  STATE_SIZE, update)
from auv_smc_ros.core.model.sixdof_allocation import allocation_values, surface_values
from auv_smc_ros.core.model.sixdof_scalar import (actuated_rk4_step, actuator_wrench,
                                                  horizontal, rk4_step, rotation)
from auv_smc_ros.core.simulation.compiled import compiled_namespace, launch, set_threads
import numpy as np

#: Columns of a record row: the state (12), tau (3), the nine reference and law terms of
#: ``SixDofTrajectory`` (depth reference, target, slope, pitch reference, diving sigma, e, beta,
#: S1, S2), the four integers (sigma, mode, diving mode, loitering) and the actuators' twelve.
C_STATE, C_TAU, C_AUX, C_INTS, C_ACTUATORS = 0, 12, 15, 24, 28
RECORD_COLUMNS = 40
#: Floats per recorded event: kind, way-point index, distance [m], time [s].
EVENT_RECORD = 4
#: Columns of the per-vehicle status: events written, time of divergence (NaN: none).
T_EVENTS, T_DIVERGED = range(2)
#: The horizontal laws' current input: none (the still-water model), the true current
#: (``controller.current.input: truth``, the diving law's too), the current observer's estimate.
INPUT_NONE, INPUT_TRUTH, INPUT_OBSERVER = range(3)

prange = range


def limit(tau_u: float, tau_r: float, limit_u: float, limit_r: float) -> tuple:
    """Return the command of :func:`~auv_smc_ros.core.control.command.limit_command`."""
    if not (math.isfinite(tau_u) and math.isfinite(tau_r)):
        return 0.0, 0.0
    if abs(tau_u) > limit_u:
        tau_u = math.copysign(limit_u, tau_u)
    if abs(tau_r) > limit_r:
        tau_r = math.copysign(limit_r, tau_r)
    return tau_u, tau_r


def velocity_ne(s) -> tuple:
    """Return the horizontal ground velocity ``(x_dot, y_dot)`` in {n} [m/s] of the 12-state."""
    rot = rotation(s[3], s[4], s[5])
    u, v, w = s[6], s[7], s[8]
    return rot[0] * u + rot[1] * v + rot[2] * w, rot[3] * u + rot[4] * v + rot[5] * w


def horizontal_law(h, rs, sigma, plan, loitering, xs, ys, final_radius, law, final_law,
                   loiter_law, station, has_current, ln, le) -> tuple:
    """Return the horizontal laws' ``(tau_u, tau_r, mode, e, beta, S1, S2)`` (_Loop's)."""
    last = xs.shape[0] - 1
    if loitering and plan == 1:
        ax, ay = loiter_aim(h[0], h[1], h[2], xs[last], ys[last], station[1], station[2],
                            station[3] != 0.0)
        return waypoint_law(h[0], h[1], h[2], h[3], h[4], h[5], ax, ay, loiter_law,
                            has_current, ln, le)
    if plan == 0:
        return 0.0, 0.0, 0, 0.0, 0.0, 0.0, 0.0
    tx, ty = xs[sigma], ys[sigma]
    if rs[S_AIMING] != 0.0:
        tx, ty = rs[S_AIM_X], rs[S_AIM_Y]
    if plan == 1:
        return dp_law(h[0], h[1], h[2], h[3], h[4], h[5], tx, ty, final_radius, final_law,
                      has_current, ln, le)
    return waypoint_law(h[0], h[1], h[2], h[3], h[4], h[5], tx, ty, law, has_current, ln, le)


def leg_ends(sigma, xs, ys, zs, x0, y0, z0) -> tuple:
    """Return ``(x, y, z)`` of leg ``sigma``'s start and end (depth.leg_points) [m]."""
    j = min(max(sigma, 0), xs.shape[0] - 1)
    if j == 0:
        return x0, y0, z0, xs[0], ys[0], zs[0]
    return xs[j - 1], ys[j - 1], zs[j - 1], xs[j], ys[j], zs[j]


def leg_depth(x, sigma, xs, ys, zs, x0, y0, z0, glide) -> tuple:
    """Return the depth reference of leg ``sigma`` (depth.leg_points and leg_reference)."""
    a = leg_ends(sigma, xs, ys, zs, x0, y0, z0)
    vx, vy = velocity_ne(x)
    return leg_reference(x[0], x[1], vx, vy, a[0], a[1], a[2], a[3], a[4], a[5], glide[0],
                         glide[1])


def loiter_depth(x, arc, arc_start, goal, glide) -> tuple:
    """Return the loiter's depth reference: the final leg's glide at ``arc`` metres flown."""
    vx, vy = velocity_ne(x)
    return glide_reference(arc, arc_start, goal, math.hypot(vx, vy), glide[0], glide[1])


def loiter_start(x, sigma, xs, ys, zs, x0, y0, z0) -> tuple:
    """Return ``(arc_start, arc)``: the final leg's start depth and along-track distance."""
    a = leg_ends(sigma, xs, ys, zs, x0, y0, z0)
    return a[2], max(along_track(x[0], x[1], a[0], a[1], a[3], a[4]), 0.0)


def laws_current(law_input, ob, v_north, v_east) -> tuple:
    """Return the horizontal laws' ``(has_current, V_north, V_east)`` (_Loop.command's)."""
    if law_input == INPUT_TRUTH:
        return True, v_north, v_east
    if law_input == INPUT_OBSERVER:
        return True, ob[O_V_NORTH], ob[O_V_EAST]
    return False, 0.0, 0.0


def actuate(x, xa, tau_u, tau_q, tau_r, surfacing, c, act, cn, ce, declared) -> tuple:
    """Return the allocator's command ``(rpm, rudder, stern)`` and the actuators' log row."""
    if surfacing:
        alloc = surface_values(x, act, declared[0], declared[1])
    else:
        alloc = allocation_values(x, tau_u, tau_q, tau_r, act, declared[0], declared[1])
    wrench = actuator_wrench(x, xa[12], xa[13], xa[14], c, act, cn, ce)
    logged = (alloc[0], alloc[1], alloc[2], xa[12], xa[13], xa[14], wrench[0], wrench[4],
              wrench[5], 1.0 if alloc[6] else 0.0, 1.0 if alloc[7] else 0.0,
              1.0 if alloc[8] else 0.0)
    return (alloc[0], alloc[1], alloc[2]), logged


def write_row(row, x, tau, aux, ints) -> None:
    """Write one sample: the state, tau, the nine reference and law terms, the four ints."""
    for j in range(12):
        row[C_STATE + j] = x[j]
    for j in range(3):
        row[C_TAU + j] = tau[j]
    for j in range(9):
        row[C_AUX + j] = aux[j]
    for j in range(4):
        row[C_INTS + j] = ints[j]


def record_events(i, rs, x, t, xs, ys, rule, buffer, events_out, count) -> int:
    """Run the supervisor at ``t`` and append its events to vehicle ``i``'s; return the count."""
    if rs[S_FAILED] != 0.0:
        return count
    written = update(rs, x[0], x[1], xs, ys, rule, buffer)
    for k in range(written):
        if count < events_out.shape[1]:
            for j in range(EVENT_FIELDS):
                events_out[i, count, j] = buffer[k * EVENT_FIELDS + j]
            events_out[i, count, EVENT_FIELDS] = t
        count += 1
    return count


def fly_sixdof(i, vehicles, initial, nominals, acts, law, final_law, loiter_law, gains, glide,
               station, xs, ys, zs, rule, final_radius, reach, limits, steps, control_period,
               substeps, plant_current, law_current, law_input, observer, surface, declared,
               actuated, record, events_out, status_out):
    """Run the closed loop of vehicle ``i`` (:func:`run_sixdof_vehicles`' arguments)."""
    last = xs.shape[0] - 1
    c, nominal, act = vehicles[i], nominals[i], acts[i]
    cn, ce = plant_current[i, 0], plant_current[i, 1]
    dn, de = 0.0, 0.0                 # the diving law's current: the current input's only
    if law_input == INPUT_TRUTH:
        dn, de = law_current[i, 0], law_current[i, 1]
    h_step = control_period / substeps
    x = (initial[i, 0], initial[i, 1], initial[i, 2], initial[i, 3], initial[i, 4],
         initial[i, 5], initial[i, 6], initial[i, 7], initial[i, 8], initial[i, 9],
         initial[i, 10], initial[i, 11])
    xa = x + (0.0, 0.0, 0.0)
    x0, y0, z0 = x[0], x[1], x[2]
    rs = np.empty(STATE_SIZE)
    start(rs, 0)
    buffer = np.empty(EVENT_FIELDS * event_capacity(xs.shape[0]))
    ob = observer_begin(horizontal(x), 0.0, 0.0, 0.0)
    loitering, began = False, False
    arc, arc_start, lx, ly = 0.0, 0.0, 0.0, 0.0
    tau_u, tau_r, count = 0.0, 0.0, 0
    status_out[i, T_DIVERGED] = math.nan
    for k in range(steps + 1):
        t = k * control_period
        count = record_events(i, rs, x, t, xs, ys, rule, buffer, events_out, count)
        failed = rs[S_FAILED] != 0.0
        sigma = int(rs[S_SIGMA])
        plan = 0 if failed else last + 1 - sigma
        h = horizontal(x)
        if law_input == INPUT_OBSERVER and k > 0:   # the command applied since t_k-1
            ob = observer_advance(ob, h, t, tau_u, law, observer)
        has, vn, ve = laws_current(law_input, ob, dn, de)
        if station[0] != 0.0 and plan == 1 and not loitering:
            loitering = math.hypot(h[0] - xs[last], h[1] - ys[last]) <= reach
        out = horizontal_law(h, rs, sigma, plan, loitering, xs, ys, final_radius, law,
                             final_law, loiter_law, station, has, vn, ve)
        tau_u, tau_r = limit(out[0], out[1], limits[0], limits[1])
        if loitering and plan == 1:
            if not began:
                arc_start, arc = loiter_start(x, sigma, xs, ys, zs, x0, y0, z0)
                began = True
            else:
                arc += math.hypot(x[0] - lx, x[1] - ly)
            lx, ly = x[0], x[1]
            ref = loiter_depth(x, arc, arc_start, zs[last], glide)
        else:
            ref = leg_depth(x, sigma, xs, ys, zs, x0, y0, z0, glide)
        dive = diving_moment(x, ref[0], ref[1], ref[2], ref[3], tau_u, tau_r, nominal, gains,
                             dn, de)
        surfacing = surface and failed        # on_failure: surface, the diving law off
        tau = (0.0, 0.0, 0.0) if surfacing else (tau_u, dive[0], tau_r)
        write_row(record[i, k], x, tau,
                  (ref[0], ref[4], ref[1], dive[3], dive[2], out[3], out[4], out[5], out[6]),
                  (float(last + 1 if failed else sigma), float(out[2]),
                   float(MODE_SURFACE if surfacing else dive[1]), 1.0 if loitering else 0.0))
        if actuated:
            command, logged = actuate(x, xa, tau[0], tau[1], tau[2], surfacing, c, act, cn, ce,
                                      declared)
            for j in range(12):
                record[i, k, C_ACTUATORS + j] = logged[j]
            if k < steps:
                for _ in range(substeps):
                    xa = actuated_rk4_step(xa, command, h_step, c, act, cn, ce)
                x = (xa[0], xa[1], xa[2], xa[3], xa[4], xa[5], xa[6], xa[7], xa[8], xa[9],
                     xa[10], xa[11])
        elif k < steps:
            wrench = (tau[0], 0.0, 0.0, 0.0, tau[1], tau[2])
            for _ in range(substeps):
                x = rk4_step(x, wrench, h_step, c, cn, ce)
        finite = True
        for j in range(12):
            finite = finite and math.isfinite(x[j])
        if not finite:
            status_out[i, T_DIVERGED] = t
            break
    status_out[i, T_EVENTS] = float(count)


def run_sixdof_vehicles(vehicles, initial, nominals, acts, law, final_law, loiter_law, gains,
                        glide, station, xs, ys, zs, rule, final_radius, reach, limits, steps,
                        control_period, substeps, plant_current, law_current, law_input,
                        observer, surface, declared, actuated, record, events_out, status_out):
    """
    Run every vehicle's 6-DOF closed loop; write its samples into ``record``.

    Parameters
    ----------
    vehicles : ndarray (N, COEFFICIENT_COUNT)
        True vehicles' coefficient rows (:mod:`~auv_smc_ros.core.model.sixdof_scalar`).
    initial : ndarray (N, 12)
        Initial states.
    nominals : ndarray (N, COEFFICIENT_COUNT)
        The diving law's nominal vehicle of each.
    acts : ndarray (N, ACTUATOR_COUNT)
        The REMUS actuators' coefficients of each (any values with ideal actuators).
    law, final_law, loiter_law : tuple
        :func:`~auv_smc_ros.core.control.scalar_laws.law_parameters` of the controller, of
        the final laws (the loiter's steerage speed) and of the loiter's way-point law.
    gains : tuple
        :func:`~auv_smc_ros.core.control.diving_scalar.gain_parameters`.
    glide : (float, float)
        ``(max_slope, blend)`` of the glide path.
    station : (float, float, float, float)
        Loiter (1.0) or stop (0.0), radius [m], aim distance [m], clockwise (1.0 or 0.0).
    xs, ys, zs : ndarray (n,)
        Way-points and their depths [m].
    rule : tuple
        :func:`~auv_smc_ros.core.guidance.sigma_rule.rule_parameters` of the mission.
    final_radius, reach : float
        eps_n [m] and the loiter's start radius eps_n + BALL_TOLERANCE [m].
    limits : (float, float)
        The command limits (the actuator limits and the default bound) [N, N m].
    steps, control_period, substeps
        Control periods, T_c [s] and RK4 steps per period.
    plant_current, law_current : ndarray (N, 2)
        Constant physical current and the true current input per vehicle (clipped) [m/s].
    law_input : int
        The horizontal laws' current: :data:`INPUT_NONE`, :data:`INPUT_TRUTH` (both laws take
        ``law_current``) or :data:`INPUT_OBSERVER` (the observer's estimate; the diving law
        still water, as with INPUT_NONE).
    observer : tuple
        :func:`~auv_smc_ros.core.control.current_observer_scalar.observer_parameters` (the
        nominal vehicle is ``law``'s).
    surface : bool
        ``mission.on_failure: surface``: once the goal has failed, zero demands (ideal) or
        :func:`~auv_smc_ros.core.model.sixdof_allocation.surface_values` (REMUS actuators).
    declared : (float, float)
        The current the allocator assumes [m/s].
    actuated : bool
        Through the REMUS actuators (else ideal).
    record, events_out, status_out
        (N, steps + 1, RECORD_COLUMNS) samples, (N, E, EVENT_RECORD) events, (N, 2) status.

    """
    for i in prange(vehicles.shape[0]):
        fly_sixdof(i, vehicles, initial, nominals, acts, law, final_law, loiter_law, gains, glide,
                   station, xs, ys, zs, rule, final_radius, reach, limits, steps,
                   control_period, substeps, plant_current, law_current, law_input, observer,
                   surface, declared, actuated, record, events_out, status_out)


def run_kernel(args: tuple, threads=None, interpreted: bool = False) -> None:
    """Call :func:`run_sixdof_vehicles` compiled (or in plain Python) with ``args``."""
    if interpreted:
        run_sixdof_vehicles(*args)
        return
    run = compiled_namespace(__name__)['run_sixdof_vehicles']
    set_threads(threads)
    launch(run, *args)


#: The functions :mod:`auv_smc_ros.core.simulation.compiled` compiles; PARALLEL: with ``prange``.
COMPILED = ('limit', 'velocity_ne', 'horizontal_law', 'leg_ends', 'leg_depth', 'loiter_depth',
            'loiter_start', 'laws_current', 'actuate', 'write_row', 'record_events',
            'fly_sixdof', 'run_sixdof_vehicles')
PARALLEL = ('run_sixdof_vehicles',)

__all__ = ['C_ACTUATORS', 'C_AUX', 'C_INTS', 'C_STATE', 'C_TAU', 'EVENT_RECORD',
           'INPUT_NONE', 'INPUT_OBSERVER', 'INPUT_TRUTH', 'limit', 'RECORD_COLUMNS', 'run_kernel',
           'run_sixdof_vehicles', 'T_DIVERGED', 'T_EVENTS']
