"""
The control laws of one vehicle in plain floats: the one source of the laws (issue 14).

The DP law (14)-(18) with Lemma 1 (9)-(10), the way-point law (45)-(48), the bearing surfaces,
f_bar (7) in its chain-rule and printed forms, the current-aware model terms and the fin-steered
DP of :mod:`auv_smc_ros.core.control.smc`, written as functions of floats, tuples and ints only: no
dataclass, no module argument, no array. Two things run this source:

* plain Python: :func:`auv_smc_ros.core.control.smc.dp_control` and
  :func:`~auv_smc_ros.core.control.smc.waypoint_control` call :func:`dp_law` and
  :func:`waypoint_law` for one vehicle, so the controller node, the offline loop
  (:mod:`auv_smc_ros.core.simulation.simulate`) and ``rerun`` execute these lines;
* numba: :mod:`auv_smc_ros.core.simulation.compiled` compiles the same function objects (their code
  with the helpers rebound to their compiled copies) into the batch kernel of
  :mod:`auv_smc_ros.core.simulation.batch_kernel`, one vehicle per ``prange`` iteration.

The numpy formulation in :mod:`~auv_smc_ros.core.control.smc` (the laws broadcast over a vehicle
axis) is the batch's fallback when numba is absent or a feature is not compiled; a test checks that
both give the same commands.

``tanh``, ``atan2`` and ``hypot`` are numpy's on one float, as the numpy batch computes them
(numpy's SIMD kernels differ from :mod:`math`'s in the last bit for some inputs): in plain
Python the laws stay bit for bit equal to the numpy batch. Compiled, numba takes them from the
C library, which can differ in the last bit (the documented tolerance of the compiled batch).

The laws' parameters are one tuple of floats, :func:`law_parameters` of a
:class:`~auv_smc_ros.core.control.config.ControllerConfig` (indices ``P_*`` below); a current
estimate is ``(has_current, v_north, v_east)`` (has_current False: the paper's still-water model).
"""

import math

import numpy as np

#: Indices into the law-parameter tuple: the nominal vehicle.
P_M1, P_M2, P_M3, P_A1, P_A2, P_A3, P_XU, P_YV, P_NR, P_MASS, P_XUDOT, P_YVDOT = range(12)
#: The bounds (D1, D2, D3 plus the current allowance), Lemma 1, the f_bar form (1: chain).
P_D1, P_D2, P_D3, P_K1, P_K2, P_RADIUS, P_BLEND, P_CHAIN = range(12, 20)
#: DP gains (15)-(18).
P_DP_K, P_DP_C1, P_DP_C2, P_DP_W1, P_DP_W2, P_DP_PHI, P_DP_SETTLE, P_DP_TURN, P_DP_STEER = \
    range(20, 29)
#: Way-point gains (45)-(48).
P_WP_UD, P_WP_C, P_WP_W1, P_WP_W2, P_WP_PHI, P_WP_TURN = range(29, 35)
#: Fin-steered DP: the share of the along-hull current added to the steerage speed.
P_DP_STEER_CURRENT = 35
#: Length of the tuple.
PARAMETER_COUNT = 36

#: The ControlMode values (core/control/smc.py), as plain ints.
MODE_WAYPOINT, MODE_DP, MODE_LEMMA1 = 1, 2, 3

#: Below this speed [m/s] a current estimate gives no heading to hold (fin DP).
MIN_CURRENT_FOR_HEADING = 0.02


def tanh(value: float) -> float:
    """Return numpy's tanh of one float."""
    return float(np.tanh(value))


def atan2(y: float, x: float) -> float:
    """Return numpy's arctan2 of two floats [rad]."""
    return float(np.arctan2(y, x))


def hypot(x: float, y: float) -> float:
    """Return numpy's hypot of two floats."""
    return float(np.hypot(x, y))


def clip(value: float, low: float, high: float) -> float:
    """Return ``value`` limited to [low, high] (NaN stays NaN, as np.clip)."""
    return low if value < low else high if value > high else value


def sat(s: float, phi: float) -> float:
    """Saturate with the boundary layer of (36): clip(s / phi, -1, 1), replacing sign(s)."""
    return clip(s / phi, -1.0, 1.0)


def wrap(angle: float) -> float:
    """Wrap an angle [rad] to (-pi, pi] (Python's % is numpy's floor mod)."""
    wrapped = (angle + math.pi) % (2.0 * math.pi) - math.pi
    return math.pi if wrapped == -math.pi else wrapped


def model_terms(psi: float, u: float, v: float, r: float, p: tuple, has_current: bool,
                v_north: float, v_east: float) -> tuple:
    """
    Return the nominal model terms ``(surge [N], sway [m/s^2], yaw [N m])`` the laws cancel.

    Still water (``has_current`` False): eq. (2) as printed. With a current estimate
    ``(v_north, v_east)`` [m/s]: Fossen's relative-motion forces on ``nu - R^T V_c``
    (:func:`~auv_smc_ros.core.model.vehicle.relative_forces`, the current taken as constant).
    """
    if not has_current:
        return (p[P_XU] * u + p[P_A1] * v * r,
                p[P_M2] * (p[P_YV] * v + p[P_A2] * u * r),
                p[P_NR] * r + p[P_A3] * u * v)
    cos_psi, sin_psi = math.cos(psi), math.sin(psi)
    u_c = v_north * cos_psi + v_east * sin_psi
    v_c = v_east * cos_psi - v_north * sin_psi
    u_r, v_r = u - u_c, v - v_c
    uc_dot = r * v_c + 0.0
    vc_dot = 0.0 - r * u_c
    force_x = (p[P_XU] * u_r + p[P_MASS] * v * r - p[P_YVDOT] * v_r * r
               - p[P_XUDOT] * uc_dot)
    force_y = (p[P_YV] * v_r - p[P_MASS] * u * r + p[P_XUDOT] * u_r * r
               - p[P_YVDOT] * vc_dot)
    return force_x, p[P_M2] * force_y, p[P_NR] * r + p[P_A3] * u_r * v_r


def bearing_surface(beta: float, beta_dot: float, slope: float, turn_rate: float) -> tuple:
    """
    Return the bearing surface and the derivative of its beta term: ``(S2, dsigma/dbeta)``.

    The paper's ``S2 = beta_dot + c beta`` (16)/(46) for ``turn_rate`` 0, else the
    envelope-aware ``beta_dot + rho tanh(c beta / rho)`` (:func:`~auv_smc_ros.core.control.smc.
    bearing_surface`).
    """
    if turn_rate <= 0.0:
        return beta_dot + slope * beta, slope
    th = tanh(slope * beta / turn_rate)
    return beta_dot + turn_rate * th, slope * (1.0 - th * th)


def fbar(u: float, v: float, e_safe: float, cos_b: float, sin_b: float, e_dot: float,
         beta_dot: float, tau_u: float, p: tuple, terms: tuple) -> float:
    """Drift term f_bar of beta_ddot, eqs. (6)-(7): chain rule or as printed [rad/s^2]."""
    kinematic = (e_safe * beta_dot * (u * cos_b + v * sin_b)
                 - e_dot * (u * sin_b - v * cos_b)) / (e_safe * e_safe)
    sway = terms[1]
    yaw = p[P_M3] * terms[2]
    if p[P_CHAIN] != 0.0:
        surge = p[P_M1] * (terms[0] + tau_u)
        return kinematic + (sin_b * surge - cos_b * sway) / e_safe - yaw
    surge = p[P_M1] * terms[0]
    return kinematic + (sin_b * surge - cos_b * sway) / (e_safe * e_safe) - yaw


def yaw_law(u: float, v: float, e_safe: float, beta: float, cos_b: float, sin_b: float,
            e_dot: float, beta_dot: float, tau_u: float, slope: float, w2: float, phi: float,
            turn_rate: float, p: tuple, terms: tuple) -> tuple:
    """Yaw torque of (18)/(48) on the bearing surface: ``(tau_r [N m], S2 [rad/s])``."""
    s2, dsigma = bearing_surface(beta, beta_dot, slope, turn_rate)
    divisor = e_safe if p[P_CHAIN] != 0.0 else e_safe * e_safe
    gain = (p[P_D1] + p[P_D2]) / divisor + p[P_D3] + w2
    f = fbar(u, v, e_safe, cos_b, sin_b, e_dot, beta_dot, tau_u, p, terms)
    tau_r = (-f - dsigma * beta_dot - gain * sat(s2, phi)) / -p[P_M3]
    return tau_r, s2


def lemma1_law(u: float, r: float, p: tuple, terms: tuple) -> tuple:
    """Apply the e = 0 branch, Lemma 1 (9)-(10): drive u and r to zero: ``(tau_u, tau_r)``."""
    phi = p[P_DP_PHI]
    return (-terms[0] - p[P_K1] / p[P_M1] * sat(u, phi),
            -terms[2] - p[P_K2] / p[P_M3] * sat(r, phi))


def errors(px: float, py: float, psi: float, u: float, v: float, r: float, xd: float,
           yd: float, p: tuple) -> tuple:
    """
    Return the error terms both laws start from, eqs. (3) and (5).

    ``(e, beta, at_goal, e_safe, cos beta, sin beta, e_dot, beta_dot)``: e below the Lemma-1
    radius is ``at_goal``, and ``e_safe`` (1 there) replaces e in the divisions.
    """
    dx, dy = xd - px, yd - py
    e = hypot(dx, dy)
    beta = wrap(atan2(dy, dx) - psi)
    at_goal = e < p[P_RADIUS]
    e_safe = 1.0 if at_goal else e
    cos_b, sin_b = math.cos(beta), math.sin(beta)
    e_dot = -u * cos_b - v * sin_b
    beta_dot = (u * sin_b - v * cos_b) / e_safe - r
    return e, beta, at_goal, e_safe, cos_b, sin_b, e_dot, beta_dot


def with_lemma1(u: float, r: float, e: float, at_goal: bool, mode: int, tau_u: float,
                tau_r: float, p: tuple, terms: tuple) -> tuple:
    """
    Take the Lemma-1 commands where e is below its radius: ``(tau_u, tau_r, mode)``.

    With a blend width > 0 the commands blend from Lemma 1 at the radius to the law at radius
    + blend (weight ``3 s^2 - 2 s^3``); the mode is LEMMA1 where the weight is below 1/2.
    """
    blend = p[P_BLEND]
    if blend > 0.0:
        if e < p[P_RADIUS] + blend:
            s = clip((e - p[P_RADIUS]) / blend, 0.0, 1.0)
            weight = s * s * (3.0 - 2.0 * s)
            tau_u0, tau_r0 = lemma1_law(u, r, p, terms)
            tau_u = weight * tau_u + (1.0 - weight) * tau_u0
            tau_r = weight * tau_r + (1.0 - weight) * tau_r0
            at_goal = weight < 0.5
    elif at_goal:
        tau_u, tau_r = lemma1_law(u, r, p, terms)
    return tau_u, tau_r, MODE_LEMMA1 if at_goal else mode


def heading_error(psi: float, has_current: bool, v_north: float, v_east: float) -> float:
    """Heading error to into-the-current, wrapped [rad]; 0 without a large enough estimate."""
    if not has_current:
        return 0.0
    if hypot(v_north, v_east) <= MIN_CURRENT_FOR_HEADING:
        return 0.0
    return wrap(psi - atan2(-v_east, -v_north))


def dp_law(px: float, py: float, psi: float, u: float, v: float, r: float, xd: float,
           yd: float, eps: float, p: tuple, has_current: bool, v_north: float,
           v_east: float) -> tuple:
    """
    Dynamic-positioning law, eqs. (14)-(18), with the Lemma-1 branch for e ~ 0.

    Parameters
    ----------
    px, py, psi, u, v, r : float
        Measured state [m, m, rad, m/s, m/s, rad/s].
    xd, yd : float
        Goal [m].
    eps : float
        Radius of the goal neighbourhood (14) [m].
    p : tuple
        :func:`law_parameters` of the controller.
    has_current, v_north, v_east : bool, float, float
        Current estimate in the earth frame [m/s]; has_current False: the paper's law.

    Returns
    -------
    tuple
        ``(tau_u [N], tau_r [N m], mode, e [m], beta [rad], S1 [m/s], S2 [rad/s])``.

    """
    e, beta, at_goal, e_safe, cos_b, sin_b, e_dot, beta_dot = errors(px, py, psi, u, v, r,
                                                                     xd, yd, p)
    terms = model_terms(psi, u, v, r, p, has_current, v_north, v_east)
    k, c1, steer_speed = p[P_DP_K], p[P_DP_C1], p[P_DP_STEER]
    w1, phi = p[P_DP_W1], p[P_DP_PHI]
    if steer_speed > 0.0:
        # Fin-steered DP (core/control/smc.py _fin_dp): never slower than u_s outside the ball,
        # creep inside it and hold the heading into the current.
        outside = e > eps
        th = tanh(k * (e - eps))
        tanh_ref = c1 * th
        floor = steer_speed
        if has_current and p[P_DP_STEER_CURRENT] > 0.0:
            # The least speed through the water: u_s plus a following current along the hull
            # (a head current is not taken off: the vehicle must still close the distance).
            floor = steer_speed + p[P_DP_STEER_CURRENT] * max(
                v_north * math.cos(psi) + v_east * math.sin(psi), 0.0)
        steer = tanh_ref < floor
        creep = steer_speed * (e / eps) * clip(cos_b, 0.0, 1.0)
        if outside:
            u_ref = floor if steer else tanh_ref
            u_ref_dot = 0.0 if steer else c1 * k * e_dot * (1.0 - th * th)
        else:
            u_ref, u_ref_dot = creep, 0.0
        s1 = u - u_ref
        tau_u = -terms[0] + (u_ref_dot - (p[P_D1] + w1) * sat(s1, phi)) / p[P_M1]
        if outside:
            tau_r, s2 = yaw_law(u, v, e_safe, beta, cos_b, sin_b, e_dot, beta_dot, tau_u,
                                p[P_DP_C2], p[P_DP_W2], phi, p[P_DP_TURN], p, terms)
        else:
            s2 = r + p[P_DP_C2] * heading_error(psi, has_current, v_north, v_east)
            tau_r = -terms[2] - (p[P_DP_C2] * r + p[P_DP_W2] * sat(s2, phi)) / p[P_M3]
    else:
        settle = p[P_DP_SETTLE]
        e_tilde = e - (eps if settle == 0.0 else max(eps - settle, 0.0))    # (14)
        th = tanh(k * e_tilde)
        s1 = u - c1 * th                                                     # (15)
        sech2 = 1.0 - th * th
        tau_u = -terms[0] + (c1 * k * e_dot * sech2 - (p[P_D1] + w1) * sat(s1, phi)) / p[P_M1]
        tau_r, s2 = yaw_law(u, v, e_safe, beta, cos_b, sin_b, e_dot, beta_dot, tau_u,
                            p[P_DP_C2], p[P_DP_W2], phi, p[P_DP_TURN], p, terms)
    tau_u, tau_r, mode = with_lemma1(u, r, e, at_goal, MODE_DP, tau_u, tau_r, p, terms)
    return tau_u, tau_r, mode, e, beta, s1, s2


def waypoint_law(px: float, py: float, psi: float, u: float, v: float, r: float, xd: float,
                 yd: float, p: tuple, has_current: bool, v_north: float,
                 v_east: float) -> tuple:
    """
    Way-point (transit) law, eqs. (45)-(48), towards ``(xd, yd)``; arguments as :func:`dp_law`.

    The Lemma-1 branch is still taken below the Lemma-1 radius, for safety.
    """
    e, beta, at_goal, e_safe, cos_b, sin_b, e_dot, beta_dot = errors(px, py, psi, u, v, r,
                                                                     xd, yd, p)
    terms = model_terms(psi, u, v, r, p, has_current, v_north, v_east)
    s1 = u - p[P_WP_UD]                                                      # (45)
    tau_u = -terms[0] - (p[P_D1] + p[P_WP_W1]) * sat(s1, p[P_WP_PHI]) / p[P_M1]   # (47)
    tau_r, s2 = yaw_law(u, v, e_safe, beta, cos_b, sin_b, e_dot, beta_dot, tau_u, p[P_WP_C],
                        p[P_WP_W2], p[P_WP_PHI], p[P_WP_TURN], p, terms)     # (46), (48)
    tau_u, tau_r, mode = with_lemma1(u, r, e, at_goal, MODE_WAYPOINT, tau_u, tau_r, p, terms)
    return tau_u, tau_r, mode, e, beta, s1, s2


def law_parameters(vehicle, bounds, config) -> tuple:
    """
    Pack a controller's nominal vehicle, bounds and gains into the laws' tuple of floats.

    Parameters
    ----------
    vehicle : VehicleParams
        The nominal model (scalar fields).
    bounds : (float, float, float)
        The switching-gain bounds (``ControllerConfig.bounds``).
    config : ControllerConfig
        Gains, Lemma 1 and the f_bar form.

    """
    dp, wp = config.dp, config.waypoint
    values = (vehicle.M1, vehicle.M2, vehicle.M3, vehicle.a1, vehicle.a2, vehicle.a3,
              vehicle.X_u, vehicle.Y_v, vehicle.N_r, vehicle.m, vehicle.X_udot, vehicle.Y_vdot,
              bounds[0], bounds[1], bounds[2], config.K1, config.K2, config.lemma1_radius,
              config.lemma1_blend, 1.0 if config.fbar_form.value == 'chain' else 0.0,
              dp.k, dp.c1, dp.c2, dp.W1, dp.W2, dp.phi, dp.settle, dp.turn_rate,
              dp.steerage_speed, wp.u_d, wp.c, wp.W1, wp.W2, wp.phi, wp.turn_rate,
              dp.steerage_current)
    return tuple(float(value) for value in values)


#: The functions :mod:`auv_smc_ros.core.simulation.compiled` compiles (law_parameters stays
#: Python).
COMPILED = ('tanh', 'atan2', 'hypot', 'clip', 'sat', 'wrap', 'model_terms', 'bearing_surface',
            'fbar', 'yaw_law', 'lemma1_law', 'errors', 'with_lemma1', 'heading_error', 'dp_law',
            'waypoint_law')
#: Compiled inline into the batch kernel's loop (core/simulation/compiled.py).
INLINE = ('dp_law', 'waypoint_law')
