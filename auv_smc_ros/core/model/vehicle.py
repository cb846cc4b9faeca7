"""
Vehicle parameters and the 3-DOF horizontal-plane model, eqs. (1)-(2).

State vector ``x = [x, y, psi, u, v, r]`` (Fossen's eta = (x, y, psi) in the earth-fixed NED frame
{n} [m, m, rad], nu = (u, v, r) in the body-fixed FRD frame {b} [m/s, m/s, rad/s]).
Input ``tau = [tau_u, tau_r]``: surge force [N] and yaw torque [N m]; sway is unactuated.

With a physical current (:mod:`auv_smc_ros.core.model.currents`) the hydrodynamic terms act on the
water-relative velocity ``nu_r = nu - R(psi)^T V_c`` (:func:`water_relative_velocity`), the
rigid body and the kinematics (1) on the ground velocity ``nu`` that the state holds (what a
DVL bottom-track / INS measures). Without one, the plant is eq. (2) exactly as printed.

Every function here broadcasts: ``x`` may have shape ``(6,)`` or ``(N, 6)``, and the fields of
:class:`VehicleParams` may be floats or arrays of shape ``(N,)`` (one vehicle each, as in the Monte
Carlo batch).
"""

from dataclasses import dataclass, fields, replace
from functools import cached_property
import math
from typing import Callable, ClassVar, Mapping, Optional, Union

from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.model.currents import body_current
import numpy as np

ArrayLike = Union[float, np.ndarray]

STATE_NAMES = ('x', 'y', 'psi', 'u', 'v', 'r')
STATE_SIZE = 6

#: Physical parameters perturbed by the uncertainty model (the length is geometry, not dynamics).
UNCERTAIN_FIELDS = ('m', 'Iz', 'X_udot', 'Y_vdot', 'N_rdot', 'X_u', 'Y_v', 'N_r')


@dataclass(frozen=True)
class VehicleParams:
    """
    Rigid-body, added-mass and linear-damping parameters of the horizontal-plane model.

    Parameters
    ----------
    m : float
        Mass [kg].
    Iz : float
        Moment of inertia about the body z axis [kg m^2].
    X_udot, Y_vdot : float
        Surge and sway added mass [kg] (negative by SNAME convention).
    N_rdot : float
        Yaw added inertia [kg m^2] (negative).
    X_u, Y_v : float
        Linear surge and sway damping [kg/s] (negative).
    N_r : float
        Linear yaw damping [kg m^2/s] (negative).
    length : float
        Vehicle length [m] (used for plots and default radii only).

    """

    m: ArrayLike = 30.48
    Iz: ArrayLike = 3.45
    X_udot: ArrayLike = -0.93
    Y_vdot: ArrayLike = -35.5
    N_rdot: ArrayLike = -4.88
    X_u: ArrayLike = -8.81
    Y_v: ArrayLike = -65.5
    N_r: ArrayLike = -6.74
    length: float = 1.6

    #: Whether the vehicle has terms beyond eq. (2) (a
    #: :class:`~auv_smc_ros.core.model.true_plant.TrueVehicle`: the plant then runs its
    #: ``plant_dynamics``); False: the plant of eq. (2), bit for bit.
    extended: ClassVar[bool] = False

    def __post_init__(self) -> None:
        """Check every value is finite and the inertias M1..M3 are positive."""
        for f in fields(self):
            value = np.asarray(getattr(self, f.name), dtype=float)
            if not np.all(np.isfinite(value)):
                raise ConfigError(f'vehicle parameter {f.name} must be finite, got {value!r}')
        for name, value in (('m - X_udot', self.inv_M1), ('m - Y_vdot', self.inv_M2),
                            ('Iz - N_rdot', self.inv_M3)):
            if np.any(np.asarray(value) <= 0.0):
                raise ConfigError(f'vehicle parameters give {name} = {value!r}; it must be > 0 '
                                  '(check m, Iz and the added-mass terms)')
        if np.any(np.asarray(self.length) <= 0.0):
            raise ConfigError(f'vehicle parameter length must be > 0, got {self.length!r}')

    # Derived quantities of eq. (2).
    @cached_property
    def inv_M1(self) -> ArrayLike:
        """Surge inertia m - X_udot [kg]."""
        return self.m - self.X_udot

    @cached_property
    def inv_M2(self) -> ArrayLike:
        """Sway inertia m - Y_vdot [kg]."""
        return self.m - self.Y_vdot

    @cached_property
    def inv_M3(self) -> ArrayLike:
        """Yaw inertia Iz - N_rdot [kg m^2]."""
        return self.Iz - self.N_rdot

    @cached_property
    def M1(self) -> ArrayLike:
        """M1 = 1 / (m - X_udot) [1/kg], eq. (2)."""
        return 1.0 / self.inv_M1

    @cached_property
    def M2(self) -> ArrayLike:
        """M2 = 1 / (m - Y_vdot) [1/kg], eq. (2)."""
        return 1.0 / self.inv_M2

    @cached_property
    def M3(self) -> ArrayLike:
        """M3 = 1 / (Iz - N_rdot) [1/(kg m^2)], eq. (2)."""
        return 1.0 / self.inv_M3

    @cached_property
    def a1(self) -> ArrayLike:
        """a1 = m - Y_vdot [kg], eq. (2)."""
        return self.m - self.Y_vdot

    @cached_property
    def a2(self) -> ArrayLike:
        """a2 = X_udot - m [kg], eq. (2)."""
        return self.X_udot - self.m

    @cached_property
    def a3(self) -> ArrayLike:
        """a3 = Y_vdot - X_udot [kg], eq. (2)."""
        return self.Y_vdot - self.X_udot

    def perturbed(self, fraction: float, seed: int) -> 'VehicleParams':
        """
        Return a copy with each physical parameter scaled by ``1 + U(-fraction, fraction)``.

        The draw uses ``numpy.random.default_rng(seed)`` and the order of
        :data:`UNCERTAIN_FIELDS`, so the same seed gives the same vehicle in a single run and in
        the batch. ``self`` is not modified.

        Parameters
        ----------
        fraction : float
            Relative half-width of the uniform draw, e.g. 0.2 for +-20 %; 0 <= fraction < 1.
        seed : int
            Seed of the draw.

        """
        fraction = float(fraction)
        if not 0.0 <= fraction < 1.0:
            raise ConfigError(f'uncertainty fraction must be in [0, 1), got {fraction!r}')
        if fraction == 0.0:
            return self
        rng = np.random.default_rng(int(seed))
        scales = rng.uniform(1.0 - fraction, 1.0 + fraction, size=len(UNCERTAIN_FIELDS))
        return replace(self, **{name: float(getattr(self, name)) * float(scale)
                                for name, scale in zip(UNCERTAIN_FIELDS, scales)})

    def as_dict(self) -> dict:
        """Return the parameters as a plain ``{name: float}`` mapping."""
        return {f.name: float(getattr(self, f.name)) for f in fields(self)}

    @classmethod
    def from_mapping(cls, values: Mapping, source: str = 'vehicle') -> 'VehicleParams':
        """Build from a mapping of field names, rejecting unknown names and non-numbers."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ConfigError(f'{source}: unknown vehicle parameter(s) {unknown}; '
                              f'expected some of {sorted(known)}')
        converted = {}
        for name, value in values.items():
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(f'{source}: vehicle parameter {name} must be a number, '
                                  f'got {value!r}')
            converted[name] = float(value)
        try:
            return cls(**converted)
        except ConfigError as err:
            raise ConfigError(f'{source}: {err}') from None


def stack_last(parts) -> np.ndarray:
    """Stack equally shaped scalars or arrays along a new last axis (fast path for scalars)."""
    if np.ndim(parts[0]) == 0:
        return np.array(parts, dtype=float)
    return np.stack(parts, axis=-1)


#: A disturbance: ``d(t, x) -> array (..., 3)`` of accelerations (d1 [m/s^2], d2 [m/s^2],
#: d3 [rad/s^2]), eq. (2).
Disturbance = Callable[[float, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class PlantParams:
    """
    What the plant model needs besides state and input.

    Parameters
    ----------
    vehicle : VehicleParams
        The (true) vehicle.
    disturbance : callable, optional
        Additive accelerations d(t, x) of eq. (2): cases (37)-(39), Remark 6's current.
    current : object with ``velocity(t)``, optional
        A physical current (:class:`~auv_smc_ros.core.model.currents.ConstantCurrent`,
        :class:`~auv_smc_ros.core.model.currents.GaussMarkovCurrent`, or for a batch
        :class:`~auv_smc_ros.core.model.currents.StackedCurrents`): the hydrodynamics then act on
        the water-relative velocity.

    """

    vehicle: VehicleParams
    disturbance: Optional[Disturbance] = None
    current: Optional[object] = None


def water_relative_velocity(t: float, x: np.ndarray, params: PlantParams):
    """
    Return the velocity relative to the water ``nu_r = nu - R(psi)^T V_c``: ``(u_r, v_r, r)``.

    What the hydrodynamics (and a propeller or fin model) see [m/s, m/s, rad/s]; equal to the
    ground velocity ``(u, v, r)`` of the state without a physical current. Floats for a state of
    shape (6,), arrays for (N, 6).
    """
    x = np.asarray(x, dtype=float)
    if x.ndim == 1:
        _, _, psi, u, v, r = x.tolist()
        cos_psi, sin_psi = math.cos(psi), math.sin(psi)
    else:
        psi, u, v, r = x[..., 2], x[..., 3], x[..., 4], x[..., 5]
        cos_psi, sin_psi = np.cos(psi), np.sin(psi)
    if params.current is None:
        return u, v, r
    u_c, v_c, _, _ = body_current(params.current.velocity(t), cos_psi, sin_psi)
    return u - u_c, v - v_c, r


def relative_forces(vp: VehicleParams, u, v, r, current_body):
    """
    Surge and sway forces and yaw moment on the vehicle in a current, without ``tau``.

    Fossen (2021), Handbook of Marine Craft Hydrodynamics and Motion Control, chapter 10
    (equations of relative motion), in 3 DOF with the centre of gravity at the origin::

        M_RB nu_dot + C_RB(nu) nu + M_A nu_r_dot + C_A(nu_r) nu_r + D nu_r = tau

    with ``nu_r_dot = nu_dot - d/dt(R^T V_c)`` and ``d/dt(R^T V_c) = (r v_c, -r u_c) + R^T
    dV_c/dt``. So ``(m - X_udot) u_dot = X + tau_u``, ``(m - Y_vdot) v_dot = Y`` and
    ``(Iz - N_rdot) r_dot = N + tau_r`` with::

        X = X_u u_r + m v r - Y_vdot v_r r - X_udot uc_dot
        Y = Y_v v_r - m u r + X_udot u_r r - Y_vdot vc_dot
        N = N_r r + (Y_vdot - X_udot) u_r v_r          (the Munk moment on nu_r)

    With V_c = 0 this is eq. (2). The plant and the controller's current-aware model both use
    it (floats for one vehicle, arrays for many).

    Parameters
    ----------
    vp : VehicleParams
        The vehicle (true for the plant, nominal for the controller).
    u, v, r : float or ndarray
        Ground velocity in the body frame [m/s, m/s, rad/s].
    current_body : tuple
        ``(u_c, v_c, a_u, a_v)`` of :func:`~auv_smc_ros.core.model.currents.body_current`: the
        current in the body frame [m/s] and ``R^T dV_c/dt`` [m/s^2].

    Returns
    -------
    tuple
        ``(X [N], Y [N], N [N m])``.

    """
    u_c, v_c, a_u, a_v = current_body
    u_r, v_r = u - u_c, v - v_c
    uc_dot = r * v_c + a_u
    vc_dot = a_v - r * u_c
    return (vp.X_u * u_r + vp.m * v * r - vp.Y_vdot * v_r * r - vp.X_udot * uc_dot,
            vp.Y_v * v_r - vp.m * u * r + vp.X_udot * u_r * r - vp.Y_vdot * vc_dot,
            vp.N_r * r + vp.a3 * u_r * v_r)


def _relative_kinetics(vp: VehicleParams, u, v, r, tau_u, tau_r, current_body):
    """Surge, sway and yaw accelerations in a current (one vehicle): :func:`relative_forces`."""
    force_x, force_y, moment_n = relative_forces(vp, u, v, r, current_body)
    return vp.M1 * (force_x + tau_u), vp.M2 * force_y, vp.M3 * (moment_n + tau_r)


def add_disturbance(disturbance, t: float, x: np.ndarray, cos_psi, sin_psi, u_dot, v_dot,
                    r_dot):
    """
    Return ``(u_dot, v_dot, r_dot)`` with the disturbance accelerations added (none: as given).

    The built-in cases give ``components(t, x, cos_psi, sin_psi)`` (no second cos/sin, no
    array); any other callable returns ``(..., 3)``.
    """
    if disturbance is None:
        return u_dot, v_dot, r_dot
    components = getattr(disturbance, 'components', None)
    if components is not None:
        d1, d2, d3 = components(t, x, cos_psi, sin_psi)
    else:
        d = disturbance(t, x)
        d1, d2, d3 = d[..., 0], d[..., 1], d[..., 2]
    return u_dot + d1, v_dot + d2, r_dot + d3


def dynamics(t: float, x: np.ndarray, tau: np.ndarray, params: PlantParams,
             out: Optional[np.ndarray] = None) -> np.ndarray:
    """
    Return the state derivative of the plant: the kinematics and kinetics of eqs. (1)-(2).

    Parameters
    ----------
    t : float
        Time [s] (used by time-varying disturbances).
    x : ndarray, shape (..., 6)
        State ``[x, y, psi, u, v, r]``.
    tau : ndarray, shape (..., 2) or (..., 3)
        ``[tau_u, tau_r]`` [N, N m], or ``[tau_u, tau_r, tau_v]`` with a sway force tau_v [N]
        (the rudder's: :mod:`auv_smc_ros.core.model.actuators`), added as ``M2 tau_v`` to v_dot.
    params : PlantParams
        True plant parameters and disturbance. A vehicle of another structure (a
        :class:`~auv_smc_ros.core.model.true_plant.TrueVehicle`: extra damping, actuator
        gains) runs its own derivative, ``true_plant.true_dynamics``.
    out : ndarray, shape (..., 6), optional
        N vehicles only: array to write the derivative into (the batch's RK4 stages); it must
        not share memory with ``x`` or ``tau``. A new array when omitted.

    Returns
    -------
    ndarray, shape (..., 6)
        ``[x_dot, y_dot, psi_dot, u_dot, v_dot, r_dot]``.

    """
    vp = params.vehicle
    if vp.extended:   # a true vehicle of another structure (core/model/true_plant.py)
        return vp.plant_dynamics(t, x, tau, params, out)
    if x.ndim > 1:
        return _dynamics_batch(t, x, tau, params, out)
    # One vehicle: plain floats are several times faster than numpy scalars.
    _, _, psi, u, v, r = x.tolist()
    tau_u, tau_r = float(tau[0]), float(tau[1])
    cos_psi, sin_psi = math.cos(psi), math.sin(psi)
    if params.current is None:
        u_dot = vp.M1 * (vp.X_u * u + vp.a1 * v * r + tau_u)
        v_dot = vp.M2 * (vp.Y_v * v + vp.a2 * u * r)
        r_dot = vp.M3 * (vp.N_r * r + vp.a3 * u * v + tau_r)
    else:
        u_dot, v_dot, r_dot = _relative_kinetics(
            vp, u, v, r, tau_u, tau_r,
            body_current(params.current.velocity(t), cos_psi, sin_psi))
    if len(tau) > 2:
        v_dot = v_dot + vp.M2 * float(tau[2])
    disturbance = params.disturbance
    u_dot, v_dot, r_dot = add_disturbance(disturbance, t, x, cos_psi, sin_psi, u_dot, v_dot,
                                          r_dot)
    return stack_last((u * cos_psi - v * sin_psi, u * sin_psi + v * cos_psi, r,
                       u_dot, v_dot, r_dot))


def _dynamics_batch(t: float, x: np.ndarray, tau: np.ndarray, params: PlantParams,
                    out: Optional[np.ndarray]) -> np.ndarray:
    """
    Batch branch of :func:`dynamics`: the same formulas, evaluated into the columns of ``out``.

    This is the Monte Carlo hot path (four calls per RK4 step). Every expression is computed
    with in-place ufuncs straight into its column of ``out`` (column-major like the batch's
    state, so each column is contiguous) instead of building temporaries and copying them in.
    The floating point operations and their order are those of the one-vehicle branch, e.g.
    ``M1 * ((X_u * u + (a1 * v) * r) + tau_u)``, so the results are bit for bit the same.
    """
    vp = params.vehicle
    psi, u, v, r = x[..., 2], x[..., 3], x[..., 4], x[..., 5]
    tau_u, tau_r = tau[..., 0], tau[..., 1]
    cos_psi, sin_psi = np.cos(psi), np.sin(psi)
    if out is None:
        shape = np.broadcast_shapes(x.shape, np.shape(tau_u) + (STATE_SIZE,),
                                    np.shape(vp.M1) + (STATE_SIZE,))
        out = np.empty_like(x, shape=shape)
    # The six column views of out (unpacking the first axis of its transpose is the cheapest
    # way to get them).
    x_dot, y_dot, psi_dot, u_dot, v_dot, r_dot = out.T if out.ndim == 2 else \
        np.moveaxis(out, -1, 0)
    scratch = np.empty_like(u_dot)
    if params.current is not None:
        _relative_kinetics_batch(vp, u, v, r, tau_u, tau_r,
                                 body_current(params.current.velocity(t), cos_psi, sin_psi),
                                 u_dot, v_dot, r_dot, scratch)
    else:
        _kinetics_batch(vp, u, v, r, tau_u, tau_r, u_dot, v_dot, r_dot, scratch)
    if tau.shape[-1] > 2:
        np.multiply(vp.M2, tau[..., 2], out=scratch)
        v_dot += scratch
    disturbance = params.disturbance
    if disturbance is not None:
        components = getattr(disturbance, 'components', None)
        if components is not None:   # the built-in cases: no second cos/sin, no array
            d1, d2, d3 = components(t, x, cos_psi, sin_psi)
        else:
            d = disturbance(t, x)
            d1, d2, d3 = d[..., 0], d[..., 1], d[..., 2]
        u_dot += d1
        v_dot += d2
        r_dot += d3   # also when d3 is 0.0: -0.0 + 0.0 is +0.0, as in the one-vehicle branch
    # Kinematics (1): x_dot = u cos(psi) - v sin(psi), y_dot = u sin(psi) + v cos(psi).
    np.multiply(u, cos_psi, out=x_dot)
    np.multiply(v, sin_psi, out=scratch)
    x_dot -= scratch
    np.multiply(u, sin_psi, out=y_dot)
    np.multiply(v, cos_psi, out=scratch)
    y_dot += scratch
    psi_dot[...] = r
    return out


def _kinetics_batch(vp, u, v, r, tau_u, tau_r, u_dot, v_dot, r_dot, scratch) -> None:
    """Eq. (2) into the columns ``u_dot``, ``v_dot``, ``r_dot`` (the one-vehicle operations)."""
    # u_dot = M1 * (X_u u + a1 v r + tau_u)
    np.multiply(vp.X_u, u, out=u_dot)
    np.multiply(vp.a1, v, out=scratch)
    scratch *= r
    u_dot += scratch
    u_dot += tau_u
    u_dot *= vp.M1
    # v_dot = M2 * (Y_v v + a2 u r)
    np.multiply(vp.Y_v, v, out=v_dot)
    np.multiply(vp.a2, u, out=scratch)
    scratch *= r
    v_dot += scratch
    v_dot *= vp.M2
    # r_dot = M3 * (N_r r + a3 u v + tau_r)
    np.multiply(vp.N_r, r, out=r_dot)
    np.multiply(vp.a3, u, out=scratch)
    scratch *= v
    r_dot += scratch
    r_dot += tau_r
    r_dot *= vp.M3


def _relative_kinetics_batch(vp, u, v, r, tau_u, tau_r, current_body, u_dot, v_dot, r_dot,
                             scratch) -> None:
    """:func:`relative_forces` into the columns, with the same operations in the same order."""
    u_c, v_c, a_u, a_v = current_body
    u_r = u - u_c
    v_r = v - v_c
    uc_dot = r * v_c
    uc_dot += a_u
    vc_dot = a_v - r * u_c
    # u_dot = M1 * (X_u u_r + m v r - Y_vdot v_r r - X_udot uc_dot + tau_u)
    np.multiply(vp.X_u, u_r, out=u_dot)
    np.multiply(vp.m, v, out=scratch)
    scratch *= r
    u_dot += scratch
    np.multiply(vp.Y_vdot, v_r, out=scratch)
    scratch *= r
    u_dot -= scratch
    np.multiply(vp.X_udot, uc_dot, out=scratch)
    u_dot -= scratch
    u_dot += tau_u
    u_dot *= vp.M1
    # v_dot = M2 * (Y_v v_r - m u r + X_udot u_r r - Y_vdot vc_dot)
    np.multiply(vp.Y_v, v_r, out=v_dot)
    np.multiply(vp.m, u, out=scratch)
    scratch *= r
    v_dot -= scratch
    np.multiply(vp.X_udot, u_r, out=scratch)
    scratch *= r
    v_dot += scratch
    np.multiply(vp.Y_vdot, vc_dot, out=scratch)
    v_dot -= scratch
    v_dot *= vp.M2
    # r_dot = M3 * (N_r r + a3 u_r v_r + tau_r)
    np.multiply(vp.N_r, r, out=r_dot)
    np.multiply(vp.a3, u_r, out=scratch)
    scratch *= v_r
    r_dot += scratch
    r_dot += tau_r
    r_dot *= vp.M3


def kinetic_energy(x: np.ndarray, vehicle: VehicleParams) -> ArrayLike:
    """Kinetic energy including added mass [J]: 0.5 (m11 u^2 + m22 v^2 + m33 r^2)."""
    u, v, r = x[..., 3], x[..., 4], x[..., 5]
    return 0.5 * (vehicle.inv_M1 * u ** 2 + vehicle.inv_M2 * v ** 2 + vehicle.inv_M3 * r ** 2)
