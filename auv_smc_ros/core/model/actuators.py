"""
REMUS 100 actuators: a propeller and a rudder, their forces, dynamics, limits and inversion.

The paper's plant takes a surge force tau_u and a yaw torque tau_r directly. A REMUS 100 has one
propeller and steers with fins whose force grows with the square of the speed through the water
and is nothing at rest. With ``actuators: remus`` the plant takes a propeller speed command n_c
[rpm] and a rudder angle command delta_c [rad] instead; the state is augmented with the actual
propeller speed n and rudder angle delta (:data:`ACTUATED_STATE_SIZE` = 8).

Every value below is in ``config/remus100_actuators.yaml`` with its source; in short:

* **Propeller** (Fossen 2021, Handbook of Marine Craft Hydrodynamics and Motion Control, 2nd
  ed., section 9.4, as in his REMUS 100 model, after Allen, Vorus and Prestero 2000): open-water
  thrust and torque ``T = rho D^4 K_T(J) |n| n``, ``Q = rho D^5 K_Q(J) |n| n`` with the
  Wageningen B-series coefficients linearised in the advance number ``J = V_a / (n D)``,
  ``K_T(J) = K_T0 + (K_Tmax - K_T0) J / J_max`` (likewise K_Q), for n > 0, and ``K_T0`` for
  reverse; advance speed ``V_a = (1 - w) u_r`` through the water; the hull feels
  ``(1 - t) T``. First-order speed lag ``n_dot = (n_c - n) / T_n``, ``|n_c| <= n_max`` (1525
  rpm).
* **Rudder** (Prestero 2001, MIT/WHOI thesis: the fin lift coefficients of the REMUS 100, as
  Hall and Anstee, DSTO-TR-2576, reproduce them): the lift the deflection adds,
  ``Y = Y_uudr U_fin^2 delta``, ``N = N_uudr U_fin^2 delta`` (so the force acts at
  ``x_fin = N_uudr / Y_uudr`` behind the centre), with ``U_fin^2 = u_r^2 + (v_r + x_fin r)^2``
  the squared speed of the water at the fin (signed by u_r: the lift reverses with the flow),
  and the drag ``X = -|Y_uudr| U_fin^2 delta^2`` (the lift tilted by the deflection, as in
  Fossen's model). The lift is linear in the angle of attack delta - beta_fin; the part due to
  the inflow angle beta_fin at zero deflection is already in the plant's Y_v and N_r (Hall and
  Anstee's fin terms Zwf and Mqf at 1.5 m/s), so only the deflection's part is added here. The
  coupled fins of the REMUS are modelled as one rudder (the upper and lower rudder fins on one
  shaft: Prestero's coefficients are for the pair) and the stern planes (the elevator pair, held
  at ``stern_plane_angle``) add their drag only, their lift acting in heave and pitch, outside
  this 3-DOF model. Servo: ``delta_dot = clip((delta_c - delta) / T_delta, +-rate_max)``,
  ``|delta_c| <= delta_max`` (15 deg).

Everything here is current-aware through the water-relative velocity ``nu_r = (u_r, v_r, r)``
(:func:`~auv_smc_ros.core.model.vehicle.water_relative_velocity`), and broadcasts: floats for one
vehicle, arrays of shape (N,) for a batch, with the same floating point operations in both
(the batch equals the single runs bit for bit). The plant's actuators may differ from the
model the allocator inverts: a :class:`~auv_smc_ros.core.model.true_plant.TrueVehicle` (a
plant mismatch family) scales the true thrust, rudder lift and time constants
(:func:`actuator_wrench`, :func:`actuator_rates`, :func:`actuated_dynamics` take the plant's
vehicle; the allocator never does). Where it stops: no stall (the angles stay below
15 deg plus the small inflow angle), no propeller-hull interaction beyond constant w and t, no
fin-fin interference, no motor current or torque limit (the rpm limit stands for them), a first
order propeller and rudder servo.
"""

from dataclasses import dataclass, field, fields
import enum
import math
from typing import Mapping, NamedTuple, Optional, Union

from auv_smc_ros.core.errors import ConfigError, parse_choice
from auv_smc_ros.core.model.integrate import rk4_step
from auv_smc_ros.core.model.vehicle import (dynamics, PlantParams, STATE_SIZE,
                                            water_relative_velocity)
import numpy as np

ArrayLike = Union[float, np.ndarray]

#: Actuated state ``[x, y, psi, u, v, r, n, delta]``: the plant's and the propeller speed
#: [rpm] and rudder angle [rad].
ACTUATED_STATE_SIZE = STATE_SIZE + 2

#: rpm -> revolutions per second.
RPM_TO_RPS = 1.0 / 60.0


class ActuatorKind(enum.Enum):
    """What the plant takes (a scenario's ``actuators``)."""

    IDEAL = 'ideal'   #: tau_u [N] and tau_r [N m] directly, the paper's plant
    REMUS = 'remus'   #: propeller rpm and rudder angle through :class:`RemusActuators`

    @classmethod
    def parse(cls, value, where: str = 'actuators') -> 'ActuatorKind':
        """Parse a name, raising ConfigError naming the field and the value."""
        return parse_choice(cls, value, where)


def _check(where: str, name: str, value, low: float = None, positive: bool = False,
           upper: float = None) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ConfigError(f'{where}.{name} must be a number, got {value!r}')
    value = float(value)
    if not math.isfinite(value):
        raise ConfigError(f'{where}.{name} must be finite, got {value!r}')
    if positive and value <= 0.0:
        raise ConfigError(f'{where}.{name} must be > 0, got {value!r}')
    if low is not None and value < low:
        raise ConfigError(f'{where}.{name} must be >= {low:g}, got {value!r}')
    if upper is not None and value >= upper:
        raise ConfigError(f'{where}.{name} must be < {upper:g}, got {value!r}')
    return value


@dataclass(frozen=True)
class Propeller:
    """
    The REMUS 100 propeller (values and sources: ``config/remus100_actuators.yaml``).

    Parameters
    ----------
    diameter : float
        D [m].
    kt_0, kq_0 : float
        Thrust and torque coefficients at J = 0.
    kt_max, kq_max : float
        Thrust and torque coefficients at ``ja_max``.
    ja_max : float
        Advance number of the linearisation's second point.
    wake_fraction : float
        w: the advance speed is ``(1 - w) u_r``.
    thrust_deduction : float
        t: the hull feels ``(1 - t) T``.
    max_rpm : float
        n_max [rpm].
    time_constant : float
        T_n of the first-order speed lag [s].
    density : float
        Water density rho [kg/m^3].

    """

    diameter: float = 0.14
    kt_0: float = 0.4566
    kq_0: float = 0.0700
    kt_max: float = 0.1798
    kq_max: float = 0.0312
    ja_max: float = 0.6632
    wake_fraction: float = 0.056
    thrust_deduction: float = 0.1
    max_rpm: float = 1525.0
    time_constant: float = 1.0
    density: float = 1030.0

    def __post_init__(self) -> None:
        """Validate every value, naming the field."""
        where = 'actuators.propeller'
        for name in ('diameter', 'kt_0', 'kq_0', 'ja_max', 'max_rpm', 'time_constant',
                     'density'):
            object.__setattr__(self, name, _check(where, name, getattr(self, name),
                                                  positive=True))
        for name in ('kt_max', 'kq_max'):
            object.__setattr__(self, name, _check(where, name, getattr(self, name)))
        for name in ('wake_fraction', 'thrust_deduction'):
            object.__setattr__(self, name, _check(where, name, getattr(self, name), low=0.0,
                                                  upper=1.0))

    @property
    def thrust_gain(self) -> float:
        """Return rho D^4 [kg m]: the thrust per K_T n^2 (n in rev/s)."""
        return self.density * self.diameter ** 4

    @property
    def torque_gain(self) -> float:
        """Return rho D^5 [kg m^2]: the torque per K_Q n^2."""
        return self.density * self.diameter ** 5

    @property
    def kt_slope(self) -> float:
        """Return dK_T/dJ of the linearisation."""
        return (self.kt_max - self.kt_0) / self.ja_max

    @property
    def kq_slope(self) -> float:
        """Return dK_Q/dJ of the linearisation."""
        return (self.kq_max - self.kq_0) / self.ja_max


@dataclass(frozen=True)
class Rudder:
    """
    The REMUS 100 rudder (the coupled upper and lower fins) and the held stern planes.

    Parameters
    ----------
    Y_uudr : float
        Fin lift coefficient in sway [kg/(m rad)] (Prestero: 9.64).
    N_uudr : float
        Fin lift coefficient in yaw [kg/rad] (Prestero: -6.15).
    max_angle : float
        delta_max [rad] (15 deg).
    max_rate : float
        Servo slew-rate limit [rad/s].
    time_constant : float
        T_delta of the servo's first-order response [s].
    stern_plane_angle : float
        Angle at which the stern planes are held [rad] (drag only).
    Z_uuds : float
        Stern-plane lift coefficient [kg/(m rad)] (Prestero: -9.64), for their drag.

    """

    Y_uudr: float = 9.64
    N_uudr: float = -6.15
    max_angle: float = math.radians(15.0)
    max_rate: float = math.radians(30.0)
    time_constant: float = 0.1
    stern_plane_angle: float = 0.0
    Z_uuds: float = -9.64

    def __post_init__(self) -> None:
        """Validate every value, naming the field."""
        where = 'actuators.rudder'
        for name in ('Y_uudr', 'N_uudr', 'Z_uuds', 'stern_plane_angle'):
            object.__setattr__(self, name, _check(where, name, getattr(self, name)))
        for name in ('Y_uudr', 'N_uudr'):
            if getattr(self, name) == 0.0:
                raise ConfigError(f'{where}.{name} must not be 0')
        for name in ('max_angle', 'max_rate', 'time_constant'):
            object.__setattr__(self, name, _check(where, name, getattr(self, name),
                                                  positive=True))
        if self.max_angle >= math.pi / 2:
            raise ConfigError(f'{where}.max_angle must be below 90 deg, got '
                              f'{math.degrees(self.max_angle)!r} deg')

    @property
    def x_fin(self) -> float:
        """Where the fin force acts, N_uudr / Y_uudr [m] (negative: behind the centre)."""
        return self.N_uudr / self.Y_uudr


@dataclass(frozen=True)
class RemusActuators:
    """The propeller and the rudder of one vehicle."""

    propeller: Propeller = field(default_factory=Propeller)
    rudder: Rudder = field(default_factory=Rudder)

    def as_mapping(self) -> dict:
        """Return the parameter-file mapping (angles in degrees, as the file gives them)."""
        rudder = {f.name: float(getattr(self.rudder, f.name)) for f in fields(Rudder)}
        for name in _DEGREE_FIELDS:
            rudder[_DEGREE_FIELDS[name]] = math.degrees(rudder.pop(name))
        return {'propeller': {f.name: float(getattr(self.propeller, f.name))
                              for f in fields(Propeller)},
                'rudder': rudder}

    @classmethod
    def from_mapping(cls, data: Mapping, source: str = 'actuators') -> 'RemusActuators':
        """Build from ``{propeller: {...}, rudder: {...}}`` (file units), refusing unknown keys."""
        if not isinstance(data, Mapping):
            raise ConfigError(f'{source}: actuators must be a mapping, got {data!r}')
        unknown = sorted(set(data) - {'propeller', 'rudder'})
        if unknown:
            raise ConfigError(f'{source}: unknown actuator section(s) {unknown}; expected '
                              'propeller, rudder')
        prop = dict(data.get('propeller') or {})
        rud = dict(data.get('rudder') or {})
        known_p = {f.name for f in fields(Propeller)}
        known_r = ({f.name for f in fields(Rudder)} - set(_DEGREE_FIELDS)) \
            | set(_DEGREE_FIELDS.values())
        for section, values, known in (('propeller', prop, known_p), ('rudder', rud, known_r)):
            bad = sorted(set(values) - known)
            if bad:
                raise ConfigError(f'{source}: unknown actuators.{section} parameter(s) {bad}; '
                                  f'expected some of {sorted(known)}')
        for name, file_name in _DEGREE_FIELDS.items():
            if file_name in rud:
                value = _check('actuators.rudder', file_name, rud.pop(file_name))
                rud[name] = math.radians(value)
        try:
            return cls(Propeller(**prop), Rudder(**rud))
        except ConfigError as err:
            raise ConfigError(f'{source}: {err}') from None


#: Rudder fields given in degrees in the files and parameters: field -> file name.
_DEGREE_FIELDS = {'max_angle': 'max_angle_deg', 'max_rate': 'max_rate_deg_s',
                  'stern_plane_angle': 'stern_plane_angle_deg'}


def _ops(value):
    """Return (sqrt, abs, where) for floats or arrays (the same IEEE operations)."""
    if np.ndim(value) == 0:
        return math.sqrt, abs, (lambda c, a, b: a if c else b)
    return np.sqrt, np.abs, np.where


def propeller_thrust(n_rpm: ArrayLike, u_r: ArrayLike, prop: Propeller):
    """
    Open-water thrust T [N] and torque Q [N m] of the propeller at n [rpm], surge u_r [m/s].

    ``T = rho D^4 (K_T0 |n| n + dK_T/dJ (V_a / D) |n|)`` for n > 0 (n in rev/s, the linear
    K_T(J) of Fossen 2021 section 9.4), ``rho D^4 K_T0 |n| n`` otherwise; Q likewise with
    rho D^5 and K_Q. The hull feels ``(1 - t) T`` (:func:`actuator_wrench`).
    """
    _, absolute, where = _ops(n_rpm)
    n = n_rpm * RPM_TO_RPS
    an = absolute(n)
    va_d = (1.0 - prop.wake_fraction) * u_r / prop.diameter
    forward = n > 0.0
    thrust = prop.thrust_gain * where(forward, prop.kt_0 * an * n + prop.kt_slope * va_d * an,
                                      prop.kt_0 * an * n)
    torque = prop.torque_gain * where(forward, prop.kq_0 * an * n + prop.kq_slope * va_d * an,
                                      prop.kq_0 * an * n)
    return thrust, torque


def fin_speed_squared(u_r: ArrayLike, v_r: ArrayLike, r: ArrayLike, rudder: Rudder):
    """``sign(u_r) (u_r^2 + (v_r + x_fin r)^2)``: the fin's squared water speed [m^2/s^2]."""
    _, _, where = _ops(u_r)
    cross = v_r + rudder.x_fin * r
    speed2 = u_r * u_r + cross * cross
    return where(u_r < 0.0, -speed2, speed2)


def rudder_force(delta: ArrayLike, u_r: ArrayLike, v_r: ArrayLike, r: ArrayLike,
                 rudder: Rudder, gain: Optional[ArrayLike] = None):
    """
    Surge, sway and yaw of the rudder at angle delta [rad] and the stern planes' drag.

    Returns ``(X [N], Y [N], N [N m])``: ``Y = Y_uudr q delta``, ``N = N_uudr q delta``,
    ``X = -|Y_uudr| |q| delta^2 - |Z_uuds| u_r^2 delta_s^2`` with q the signed
    :func:`fin_speed_squared`. ``gain`` (a true rudder's effectiveness,
    :class:`~auv_smc_ros.core.model.true_plant.TrueVehicle`) scales Y_uudr and N_uudr (so the
    fin stays where it is); None: the model's rudder.
    """
    _, absolute, _ = _ops(u_r)
    q = fin_speed_squared(u_r, v_r, r, rudder)
    lift = q * delta
    y_uudr, n_uudr = rudder.Y_uudr, rudder.N_uudr
    if gain is not None:
        y_uudr, n_uudr = gain * y_uudr, gain * n_uudr
    drag = absolute(y_uudr) * absolute(q) * (delta * delta) \
        + absolute(rudder.Z_uuds) * (u_r * u_r) * (rudder.stern_plane_angle
                                                   * rudder.stern_plane_angle)
    return -drag, y_uudr * lift, n_uudr * lift


class ActuatorWrench(NamedTuple):
    """What the actuators exert on the hull (broadcast like their inputs)."""

    X: ArrayLike         #: surge force [N]: (1 - t) T plus the fin and stern-plane drag
    Y: ArrayLike         #: sway force of the rudder [N]
    N: ArrayLike         #: yaw moment of the rudder [N m]
    torque: ArrayLike    #: propeller torque Q [N m] (roll: outside the 3-DOF model)


def _true(vehicle) -> bool:
    """Tell whether ``vehicle`` is a true vehicle with its own actuator gains and lags."""
    return vehicle is not None and vehicle.extended


def actuator_wrench(n_rpm: ArrayLike, delta: ArrayLike, u_r: ArrayLike, v_r: ArrayLike,
                    r: ArrayLike, actuators: RemusActuators, vehicle=None) -> ActuatorWrench:
    """
    Return the wrench of the propeller at n [rpm] and the rudder at delta [rad] in nu_r.

    ``vehicle``: the plant's vehicle; a
    :class:`~auv_smc_ros.core.model.true_plant.TrueVehicle` scales the thrust by its
    ``thrust_gain`` and the rudder by its ``rudder_gain`` (the true actuators); None or a
    :class:`~auv_smc_ros.core.model.vehicle.VehicleParams`: the model's actuators.
    """
    thrust, torque = propeller_thrust(n_rpm, u_r, actuators.propeller)
    gain = None
    if _true(vehicle):
        thrust, gain = vehicle.thrust_gain * thrust, vehicle.rudder_gain
    x_fin, y_fin, n_fin = rudder_force(delta, u_r, v_r, r, actuators.rudder, gain)
    return ActuatorWrench((1.0 - actuators.propeller.thrust_deduction) * thrust + x_fin,
                          y_fin, n_fin, torque)


def clip(value: ArrayLike, limit: float):
    """Clip to [-limit, limit] (floats or arrays; NaN stays NaN)."""
    if np.ndim(value) == 0:
        return -limit if value < -limit else limit if value > limit else value
    return np.clip(value, -limit, limit)


def actuator_rates(n_rpm: ArrayLike, delta: ArrayLike, n_cmd: ArrayLike, delta_cmd: ArrayLike,
                   actuators: RemusActuators, vehicle=None):
    """
    Return ``(n_dot [rpm/s], delta_dot [rad/s])``: the propeller lag and the rudder servo.

    The commands are clipped to +-n_max and +-delta_max; the servo's rate to +-rate_max. A
    :class:`~auv_smc_ros.core.model.true_plant.TrueVehicle` ``vehicle`` multiplies the time
    constants by its ``propeller_lag`` and ``rudder_lag``.
    """
    prop, rud = actuators.propeller, actuators.rudder
    time_n, time_delta = prop.time_constant, rud.time_constant
    if _true(vehicle):
        time_n, time_delta = time_n * vehicle.propeller_lag, time_delta * vehicle.rudder_lag
    n_dot = (clip(n_cmd, prop.max_rpm) - n_rpm) / time_n
    delta_dot = clip((clip(delta_cmd, rud.max_angle) - delta) / time_delta,
                     rud.max_rate)
    return n_dot, delta_dot


@dataclass(frozen=True)
class ActuatedPlant:
    """The plant of :mod:`~auv_smc_ros.core.model.vehicle` driven by :class:`RemusActuators`."""

    plant: PlantParams
    actuators: RemusActuators = field(default_factory=RemusActuators)


def actuated_dynamics(t: float, xa: np.ndarray, command: np.ndarray, params: ActuatedPlant,
                      out: Optional[np.ndarray] = None) -> np.ndarray:
    """
    Return the derivative of the actuated state ``[x, y, psi, u, v, r, n, delta]``.

    Parameters
    ----------
    t : float
        Time [s].
    xa : ndarray, shape (8,) or (N, 8)
        Actuated state.
    command : ndarray, shape (2,) or (N, 2)
        ``[n_c [rpm], delta_c [rad]]``, held over the step.
    params : ActuatedPlant
        The plant (vehicle, disturbance, physical current) and the actuators.
    out : ndarray, shape (N, 8), optional
        Batch only: where to write the derivative (column-major, like the batch's state).

    """
    plant, act = params.plant, params.actuators
    vehicle = plant.vehicle     # a TrueVehicle: the true actuators' gains and lags
    if xa.ndim == 1:
        x = xa[:STATE_SIZE]
        n, delta = float(xa[6]), float(xa[7])
        u_r, v_r, r = water_relative_velocity(t, x, plant)
        wrench = actuator_wrench(n, delta, u_r, v_r, r, act, vehicle)
        base = dynamics(t, x, np.array((wrench.X, wrench.N, wrench.Y)), plant)
        n_dot, delta_dot = actuator_rates(n, delta, float(command[0]), float(command[1]), act,
                                          vehicle)
        return np.concatenate((base, (n_dot, delta_dot)))
    x = xa[:, :STATE_SIZE]
    u_r, v_r, r = water_relative_velocity(t, x, plant)
    wrench = actuator_wrench(xa[:, 6], xa[:, 7], u_r, v_r, r, act, vehicle)
    tau = np.empty((xa.shape[0], 3), order='F')
    tau[:, 0], tau[:, 1], tau[:, 2] = wrench.X, wrench.N, wrench.Y
    if out is None:
        out = np.empty_like(xa, order='F')
    dynamics(t, x, tau, plant, out=out[:, :STATE_SIZE])
    out[:, 6], out[:, 7] = actuator_rates(xa[:, 6], xa[:, 7], command[:, 0], command[:, 1],
                                          act, vehicle)
    return out


def actuated_step(t: float, xa: np.ndarray, command: np.ndarray, control_period: float,
                  n_substeps: int, params: ActuatedPlant) -> np.ndarray:
    """Advance the actuated plant over one control period with the command held (RK4)."""
    h = control_period / n_substeps
    for i in range(n_substeps):
        xa = rk4_step(actuated_dynamics, t + i * h, xa, command, h, params)
    return xa


class Allocation(NamedTuple):
    """The actuator commands for a demanded wrench, and what they would deliver."""

    rpm: ArrayLike           #: propeller speed command [rpm], within +-n_max
    rudder: ArrayLike        #: rudder angle command [rad], within +-delta_max
    tau_u: ArrayLike         #: surge force the commands deliver in steady state [N]
    tau_r: ArrayLike         #: yaw moment the commands deliver [N m]
    rpm_saturated: ArrayLike     #: the rpm command was clipped
    rudder_saturated: ArrayLike  #: the rudder command was clipped (or no flow: neutral)


#: Below this squared fin speed [m^2/s^2] (0.05 m/s) the rudder has no useful authority (at
#: most 4 mN m): the allocator leaves it neutral rather than flip it with the sign of a
#: vanishing flow.
MIN_FIN_SPEED2 = 0.05 ** 2


def allocate(tau_u: ArrayLike, tau_r: ArrayLike, u_r: ArrayLike, v_r: ArrayLike,
             r: ArrayLike, actuators: RemusActuators,
             gains=None) -> Allocation:
    """
    Invert the actuator model at the speed through the water: (tau_u, tau_r) -> (n_c, delta_c).

    The rudder gives the yaw moment, ``delta = tau_r / (N_uudr q)`` clipped to +-delta_max
    (neutral when the fin speed is below :data:`MIN_FIN_SPEED2`); the propeller gives the surge
    force that remains once the rudder's drag is counted, solving the thrust model for n (the
    positive root of its quadratic in n for forward thrust, ``-sqrt(-T / (rho D^4 K_T0))`` for
    reverse), clipped to +-n_max. The inversion is static: the propeller lag and the servo
    act after it (the controller sees them as actuator dynamics). The rudder's sway force is a
    side effect no actuator can cancel. Returns the commands and the wrench they deliver in
    steady state at this speed (the delivered fraction of the allocator's diagnostics).
    ``gains`` (:class:`~auv_smc_ros.core.estimation.adaptation.ActuatorGains`, the estimated
    effectiveness): the model's rudder lift times ``gains.rudder_gain``, its thrust times
    ``gains.thrust_gain``; None: the model as it is.
    """
    sqrt, absolute, where = _ops(u_r)
    prop, rud = actuators.propeller, actuators.rudder
    rudder_gain = None if gains is None else gains.rudder_gain
    q = fin_speed_squared(u_r, v_r, r, rud)
    flow = absolute(q) > MIN_FIN_SPEED2
    gain = rud.N_uudr * where(flow, q, 1.0)
    if rudder_gain is not None:
        gain = rudder_gain * gain
    wanted = where(flow, tau_r / gain, 0.0)
    delta = clip(wanted, rud.max_angle)
    # Saturated: the demanded moment cannot be given (clipped, or no flow for a non-zero one).
    rudder_saturated = (delta != wanted) | (~flow & (tau_r != 0.0)) if np.ndim(flow) else \
        (delta != wanted or (not flow and tau_r != 0.0))
    x_fin, _, n_fin = rudder_force(delta, u_r, v_r, r, rud, rudder_gain)
    thrust = (tau_u - x_fin) / (1.0 - prop.thrust_deduction)
    if gains is not None:
        thrust = thrust / gains.thrust_gain    # the model's thrust that gives it
    # Forward: kt_0 n^2 + b n - T / (rho D^4) = 0 with b = dK_T/dJ (1 - w) u_r / D (n in rev/s).
    b = prop.kt_slope * ((1.0 - prop.wake_fraction) * u_r / prop.diameter)
    c = thrust / prop.thrust_gain
    disc = b * b + 4.0 * prop.kt_0 * where(c > 0.0, c, 0.0)
    forward = (-b + sqrt(disc)) / (2.0 * prop.kt_0)
    reverse = -sqrt(where(c < 0.0, -c, 0.0) / prop.kt_0)
    n_wanted = where(c > 0.0, forward, where(c < 0.0, reverse, 0.0)) / RPM_TO_RPS
    n_cmd = clip(n_wanted, prop.max_rpm)
    rpm_saturated = n_cmd != n_wanted
    delivered = actuator_wrench(n_cmd, delta, u_r, v_r, r, actuators, gains)
    return Allocation(n_cmd, delta, delivered.X, n_fin, rpm_saturated, rudder_saturated)


def relative_from_ground(z: np.ndarray, current_ne=None):
    """
    Return ``(u_r, v_r, r)`` from a measured state and a declared current.

    ``z`` is a state ``[x, y, psi, u, v, r]`` (shape (6,) or (N, 6)) with the ground velocity
    a DVL bottom track or an INS gives; ``current_ne`` the declared current ``(V_north,
    V_east)`` [m/s] over the ground (None: still water, nu_r = nu). What the allocator inverts
    the actuator model at, the same offline and in the node.
    """
    z = np.asarray(z, dtype=float)
    if z.ndim == 1:
        _, _, psi, u, v, r = z.tolist()
        if current_ne is None:
            return u, v, r
        vn, ve = float(current_ne[0]), float(current_ne[1])
        cos_psi, sin_psi = math.cos(psi), math.sin(psi)
    else:
        psi, u, v, r = z[:, 2], z[:, 3], z[:, 4], z[:, 5]
        if current_ne is None:
            return u, v, r
        vn, ve = float(current_ne[0]), float(current_ne[1])
        cos_psi, sin_psi = np.cos(psi), np.sin(psi)
    return u - (vn * cos_psi + ve * sin_psi), v - (ve * cos_psi - vn * sin_psi), r


def allocate_for_state(tau_u: ArrayLike, tau_r: ArrayLike, z: np.ndarray,
                       actuators: RemusActuators, current_ne=None,
                       gains=None) -> Allocation:
    """:func:`allocate` at the water-relative velocity of :func:`relative_from_ground`."""
    u_r, v_r, r = relative_from_ground(z, current_ne)
    return allocate(tau_u, tau_r, u_r, v_r, r, actuators, gains)


def yaw_authority(u_r: ArrayLike, v_r: ArrayLike, r: ArrayLike,
                  actuators: RemusActuators) -> ArrayLike:
    """Largest yaw moment the rudder can give at this speed through the water [N m]."""
    _, absolute, _ = _ops(u_r)
    rud = actuators.rudder
    return absolute(rud.N_uudr) * absolute(fin_speed_squared(u_r, v_r, r, rud)) \
        * rud.max_angle


def steady_rpm(u_r: float, tau_u: float, actuators: RemusActuators) -> float:
    """Propeller speed [rpm] that gives surge force ``tau_u`` [N] at u_r, rudder neutral."""
    return float(allocate(float(tau_u), 0.0, float(u_r), 0.0, 0.0, actuators).rpm)


def initial_actuator_state(x: np.ndarray) -> np.ndarray:
    """Return the actuated state of a plant state: propeller stopped, rudder neutral."""
    x = np.asarray(x, dtype=float)
    zeros = np.zeros(x.shape[:-1] + (2,))
    return np.concatenate((x, zeros), axis=-1)


__all__ = ['ACTUATED_STATE_SIZE', 'ActuatedPlant', 'actuated_dynamics', 'actuated_step',
           'actuator_rates', 'actuator_wrench', 'ActuatorKind', 'ActuatorWrench', 'allocate',
           'allocate_for_state', 'Allocation', 'clip', 'fin_speed_squared',
           'initial_actuator_state', 'MIN_FIN_SPEED2', 'Propeller', 'propeller_thrust',
           'relative_from_ground', 'RemusActuators', 'Rudder', 'rudder_force', 'RPM_TO_RPS',
           'steady_rpm', 'yaw_authority']
