"""
Sliding-mode diving control: depth and pitch through the pitch moment tau_q.

After A. J. Healey and D. Lienard, "Multivariable sliding mode control for autonomous diving
and steering of unmanned underwater vehicles", IEEE J. Oceanic Eng. 18(3), 1993, pp. 327-339.
What is taken from it: the decoupling of the diving subsystem (pitch rate q, pitch theta,
depth z) from steering and speed, which the paper's horizontal laws
(:mod:`auv_smc_ros.core.control.smc`) keep; one sliding surface on that subsystem, linear in
the ``(q, theta, z)`` errors, ``sigma = s^T x_tilde``, its coefficients chosen by pole
placement of the motion on the surface; the equivalent control from the model plus a
switching term smoothed in a boundary layer (sat here, as the horizontal laws' (36)). Their
linearised model about a constant speed is replaced by the nonlinear 6-DOF model of
:mod:`~auv_smc_ros.core.model.sixdof_scalar` (nominal vehicle). The equation numbers (D1)-(D6)
below are this module's: no copy of the paper was available here to cite its numbering.

The law (x the 6-DOF state, z down, theta up, gamma the flight-path angle, positive climbing)::

    gamma = -asin(z_dot / U),   alpha = theta - gamma                            (D1)
    gamma_d = gamma_path + Gamma tanh(k_z (z - z_ref) / Gamma)                   (D2)
    theta_d = clip(w_U (alpha + gamma_d), +-(theta_max - margin))                (D3)
    sigma = (theta_dot - theta_d_dot) + lambda (theta - theta_d)                 (D4)
    tau_q = [theta_ddot_d - lambda (theta_dot - theta_d_dot) - f_theta
             - (D + W) sat(sigma / phi)] / b_theta                               (D5)
    lambda = 2 zeta omega,  k_z = omega^2 / (lambda U)                           (D6)

* (D1): pitching against the flight path, not the horizon, so the angle of attack the vehicle
  needs to fly level (a buoyant REMUS flies nose down) leaves no steady depth error;
* (D2): the glide path's angle (:mod:`auv_smc_ros.core.guidance.depth`) plus a depth correction
  bounded by ``Gamma`` (``max_correction``): a depth error of any size never asks for more than
  ``max_angle + Gamma`` of climb or dive, which with the angle of attack stays below the pitch
  limit (D3);
* (D4)-(D5): on sigma = 0 the pitch error decays at lambda and, linearised (theta ~ gamma +
  alpha, z_dot ~ -U gamma), the depth error obeys ``s^2 + lambda s + lambda k_z U = 0``: the
  Healey-Lienard surface ``sigma = q + lambda theta~ - lambda k_z z~`` with the poles of (D6),
  a double pole at -omega for zeta = 1 whatever the speed (k_z scheduled with U);
* ``theta_ddot = cos(phi) q_dot - sin(phi) r_dot - (q sin(phi) + r cos(phi)) phi_dot`` with
  ``nu_dot = M^-1 F`` of the nominal model: ``f_theta`` is it at tau_q = 0 (with the horizontal
  laws' tau_u, tau_r and the current estimate), ``b_theta = cos(phi) (M^-1)_qq``; the rate of the
  angle of attack and the reference's second derivative are left to the switching gain D;
* below ``min_speed`` pitch has no depth authority: ``w_U`` (a smoothstep of the surge speed u
  over the ground from ``min_speed`` to twice it) fades the reference to a level pitch hold
  (:attr:`DivingMode.PITCH_HOLD`). A buoyant vehicle stopped at depth (DP) rises at its free
  ascent rate; with the 6-DOF model the law cannot hold depth at rest through pitch alone.
"""

from dataclasses import dataclass
import enum
import math
from typing import NamedTuple, Optional

from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.guidance.depth import DepthReference
from auv_smc_ros.core.model import sixdof_scalar as scalar
from auv_smc_ros.core.model.sixdof_vehicle import SixDofVehicle
import numpy as np


class DivingMode(enum.IntEnum):
    """What the diving law is doing (integer values for logs and diagnostics)."""

    DEPTH = 1        #: depth through pitch (D2)-(D5)
    PITCH_HOLD = 2   #: too slow for depth control: level pitch held
    SURFACE = 3      #: off: a failed goal surfaces (:mod:`~auv_smc_ros.core.guidance.failure`)


def _positive(name: str, value, allow_zero: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value) or value < 0.0 or (value == 0.0 and not allow_zero):
        bound = '>= 0' if allow_zero else '> 0'
        raise ConfigError(f'diving.{name} must be a finite number {bound}, got {value!r}')
    return float(value)


@dataclass(frozen=True)
class DivingGains:
    """
    Gains and limits of the diving law (D1)-(D6).

    Parameters
    ----------
    bandwidth : float
        omega of (D6) [rad/s]: the depth error's poles on the surface.
    damping : float
        zeta of (D6) [-].
    max_correction : float
        Gamma of (D2): the largest climb or dive angle the depth error adds to the path [rad].
    max_pitch : float
        theta_max [rad]: the vehicle's pitch limit.
    pitch_margin : float
        The commanded pitch stays within ``max_pitch - pitch_margin`` (D3) [rad].
    reaching : float
        W of (D5) [rad/s^2].
    bound : float
        D of (D5) [rad/s^2]: the model error and the neglected rates it covers.
    phi : float
        Boundary layer of sat (D5) [rad/s].
    min_speed : float
        Surge speed u below which the law holds the pitch level [m/s] (full depth control
        from twice it).
    max_moment : float
        |tau_q| limit [N m] (the ideal actuator's; the stern planes' authority is the
        allocator's business).

    """

    bandwidth: float = 0.4
    damping: float = 1.0
    max_correction: float = math.radians(6.0)
    max_pitch: float = math.radians(30.0)
    pitch_margin: float = math.radians(3.0)
    reaching: float = 0.2
    bound: float = 0.1
    phi: float = 0.05
    min_speed: float = 0.2
    max_moment: float = 50.0

    def __post_init__(self) -> None:
        """Validate every gain (ConfigError naming it) and the pitch budget."""
        for name in ('bandwidth', 'damping', 'max_correction', 'max_pitch', 'reaching', 'phi',
                     'min_speed', 'max_moment'):
            object.__setattr__(self, name, _positive(name, getattr(self, name)))
        for name in ('pitch_margin', 'bound'):
            object.__setattr__(self, name, _positive(name, getattr(self, name), True))
        if self.max_pitch >= math.radians(80.0):
            raise ConfigError(f'diving.max_pitch must be below 80 deg, got '
                              f'{math.degrees(self.max_pitch)!r} deg')
        if self.pitch_margin >= self.max_pitch:
            raise ConfigError('diving.pitch_margin must be below diving.max_pitch')

    @property
    def slope(self) -> float:
        """Return lambda = 2 zeta omega [1/s] of (D6)."""
        return 2.0 * self.damping * self.bandwidth

    @property
    def pitch_command_limit(self) -> float:
        """Return ``max_pitch - pitch_margin`` [rad] (D3)."""
        return self.max_pitch - self.pitch_margin


class DivingOutput(NamedTuple):
    """The diving law's command and its terms."""

    tau_q: float          #: pitch moment [N m], within +-max_moment
    mode: int             #: DivingMode value
    sigma: float          #: sliding variable (D4) [rad/s]
    pitch_reference: float  #: theta_d (D3) [rad]
    depth_error: float    #: z - z_ref [m] (positive: too deep)


def smoothstep(value: float) -> float:
    """Return ``3 s^2 - 2 s^3`` of ``s = clip(value, 0, 1)``."""
    s = 0.0 if value < 0.0 else 1.0 if value > 1.0 else value
    return s * s * (3.0 - 2.0 * s)


def nominal_accelerations(state: tuple, tau_u: float, tau_r: float, vehicle: SixDofVehicle,
                          current) -> tuple:
    """Return ``nu_dot`` of the nominal model at tau_q = 0 (the horizontal laws' tau_u, tau_r)."""
    vn, ve = (0.0, 0.0) if current is None else (float(current[0]), float(current[1]))
    c = vehicle.coefficients
    force, _ = scalar.generalized_forces(state, (tau_u, 0.0, 0.0, 0.0, 0.0, tau_r), c, vn, ve,
                                         0.0, 0.0)
    return scalar.solve_mass(force, c)


def flight_path(state: tuple) -> tuple:
    """
    Return ``(gamma, z_dot, U)``: the flight-path angle (D1) [rad], depth rate [m/s], speed.

    ``gamma = -asin(z_dot / U)`` (positive climbing) with U the ground speed; 0 at rest.
    """
    rot = scalar.rotation(state[3], state[4], state[5])
    u, v, w = state[6], state[7], state[8]
    z_dot = rot[6] * u + rot[7] * v + rot[8] * w
    speed = math.sqrt(u * u + v * v + w * w)
    if speed <= 1e-9:
        return 0.0, z_dot, speed
    ratio = max(-1.0, min(1.0, z_dot / speed))
    return -math.asin(ratio), z_dot, speed


def _horizontal_velocity(state: tuple) -> tuple:
    """Return the horizontal ground velocity ``(x_dot, y_dot)`` in {n} [m/s] (S1)."""
    rot = scalar.rotation(state[3], state[4], state[5])
    u, v, w = state[6], state[7], state[8]
    return rot[0] * u + rot[1] * v + rot[2] * w, rot[3] * u + rot[4] * v + rot[5] * w


def _pitch_reference(state: tuple, reference: DepthReference, gains: DivingGains):
    """Return ``(theta_d, theta_d_dot (known part), depth error, weight)`` of (D1)-(D3)."""
    gamma, z_dot, speed = flight_path(state)
    x_dot, y_dot = _horizontal_velocity(state)
    horizontal = math.hypot(x_dot, y_dot)
    weight = smoothstep((state[6] - gains.min_speed) / gains.min_speed)
    depth_error = state[2] - reference.depth
    if weight == 0.0:
        return 0.0, 0.0, depth_error, weight
    k_z = gains.bandwidth ** 2 / (gains.slope * max(speed, gains.min_speed))
    big = gains.max_correction
    th = math.tanh(k_z * depth_error / big)
    correction = big * th                                                 # (D2)
    correction_rate = k_z * (1.0 - th * th) * (z_dot - reference.rate)
    alpha = state[4] - gamma                                              # (D1)
    wanted = weight * (alpha + reference.path_angle(horizontal) + correction)
    limit = gains.pitch_command_limit
    if abs(wanted) >= limit:                                              # (D3)
        return math.copysign(limit, wanted), 0.0, depth_error, weight
    return (wanted, weight * (reference.path_angle_rate(horizontal) + correction_rate),
            depth_error, weight)


def diving_law(x, reference: DepthReference, tau_u: float, tau_r: float,
               vehicle: SixDofVehicle, gains: DivingGains,
               current: Optional[tuple] = None) -> DivingOutput:
    """
    Return the pitch moment of the sliding-mode diving law (D1)-(D6).

    Parameters
    ----------
    x : array_like, shape (12,)
        Measured 6-DOF state ``[x, y, z, phi, theta, psi, u, v, w, p, q, r]``.
    reference : DepthReference
        The depth reference (:func:`~auv_smc_ros.core.guidance.depth.leg_reference` on a leg,
        :func:`~auv_smc_ros.core.guidance.depth.hold_reference` for a depth hold).
    tau_u, tau_r : float
        The horizontal laws' surge force [N] and yaw moment [N m] of this instant.
    vehicle : SixDofVehicle
        The nominal 6-DOF model the law cancels.
    gains : DivingGains
        Gains and limits.
    current : (V_north, V_east), optional
        Current estimate [m/s] for the nominal model; None: still water.

    Returns
    -------
    DivingOutput
        tau_q clipped to +-max_moment (a non-finite value becomes 0), the mode, sigma (D4),
        theta_d (D3) and the depth error.

    """
    state = tuple(np.asarray(x, dtype=float).reshape(12).tolist())
    phi, theta, q, r, p = state[3], state[4], state[10], state[11], state[9]
    theta_d, theta_d_dot, depth_error, weight = _pitch_reference(state, reference, gains)
    cphi, sphi = math.cos(phi), math.sin(phi)
    theta_dot = cphi * q - sphi * r
    phi_dot = p + (sphi * q + cphi * r) * math.tan(theta)
    lam = gains.slope
    sigma = (theta_dot - theta_d_dot) + lam * (theta - theta_d)                 # (D4)
    nu_dot = nominal_accelerations(state, float(tau_u), float(tau_r), vehicle, current)
    f_theta = cphi * nu_dot[4] - sphi * nu_dot[5] - (q * sphi + r * cphi) * phi_dot
    b_theta = max(cphi, 0.5) * vehicle.coefficients[scalar.Q_MINV + 28]
    switching = (gains.bound + gains.reaching) * max(-1.0, min(1.0, sigma / gains.phi))
    tau_q = (-lam * (theta_dot - theta_d_dot) - f_theta - switching) / b_theta  # (D5)
    if not math.isfinite(tau_q):
        tau_q = 0.0
    tau_q = max(-gains.max_moment, min(gains.max_moment, tau_q))
    mode = DivingMode.DEPTH if weight > 0.0 else DivingMode.PITCH_HOLD
    return DivingOutput(tau_q, int(mode), sigma, theta_d, depth_error)


__all__ = ['diving_law', 'DivingGains', 'DivingMode', 'DivingOutput', 'flight_path',
           'nominal_accelerations', 'smoothstep']
