"""
The sliding-mode diving law (D1)-(D6) in plain floats, for the compiled batch.

:func:`diving_moment` is :func:`~auv_smc_ros.core.control.diving.diving_law` written as a
function of floats and tuples (no dataclass, no NamedTuple, no array), in the same operations
in the same order, so that ``numba.njit`` compiles it (:mod:`~auv_smc_ros.core.simulation.
compiled`) and, run as plain Python, it gives that law's numbers bit for bit. The gains are the
tuple of :func:`gain_parameters` (indices ``G_*``), the reference the five floats of a
:class:`~auv_smc_ros.core.guidance.depth.DepthReference`, the nominal vehicle its coefficient
tuple (or array row).

:mod:`~auv_smc_ros.core.control.diving` stays the source the nodes and the offline loop run; a
test (``test/test_core_sixdof_batch.py``) compares both on many states and references, so a
change of the law there that is not made here fails loudly.
"""

import math

from auv_smc_ros.core.guidance.depth_scalar import path_angle, path_angle_rate
from auv_smc_ros.core.model.sixdof_scalar import (generalized_forces, Q_MINV, rotation,
                                                  solve_mass)

#: Indices into the gains tuple: omega, lambda = 2 zeta omega, Gamma, the pitch command limit
#: theta_max - margin, W, D, phi, the minimum speed, the moment limit.
(G_BANDWIDTH, G_SLOPE, G_CORRECTION, G_PITCH_LIMIT, G_REACHING, G_BOUND, G_PHI, G_MIN_SPEED,
 G_MAX_MOMENT) = range(9)
#: The DivingMode values (core/control/diving.py), as plain ints.
MODE_DEPTH, MODE_PITCH_HOLD, MODE_SURFACE = 1, 2, 3


def gain_parameters(gains) -> tuple:
    """Pack :class:`~auv_smc_ros.core.control.diving.DivingGains` into the gains tuple."""
    return (float(gains.bandwidth), float(gains.slope), float(gains.max_correction),
            float(gains.pitch_command_limit), float(gains.reaching), float(gains.bound),
            float(gains.phi), float(gains.min_speed), float(gains.max_moment))


def smoothstep(value: float) -> float:
    """Return ``3 s^2 - 2 s^3`` of ``s = clip(value, 0, 1)``."""
    s = 0.0 if value < 0.0 else 1.0 if value > 1.0 else value
    return s * s * (3.0 - 2.0 * s)


def flight_path(s) -> tuple:
    """Return ``(gamma, z_dot, U)`` of the 12-state (diving.flight_path)."""
    rot = rotation(s[3], s[4], s[5])
    u, v, w = s[6], s[7], s[8]
    z_dot = rot[6] * u + rot[7] * v + rot[8] * w
    speed = math.sqrt(u * u + v * v + w * w)
    if speed <= 1e-9:
        return 0.0, z_dot, speed
    ratio = max(-1.0, min(1.0, z_dot / speed))
    return -math.asin(ratio), z_dot, speed


def pitch_reference(s, depth: float, slope: float, curvature: float, along_rate: float,
                    g) -> tuple:
    """Return ``(theta_d, theta_d_dot (known part), depth error, weight)`` of (D1)-(D3)."""
    gamma, z_dot, speed = flight_path(s)
    rot = rotation(s[3], s[4], s[5])
    u, v, w = s[6], s[7], s[8]
    x_dot = rot[0] * u + rot[1] * v + rot[2] * w
    y_dot = rot[3] * u + rot[4] * v + rot[5] * w
    horizontal = math.hypot(x_dot, y_dot)
    weight = smoothstep((s[6] - g[G_MIN_SPEED]) / g[G_MIN_SPEED])
    depth_error = s[2] - depth
    if weight == 0.0:
        return 0.0, 0.0, depth_error, weight
    k_z = g[G_BANDWIDTH] ** 2 / (g[G_SLOPE] * max(speed, g[G_MIN_SPEED]))
    big = g[G_CORRECTION]
    th = math.tanh(k_z * depth_error / big)
    correction = big * th                                                 # (D2)
    correction_rate = k_z * (1.0 - th * th) * (z_dot - slope * along_rate)
    alpha = s[4] - gamma                                                  # (D1)
    wanted = weight * (alpha + path_angle(slope, along_rate, horizontal) + correction)
    limit = g[G_PITCH_LIMIT]
    if abs(wanted) >= limit:                                              # (D3)
        return math.copysign(limit, wanted), 0.0, depth_error, weight
    return (wanted, weight * (path_angle_rate(slope, curvature, along_rate, horizontal)
                              + correction_rate), depth_error, weight)


def diving_moment(s, depth: float, slope: float, curvature: float, along_rate: float,
                  tau_u: float, tau_r: float, c, g, v_north: float, v_east: float) -> tuple:
    """
    Return ``(tau_q [N m], mode, sigma, theta_d, depth error)`` of the diving law (D1)-(D6).

    ``s``: the measured 12-state; ``depth .. along_rate``: the reference; ``tau_u``, ``tau_r``:
    the horizontal laws' commands; ``c``: the nominal vehicle's coefficients; ``g``: the gains
    tuple; the current estimate [m/s] (0, 0: still water, as the law's None).
    """
    phi, theta, q, r, p = s[3], s[4], s[10], s[11], s[9]
    theta_d, theta_d_dot, depth_error, weight = pitch_reference(s, depth, slope, curvature,
                                                                along_rate, g)
    cphi, sphi = math.cos(phi), math.sin(phi)
    theta_dot = cphi * q - sphi * r
    phi_dot = p + (sphi * q + cphi * r) * math.tan(theta)
    lam = g[G_SLOPE]
    sigma = (theta_dot - theta_d_dot) + lam * (theta - theta_d)                 # (D4)
    force, _ = generalized_forces(s, (tau_u, 0.0, 0.0, 0.0, 0.0, tau_r), c, v_north, v_east,
                                  0.0, 0.0)
    nu_dot = solve_mass(force, c)
    f_theta = cphi * nu_dot[4] - sphi * nu_dot[5] - (q * sphi + r * cphi) * phi_dot
    b_theta = max(cphi, 0.5) * c[Q_MINV + 28]
    switching = (g[G_BOUND] + g[G_REACHING]) * max(-1.0, min(1.0, sigma / g[G_PHI]))
    tau_q = (-lam * (theta_dot - theta_d_dot) - f_theta - switching) / b_theta  # (D5)
    if not math.isfinite(tau_q):
        tau_q = 0.0
    tau_q = max(-g[G_MAX_MOMENT], min(g[G_MAX_MOMENT], tau_q))
    mode = MODE_DEPTH if weight > 0.0 else MODE_PITCH_HOLD
    return tau_q, mode, sigma, theta_d, depth_error


#: The functions :mod:`~auv_smc_ros.core.simulation.compiled` compiles.
COMPILED = ('smoothstep', 'flight_path', 'pitch_reference', 'diving_moment')

__all__ = ['diving_moment', 'flight_path', 'G_BANDWIDTH', 'G_BOUND', 'G_CORRECTION',
           'G_MAX_MOMENT', 'G_MIN_SPEED', 'G_PHI', 'G_PITCH_LIMIT', 'G_REACHING', 'G_SLOPE',
           'gain_parameters', 'MODE_DEPTH', 'MODE_PITCH_HOLD', 'MODE_SURFACE', 'pitch_reference',
           'smoothstep']
