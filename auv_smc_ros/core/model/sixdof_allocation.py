"""
The 6-DOF allocator: (tau_u, tau_q, tau_r) -> propeller speed, rudder and stern-plane angles.

The inverse of the REMUS actuator model of :func:`~auv_smc_ros.core.model.sixdof_scalar.
actuator_wrench` at the vehicle's velocity through the water (a declared current), as the
3-DOF allocator (:func:`~auv_smc_ros.core.model.actuators.allocate`) inverts the planar one:

* the rudder gives the yaw moment, ``delta_r = tau_r / (N_uudr q_r)`` with
  ``q_r = sign(u_r) (u_r^2 + (v_r + x_r r)^2)`` the squared water speed at the fin;
* the stern planes give the pitch moment, ``delta_s = tau_q / (M_uuds q_s)`` with
  ``q_s = sign(u_r) (u_r^2 + (w_r - x_s q)^2)`` (A1);
* each angle clipped to +-delta_max, neutral when the fin speed is below
  :data:`~auv_smc_ros.core.model.actuators.MIN_FIN_SPEED2` (no authority at rest);
* the propeller gives the surge force that remains once both fin pairs' drag
  ``|Y_uudr| |q_r| delta_r^2 + |Z_uuds| |q_s| delta_s^2`` is counted: the positive root of the
  thrust model's quadratic in n for forward thrust, ``-sqrt(-T / (rho D^4 K_T0))`` for reverse,
  clipped to +-n_max.

The inversion is static (the propeller lag and the servos act after it). The stern planes'
heave force ``Z = Z_uuds q_s delta_s`` and the rudder's sway force are side effects no
actuator cancels (the diving law's bound covers the first: it acts at the fins, 0.64 m behind
the centre, with the moment); the propeller's reaction torque rolls the vehicle (its metacentric
height restores it). What was delivered is returned for the diagnostics and the metrics. Plain
floats on the actuators' coefficient tuple (``A_*`` of
:mod:`~auv_smc_ros.core.model.sixdof_scalar`), like the plant: :func:`allocation_values`
returns a plain tuple, so that the compiled 6-DOF batch
(:mod:`~auv_smc_ros.core.simulation.sixdof_kernel`) runs this source through ``numba.njit``;
:func:`allocate_sixdof` names its fields.
"""

import math
from typing import NamedTuple

from auv_smc_ros.core.model.actuators import MIN_FIN_SPEED2
from auv_smc_ros.core.model.sixdof_scalar import (A_DEDUCTION, A_DIAMETER, A_KT0, A_KTSLOPE,
                                                  A_MUUDS, A_NMAX, A_NUUDR, A_RMAX, A_SMAX,
                                                  A_TGAIN, A_WAKE, A_XRUDDER, A_XSTERN,
                                                  A_YUUDR, A_ZUUDS, body_current, clip,
                                                  fin_speed_squared, propeller, rotation,
                                                  RPM_TO_RPS)


class SixDofAllocation(NamedTuple):
    """The commands for a demanded (tau_u, tau_q, tau_r) and what they deliver."""

    rpm: float                 #: propeller speed command [rpm], within +-n_max
    rudder: float              #: rudder angle command [rad], within +-delta_max
    stern: float               #: stern-plane angle command [rad], within +-delta_max
    tau_u: float               #: surge force the commands deliver in steady state [N]
    tau_q: float               #: pitch moment the stern planes deliver [N m]
    tau_r: float               #: yaw moment the rudder delivers [N m]
    rpm_saturated: bool        #: the rpm command was clipped
    rudder_saturated: bool     #: the rudder was clipped (or had no flow for a moment)
    stern_saturated: bool      #: the stern planes were clipped (or had no flow)


def _fin(moment: float, gain: float, speed2: float, limit: float):
    """Return ``(angle, saturated)`` of a fin pair for a moment [N m] (A1)."""
    if abs(speed2) <= MIN_FIN_SPEED2:
        return 0.0, moment != 0.0
    wanted = moment / (gain * speed2)
    angle = clip(wanted, limit)
    if not math.isfinite(angle):
        return 0.0, True
    return angle, angle != wanted


def _rpm(thrust: float, u_r: float, a) -> float:
    """Return the propeller speed [rpm] whose open-water thrust at u_r is ``thrust`` [N]."""
    kt0 = a[A_KT0]
    b = a[A_KTSLOPE] * (a[A_WAKE] * u_r / a[A_DIAMETER])
    c = thrust / a[A_TGAIN]
    if c > 0.0:
        n = (-b + math.sqrt(b * b + 4.0 * kt0 * c)) / (2.0 * kt0)
    elif c < 0.0:
        n = -math.sqrt(-c / kt0)
    else:
        n = 0.0
    return n / RPM_TO_RPS


def water_velocity(state: tuple, v_north: float, v_east: float) -> tuple:
    """Return ``(u_r, v_r, w_r)`` [m/s]: the body velocity through a horizontal current."""
    rot = rotation(state[3], state[4], state[5])
    u_c, v_c, w_c, _, _, _ = body_current(rot, state[9], state[10], state[11], v_north,
                                          v_east, 0.0, 0.0)
    return state[6] - u_c, state[7] - v_c, state[8] - w_c


def allocation_values(state, tau_u: float, tau_q: float, tau_r: float, a,
                      v_north: float, v_east: float) -> tuple:
    """Return the fields of :class:`SixDofAllocation` as a plain tuple (numba compiles it)."""
    u_r, v_r, w_r = water_velocity(state, v_north, v_east)
    q_r = fin_speed_squared(u_r, v_r + a[A_XRUDDER] * state[11])
    q_s = fin_speed_squared(u_r, w_r - a[A_XSTERN] * state[10])
    rudder, rudder_saturated = _fin(float(tau_r), a[A_NUUDR], q_r, a[A_RMAX])
    stern, stern_saturated = _fin(float(tau_q), a[A_MUUDS], q_s, a[A_SMAX])
    drag = (abs(a[A_YUUDR]) * abs(q_r) * rudder * rudder
            + abs(a[A_ZUUDS]) * abs(q_s) * stern * stern)
    wanted = _rpm((float(tau_u) + drag) / a[A_DEDUCTION], u_r, a)
    rpm = clip(wanted, a[A_NMAX]) if math.isfinite(wanted) else 0.0
    thrust, _ = propeller(rpm, u_r, a)
    return (rpm, rudder, stern, a[A_DEDUCTION] * thrust - drag, a[A_MUUDS] * q_s * stern,
            a[A_NUUDR] * q_r * rudder, rpm != wanted, rudder_saturated, stern_saturated)


def allocate_sixdof(state: tuple, tau_u: float, tau_q: float, tau_r: float, a,
                    v_north: float = 0.0, v_east: float = 0.0) -> SixDofAllocation:
    """
    Invert the REMUS actuators for ``(tau_u [N], tau_q [N m], tau_r [N m])`` (module docstring).

    Parameters
    ----------
    state : tuple of 12 floats
        The (measured) 6-DOF state ``(x, y, z, phi, theta, psi, u, v, w, p, q, r)``.
    tau_u, tau_q, tau_r : float
        The laws' demands.
    a : tuple
        The actuators' coefficients
        (:attr:`~auv_smc_ros.core.model.sixdof_actuators.SixDofActuators.coefficients`).
    v_north, v_east : float
        The declared current [m/s] the inversion assumes (0: still water).

    """
    return SixDofAllocation(*allocation_values(state, tau_u, tau_q, tau_r, a, v_north, v_east))


def surface_values(state, a, v_north: float, v_east: float) -> tuple:
    """Return the fields of :func:`surface_allocation` as a plain tuple (numba compiles it)."""
    u_r, _, w_r = water_velocity(state, v_north, v_east)
    q_s = fin_speed_squared(u_r, w_r - a[A_XSTERN] * state[10])
    stern = math.copysign(a[A_SMAX], a[A_MUUDS])
    drag = abs(a[A_ZUUDS]) * abs(q_s) * stern * stern
    return (0.0, 0.0, stern, -drag, a[A_MUUDS] * q_s * stern, 0.0, False, False, True)


def surface_allocation(state: tuple, a, v_north: float = 0.0,
                       v_east: float = 0.0) -> SixDofAllocation:
    """
    Return the commands of a vehicle sent to the surface: no thrust, the planes to rise.

    The propeller stopped (0 rpm), the rudder neutral and the stern planes at their limit in
    the sense of a nose-up moment (``sign(M_uuds) delta_max``); what they deliver at the
    (measured) state and the declared current [m/s] as :func:`allocate_sixdof` reports it
    (a stopped propeller's thrust is 0; the planes' drag is not compensated). The stern planes
    count as saturated (at their limit on purpose). A failed goal with ``on_failure: surface``
    (:mod:`~auv_smc_ros.core.guidance.failure`).
    """
    return SixDofAllocation(*surface_values(state, a, v_north, v_east))


#: The functions :mod:`~auv_smc_ros.core.simulation.compiled` compiles.
COMPILED = ('_fin', '_rpm', 'water_velocity', 'allocation_values', 'surface_values')


__all__ = ['allocate_sixdof', 'allocation_values', 'SixDofAllocation', 'surface_allocation',
           'surface_values', 'water_velocity']
