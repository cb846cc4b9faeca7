"""
The current observer of one vehicle in plain floats, for the compiled 6-DOF batch.

:func:`observer_begin` and :func:`observer_advance` are
:func:`~auv_smc_ros.core.control.current_observer.observer_start` and
:func:`~auv_smc_ros.core.control.current_observer.observer_update` of one vehicle (the forward
Euler prediction from the previous measurement in the estimated current, the correction of the
current by the innovation, :func:`~auv_smc_ros.core.control.current_observer.clip_speed`),
written as functions of floats and tuples (no NamedTuple, no array), in the same operations in
the same order, so that ``numba.njit`` compiles them
(:mod:`~auv_smc_ros.core.simulation.compiled`) and, run as plain Python, they give that module's
numbers bit for bit (``hypot`` is numpy's, as ``clip_speed`` takes it). The nominal vehicle is
the laws' tuple of :func:`~auv_smc_ros.core.control.scalar_laws.law_parameters` (the
controller's vehicle, as the observer's), the settings the tuple of :func:`observer_parameters`.

The observer's state is the tuple ``(u_hat, v_hat, V_north, V_east, psi, u, v, r, t)``
(indices ``O_*``): the predictions [m/s], the current estimate [m/s], the horizontal
measurement ``(psi, u, v, r)`` the next prediction starts from and its time [s].

:mod:`~auv_smc_ros.core.control.current_observer` stays the source the nodes and the offline
loops run; a test (``test/test_core_sixdof_batch.py``) compares both along random runs, so a
change there that is not made here fails loudly.
"""

import math

from auv_smc_ros.core.control.current_observer import MAX_GAP
from auv_smc_ros.core.control.scalar_laws import (hypot, P_M1, P_M2, P_MASS, P_XU, P_XUDOT,
                                                  P_YV, P_YVDOT)

#: Indices into the observer's state tuple.
O_U_HAT, O_V_HAT, O_V_NORTH, O_V_EAST, O_PSI, O_U, O_V, O_R, O_T = range(9)
#: Indices into the settings tuple: omega [rad/s], zeta [-], the largest estimate [m/s].
OB_BANDWIDTH, OB_DAMPING, OB_MAX_SPEED = range(3)


def observer_parameters(config) -> tuple:
    """Pack a ControllerConfig's ``current`` settings into the observer's tuple of floats."""
    settings = config.current
    return (float(settings.bandwidth), float(settings.damping), float(settings.max_speed))


def observer_begin(h, t: float, v_north: float, v_east: float) -> tuple:
    """Return the observer started at the horizontal measurement ``h`` of time ``t`` [s]."""
    return h[3], h[4], v_north, v_east, h[2], h[3], h[4], h[5], t


def clip_current(v_north: float, v_east: float, max_speed: float) -> tuple:
    """Scale ``(v_north, v_east)`` [m/s] down to ``max_speed`` where it is faster."""
    speed = hypot(v_north, v_east)
    if speed > max_speed:
        factor = max_speed / speed
        return v_north * factor, v_east * factor
    return v_north, v_east


def observer_advance(o, h, t: float, tau_u: float, p, g) -> tuple:
    """
    Return the observer advanced to the horizontal measurement ``h`` of time ``t`` [s].

    ``o``: the observer's state tuple; ``h``: ``(x, y, psi, u, v, r)``; ``tau_u``: the surge
    command applied since the previous measurement [N]; ``p``: the laws' tuple (the nominal
    vehicle); ``g``: :func:`observer_parameters`.
    """
    dt = t - o[O_T]
    if dt == 0.0:
        return o
    if not 0.0 < dt <= MAX_GAP:
        return observer_begin(h, t, o[O_V_NORTH], o[O_V_EAST])
    omega = g[OB_BANDWIDTH]
    gain_l = 2.0 * g[OB_DAMPING] * omega
    psi0, u0, v0, r0 = o[O_PSI], o[O_U], o[O_V], o[O_R]
    cos0, sin0 = math.cos(psi0), math.sin(psi0)
    v_north, v_east = o[O_V_NORTH], o[O_V_EAST]
    u_c = v_north * cos0 + v_east * sin0
    v_c = v_east * cos0 - v_north * sin0
    u_r, v_r = u0 - u_c, v0 - v_c                 # vehicle.relative_forces, no dV_c/dt
    uc_dot = r0 * v_c + 0.0
    vc_dot = 0.0 - r0 * u_c
    force_x = p[P_XU] * u_r + p[P_MASS] * v0 * r0 - p[P_YVDOT] * v_r * r0 - p[P_XUDOT] * uc_dot
    force_y = p[P_YV] * v_r - p[P_MASS] * u0 * r0 + p[P_XUDOT] * u_r * r0 - p[P_YVDOT] * vc_dot
    u_hat = o[O_U_HAT] + dt * (p[P_M1] * (force_x + tau_u) + gain_l * (u0 - o[O_U_HAT]))
    v_hat = o[O_V_HAT] + dt * (p[P_M2] * force_y + gain_l * (v0 - o[O_V_HAT]))
    psi, u, v = h[2], h[3], h[4]
    cos_psi, sin_psi = math.cos(psi), math.sin(psi)
    scale = dt * omega * omega
    du = scale * (u - u_hat) / (p[P_M1] * abs(p[P_XU]))
    dv = scale * (v - v_hat) / (p[P_M2] * abs(p[P_YV]))
    v_north = v_north + (cos_psi * du - sin_psi * dv)
    v_east = v_east + (sin_psi * du + cos_psi * dv)
    v_north, v_east = clip_current(v_north, v_east, g[OB_MAX_SPEED])
    return u_hat, v_hat, v_north, v_east, h[2], h[3], h[4], h[5], t


#: The functions :mod:`~auv_smc_ros.core.simulation.compiled` compiles.
COMPILED = ('observer_begin', 'clip_current', 'observer_advance')

__all__ = ['clip_current', 'O_T', 'O_U', 'O_U_HAT', 'O_V', 'O_V_EAST', 'O_V_HAT', 'O_V_NORTH',
           'O_PSI', 'O_R', 'OB_BANDWIDTH', 'OB_DAMPING', 'OB_MAX_SPEED', 'observer_advance',
           'observer_begin', 'observer_parameters']
