"""
The true plant's terms that the design model does not have (structural mismatch, issue 22).

The controller, the estimator, the allocator and the feasibility check are built on the 3-DOF
model of :mod:`~auv_smc_ros.core.model.vehicle` (eq. (2): linear damping, the actuators as the
design knows them). A :class:`TrueVehicle` is a vehicle of another structure: the same
parameters plus

* **damping of another structure** in sway and yaw, on the water-relative velocity
  ``nu_r = (u_r, v_r, r)``::

      Y += Y_vv |v_r| v_r + Y_r r          (quadratic sway damping, yaw-into-sway coupling)
      N += N_rr |r| r + N_v v_r            (quadratic yaw damping, sway-into-yaw coupling)

  (Prestero's REMUS 100 model has both kinds: Y_vv = -1310 kg/m, N_rr = -94 kg m^2, and the
  cross terms Y_ur u r, N_uv u v);
* **actuator effectiveness**: ``thrust_gain`` scales the propeller's thrust, ``rudder_gain``
  the rudder's coefficients Y_uudr and N_uudr (with ``actuators: remus``:
  :func:`~auv_smc_ros.core.model.actuators.actuator_wrench`); with ideal actuators they scale
  the delivered ``tau_u`` and ``tau_r`` (:func:`true_dynamics`);
* **actuator lags**: ``propeller_lag`` and ``rudder_lag`` multiply the propeller's and the
  rudder servo's time constants (:func:`~auv_smc_ros.core.model.actuators.actuator_rates`).

The design model never sees a TrueVehicle: only the plant does (a scenario's
``plant_mismatch``, :mod:`~auv_smc_ros.core.model.mismatch`). A plain
:class:`~auv_smc_ros.core.model.vehicle.VehicleParams` keeps the plant of eq. (2) exactly, bit
for bit. Like the base model, everything here broadcasts: floats for one vehicle, arrays of
shape (N,) for a batch, with the same floating point operations in the same order in both, so
the batch equals the single runs bit for bit.
"""

from dataclasses import dataclass
import math
from typing import ClassVar, Optional

from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.model.currents import body_current
from auv_smc_ros.core.model.vehicle import (add_disturbance, ArrayLike, PlantParams,
                                            relative_forces, stack_last, STATE_SIZE,
                                            VehicleParams)
import numpy as np

#: The fields a TrueVehicle adds, with their neutral values (the plant of eq. (2)).
STRUCTURE_FIELDS = {'Y_vv': 0.0, 'N_rr': 0.0, 'Y_r': 0.0, 'N_v': 0.0, 'thrust_gain': 1.0,
                    'rudder_gain': 1.0, 'propeller_lag': 1.0, 'rudder_lag': 1.0}


@dataclass(frozen=True)
class TrueVehicle(VehicleParams):
    """
    A true vehicle: :class:`VehicleParams` plus the terms the design model lacks.

    Parameters
    ----------
    Y_vv : float
        Quadratic sway damping [kg/m] (negative): ``Y_vv |v_r| v_r``.
    N_rr : float
        Quadratic yaw damping [kg m^2] (negative): ``N_rr |r| r``.
    Y_r : float
        Sway force per yaw rate [kg m/s]: ``Y_r r``.
    N_v : float
        Yaw moment per sway speed [kg m/s]: ``N_v v_r``.
    thrust_gain : float
        Thrust of the true propeller (ideal actuators: the delivered tau_u) per the model's
        (> 0).
    rudder_gain : float
        Y_uudr and N_uudr of the true rudder (ideal actuators: the delivered tau_r) per the
        model's (> 0).
    propeller_lag, rudder_lag : float
        Time constants of the true propeller and rudder servo per the model's (> 0).

    """

    Y_vv: ArrayLike = 0.0
    N_rr: ArrayLike = 0.0
    Y_r: ArrayLike = 0.0
    N_v: ArrayLike = 0.0
    thrust_gain: ArrayLike = 1.0
    rudder_gain: ArrayLike = 1.0
    propeller_lag: ArrayLike = 1.0
    rudder_lag: ArrayLike = 1.0

    #: The plant dispatches on this (:func:`~auv_smc_ros.core.model.vehicle.dynamics`).
    extended: ClassVar[bool] = True

    def __post_init__(self) -> None:
        """Check the base parameters, then that the gains and lag factors are positive."""
        super().__post_init__()
        for name in ('thrust_gain', 'rudder_gain', 'propeller_lag', 'rudder_lag'):
            if np.any(np.asarray(getattr(self, name)) <= 0.0):
                raise ConfigError(f'true vehicle parameter {name} must be > 0, got '
                                  f'{getattr(self, name)!r}')

    @classmethod
    def of(cls, vehicle: VehicleParams, **terms) -> 'TrueVehicle':
        """Return ``vehicle`` (its parameters, or its own terms too) with ``terms`` set."""
        values = vehicle.as_dict()
        values.update(terms)
        return cls(**values)

    def plant_dynamics(self, t: float, x: np.ndarray, tau: np.ndarray, params: PlantParams,
                       out: Optional[np.ndarray] = None) -> np.ndarray:
        """Return the plant's derivative for this vehicle: :func:`true_dynamics`."""
        return true_dynamics(t, x, tau, params, out)


def true_dynamics(t: float, x: np.ndarray, tau: np.ndarray, params: PlantParams,
                  out: Optional[np.ndarray] = None) -> np.ndarray:
    """
    Return the state derivative of a plant whose vehicle is a :class:`TrueVehicle`.

    Eqs. (1)-(2) as :func:`~auv_smc_ros.core.model.vehicle.dynamics` writes them (in a
    physical current the forces of :func:`~auv_smc_ros.core.model.vehicle.relative_forces`),
    plus the sway and yaw terms of the module notes. A ``tau`` of two columns is an ideal
    actuator's command ``[tau_u, tau_r]``: the plant receives ``(thrust_gain tau_u,
    rudder_gain tau_r)``; three columns ``[X, N, Y]`` are the wrench of the actuator model,
    which has applied the gains itself. The disturbance adds as in the base model.

    Parameters
    ----------
    t : float
        Time [s].
    x : ndarray, shape (6,) or (N, 6)
        State ``[x, y, psi, u, v, r]``.
    tau : ndarray, shape (2,), (3,), (N, 2) or (N, 3)
        Ideal command [N, N m] or actuator wrench [N, N m, N].
    params : PlantParams
        The plant; ``params.vehicle`` a TrueVehicle (fields floats, or arrays (N,)).
    out : ndarray, shape (N, 6), optional
        N vehicles only: where to write the derivative.

    Returns
    -------
    ndarray
        ``[x_dot, y_dot, psi_dot, u_dot, v_dot, r_dot]``.

    """
    vp = params.vehicle
    if x.ndim > 1:
        psi, u, v, r = x[..., 2], x[..., 3], x[..., 4], x[..., 5]
        cos_psi, sin_psi = np.cos(psi), np.sin(psi)
        tau_u, tau_r = tau[..., 0], tau[..., 1]
        tau_v = tau[..., 2] if tau.shape[-1] > 2 else None
        absolute = np.abs
    else:
        _, _, psi, u, v, r = x.tolist()
        cos_psi, sin_psi = math.cos(psi), math.sin(psi)
        tau_u, tau_r = float(tau[0]), float(tau[1])
        tau_v = float(tau[2]) if len(tau) > 2 else None
        absolute = abs
    if tau_v is None:       # an ideal actuator: what the true one delivers
        tau_u = vp.thrust_gain * tau_u
        tau_r = vp.rudder_gain * tau_r
    if params.current is None:
        v_r = v
        force_x = vp.X_u * u + vp.a1 * v * r
        force_y = vp.Y_v * v + vp.a2 * u * r
        moment_n = vp.N_r * r + vp.a3 * u * v
    else:
        current_body = body_current(params.current.velocity(t), cos_psi, sin_psi)
        v_r = v - current_body[1]
        force_x, force_y, moment_n = relative_forces(vp, u, v, r, current_body)
    force_y = force_y + (vp.Y_vv * absolute(v_r) * v_r + vp.Y_r * r)
    moment_n = moment_n + (vp.N_rr * absolute(r) * r + vp.N_v * v_r)
    u_dot = vp.M1 * (force_x + tau_u)
    v_dot = vp.M2 * force_y
    r_dot = vp.M3 * (moment_n + tau_r)
    if tau_v is not None:
        v_dot = v_dot + vp.M2 * tau_v
    disturbance = params.disturbance
    u_dot, v_dot, r_dot = add_disturbance(disturbance, t, x, cos_psi, sin_psi, u_dot, v_dot,
                                          r_dot)
    derivative = (u * cos_psi - v * sin_psi, u * sin_psi + v * cos_psi, r, u_dot, v_dot, r_dot)
    if x.ndim == 1:
        return stack_last(derivative)
    if out is None:
        shape = np.broadcast_shapes(x.shape, np.shape(u_dot) + (STATE_SIZE,))
        out = np.empty_like(x, shape=shape)
    for column, value in enumerate(derivative):
        out[..., column] = value
    return out


__all__ = ['STRUCTURE_FIELDS', 'true_dynamics', 'TrueVehicle']
