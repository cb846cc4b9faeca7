"""
In-flight estimation of the rudder's and the propeller's effectiveness (issue 22, item 2).

The allocator inverts the REMUS actuator model (:func:`~auv_smc_ros.core.model.actuators.
allocate`); a vehicle whose rudder is weaker or stronger than the model's (a
``plant_mismatch: rudder`` family, another vehicle) gets the wrong angles: with a rudder of
x0.15 it asks 2 deg where 12 are needed. :class:`EffectivenessEstimator` learns, from the
odometry and the set-points the allocator itself sent, two numbers:

* ``rudder_gain`` g_r: the true rudder's lift per the model's (Y_uudr, N_uudr times g_r);
* ``thrust_gain`` g_t: the true propeller's thrust per the model's.

**Regression.** The allocator's model of its actuators (the propeller's first-order lag and the
rudder servo's, with its rate limit, of the nominal :class:`~auv_smc_ros.core.model.actuators.
RemusActuators`) turns the set-points it sent into the propeller speed n and the rudder angle
delta they should have reached. The design model's yaw and surge equations (eq. (2) in the
water-relative velocity of the declared current, :func:`~auv_smc_ros.core.model.vehicle.
relative_forces`) are then linear in the two gains::

    r_dot   - M3 N(nu_r)          = g_r * M3 N_fin(delta, nu_r)
    u_dot   - M1 (X(nu_r) + X_fin) = g_t * M1 (1 - t) T(n, u_r)

(``N_fin = N_uudr U_fin^2 delta``, ``T`` the open-water thrust, ``X_fin`` the fin and stern-
plane drag). The derivatives are not measured: both sides pass through the same first-order
filter ``1 / (T_f s + 1)`` (``filter_time``), so the left side needs only the filtered rate,
``(r - r_f) / T_f`` (the state variable filter of the identification literature: Ljung, System
Identification, 2nd ed., section 7.3). Each gain is a scalar least-squares estimate with
exponential forgetting (information form)::

    J <- lambda J + dt phi^2,   S <- lambda S + dt phi y,   g = clip(S / J, min_gain, max_gain)

with ``lambda = T_m / (T_m + dt)`` (``memory`` T_m [s], about exp(-dt / T_m)) and the prior
``J_0 = prior_time * phi_ref^2``, ``S_0 = J_0`` (g = 1, worth ``prior_time`` seconds of
excitation at ``phi_ref``, then forgotten like any other data).

**Excitation gate.** A gain is updated only while its filtered regressor ``|phi|`` is at least
``yaw_excitation`` [rad/s^2] (rudder) or ``surge_excitation`` [m/s^2] (propeller); otherwise
nothing moves, not even the forgetting, so in steady straight flight (rudder near neutral) the
rudder estimate neither drifts nor forgets what the last turn taught it. The bounds
``[min_gain, max_gain]`` (default x0.1 .. x3) keep the inversion sane whatever the data.

**What the inversion uses.** The thrust estimate as it is; the rudder estimate capped below at
``1 / max_boost`` (default 1: a rudder stronger than the model's gets proportionally smaller
angles, a weaker one the model's). Measured on ``remus_survey`` (directionally unstable at its
1.5 m/s): inverting a weak rudder fully (the design's yaw loop gain restored) drives it into
saturation against the servo's rate limit at the first turns, the sway builds up and the Munk
moment exceeds what the weak rudder can give: the vehicle spins (rudder family 31/50 against
38/50 without adaptation; of the 8 runs with g from 0.35 to 0.52, a cap of x1 / x1.5 / x2 /
none passed 6 / 5 / 3 / 2). The estimate itself is not capped: it gives the envelope
(:func:`adapted_actuators`, the allocator node's turning radius).

What it cannot see: everything the regression attributes to the gains that is model error of
another kind (a yaw damping of another structure, +-20 % parameters) biases them, by the share
of that error in the fin's moment (measured in docs/usage.md, "Online adaptation"); the
actuators' true lags (the model's are used).

Everything broadcasts over N vehicles with arithmetic only (no exp or trigonometry on the
per-vehicle values), so the single run (N = 1), the batch and the allocator node compute the
same bits; time is in integer nanoseconds, as in the estimator.
"""

from dataclasses import dataclass, replace
import enum
import math
from typing import NamedTuple, Optional

from auv_smc_ros.core.errors import ConfigError, parse_choice
from auv_smc_ros.core.model.actuators import (ArrayLike, propeller_thrust, relative_from_ground,
                                              RemusActuators, rudder_force)
from auv_smc_ros.core.model.vehicle import relative_forces, STATE_SIZE, VehicleParams
import numpy as np

NS_PER_S = 1_000_000_000


class Adaptation(enum.Enum):
    """
    The switch of online adaptation (a scenario's ``adaptation``, a node's parameter).

    ``auto`` (the default): on with REMUS actuators (the allocator's effectiveness estimates)
    and with ``tuning: navigation`` (the estimator's innovation gate); ``on``: both wherever
    they apply; ``off``: neither (the design model as it is).
    """

    AUTO = 'auto'
    ON = 'on'
    OFF = 'off'

    @classmethod
    def parse(cls, value, where: str = 'adaptation') -> 'Adaptation':
        """Parse a name (YAML's true / false for on / off), raising ConfigError if unknown."""
        if isinstance(value, bool):
            return cls.ON if value else cls.OFF
        return parse_choice(cls, value, where)

    def allocator(self, remus: bool) -> bool:
        """Tell whether the allocator adapts (``remus``: the plant has REMUS actuators)."""
        return remus and self is not Adaptation.OFF

    def estimator(self, navigation_tuning: bool) -> bool:
        """Tell whether the estimator gates its model by its innovations."""
        return self is Adaptation.ON or (self is Adaptation.AUTO and navigation_tuning)


class ActuatorGains(NamedTuple):
    """
    Effectiveness of the actual propeller and rudder per the model's (floats or arrays (N,)).

    What :func:`~auv_smc_ros.core.model.actuators.allocate` takes as ``gains``; also read by
    :func:`~auv_smc_ros.core.model.actuators.actuator_wrench` like a true vehicle's gains
    (``extended``; lags unchanged).
    """

    thrust_gain: ArrayLike = 1.0    #: thrust per the model's
    rudder_gain: ArrayLike = 1.0    #: rudder lift per the model's

    extended = True
    propeller_lag = 1.0
    rudder_lag = 1.0


def adapted_actuators(actuators: RemusActuators, gains: ActuatorGains) -> RemusActuators:
    """
    Return the actuator model with ``gains`` (floats) applied: the envelope measured in flight.

    The rudder's Y_uudr and N_uudr times ``rudder_gain``; the propeller's density times
    ``thrust_gain`` (thrust and torque scale with it; the 3-DOF model uses the thrust).
    """
    rudder, propeller = actuators.rudder, actuators.propeller
    return RemusActuators(
        replace(propeller, density=propeller.density * float(gains.thrust_gain)),
        replace(rudder, Y_uudr=rudder.Y_uudr * float(gains.rudder_gain),
                N_uudr=rudder.N_uudr * float(gains.rudder_gain)))


@dataclass(frozen=True)
class AdaptationConfig:
    """
    Parameters of :class:`EffectivenessEstimator` (module notes).

    Parameters
    ----------
    enabled : bool
        Estimate and use the gains (off: the model's actuators, gains 1).
    memory : float
        Forgetting time constant T_m [s].
    filter_time : float
        Time constant T_f of the regressor filter [s].
    min_gain, max_gain : float
        Bounds of both gains (0 < min_gain < 1 < max_gain).
    yaw_excitation : float
        Least filtered fin yaw acceleration |phi_r| for a rudder update [rad/s^2].
    surge_excitation : float
        Least filtered thrust acceleration |phi_u| for a propeller update [m/s^2].
    prior_time : float
        Weight of the prior g = 1 [s of excitation at the gate's level x 4].
    max_boost : float
        Largest factor (>= 1) by which the inversion may enlarge the model's rudder angles for
        a rudder weaker than the model's: it inverts with ``max(g_r, 1 / max_boost)``. Default
        1: a stronger rudder gets smaller angles, a weaker one the model's (measured: the full
        inversion put the weak-rudder survey runs into spins, module notes).

    """

    enabled: bool = False
    memory: float = 30.0
    filter_time: float = 1.0
    min_gain: float = 0.1
    max_gain: float = 3.0
    yaw_excitation: float = 0.01
    surge_excitation: float = 0.02
    prior_time: float = 2.0
    max_boost: float = 1.0

    def __post_init__(self) -> None:
        """Validate every value, naming the field."""
        if not isinstance(self.enabled, (bool, np.bool_)):
            raise ConfigError(f'adaptation.enabled must be true or false, got '
                              f'{self.enabled!r}')
        object.__setattr__(self, 'enabled', bool(self.enabled))
        for name in ADAPTATION_NUMBERS:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or value <= 0:
                raise ConfigError(f'adaptation.{name} must be a finite number > 0, '
                                  f'got {value!r}')
            object.__setattr__(self, name, float(value))
        if self.max_boost < 1.0:
            raise ConfigError(f'adaptation.max_boost must be >= 1, got {self.max_boost!r}')
        if not self.min_gain < 1.0 < self.max_gain:
            raise ConfigError(f'adaptation: min_gain ({self.min_gain!r}) < 1 < max_gain '
                              f'({self.max_gain!r}) is required')


#: The numeric fields of :class:`AdaptationConfig`.
ADAPTATION_NUMBERS = ('memory', 'filter_time', 'min_gain', 'max_gain', 'yaw_excitation',
                      'surge_excitation', 'prior_time', 'max_boost')


class _Channel:
    """One gain: the filtered signals and the forgetting least squares (N vehicles)."""

    def __init__(self, count: int, gate: float, prior_time: float) -> None:
        self.gate = gate
        self.measured = np.zeros(count)     # filtered rate (r or u)
        self.known = np.zeros(count)        # filtered model part without the actuator
        self.regressor = np.zeros(count)    # filtered actuator part per unit gain
        prior = prior_time * (4.0 * gate) ** 2
        self.information = np.full(count, prior)
        self.moment = np.full(count, prior)

    def start(self, mask, rate, known, regressor) -> None:
        """Set the filters of the vehicles in ``mask`` to their first values."""
        self.measured = np.where(mask, rate, self.measured)
        self.known = np.where(mask, known, self.known)
        self.regressor = np.where(mask, regressor, self.regressor)

    def update(self, mask, dt, rate, known, regressor, filter_time, memory) -> None:
        """Filter the new values (dt [s] per vehicle) and update where excited."""
        alpha = dt / (filter_time + dt)
        self.measured = np.where(mask, self.measured + alpha * (rate - self.measured),
                                 self.measured)
        self.known = np.where(mask, self.known + alpha * (known - self.known), self.known)
        self.regressor = np.where(mask, self.regressor + alpha * (regressor - self.regressor),
                                  self.regressor)
        derivative = (rate - self.measured) / filter_time
        phi = self.regressor
        target = derivative - self.known
        excited = mask & (np.abs(phi) >= self.gate)
        forget = memory / (memory + dt)
        self.information = np.where(excited, forget * self.information + dt * phi * phi,
                                    self.information)
        self.moment = np.where(excited, forget * self.moment + dt * phi * target, self.moment)

    def gain(self, low: float, high: float) -> np.ndarray:
        """Return the bounded estimate S / J."""
        return np.clip(self.moment / self.information, low, high)


class EffectivenessEstimator:
    """
    The rudder and propeller effectiveness of N vehicles (module notes).

    Parameters
    ----------
    config : AdaptationConfig
        Time constants, gates and bounds.
    vehicle : VehicleParams
        The design model (the controller's).
    actuators : RemusActuators
        The actuator model the allocator inverts.
    count : int
        Number of vehicles (1 for the offline loop and the node).

    """

    def __init__(self, config: AdaptationConfig, vehicle: VehicleParams,
                 actuators: RemusActuators, count: int = 1) -> None:
        self.config, self.vehicle, self.actuators = config, vehicle, actuators
        self.count = int(count)
        self.yaw = _Channel(self.count, config.yaw_excitation, config.prior_time)
        self.surge = _Channel(self.count, config.surge_excitation, config.prior_time)
        self.started = np.zeros(self.count, dtype=bool)
        self.last_ns = np.zeros(self.count, dtype=np.int64)
        self.rpm = np.zeros(self.count)        # the model's propeller speed [rpm]
        self.rudder = np.zeros(self.count)     # the model's rudder angle [rad]
        self.rpm_cmd = np.zeros(self.count)    # the set-points last sent
        self.rudder_cmd = np.zeros(self.count)

    @property
    def estimates(self) -> ActuatorGains:
        """Return the current estimates, arrays (N,) (1 when disabled)."""
        if not self.config.enabled:
            ones = np.ones(self.count)
            return ActuatorGains(ones, ones)
        low, high = self.config.min_gain, self.config.max_gain
        return ActuatorGains(self.surge.gain(low, high), self.yaw.gain(low, high))

    @property
    def gains(self) -> ActuatorGains:
        """Return the gains the allocator inverts with: the estimates, the rudder's capped."""
        estimates = self.estimates
        return ActuatorGains(estimates.thrust_gain, np.maximum(
            estimates.rudder_gain, 1.0 / self.config.max_boost))

    def gains_of(self, index: int = 0) -> ActuatorGains:
        """Return vehicle ``index``'s gains to invert with, as floats."""
        gains = self.gains
        return ActuatorGains(float(gains.thrust_gain[index]), float(gains.rudder_gain[index]))

    def estimates_of(self, index: int = 0) -> ActuatorGains:
        """Return vehicle ``index``'s estimates as floats."""
        estimates = self.estimates
        return ActuatorGains(float(estimates.thrust_gain[index]),
                             float(estimates.rudder_gain[index]))

    def applied(self, rpm, rudder) -> None:
        """Remember the set-points sent (held until the next update), floats or (N,)."""
        self.rpm_cmd = np.broadcast_to(np.asarray(rpm, dtype=float), (self.count,)).copy()
        self.rudder_cmd = np.broadcast_to(np.asarray(rudder, dtype=float),
                                          (self.count,)).copy()

    def _advance_actuators(self, mask, dt) -> None:
        """Move the model's propeller and rudder towards the held set-points over dt."""
        prop, rud = self.actuators.propeller, self.actuators.rudder
        rpm = self.rpm + dt / (prop.time_constant + dt) * (self.rpm_cmd - self.rpm)
        step = np.clip(dt / (rud.time_constant + dt) * (self.rudder_cmd - self.rudder),
                       -rud.max_rate * dt, rud.max_rate * dt)
        self.rpm = np.where(mask, rpm, self.rpm)
        self.rudder = np.where(mask, self.rudder + step, self.rudder)

    def _signals(self, z: np.ndarray, current_ne) -> tuple:
        """Return (u, r, surge known, surge regressor, yaw known, yaw regressor), each (N,)."""
        vp, act = self.vehicle, self.actuators
        u_r, v_r, r = relative_from_ground(z, current_ne)
        u, v = z[:, 3], z[:, 4]
        current_body = (u - u_r, v - v_r, 0.0, 0.0)
        force_x, _, moment_n = relative_forces(vp, u, v, r, current_body)
        x_fin, _, n_fin = rudder_force(self.rudder, u_r, v_r, r, act.rudder)
        thrust, _ = propeller_thrust(self.rpm, u_r, act.propeller)
        surge_known = vp.M1 * (force_x + x_fin)
        surge_regressor = vp.M1 * ((1.0 - act.propeller.thrust_deduction) * thrust)
        return u, r, surge_known, surge_regressor, vp.M3 * moment_n, vp.M3 * n_fin

    def update(self, now_ns: int, z: np.ndarray, current_ne=None,
               valid: Optional[np.ndarray] = None) -> ActuatorGains:
        """
        Take the state ``z`` (N, 6) measured at ``now_ns`` and return the gains to allocate with.

        ``current_ne``: the declared current (V_north, V_east) [m/s] (None: still water);
        ``valid``: which vehicles have a state (default all). A vehicle's first state starts
        its filters (its actuators are taken as stopped and neutral, the set-points before any
        odometry).
        """
        if not self.config.enabled:
            return self.gains
        z = np.asarray(z, dtype=float).reshape(self.count, STATE_SIZE)
        valid = np.ones(self.count, dtype=bool) if valid is None else np.asarray(valid, bool)
        now_ns = int(now_ns)
        old = valid & self.started & (now_ns > self.last_ns)
        fresh = valid & ~self.started
        dt = np.where(old, (now_ns - self.last_ns) * 1e-9, 0.0)
        self._advance_actuators(old, dt)
        u, r, surge_known, surge_phi, yaw_known, yaw_phi = self._signals(z, current_ne)
        cfg = self.config
        self.yaw.start(fresh, r, yaw_known, yaw_phi)
        self.surge.start(fresh, u, surge_known, surge_phi)
        self.yaw.update(old, dt, r, yaw_known, yaw_phi, cfg.filter_time, cfg.memory)
        self.surge.update(old, dt, u, surge_known, surge_phi, cfg.filter_time, cfg.memory)
        self.started = self.started | valid
        self.last_ns = np.where(old | fresh, now_ns, self.last_ns)
        return self.gains


__all__ = ['ActuatorGains', 'Adaptation', 'ADAPTATION_NUMBERS', 'AdaptationConfig',
           'adapted_actuators', 'EffectivenessEstimator', 'NS_PER_S']
