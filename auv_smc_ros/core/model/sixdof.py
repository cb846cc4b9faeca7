"""
The 6-DOF REMUS 100 plant: state, dynamics, integration, energy, the horizontal projection.

State ``x = [x, y, z, phi, theta, psi, u, v, w, p, q, r]`` (:data:`STATE_NAMES`, Fossen's eta
in NED and nu in FRD, see :mod:`~auv_smc_ros.core.model.sixdof_scalar` for the equations
(S1)-(S6)). Two ways to drive it, as the 3-DOF plant:

* ideal actuators: ``tau = [tau_u, tau_q, tau_r]``, a surge force [N], a pitch moment [N m] and
  a yaw moment [N m] (:func:`dynamics`, :func:`plant_step`);
* ``actuators: remus``: the command ``[n_c [rpm], delta_r_c [rad], delta_s_c [rad]]`` through the
  propeller, rudder and stern planes of :mod:`~auv_smc_ros.core.model.sixdof_actuators`, the
  state augmented with ``[n, delta_r, delta_s]`` (:func:`actuated_dynamics`,
  :func:`actuated_step`).

Both are current-aware (the hydrodynamics and the fins on the velocity through the water, the
state and the kinematics on the ground velocity, as the 3-DOF plant with a physical current).
One vehicle here, in plain floats through the scalar source; a batch would run the same scalar
functions compiled (the plan: a row of coefficients per vehicle, a ``prange`` over vehicles,
as :mod:`~auv_smc_ros.core.simulation.batch_kernel` does for the 3-DOF plant). Inputs are never
modified; every function returns new arrays.
"""

from dataclasses import dataclass
import enum
import math
from typing import Optional

from auv_smc_ros.core.errors import ConfigError, parse_choice
from auv_smc_ros.core.model import sixdof_scalar as scalar
from auv_smc_ros.core.model.currents import ConstantCurrent
from auv_smc_ros.core.model.integrate import rk4_step
from auv_smc_ros.core.model.sixdof_actuators import ACTUATED_STATE_SIZE, SixDofActuators
from auv_smc_ros.core.model.sixdof_vehicle import SixDofVehicle
import numpy as np

STATE_NAMES = ('x', 'y', 'z', 'phi', 'theta', 'psi', 'u', 'v', 'w', 'p', 'q', 'r')
STATE_SIZE = 12
#: Indices of the state.
(IX, IY, IZ, IPHI, ITHETA, IPSI, IU, IV, IW, IP, IQ, IR) = range(STATE_SIZE)


class PlantKind(enum.Enum):
    """Which plant a scenario flies (its ``plant``)."""

    THREE_DOF = '3dof'   #: the paper's horizontal plant (:mod:`~auv_smc_ros.core.model.vehicle`)
    SIX_DOF = '6dof'     #: this module's plant, with depth and the diving law

    @classmethod
    def parse(cls, value, where: str = 'plant') -> 'PlantKind':
        """Parse a plant name, raising ConfigError naming the field and the value."""
        return parse_choice(cls, value, where)


@dataclass(frozen=True)
class SixDofPlant:
    """
    What the 6-DOF plant needs besides state and input.

    Parameters
    ----------
    vehicle : SixDofVehicle
        The (true) vehicle.
    current : object with ``velocity(t)``, optional
        A physical current (:class:`~auv_smc_ros.core.model.currents.ConstantCurrent` or
        :class:`~auv_smc_ros.core.model.currents.GaussMarkovCurrent`), horizontal.
    actuators : SixDofActuators, optional
        The REMUS actuators (``actuators: remus``); needed by the actuated functions only.

    """

    vehicle: SixDofVehicle
    current: Optional[object] = None
    actuators: Optional[SixDofActuators] = None


def _current(plant: SixDofPlant, t: float):
    if plant.current is None:
        return 0.0, 0.0, 0.0, 0.0
    vn, ve, an, ae = plant.current.velocity(t)
    return float(vn), float(ve), float(an), float(ae)


def _state(x, size: int = STATE_SIZE) -> tuple:
    values = np.asarray(x, dtype=float)
    if values.shape != (size,):
        raise ConfigError(f'the 6-DOF state must have shape ({size},), got {values.shape}')
    return tuple(values.tolist())


def ideal_wrench(tau) -> tuple:
    """Return the wrench ``(X, Y, Z, K, M, N)`` of ideal actuators ``[tau_u, tau_q, tau_r]``."""
    tau_u, tau_q, tau_r = (float(v) for v in np.asarray(tau, dtype=float).reshape(3))
    return tau_u, 0.0, 0.0, 0.0, tau_q, tau_r


def dynamics(t: float, x: np.ndarray, tau: np.ndarray, params: SixDofPlant) -> np.ndarray:
    """
    Return the state derivative (S1)-(S2) of the plant with ideal actuators.

    Parameters
    ----------
    t : float
        Time [s] (a varying current).
    x : ndarray, shape (12,)
        State ``[x, y, z, phi, theta, psi, u, v, w, p, q, r]``.
    tau : ndarray, shape (3,)
        ``[tau_u [N], tau_q [N m], tau_r [N m]]``.
    params : SixDofPlant
        The vehicle and the current.

    Returns
    -------
    ndarray, shape (12,)
        ``[x_dot, y_dot, z_dot, phi_dot, theta_dot, psi_dot, u_dot, .., r_dot]``.

    """
    vn, ve, an, ae = _current(params, t)
    return np.array(scalar.rates(_state(x), ideal_wrench(tau), params.vehicle.coefficients,
                                 vn, ve, an, ae))


def _constant_current(plant: SixDofPlant):
    """Return ``(v_north, v_east)`` of a constant (or no) current, None for a varying one."""
    if plant.current is None:
        return 0.0, 0.0
    if isinstance(plant.current, ConstantCurrent):
        return float(plant.current.v_north), float(plant.current.v_east)
    return None


def plant_step(t: float, x: np.ndarray, tau: np.ndarray, control_period: float,
               n_substeps: int, plant: SixDofPlant) -> np.ndarray:
    """Advance the plant over one control period, ``tau`` held, in RK4 sub-steps (new array)."""
    h = control_period / n_substeps
    constant = _constant_current(plant)
    if constant is None:
        state = np.asarray(x, dtype=float)
        for i in range(n_substeps):
            state = rk4_step(dynamics, t + i * h, state, tau, h, plant)
        return np.array(state, dtype=float)
    state, wrench, c = _state(x), ideal_wrench(tau), plant.vehicle.coefficients
    for _ in range(n_substeps):
        state = scalar.rk4_step(state, wrench, h, c, constant[0], constant[1])
    return np.array(state)


def _actuators(plant: SixDofPlant) -> SixDofActuators:
    if plant.actuators is None:
        raise ConfigError('the actuated 6-DOF plant needs its actuators (SixDofPlant.actuators)')
    return plant.actuators


def actuated_dynamics(t: float, xa: np.ndarray, command: np.ndarray,
                      params: SixDofPlant) -> np.ndarray:
    """
    Return the derivative of the actuated state ``[x .. r, n, delta_r, delta_s]`` (15,).

    ``command``: ``[n_c [rpm], delta_r_c [rad], delta_s_c [rad]]``, held. A varying current is
    taken at ``t`` (its rate is neglected in the fins' and propeller's inflow).
    """
    vn, ve, an, ae = _current(params, t)
    state = _state(xa, ACTUATED_STATE_SIZE)
    act = _actuators(params)
    body = state[:STATE_SIZE]
    c, a = params.vehicle.coefficients, act.coefficients
    wrench = scalar.actuator_wrench(body, state[12], state[13], state[14], c, a, vn, ve)
    k = scalar.rates(body, wrench, c, vn, ve, an, ae)
    cmd = np.asarray(command, dtype=float).reshape(3).tolist()
    return np.array(k + scalar.actuator_rates(state[12], state[13], state[14], cmd[0], cmd[1],
                                              cmd[2], a))


def actuated_step(t: float, xa: np.ndarray, command: np.ndarray, control_period: float,
                  n_substeps: int, plant: SixDofPlant) -> np.ndarray:
    """Advance the actuated plant over one control period with the command held (RK4)."""
    h = control_period / n_substeps
    constant = _constant_current(plant)
    if constant is None:
        state = np.asarray(xa, dtype=float)
        for i in range(n_substeps):
            state = rk4_step(actuated_dynamics, t + i * h, state, command, h, plant)
        return np.array(state, dtype=float)
    state = _state(xa, ACTUATED_STATE_SIZE)
    cmd = tuple(np.asarray(command, dtype=float).reshape(3).tolist())
    c, a = plant.vehicle.coefficients, _actuators(plant).coefficients
    for _ in range(n_substeps):
        state = scalar.actuated_rk4_step(state, cmd, h, c, a, constant[0], constant[1])
    return np.array(state)


def initial_actuated_state(x: np.ndarray) -> np.ndarray:
    """Return the actuated state of a plant state: propeller stopped, fins neutral (15,)."""
    return np.concatenate((np.asarray(x, dtype=float).reshape(STATE_SIZE), np.zeros(3)))


def energy(x: np.ndarray, vehicle: SixDofVehicle) -> float:
    """
    Return the kinetic plus potential energy [J] of the vehicle (no current).

    ``0.5 nu^T M nu`` with the added mass, plus ``(B - W) z - (W r_g - B r_b) . k_b`` with
    ``k_b = R^T (0, 0, 1) = (-sin theta, cos theta sin phi, cos theta cos phi)`` (gravity and
    buoyancy; z down). Without damping and actuators it is conserved (C_RB and C_A are
    skew-symmetric, g is its gradient); the damping of (S5) can only dissipate through its
    diagonal drag (the lift terms are not passive).
    """
    state = np.asarray(x, dtype=float).reshape(STATE_SIZE)
    nu = state[IU:]
    kinetic = 0.5 * float(nu @ vehicle.mass_matrix @ nu)
    phi, theta = float(state[IPHI]), float(state[ITHETA])
    down = (-math.sin(theta), math.cos(theta) * math.sin(phi), math.cos(theta) * math.cos(phi))
    moment = (vehicle.x_g * vehicle.weight - vehicle.x_b * vehicle.buoyancy,
              vehicle.y_g * vehicle.weight - vehicle.y_b * vehicle.buoyancy,
              vehicle.z_g * vehicle.weight - vehicle.z_b * vehicle.buoyancy)
    potential = (vehicle.net_buoyancy * float(state[IZ])
                 - sum(a * b for a, b in zip(moment, down)))
    return kinetic + potential


def horizontal_state(x: np.ndarray) -> np.ndarray:
    """
    Return the 3-DOF state ``[x, y, psi, u_h, v_h, r_h]`` the paper's horizontal laws read.

    The ground velocity in {n} projected on the horizontal and rotated into the heading frame,
    ``(u_h, v_h) = R(psi)^T (x_dot, y_dot)`` [m/s], and ``r_h = psi_dot`` [rad/s]: on a level
    vehicle (phi = theta = 0) exactly ``(u, v, r)``; when it pitches the laws still see the
    horizontal kinematics (1) they are built on.
    """
    return np.array(scalar.horizontal(np.asarray(x, dtype=float).reshape(STATE_SIZE).tolist()))


def depth_rate(x: np.ndarray) -> float:
    """Return ``z_dot`` [m/s] (positive down) of the state (S1)."""
    state = np.asarray(x, dtype=float).reshape(STATE_SIZE).tolist()
    rot = scalar.rotation(state[IPHI], state[ITHETA], state[IPSI])
    return rot[6] * state[IU] + rot[7] * state[IV] + rot[8] * state[IW]


__all__ = ['ACTUATED_STATE_SIZE', 'actuated_dynamics', 'actuated_step', 'depth_rate',
           'dynamics', 'energy', 'horizontal_state', 'ideal_wrench', 'initial_actuated_state',
           'plant_step', 'PlantKind', 'SixDofPlant', 'STATE_NAMES', 'STATE_SIZE']
