"""
The 6-DOF REMUS 100 plant of one vehicle in plain floats: the one source of its equations.

Fossen's notation (Handbook of Marine Craft Hydrodynamics and Motion Control, 2nd ed., 2021):
state ``x = (x, y, z, phi, theta, psi, u, v, w, p, q, r)``, eta in the earth-fixed NED frame
{n} [m, m, m, rad, rad, rad] (z positive down, zyx Euler angles), nu in the body-fixed FRD frame
{b} [m/s, rad/s], origin at the centre of buoyancy (Prestero 2001). The equations of relative
motion (Fossen 2021, ch. 10) in a horizontal, irrotational current ``V_c = (V_N, V_E, 0)``::

    eta_dot = J(eta) nu                                                          (S1)
    M nu_dot = tau + f_RB(nu) + f_A(nu_r) + M_A nu_c_dot + f_D(nu_r) + f_G(eta)  (S2)

with ``M = M_RB + M_A`` (constant, symmetric: its inverse is in the coefficient tuple),
``nu_r = nu - (R^T V_c, 0)`` the velocity through the water, ``nu_c_dot = (-omega x R^T V_c +
R^T V_c_dot, 0)``, and the generalized forces [N, N m]:

* ``f_RB = -C_RB(nu) nu``: ``-(m omega x v + m omega x (omega x r_g))`` and
  ``-(m r_g x (omega x v) + omega x (I_o omega))`` (S3), the rigid body on the ground velocity;
* ``f_A = -C_A(nu_r) nu_r``: ``a1 x omega`` and ``a1 x v_r + b1 x omega`` with
  ``(a1, b1) = M_A nu_r`` (S4): Prestero's added-mass cross terms (his X_wq .. N_pq, the Munk
  moments M_uwa, N_uva) are these products;
* ``f_D``: axial and cross-flow drag, body lift, the fins' lift due to the inflow and optional
  linear damping, all on ``nu_r`` (S5);
* ``f_G = -g(eta)``: weight W, buoyancy B at r_g, r_b (S6).

``tau`` is what the actuators exert (ideal: ``(tau_u, 0, 0, 0, tau_q, tau_r)``; the REMUS
propeller, rudder and stern planes: :func:`actuator_wrench`). With ``V_c = 0`` this is the
plant without current; in the horizontal plane, with the 3-DOF plant's structure (linear
damping, z_g = 0, W = B), it is :func:`auv_smc_ros.core.model.vehicle.dynamics` (a test checks it).

Everything is written in floats, tuples and ``math``: no array, no dataclass, no module
argument, so that ``numba.njit`` compiles these function objects as they are (as
:mod:`auv_smc_ros.core.simulation.compiled` compiles :mod:`~auv_smc_ros.core.model.scalar_plant`;
a test compiles them and compares). The vehicle is the coefficient tuple ``q`` of
:meth:`~auv_smc_ros.core.model.sixdof_vehicle.SixDofVehicle.coefficients` (indices ``Q_*``; a
row of an array in a batch), the actuators the tuple ``a`` (indices ``A_*``).
"""

import math

#: Indices into the vehicle's coefficient tuple: rigid body and hydrostatics.
(Q_M, Q_W, Q_B, Q_XG, Q_YG, Q_ZG, Q_XB, Q_YB, Q_ZB, Q_IXX, Q_IYY, Q_IZZ) = range(12)
#: Added mass (N_vdot = Y_rdot and M_wdot = Z_qdot: M_A is symmetric).
(Q_XUDOT, Q_YVDOT, Q_ZWDOT, Q_KPDOT, Q_MQDOT, Q_NRDOT, Q_YRDOT, Q_ZQDOT) = range(12, 20)
#: Damping and lift of (S5): surge, sway, heave.
(Q_XUU, Q_XU, Q_YVV, Q_YRR, Q_YUV, Q_YUR, Q_YV, Q_YR, Q_ZWW, Q_ZQQ, Q_ZUW, Q_ZUQ, Q_ZW,
 Q_ZQ) = range(20, 34)
#: Roll, pitch, yaw.
(Q_KPP, Q_KP, Q_MWW, Q_MQQ, Q_MUW, Q_MUQ, Q_MW, Q_MQ, Q_NVV, Q_NRR, Q_NUV, Q_NUR, Q_NV,
 Q_NR) = range(34, 48)
#: The inverse mass matrix, row-major: entry (i, j) at ``Q_MINV + 6 i + j``.
Q_MINV = 48
#: Length of the tuple.
COEFFICIENT_COUNT = Q_MINV + 36

#: Indices into the actuators' tuple: propeller (rho D^4, rho D^5, K_T0, dK_T/dJ, K_Q0,
#: dK_Q/dJ, 1 - w, D, 1 - t, n_max [rpm], T_n [s]) ...
(A_TGAIN, A_QGAIN, A_KT0, A_KTSLOPE, A_KQ0, A_KQSLOPE, A_WAKE, A_DIAMETER, A_DEDUCTION,
 A_NMAX, A_NTAU) = range(11)
#: ... the rudder (Y_uudr, N_uudr, x_fin, delta_max, rate_max, T_delta) ...
(A_YUUDR, A_NUUDR, A_XRUDDER, A_RMAX, A_RRATE, A_RTAU) = range(11, 17)
#: ... and the stern planes (Z_uuds, M_uuds, x_fin, delta_max, rate_max, T_delta).
(A_ZUUDS, A_MUUDS, A_XSTERN, A_SMAX, A_SRATE, A_STAU) = range(17, 23)
#: Length of the actuators' tuple.
ACTUATOR_COUNT = 23

#: rpm -> revolutions per second.
RPM_TO_RPS = 1.0 / 60.0


def rotation(phi: float, theta: float, psi: float) -> tuple:
    """Return R(Theta) of {b} in {n} (zyx convention, Fossen 2021 eq. 2.18), row-major."""
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    cpsi, spsi = math.cos(psi), math.sin(psi)
    return (cpsi * cth, -spsi * cphi + cpsi * sth * sphi, spsi * sphi + cpsi * cphi * sth,
            spsi * cth, cpsi * cphi + sphi * sth * spsi, -cpsi * sphi + sth * spsi * cphi,
            -sth, cth * sphi, cth * cphi)


def body_current(rot: tuple, p: float, q: float, r: float, v_north: float, v_east: float,
                 a_north: float, a_east: float) -> tuple:
    """
    Return the current in {b} and its rate: ``(u_c, v_c, w_c, u_c_dot, v_c_dot, w_c_dot)``.

    ``nu_c = R^T V_c`` [m/s] and ``d/dt nu_c = -omega x nu_c + R^T dV_c/dt`` [m/s^2] for a
    horizontal current ``V_c = (v_north, v_east, 0)`` with rate ``(a_north, a_east, 0)``.
    """
    u_c = rot[0] * v_north + rot[3] * v_east
    v_c = rot[1] * v_north + rot[4] * v_east
    w_c = rot[2] * v_north + rot[5] * v_east
    a_u = rot[0] * a_north + rot[3] * a_east
    a_v = rot[1] * a_north + rot[4] * a_east
    a_w = rot[2] * a_north + rot[5] * a_east
    return (u_c, v_c, w_c, a_u - (q * w_c - r * v_c), a_v - (r * u_c - p * w_c),
            a_w - (p * v_c - q * u_c))


def rigid_body_forces(u: float, v: float, w: float, p: float, q: float, r: float,
                      c) -> tuple:
    """Return ``-C_RB(nu) nu`` (S3) [N, N m] on the ground velocity."""
    m, xg, yg, zg = c[Q_M], c[Q_XG], c[Q_YG], c[Q_ZG]
    c1, c2, c3 = q * w - r * v, r * u - p * w, p * v - q * u          # omega x v
    g1, g2, g3 = q * zg - r * yg, r * xg - p * zg, p * yg - q * xg    # omega x r_g
    return (-m * (c1 + (q * g3 - r * g2)), -m * (c2 + (r * g1 - p * g3)),
            -m * (c3 + (p * g2 - q * g1)),
            -(m * (yg * c3 - zg * c2) + (c[Q_IZZ] - c[Q_IYY]) * q * r),
            -(m * (zg * c1 - xg * c3) + (c[Q_IXX] - c[Q_IZZ]) * r * p),
            -(m * (xg * c2 - yg * c1) + (c[Q_IYY] - c[Q_IXX]) * p * q))


def added_mass_forces(u_r: float, v_r: float, w_r: float, p: float, q: float, r: float,
                      c) -> tuple:
    """Return ``-C_A(nu_r) nu_r`` (S4) [N, N m]: Prestero's added-mass cross terms."""
    a1x = -c[Q_XUDOT] * u_r
    a1y = -c[Q_YVDOT] * v_r - c[Q_YRDOT] * r
    a1z = -c[Q_ZWDOT] * w_r - c[Q_ZQDOT] * q
    b1x = -c[Q_KPDOT] * p
    b1y = -c[Q_ZQDOT] * w_r - c[Q_MQDOT] * q
    b1z = -c[Q_YRDOT] * v_r - c[Q_NRDOT] * r
    return (a1y * r - a1z * q, a1z * p - a1x * r, a1x * q - a1y * p,
            (a1y * w_r - a1z * v_r) + (b1y * r - b1z * q),
            (a1z * u_r - a1x * w_r) + (b1z * p - b1x * r),
            (a1x * v_r - a1y * u_r) + (b1x * q - b1y * p))


def damping_forces(u_r: float, v_r: float, w_r: float, p: float, q: float, r: float,
                   c) -> tuple:
    """Return the drag, lift and linear damping of (S5) [N, N m] on ``nu_r``."""
    return (c[Q_XUU] * u_r * abs(u_r) + c[Q_XU] * u_r,
            c[Q_YVV] * v_r * abs(v_r) + c[Q_YRR] * r * abs(r) + c[Q_YUV] * u_r * v_r
            + c[Q_YUR] * u_r * r + c[Q_YV] * v_r + c[Q_YR] * r,
            c[Q_ZWW] * w_r * abs(w_r) + c[Q_ZQQ] * q * abs(q) + c[Q_ZUW] * u_r * w_r
            + c[Q_ZUQ] * u_r * q + c[Q_ZW] * w_r + c[Q_ZQ] * q,
            c[Q_KPP] * p * abs(p) + c[Q_KP] * p,
            c[Q_MWW] * w_r * abs(w_r) + c[Q_MQQ] * q * abs(q) + c[Q_MUW] * u_r * w_r
            + c[Q_MUQ] * u_r * q + c[Q_MW] * w_r + c[Q_MQ] * q,
            c[Q_NVV] * v_r * abs(v_r) + c[Q_NRR] * r * abs(r) + c[Q_NUV] * u_r * v_r
            + c[Q_NUR] * u_r * r + c[Q_NV] * v_r + c[Q_NR] * r)


def restoring_forces(phi: float, theta: float, c) -> tuple:
    """Return ``-g(eta)`` (S6) [N, N m] (Fossen 2021 eq. 4.6): weight and buoyancy."""
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    weight, buoyancy = c[Q_W], c[Q_B]
    net = weight - buoyancy
    mx = c[Q_XG] * weight - c[Q_XB] * buoyancy
    my = c[Q_YG] * weight - c[Q_YB] * buoyancy
    mz = c[Q_ZG] * weight - c[Q_ZB] * buoyancy
    return (-net * sth, net * cth * sphi, net * cth * cphi,
            my * cth * cphi - mz * cth * sphi,
            -(mz * sth + mx * cth * cphi),
            mx * cth * sphi + my * sth)


def generalized_forces(s: tuple, wrench: tuple, c, v_north: float, v_east: float,
                       a_north: float, a_east: float) -> tuple:
    """
    Return the right-hand side of (S2), ``M nu_dot``, [N, N m], and the rotation R.

    ``s`` is the 12-state, ``wrench`` the actuators' ``(X, Y, Z, K, M, N)`` in {b}, ``c`` the
    vehicle's coefficients, the current ``(v_north, v_east)`` [m/s] with its rate [m/s^2].
    """
    phi, theta, psi = s[3], s[4], s[5]
    u, v, w, p, q, r = s[6], s[7], s[8], s[9], s[10], s[11]
    rot = rotation(phi, theta, psi)
    u_c, v_c, w_c, uc_dot, vc_dot, wc_dot = body_current(rot, p, q, r, v_north, v_east,
                                                         a_north, a_east)
    u_r, v_r, w_r = u - u_c, v - v_c, w - w_c
    f_rb = rigid_body_forces(u, v, w, p, q, r, c)
    f_a = added_mass_forces(u_r, v_r, w_r, p, q, r, c)
    f_d = damping_forces(u_r, v_r, w_r, p, q, r, c)
    f_g = restoring_forces(phi, theta, c)
    # M_A nu_c_dot (the fluid's inertia in an accelerating body frame), M_A = -(derivatives).
    f_c = (-c[Q_XUDOT] * uc_dot, -c[Q_YVDOT] * vc_dot, -c[Q_ZWDOT] * wc_dot, 0.0,
           -c[Q_ZQDOT] * wc_dot, -c[Q_YRDOT] * vc_dot)
    return ((wrench[0] + f_rb[0] + f_a[0] + f_d[0] + f_g[0] + f_c[0],
             wrench[1] + f_rb[1] + f_a[1] + f_d[1] + f_g[1] + f_c[1],
             wrench[2] + f_rb[2] + f_a[2] + f_d[2] + f_g[2] + f_c[2],
             wrench[3] + f_rb[3] + f_a[3] + f_d[3] + f_g[3] + f_c[3],
             wrench[4] + f_rb[4] + f_a[4] + f_d[4] + f_g[4] + f_c[4],
             wrench[5] + f_rb[5] + f_a[5] + f_d[5] + f_g[5] + f_c[5]), rot)


def solve_mass(force: tuple, c) -> tuple:
    """Return ``M^-1 force``: the accelerations nu_dot [m/s^2, rad/s^2]."""
    k = Q_MINV
    out0 = (c[k] * force[0] + c[k + 1] * force[1] + c[k + 2] * force[2]
            + c[k + 3] * force[3] + c[k + 4] * force[4] + c[k + 5] * force[5])
    out1 = (c[k + 6] * force[0] + c[k + 7] * force[1] + c[k + 8] * force[2]
            + c[k + 9] * force[3] + c[k + 10] * force[4] + c[k + 11] * force[5])
    out2 = (c[k + 12] * force[0] + c[k + 13] * force[1] + c[k + 14] * force[2]
            + c[k + 15] * force[3] + c[k + 16] * force[4] + c[k + 17] * force[5])
    out3 = (c[k + 18] * force[0] + c[k + 19] * force[1] + c[k + 20] * force[2]
            + c[k + 21] * force[3] + c[k + 22] * force[4] + c[k + 23] * force[5])
    out4 = (c[k + 24] * force[0] + c[k + 25] * force[1] + c[k + 26] * force[2]
            + c[k + 27] * force[3] + c[k + 28] * force[4] + c[k + 29] * force[5])
    out5 = (c[k + 30] * force[0] + c[k + 31] * force[1] + c[k + 32] * force[2]
            + c[k + 33] * force[3] + c[k + 34] * force[4] + c[k + 35] * force[5])
    return out0, out1, out2, out3, out4, out5


def rates(s: tuple, wrench: tuple, c, v_north: float, v_east: float, a_north: float,
          a_east: float) -> tuple:
    """
    Return the state derivative of (S1)-(S2): ``(x_dot .. psi_dot, u_dot .. r_dot)``.

    ``s``: the 12-state; ``wrench``: ``(X, Y, Z, K, M, N)`` [N, N m] of the actuators in {b};
    ``c``: the vehicle's coefficients; the current and its rate in {n} [m/s, m/s^2]. The
    Euler-angle kinematics are singular at theta = +-90 deg (never reached by the vehicle,
    whose pitch the controller keeps within +-30 deg).
    """
    force, rot = generalized_forces(s, wrench, c, v_north, v_east, a_north, a_east)
    nu_dot = solve_mass(force, c)
    phi, theta = s[3], s[4]
    u, v, w, p, q, r = s[6], s[7], s[8], s[9], s[10], s[11]
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth = math.cos(theta)
    tth = math.tan(theta)
    return (rot[0] * u + rot[1] * v + rot[2] * w,
            rot[3] * u + rot[4] * v + rot[5] * w,
            rot[6] * u + rot[7] * v + rot[8] * w,
            p + (sphi * q + cphi * r) * tth,
            cphi * q - sphi * r,
            (sphi * q + cphi * r) / cth,
            nu_dot[0], nu_dot[1], nu_dot[2], nu_dot[3], nu_dot[4], nu_dot[5])


def _stage(s: tuple, h: float, k: tuple) -> tuple:
    """Return ``s + h k`` for 12-tuples."""
    return (s[0] + h * k[0], s[1] + h * k[1], s[2] + h * k[2], s[3] + h * k[3],
            s[4] + h * k[4], s[5] + h * k[5], s[6] + h * k[6], s[7] + h * k[7],
            s[8] + h * k[8], s[9] + h * k[9], s[10] + h * k[10], s[11] + h * k[11])


def rk4_step(s: tuple, wrench: tuple, dt: float, c, v_north: float, v_east: float) -> tuple:
    """Advance the 12-state by one RK4 step ``dt`` [s], the wrench and a constant current held."""
    half = 0.5 * dt
    k1 = rates(s, wrench, c, v_north, v_east, 0.0, 0.0)
    k2 = rates(_stage(s, half, k1), wrench, c, v_north, v_east, 0.0, 0.0)
    k3 = rates(_stage(s, half, k2), wrench, c, v_north, v_east, 0.0, 0.0)
    k4 = rates(_stage(s, dt, k3), wrench, c, v_north, v_east, 0.0, 0.0)
    sixth = dt / 6.0
    return (s[0] + sixth * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
            s[1] + sixth * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
            s[2] + sixth * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]),
            s[3] + sixth * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3]),
            s[4] + sixth * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4]),
            s[5] + sixth * (k1[5] + 2.0 * k2[5] + 2.0 * k3[5] + k4[5]),
            s[6] + sixth * (k1[6] + 2.0 * k2[6] + 2.0 * k3[6] + k4[6]),
            s[7] + sixth * (k1[7] + 2.0 * k2[7] + 2.0 * k3[7] + k4[7]),
            s[8] + sixth * (k1[8] + 2.0 * k2[8] + 2.0 * k3[8] + k4[8]),
            s[9] + sixth * (k1[9] + 2.0 * k2[9] + 2.0 * k3[9] + k4[9]),
            s[10] + sixth * (k1[10] + 2.0 * k2[10] + 2.0 * k3[10] + k4[10]),
            s[11] + sixth * (k1[11] + 2.0 * k2[11] + 2.0 * k3[11] + k4[11]))


def clip(value: float, limit: float) -> float:
    """Return ``value`` limited to [-limit, limit] (NaN stays NaN)."""
    return -limit if value < -limit else limit if value > limit else value


def propeller(n_rpm: float, u_r: float, a) -> tuple:
    """
    Return the propeller's thrust T [N] and torque Q [N m] at n [rpm] and surge u_r [m/s].

    The model of :func:`auv_smc_ros.core.model.actuators.propeller_thrust` (Fossen 2021,
    section 9.4: K_T, K_Q linear in the advance number for n > 0, K_T0, K_Q0 in reverse),
    written in floats (a test checks both agree).
    """
    n = n_rpm * RPM_TO_RPS
    an = abs(n)
    va_d = a[A_WAKE] * u_r / a[A_DIAMETER]
    if n > 0.0:
        return (a[A_TGAIN] * (a[A_KT0] * an * n + a[A_KTSLOPE] * va_d * an),
                a[A_QGAIN] * (a[A_KQ0] * an * n + a[A_KQSLOPE] * va_d * an))
    return a[A_TGAIN] * (a[A_KT0] * an * n), a[A_QGAIN] * (a[A_KQ0] * an * n)


def fin_speed_squared(u_r: float, cross: float) -> float:
    """``sign(u_r) (u_r^2 + cross^2)``: a fin's squared water speed [m^2/s^2], as the 3-DOF's."""
    speed2 = u_r * u_r + cross * cross
    return -speed2 if u_r < 0.0 else speed2


def actuator_wrench(s: tuple, n_rpm: float, rudder: float, stern: float, c, a,
                    v_north: float, v_east: float) -> tuple:
    """
    Return ``(X, Y, Z, K, M, N)`` [N, N m] of the propeller, rudder and stern planes in {b}.

    At the water-relative velocity of the 12-state ``s`` in the current ``(v_north, v_east)``:
    the hull feels ``(1 - t) T`` and the propeller's reaction torque ``-Q`` in roll (a
    right-handed propeller: Prestero's K_prop < 0); the rudder at delta_r gives
    ``Y = Y_uudr q_r delta_r``, ``N = N_uudr q_r delta_r`` with ``q_r`` the signed squared water
    speed at the fin, ``u_r^2 + (v_r + x_r r)^2``; the stern planes at delta_s give
    ``Z = Z_uuds q_s delta_s``, ``M = M_uuds q_s delta_s`` with ``u_r^2 + (w_r - x_s q)^2``
    (positive delta_s: nose down). Each fin pair's drag is ``|lift coefficient| |q| delta^2``
    (as the 3-DOF actuators). The fins' lift due to the inflow at zero deflection is in the
    vehicle's (S5) (Prestero's Y_uvf .. N_urf): only the deflection's lift is here.
    """
    rot = rotation(s[3], s[4], s[5])
    p, q, r = s[9], s[10], s[11]
    u_c, v_c, w_c, _, _, _ = body_current(rot, p, q, r, v_north, v_east, 0.0, 0.0)
    u_r, v_r, w_r = s[6] - u_c, s[7] - v_c, s[8] - w_c
    thrust, torque = propeller(n_rpm, u_r, a)
    q_r = fin_speed_squared(u_r, v_r + a[A_XRUDDER] * r)
    q_s = fin_speed_squared(u_r, w_r - a[A_XSTERN] * q)
    drag = (abs(a[A_YUUDR]) * abs(q_r) * (rudder * rudder)
            + abs(a[A_ZUUDS]) * abs(q_s) * (stern * stern))
    return (a[A_DEDUCTION] * thrust - drag, a[A_YUUDR] * q_r * rudder,
            a[A_ZUUDS] * q_s * stern, -torque, a[A_MUUDS] * q_s * stern,
            a[A_NUUDR] * q_r * rudder)


def actuator_rates(n_rpm: float, rudder: float, stern: float, n_cmd: float, rudder_cmd: float,
                   stern_cmd: float, a) -> tuple:
    """
    Return ``(n_dot [rpm/s], delta_r_dot, delta_s_dot [rad/s])``.

    The propeller's first-order lag to the command clipped to +-n_max, and each fin servo's
    first-order response to its command clipped to +-delta_max, slew-rate limited (the 3-DOF
    actuators' :func:`~auv_smc_ros.core.model.actuators.actuator_rates`).
    """
    n_dot = (clip(n_cmd, a[A_NMAX]) - n_rpm) / a[A_NTAU]
    rudder_dot = clip((clip(rudder_cmd, a[A_RMAX]) - rudder) / a[A_RTAU], a[A_RRATE])
    stern_dot = clip((clip(stern_cmd, a[A_SMAX]) - stern) / a[A_STAU], a[A_SRATE])
    return n_dot, rudder_dot, stern_dot


def actuated_rates(s: tuple, command: tuple, c, a, v_north: float, v_east: float) -> tuple:
    """
    Return the derivative of the actuated 15-state ``(x .. r, n, delta_r, delta_s)``.

    ``command`` is ``(n_c [rpm], delta_r_c [rad], delta_s_c [rad])``, held; the current is
    constant.
    """
    body = (s[0], s[1], s[2], s[3], s[4], s[5], s[6], s[7], s[8], s[9], s[10], s[11])
    wrench = actuator_wrench(body, s[12], s[13], s[14], c, a, v_north, v_east)
    k = rates(body, wrench, c, v_north, v_east, 0.0, 0.0)
    n_dot, rudder_dot, stern_dot = actuator_rates(s[12], s[13], s[14], command[0],
                                                  command[1], command[2], a)
    return (k[0], k[1], k[2], k[3], k[4], k[5], k[6], k[7], k[8], k[9], k[10], k[11],
            n_dot, rudder_dot, stern_dot)


def _stage15(s: tuple, h: float, k: tuple) -> tuple:
    """Return ``s + h k`` for 15-tuples."""
    return (s[0] + h * k[0], s[1] + h * k[1], s[2] + h * k[2], s[3] + h * k[3],
            s[4] + h * k[4], s[5] + h * k[5], s[6] + h * k[6], s[7] + h * k[7],
            s[8] + h * k[8], s[9] + h * k[9], s[10] + h * k[10], s[11] + h * k[11],
            s[12] + h * k[12], s[13] + h * k[13], s[14] + h * k[14])


def actuated_rk4_step(s: tuple, command: tuple, dt: float, c, a, v_north: float,
                      v_east: float) -> tuple:
    """Advance the actuated 15-state by one RK4 step ``dt`` [s] with the command held."""
    half = 0.5 * dt
    k1 = actuated_rates(s, command, c, a, v_north, v_east)
    k2 = actuated_rates(_stage15(s, half, k1), command, c, a, v_north, v_east)
    k3 = actuated_rates(_stage15(s, half, k2), command, c, a, v_north, v_east)
    k4 = actuated_rates(_stage15(s, dt, k3), command, c, a, v_north, v_east)
    sixth = dt / 6.0
    total = (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0],
             k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1],
             k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2],
             k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3],
             k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4],
             k1[5] + 2.0 * k2[5] + 2.0 * k3[5] + k4[5],
             k1[6] + 2.0 * k2[6] + 2.0 * k3[6] + k4[6],
             k1[7] + 2.0 * k2[7] + 2.0 * k3[7] + k4[7],
             k1[8] + 2.0 * k2[8] + 2.0 * k3[8] + k4[8],
             k1[9] + 2.0 * k2[9] + 2.0 * k3[9] + k4[9],
             k1[10] + 2.0 * k2[10] + 2.0 * k3[10] + k4[10],
             k1[11] + 2.0 * k2[11] + 2.0 * k3[11] + k4[11],
             k1[12] + 2.0 * k2[12] + 2.0 * k3[12] + k4[12],
             k1[13] + 2.0 * k2[13] + 2.0 * k3[13] + k4[13],
             k1[14] + 2.0 * k2[14] + 2.0 * k3[14] + k4[14])
    return _stage15(s, sixth, total)


def horizontal(s) -> tuple:
    """
    Return the 3-DOF state ``(x, y, psi, u_h, v_h, r_h)`` the paper's horizontal laws read.

    The ground velocity in {n} projected on the horizontal and rotated into the heading frame,
    and ``r_h = psi_dot`` (:func:`~auv_smc_ros.core.model.sixdof.horizontal_state`).
    """
    rot = rotation(s[3], s[4], s[5])
    u, v, w, q, r = s[6], s[7], s[8], s[10], s[11]
    x_dot = rot[0] * u + rot[1] * v + rot[2] * w
    y_dot = rot[3] * u + rot[4] * v + rot[5] * w
    cpsi, spsi = math.cos(s[5]), math.sin(s[5])
    phi = s[3]
    psi_dot = (math.sin(phi) * q + math.cos(phi) * r) / math.cos(s[4])
    return (s[0], s[1], s[5], cpsi * x_dot + spsi * y_dot, -spsi * x_dot + cpsi * y_dot,
            psi_dot)


#: The functions a compiled batch would compile (as :mod:`~auv_smc_ros.core.model.scalar_plant`).
COMPILED = ('rotation', 'body_current', 'rigid_body_forces', 'added_mass_forces',
            'damping_forces', 'restoring_forces', 'generalized_forces', 'solve_mass', 'rates',
            '_stage', 'rk4_step', 'clip', 'propeller', 'fin_speed_squared', 'actuator_wrench',
            'actuator_rates', 'actuated_rates', '_stage15', 'actuated_rk4_step', 'horizontal')
