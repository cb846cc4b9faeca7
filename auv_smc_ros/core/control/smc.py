"""
Sliding-mode control laws: dynamic positioning (14)-(18) with Lemma 1, way-point law (45)-(48).

All laws take ``x`` of shape ``(6,)`` or ``(N, 6)`` and a target of shape ``(2,)`` or
``(N, 2)``. One vehicle runs the scalar laws of :mod:`auv_smc_ros.core.control.scalar_laws`, the
one source of the laws, which the compiled batch compiles too (issue 14); N vehicles run the numpy
formulation below, which broadcasts over the vehicle axis (the batch's fallback; the same
commands bit for bit, a test checks it). The controller uses the *nominal* vehicle parameters
it is given; the plant may differ (model uncertainty).

Erratum (PAPER_NOTES 1): the paper's beta-double-dot (4), (6), (7) divides the ``u_dot`` and
``v_dot`` terms by ``e**2`` instead of ``e`` and drops the ``tau_u`` term that ``u_dot`` contains.
The default :attr:`FbarForm.CHAIN` uses the exact chain rule of (5)::

    beta_ddot = [e beta_dot (u cos b + v sin b) - e_dot (u sin b - v cos b)] / e**2
                + (sin b u_dot - cos b v_dot) / e - r_dot

so f_bar includes ``M1 sin(b)/e (X_u u + a1 v r + tau_u)`` and the switching gain of (18)/(48) is
``D1/e + D2/e + D3``. :attr:`FbarForm.PAPER` reproduces the printed (7) and gain literally.

The laws are total over finite inputs: no operation raises (squares are products, which give
inf where ``**`` raises OverflowError), so a finite but absurd state gives at worst a
non-finite command, which the command path
(:func:`~auv_smc_ros.core.control.command.limit_command`) turns into a zero wrench. The nodes
refuse such states before (:mod:`auv_smc_ros.core.bounds`).

Currents (issue 10): the laws take an optional estimate of the current ``(V_north, V_east)``
[m/s] in the earth frame. With it, the nominal model terms that the laws cancel (the surge
force of (17)/(47), the sway and yaw dynamics inside f_bar, the Lemma-1 terms) are those of
the vehicle in that current, :func:`~auv_smc_ros.core.model.vehicle.relative_forces` on the
water-relative velocity ``nu_r = nu - R(psi)^T V_c``, while the kinematics (3)-(5) stay on the
measured ground velocity. Without it (None) the laws are the paper's, bit for bit. Where the
estimate comes from is :mod:`auv_smc_ros.core.control.current_observer`; the bounds D_i can also be
raised by the model error a given current causes
(:class:`~auv_smc_ros.core.control.config.CurrentCompensation`, ``bound_speed``).

The configuration the laws read is :class:`~auv_smc_ros.core.control.config.ControllerConfig`;
the law for a plan (SMC by the number of way-points left, or the ILOS baseline) and the zero
wrench of an empty plan are in :mod:`auv_smc_ros.core.control.command`.
"""

import enum
from typing import NamedTuple, Optional

from auv_smc_ros.core.control import scalar_laws
from auv_smc_ros.core.control.config import ControllerConfig, FbarForm
from auv_smc_ros.core.geometry import columns, error_coordinates, error_rates, math_for, wrap_angle
from auv_smc_ros.core.model.vehicle import relative_forces, VehicleParams
import numpy as np


class ControlMode(enum.IntEnum):
    """What the controller is doing; the integer values are published in diagnostics."""

    HOLD = 0       #: no plan, or disabled: zero wrench
    WAYPOINT = 1   #: transit law (45)-(48)
    DP = 2         #: dynamic-positioning law (17)-(18), e != 0 branch
    LEMMA1 = 3     #: e = 0 branch of (17)-(18), Lemma 1 (9)-(10)


class ControlOutput(NamedTuple):
    """Result of a control law (arrays broadcast like the state's leading axes)."""

    tau_u: np.ndarray   #: surge force [N]
    tau_r: np.ndarray   #: yaw torque [N m]
    mode: np.ndarray    #: ControlMode value(s)
    e: np.ndarray       #: distance to the target [m]
    beta: np.ndarray    #: bearing of the target [rad]
    s1: np.ndarray      #: surge sliding variable S1 (15) or S1_bar (45) [m/s]
    s2: np.ndarray      #: bearing sliding variable S2 (16) or S2_bar (46) [rad/s]


def sat(s, phi: float, m=np):
    """Saturate with the boundary layer of (36): clip(s / phi, -1, 1), replacing sign(s)."""
    return m.clip(s / phi, -1.0, 1.0)


class ModelTerms(NamedTuple):
    """The nominal model terms the laws cancel (everything in eq. (2) but tau)."""

    surge: object   #: X [N]: (m - X_udot) u_dot = X + tau_u
    sway: object    #: v_dot [m/s^2]
    yaw: object     #: N [N m]: (Iz - N_rdot) r_dot = N + tau_r


def model_terms(x: np.ndarray, vehicle: VehicleParams, current=None) -> ModelTerms:
    """
    Return the nominal model terms at state ``x``, in still water or in a current.

    Parameters
    ----------
    x : ndarray, shape (..., 6)
        Measured state (ground velocity).
    vehicle : VehicleParams
        Nominal model.
    current : (V_north, V_east), optional
        Current estimate in the earth frame [m/s] (floats, or arrays (N,)), taken as constant:
        :func:`~auv_smc_ros.core.model.vehicle.relative_forces` on the water-relative velocity.
        None: eq. (2) as printed (``X_u u + a1 v r``, ``M2 (Y_v v + a2 u r)``, ``N_r r + a3 u
        v``).

    """
    u, v, r = columns(x, 3, 4, 5)
    if current is None:
        return ModelTerms(vehicle.X_u * u + vehicle.a1 * v * r,
                          vehicle.M2 * (vehicle.Y_v * v + vehicle.a2 * u * r),
                          vehicle.N_r * r + vehicle.a3 * u * v)
    m = math_for(x)
    psi = columns(x, 2)[0]
    cos_psi, sin_psi = m.cos(psi), m.sin(psi)
    v_north, v_east = current
    u_c = v_north * cos_psi + v_east * sin_psi
    v_c = v_east * cos_psi - v_north * sin_psi
    force_x, force_y, moment_n = relative_forces(vehicle, u, v, r, (u_c, v_c, 0.0, 0.0))
    return ModelTerms(force_x, vehicle.M2 * force_y, moment_n)


def fbar(x: np.ndarray, e_safe, beta, e_dot, beta_dot, tau_u, vehicle: VehicleParams,
         form: FbarForm = FbarForm.CHAIN, cos_sin=None, terms: Optional[ModelTerms] = None):
    """
    Drift term f_bar of beta_ddot = f_bar + g_bar tau_r + disturbance terms, eqs. (6)-(7).

    Parameters
    ----------
    x : ndarray, shape (..., 6)
        State.
    e_safe, beta, e_dot, beta_dot : array_like
        Error coordinates and rates, eqs. (3), (5); ``e_safe`` > 0.
    tau_u : array_like
        Surge force [N] that will be applied with the yaw torque (used by the chain form only).
    vehicle : VehicleParams
        Model parameters.
    form : FbarForm
        :attr:`FbarForm.CHAIN` (exact, default) or :attr:`FbarForm.PAPER` (as printed).
    cos_sin : (array_like, array_like), optional
        ``(cos(beta), sin(beta))`` when the caller has them already.
    terms : ModelTerms, optional
        The model terms (:func:`model_terms`; default: still water).

    Returns
    -------
    array_like
        f_bar [rad/s^2].

    """
    u, v, r = columns(x, 3, 4, 5)
    if cos_sin is None:
        m = math_for(x)
        cos_sin = m.cos(beta), m.sin(beta)
    if terms is None:
        terms = model_terms(x, vehicle)
    cos_b, sin_b = cos_sin
    kinematic = (e_safe * beta_dot * (u * cos_b + v * sin_b)
                 - e_dot * (u * sin_b - v * cos_b)) / (e_safe * e_safe)
    sway = terms.sway
    yaw = vehicle.M3 * terms.yaw
    if form is FbarForm.CHAIN:
        surge = vehicle.M1 * (terms.surge + tau_u)
        return kinematic + (sin_b * surge - cos_b * sway) / e_safe - yaw
    surge = vehicle.M1 * terms.surge
    return kinematic + (sin_b * surge - cos_b * sway) / (e_safe * e_safe) - yaw


def g_bar(vehicle: VehicleParams):
    """Input gain of beta_ddot in tau_r, eq. (8): g_bar = -M3 [1/(kg m^2)]."""
    return -vehicle.M3


def bearing_switching_gain(e_safe, config: ControllerConfig):
    """Bound of the disturbance terms of beta_ddot: D1/e + D2/e + D3 (paper form: over e^2)."""
    divisor = e_safe if config.fbar_form is FbarForm.CHAIN else e_safe * e_safe
    d1, d2, d3 = config.bounds
    return (d1 + d2) / divisor + d3


def bearing_surface(beta, beta_dot, slope: float, turn_rate: float, m=np):
    """
    Return the bearing surface and the derivative of its beta term: ``(S2, dsigma/dbeta)``.

    The paper's surface (16)/(46) is ``S2 = beta_dot + c beta``: on it the bearing decays at
    ``-c beta``, a bearing rate that grows with the bearing and that a rudder, whose moment
    falls with the square of the speed, cannot give (at 0.5 m/s the REMUS rudder gives
    0.4 N m where the law asks 10). The envelope-aware surface with ``turn_rate = rho > 0``,
    ``S2 = beta_dot + rho tanh(c beta / rho)``, is the same near beta = 0 (slope c) but never
    asks for a bearing rate above rho, so the turn it plans is one the fins can fly (turning
    radius u / rho): the surface stays reachable and the law's demand within the envelope.
    Its beta term's derivative ``c (1 - tanh^2)`` replaces c in the equivalent control.
    """
    if turn_rate <= 0.0:
        return beta_dot + slope * beta, slope
    th = m.tanh(slope * beta / turn_rate)
    return beta_dot + turn_rate * th, slope * (1.0 - th * th)


def _yaw_law(x, e_safe, beta, e_dot, beta_dot, tau_u, slope, w2, phi, config, cos_sin, m,
             terms, turn_rate: float = 0.0):
    """Yaw torque of (18)/(48) on the bearing surface of :func:`bearing_surface`."""
    vehicle = config.vehicle
    s2, dsigma = bearing_surface(beta, beta_dot, slope, turn_rate, m)
    gain = bearing_switching_gain(e_safe, config) + w2
    f = fbar(x, e_safe, beta, e_dot, beta_dot, tau_u, vehicle, config.fbar_form, cos_sin,
             terms)
    tau_r = (-f - dsigma * beta_dot - gain * sat(s2, phi, m)) / g_bar(vehicle)
    return tau_r, s2


def lemma1_law(x: np.ndarray, config: ControllerConfig, current=None,
               terms: Optional[ModelTerms] = None):
    """
    Apply the e = 0 branch, Lemma 1 eqs. (9)-(10): drive u and r to zero.

    sign() is replaced by the DP boundary layer sat(., phi) as everywhere else (Remark 5).
    ``current`` (or the ``terms`` computed with it) as in :func:`model_terms`. Returns
    ``(tau_u, tau_r)``.
    """
    x = np.asarray(x, dtype=float)
    vehicle, phi, m = config.vehicle, config.dp.phi, math_for(x)
    u, v, r = columns(x, 3, 4, 5)
    if terms is None:
        terms = model_terms(x, vehicle, current)
    tau_u = -terms.surge - config.K1 / vehicle.M1 * sat(u, phi, m)
    tau_r = -terms.yaw - config.K2 / vehicle.M3 * sat(r, phi, m)
    return tau_u, tau_r


def _errors(x, target, config: ControllerConfig):
    """
    Return the state array, the math namespace and the error terms both laws start from.

    The terms are e, beta (3), the Lemma-1 mask (e below its radius), e kept away from zero
    for the divisions, (cos beta, sin beta), and e_dot, beta_dot (5).
    """
    x = np.asarray(x, dtype=float)
    target = np.asarray(target, dtype=float)
    m = math_for(x) if target.ndim == 1 else np   # floats for one vehicle (geometry notes)
    e, beta = error_coordinates(x, target)
    at_goal = e < config.lemma1_radius
    e_safe = m.where(at_goal, 1.0, e)
    cos_sin = m.cos(beta), m.sin(beta)
    e_dot, beta_dot = error_rates(x, e, beta, e_safe, cos_sin)
    return x, m, (e, beta, at_goal, e_safe, cos_sin, e_dot, beta_dot)


def _single(x, target, current):
    """
    One vehicle: ``((px, py, psi, u, v, r, xd, yd), (has_current, V_north, V_east))`` floats.

    The arguments of the scalar laws (:mod:`~auv_smc_ros.core.control.scalar_laws`), which one
    vehicle runs; None for a batch (the numpy formulation below).
    """
    if np.ndim(x) != 1 or np.ndim(target) != 1:
        return None
    if current is None:
        estimate = (False, 0.0, 0.0)
    elif np.ndim(current[0]) == 0 and np.ndim(current[1]) == 0:
        estimate = (True, float(current[0]), float(current[1]))
    else:
        return None
    state = np.asarray(x, dtype=float).tolist()
    goal = np.asarray(target, dtype=float).tolist()
    return (state[0], state[1], state[2], state[3], state[4], state[5], goal[0],
            goal[1]), estimate


def _with_lemma1(x, m, at_goal, mode: ControlMode, config: ControllerConfig, tau_u, tau_r,
                 e, beta, s1, s2, terms) -> ControlOutput:
    """
    Take the Lemma-1 commands (9)-(10) where e is below its radius; build the output.

    With ``lemma1_blend`` > 0 the commands blend from Lemma 1 at the radius to the law at
    radius + blend (weight ``3 s^2 - 2 s^3``); the mode is LEMMA1 where the weight is below 1/2.
    """
    blend = config.lemma1_blend
    if blend > 0:
        near = e < config.lemma1_radius + blend
        if m.any(near):
            s = m.clip((e - config.lemma1_radius) / blend, 0.0, 1.0)
            weight = s * s * (3.0 - 2.0 * s)
            tau_u0, tau_r0 = lemma1_law(x, config, terms=terms)
            tau_u = weight * tau_u + (1.0 - weight) * tau_u0
            tau_r = weight * tau_r + (1.0 - weight) * tau_r0
            at_goal = weight < 0.5
        modes = m.where(at_goal, int(ControlMode.LEMMA1), int(mode))
        return ControlOutput(tau_u, tau_r, modes, e, beta, s1, s2)
    if m.any(at_goal):
        tau_u0, tau_r0 = lemma1_law(x, config, terms=terms)
        tau_u = m.where(at_goal, tau_u0, tau_u)
        tau_r = m.where(at_goal, tau_r0, tau_r)
    modes = m.where(at_goal, int(ControlMode.LEMMA1), int(mode))
    return ControlOutput(tau_u, tau_r, modes, e, beta, s1, s2)


def dp_control(x: np.ndarray, target: np.ndarray, eps: float,
               config: ControllerConfig, current=None) -> ControlOutput:
    """
    Dynamic-positioning law, eqs. (14)-(18), with the Lemma-1 branch for e ~ 0.

    Parameters
    ----------
    x : ndarray, shape (..., 6)
        Measured state.
    target : ndarray, shape (..., 2)
        Goal ``(xd, yd)`` [m].
    eps : float
        Radius of the goal neighbourhood (14) [m].
    config : ControllerConfig
        Gains and nominal model.
    current : (V_north, V_east), optional
        Current estimate in the earth frame [m/s] (module docstring); None: the paper's law.

    Returns
    -------
    ControlOutput
        Commands, mode (DP or LEMMA1), e, beta, S1 (15) and S2 (16).

    """
    single = _single(x, target, current)
    if single is not None:
        return ControlOutput(*scalar_laws.dp_law(*single[0], float(eps), config.law_parameters,
                                                 *single[1]))
    x, m, (e, beta, at_goal, e_safe, cos_sin, e_dot, beta_dot) = _errors(x, target, config)
    vehicle, gains = config.vehicle, config.dp
    terms = model_terms(x, vehicle, current)
    if gains.steerage_speed > 0.0:
        return _fin_dp(x, m, e, beta, at_goal, e_safe, cos_sin, e_dot, beta_dot, eps, config,
                       current, terms)
    u = columns(x, 3)[0]
    e_tilde = e - (eps if gains.settle == 0 else max(eps - gains.settle, 0.0))   # (14)
    th = m.tanh(gains.k * e_tilde)
    s1 = u - gains.c1 * th                                           # (15)
    sech2 = 1.0 - th * th
    tau_u = (-terms.surge                                            # (17), e != 0
             + (gains.c1 * gains.k * e_dot * sech2
                - (config.bounds[0] + gains.W1) * sat(s1, gains.phi, m)) / vehicle.M1)
    tau_r, s2 = _yaw_law(x, e_safe, beta, e_dot, beta_dot, tau_u, gains.c2, gains.W2,
                         gains.phi, config, cos_sin, m, terms, gains.turn_rate)  # (16), (18)
    return _with_lemma1(x, m, at_goal, ControlMode.DP, config,
                        tau_u, tau_r, e, beta, s1, s2, terms)


#: Below this speed [m/s] a current estimate gives no heading to hold (fin DP).
MIN_CURRENT_FOR_HEADING = 0.02


def _heading_error(psi, current, m):
    """Heading error to into-the-current, wrapped; 0 without a (large enough) estimate."""
    if current is None:
        return 0.0
    vn, ve = current
    if m is np:
        speed = np.hypot(vn, ve)
        error = wrap_angle(psi - np.arctan2(-np.asarray(ve), -np.asarray(vn)))
        return np.where(speed > MIN_CURRENT_FOR_HEADING, error, 0.0)
    vn, ve = float(vn), float(ve)
    if float(np.hypot(vn, ve)) <= MIN_CURRENT_FOR_HEADING:
        return 0.0
    return wrap_angle(float(psi) - float(np.arctan2(-ve, -vn)))


def _fin_dp(x, m, e, beta, at_goal, e_safe, cos_sin, e_dot, beta_dot, eps, config, current,
            terms) -> ControlOutput:
    """
    DP for a fin-steered vehicle: no yaw authority at zero speed through the water.

    Outside the ball (e > eps) the vehicle approaches as in (15)-(18), but with the surge
    reference ``max(c1 tanh(k (e - eps)), u_s + s max(u_c, 0))``: it never slows below the
    steerage speed u_s while it still has to steer (``s = steerage_current`` of a following
    estimated current along the hull u_c added: through the water for s = 1), and the bearing
    law uses the envelope-aware surface. Inside the ball the surge reference is
    ``u_s (e / eps) max(cos beta, 0)``: it creeps towards the goal while the goal is ahead and
    stops when it is abeam, behind or reached (within its stopping distance, which the
    feasibility check compares with the ball), and the yaw law holds a heading,
    ``S = r + c2 wrap(psi - psi_h)`` with psi_h into the estimated current (so the current
    flows along the hull and the rudder keeps authority, the sway drift vanishes), or just
    ``S = r`` (stop turning) without an estimate. Pushed out, it approaches again; each failed
    approach counts towards the supervisor's ``max_failed_approaches``.
    """
    vehicle, gains = config.vehicle, config.dp
    psi, u, r = columns(x, 2, 3, 5)
    outside = e > eps
    th = m.tanh(gains.k * (e - eps))
    tanh_ref = gains.c1 * th
    floor = gains.steerage_speed
    if current is not None and gains.steerage_current > 0.0:
        # The least speed through the water: u_s plus a following current along the hull
        # (a head current is not taken off: the vehicle must still close the distance).
        floor = gains.steerage_speed + gains.steerage_current * m.clip(
            current[0] * m.cos(psi) + current[1] * m.sin(psi), 0.0, np.inf)
    steer = tanh_ref < floor
    # Inside: creep towards the goal while it is ahead (at the edge at u_s, nothing at the
    # centre), stop when it is abeam or behind: a current pushing the vehicle back out is met.
    creep = gains.steerage_speed * (e / eps) * m.clip(cos_sin[0], 0.0, 1.0)
    u_ref = m.where(outside, m.where(steer, floor, tanh_ref), creep)
    u_ref_dot = m.where(outside, m.where(steer, 0.0,
                                         gains.c1 * gains.k * e_dot * (1.0 - th * th)), 0.0)
    s1 = u - u_ref
    tau_u = (-terms.surge
             + (u_ref_dot - (config.bounds[0] + gains.W1) * sat(s1, gains.phi, m))
             / vehicle.M1)
    tau_r_out, s2_out = _yaw_law(x, e_safe, beta, e_dot, beta_dot, tau_u, gains.c2, gains.W2,
                                 gains.phi, config, cos_sin, m, terms, gains.turn_rate)
    # Inside: r_dot = M3 (yaw terms + tau_r); on S = r + c2 psi~, S_dot = -W2 sat(S / phi).
    s2_in = r + gains.c2 * _heading_error(psi, current, m)
    tau_r_in = -terms.yaw - (gains.c2 * r + gains.W2 * sat(s2_in, gains.phi, m)) / vehicle.M3
    tau_r = m.where(outside, tau_r_out, tau_r_in)
    s2 = m.where(outside, s2_out, s2_in)
    return _with_lemma1(x, m, at_goal, ControlMode.DP, config,
                        tau_u, tau_r, e, beta, s1, s2, terms)


def waypoint_control(x: np.ndarray, target: np.ndarray,
                     config: ControllerConfig, current=None) -> ControlOutput:
    """
    Way-point (transit) law, eqs. (45)-(48), towards the current way-point p_sigma.

    The law is used while the vehicle is outside the way-point's ball (e >= eps_i > 0); for
    safety the Lemma-1 branch is still taken below ``lemma1_radius``. ``current`` as in
    :func:`dp_control`.
    """
    single = _single(x, target, current)
    if single is not None:
        return ControlOutput(*scalar_laws.waypoint_law(*single[0], config.law_parameters,
                                                       *single[1]))
    x, m, (e, beta, at_goal, e_safe, cos_sin, e_dot, beta_dot) = _errors(x, target, config)
    vehicle, gains = config.vehicle, config.waypoint
    terms = model_terms(x, vehicle, current)
    u = columns(x, 3)[0]
    s1 = u - gains.u_d                                               # (45)
    tau_u = (-terms.surge
             - (config.bounds[0] + gains.W1) * sat(s1, gains.phi, m) / vehicle.M1)  # (47)
    tau_r, s2 = _yaw_law(x, e_safe, beta, e_dot, beta_dot, tau_u, gains.c, gains.W2,
                         gains.phi, config, cos_sin, m, terms, gains.turn_rate)  # (46), (48)
    return _with_lemma1(x, m, at_goal, ControlMode.WAYPOINT, config,
                        tau_u, tau_r, e, beta, s1, s2, terms)


__all__ = ['bearing_surface', 'bearing_switching_gain', 'ControlMode', 'ControlOutput',
           'dp_control', 'fbar', 'g_bar', 'lemma1_law', 'MIN_CURRENT_FOR_HEADING',
           'model_terms', 'ModelTerms', 'sat', 'waypoint_control']
