"""
State estimator of the controller: what the laws read when the odometry is a navigation solution.

The paper's laws take the exact state. On odometry with noise, at a rate below the control rate
and delayed (:mod:`auv_smc_ros.core.estimation.navigation`), the controller instead reads an
estimate that runs at its own rate (issue 15):

* **prediction**, every control period: the nominal model (1)-(2) the laws use, driven by the
  command actually applied, plus a bias ``b`` of the accelerations (the disturbance and model
  error the nominal model does not know: horizontal in the earth frame, where a current or a
  push is fixed, so that it stays learnt while the vehicle turns; and of the yaw rate),
  integrated with RK4 over the time since the last control instant; so between odometry
  samples the estimate moves as the vehicle does, instead of being held. With
  ``current_model`` and given the current the laws used with that command (the controller's
  current estimate, or its input), the model is the one of relative motion in that current
  (:func:`~auv_smc_ros.core.model.vehicle.relative_forces`: the Munk moment and the drag act on the
  water-relative velocity), so the bias only has to learn what the current estimate misses;
  without one the still-water model (1)-(2);
* **correction**, at each odometry sample: the innovation ``nu = z - x_hat(t_m)`` against the
  estimate at the sample's time ``t_m`` (kept for ``history`` seconds, so a delayed sample is
  compared with what was predicted for its time; the heading innovation wrapped) corrects the
  present estimate by ``K nu`` with ``K = 1 - exp(-dt / T)`` per channel (``T`` the channel's
  time constant, ``dt`` the time since the channel's previous sample: the same filter at any
  odometry rate and after lost samples), and the bias by ``dt / (T_v T_b) nu`` on u, v, r (a
  second-order observer per velocity channel, critically damped for ``T_b = 4 T_v``).

**Innovation gate** (``innovation_gate``, online adaptation, issue 22): the estimator trusts
its nominal model for the time constants; on a vehicle that is not that model (a weaker rudder,
another damping) the prediction runs away between samples and the estimate turns late. So each
channel keeps the mean square of its innovations over the channel's own time constant,
``m <- m + K (nu^2 - m)`` (the gain K above), against the variance the innovation should have,
``s^2`` (``innovation_sigma``: the declared odometry noise of the channel, plus what the
estimate's own error adds, taken as equal: ``2 sigma^2``). When ``m`` exceeds
:data:`GATE_RATIO` times it, the channel's time constant is divided by ``m / (GATE_RATIO s^2)``,
down to :data:`GATE_SHORTEST` of it at most: the larger the innovations against their expected
size, the more the measurement is trusted over the model; back in the model's envelope
(``m <= GATE_RATIO s^2``) the design's constants hold again. Position and heading innovations
are mostly noise and drift: the gate acts on the velocity and yaw-rate channels (u, v, r) and on
the heading.

The first accepted sample initialises the estimate; before it there is none (the controller
sends a zero wrench). A prediction that is no longer finite drops the estimate until the next
sample initialises it again. Everything broadcasts over N vehicles (the batch); a disabled
estimator holds the latest sample.

Time is counted in integer nanoseconds (the stamps of the messages), so the offline loop and the
controller node compute the same floating-point steps.
"""

from collections import deque
from dataclasses import dataclass
import math
from typing import Deque, Optional, Tuple

from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.geometry import wrap_angle
from auv_smc_ros.core.model.vehicle import (dynamics, PlantParams, relative_forces, STATE_SIZE,
                                            VehicleParams)
import numpy as np

#: The time constants, by parameter name, and the state columns they correct.
TIME_CONSTANTS = (('position_time', (0, 1)), ('heading_time', (2,)),
                  ('velocity_time', (3, 4)), ('yaw_rate_time', (5,)))
NS_PER_S = 1_000_000_000
#: Innovation gate: a channel's mean square innovation above this many times its expected
#: variance shortens its time constant ...
GATE_RATIO = 1.5
#: ... by at most this factor (the shortest time constant is this fraction of the design's).
GATE_SHORTEST = 0.05
#: The channels the gate acts on (heading, u, v, r).
GATED_COLUMNS = (2, 3, 4, 5)


@dataclass(frozen=True)
class EstimatorConfig:
    """
    Parameters of :class:`StateEstimator` (the ``estimator`` section of the controller).

    Parameters
    ----------
    enabled : bool
        Off (default): the laws read the latest odometry sample, held (the paper's setting
        when the odometry is the exact state at the control rate).
    position_time, heading_time, velocity_time, yaw_rate_time : float
        Correction time constants of x, y [s], psi [s], u, v [s] and r [s] (> 0). Long for
        what the navigation solution gives poorly (position), short for what it gives well
        (velocities).
    bias_time : float
        Time constant of the acceleration bias [s]; 0: no bias state.
    history : float
        How far back the estimates are kept for delayed samples [s] (older samples are
        compared with the oldest kept).
    current_model : bool
        Predict with the model of relative motion in the current the laws use (their current
        estimate or input) instead of the still-water model (default: still water).
    innovation_gate : bool
        Shorten the time constants of a channel whose innovations are large against their
        expected size (module notes; online adaptation). Off: the constants as given.
    innovation_sigma : tuple of 4 floats
        Declared 1-sigma odometry noise of heading [rad], u, v [m/s] and r [rad/s] (what the
        gate expects the innovations to be; ``tuning: navigation`` sets them from the
        declared accuracy).

    """

    enabled: bool = False
    position_time: float = 5.0
    heading_time: float = 1.0
    velocity_time: float = 0.3
    yaw_rate_time: float = 0.3
    bias_time: float = 2.0
    history: float = 1.0
    current_model: bool = False
    innovation_gate: bool = False
    innovation_sigma: Tuple[float, float, float, float] = (0.01, 0.02, 0.02, 0.005)

    def __post_init__(self) -> None:
        """Validate: time constants finite and > 0, bias time and history >= 0."""
        sigma = tuple(self.innovation_sigma) if isinstance(
            self.innovation_sigma, (list, tuple, np.ndarray)) else ()
        if len(sigma) != 4 or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                and v > 0 for v in sigma):
            raise ConfigError('estimator.innovation_sigma must be 4 finite numbers > 0 '
                              f'(heading, u, v, r), got {self.innovation_sigma!r}')
        object.__setattr__(self, 'innovation_sigma', tuple(float(v) for v in sigma))
        for name in ('enabled', 'current_model', 'innovation_gate'):
            value = getattr(self, name)
            if not isinstance(value, (bool, np.bool_)):
                raise ConfigError(f'estimator.{name} must be true or false, got {value!r}')
            object.__setattr__(self, name, bool(value))
        for name, _ in TIME_CONSTANTS:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or value <= 0:
                raise ConfigError(f'estimator.{name} must be a finite number > 0, '
                                  f'got {value!r}')
            object.__setattr__(self, name, float(value))
        for name in ('bias_time', 'history'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or value < 0:
                raise ConfigError(f'estimator.{name} must be a finite number >= 0, '
                                  f'got {value!r}')
            object.__setattr__(self, name, float(value))

    def as_mapping(self) -> dict:
        """Return the scenario file's ``estimator`` mapping."""
        return {'enabled': self.enabled, **{name: getattr(self, name) for name in
                                            ESTIMATOR_NUMBERS},
                'current_model': self.current_model, 'innovation_gate': self.innovation_gate,
                'innovation_sigma': list(self.innovation_sigma)}


#: The numeric fields of :class:`EstimatorConfig`.
ESTIMATOR_NUMBERS = ('position_time', 'heading_time', 'velocity_time', 'yaw_rate_time',
                     'bias_time', 'history')


def _time_constant_vector(config: EstimatorConfig) -> np.ndarray:
    times = np.empty(STATE_SIZE)
    for name, cols in TIME_CONSTANTS:
        times[list(cols)] = getattr(config, name)
    return times


class StateEstimator:
    """
    The estimate of N vehicles' states (see the module notes).

    Parameters
    ----------
    config : EstimatorConfig
        Time constants (or disabled: hold the latest sample).
    vehicle : VehicleParams
        The nominal model (the controller's).
    count : int
        Number of vehicles (1 for the offline loop and the node).

    """

    def __init__(self, config: EstimatorConfig, vehicle: VehicleParams, count: int = 1) -> None:
        self.config = config
        self.count = int(count)
        self.vehicle = vehicle
        self._plant = PlantParams(vehicle)
        self._times = _time_constant_vector(config)
        self.state: Optional[np.ndarray] = None      # (N, 6) once any vehicle has a sample
        self.has_sample = np.zeros(self.count, dtype=bool)
        self.bias = np.zeros((self.count, 3))
        self._now_ns: Optional[int] = None
        self._last_sample_ns = np.zeros(self.count, dtype=np.int64)
        # (stamp, estimate - corrections so far): adding the corrections made since gives the
        # estimate for that stamp as the later samples would have corrected it.
        self._history: Deque[Tuple[int, np.ndarray]] = deque()
        self._corrections = np.zeros((self.count, STATE_SIZE))
        self._history_ns = int(round(config.history * NS_PER_S))
        # Innovation gate: the mean square innovation of each gated channel, and its limit.
        self._mean_square = np.zeros((self.count, len(GATED_COLUMNS)))
        self._gate_limit = GATE_RATIO * 2.0 * np.square(np.asarray(config.innovation_sigma))

    def reset(self) -> None:
        """Forget everything (an odometry timeout: the next sample initialises again)."""
        self.__init__(self.config, self._plant.vehicle, self.count)

    def _derivative(self, x, tau, bias, current=None):
        """
        Return the nominal model plus the bias (earth-frame north, east in u, v; yaw in r).

        ``current`` ``(V_north, V_east)`` [m/s] (floats, or (N,) arrays): the model of relative
        motion in that constant current; None: still water.
        """
        if x.ndim == 1:
            psi = float(x[2])
            cos_psi, sin_psi = math.cos(psi), math.sin(psi)
        else:
            cos_psi, sin_psi = np.cos(x[..., 2]), np.sin(x[..., 2])
        if current is None:
            d = dynamics(0.0, x, tau, self._plant)
        else:
            d = self._relative_derivative(x, tau, current, cos_psi, sin_psi)
        d[..., 3] += cos_psi * bias[..., 0] + sin_psi * bias[..., 1]
        d[..., 4] += cos_psi * bias[..., 1] - sin_psi * bias[..., 0]
        d[..., 5] += bias[..., 2]
        return d

    def _relative_derivative(self, x, tau, current, cos_psi, sin_psi) -> np.ndarray:
        """Kinematics (1) and the relative-motion kinetics in the constant ``current``."""
        vp = self.vehicle
        v_north, v_east = current
        u, v, r = x[..., 3], x[..., 4], x[..., 5]
        if x.ndim == 1:
            u, v, r = float(u), float(v), float(r)
            v_north, v_east = float(v_north), float(v_east)
        u_c = v_north * cos_psi + v_east * sin_psi
        v_c = v_east * cos_psi - v_north * sin_psi
        force_x, force_y, moment_n = relative_forces(vp, u, v, r, (u_c, v_c, 0.0, 0.0))
        d = np.empty(x.shape)
        d[..., 0] = u * cos_psi - v * sin_psi
        d[..., 1] = u * sin_psi + v * cos_psi
        d[..., 2] = r
        d[..., 3] = vp.M1 * (force_x + tau[..., 0])
        d[..., 4] = vp.M2 * force_y
        d[..., 5] = vp.M3 * (moment_n + tau[..., 1])
        return d

    def predict(self, now_ns: int, tau: np.ndarray, current=None) -> None:
        """
        Advance the estimate to ``now_ns`` with the command ``tau`` (N, 2) held since the last.

        ``current`` ``(V_north, V_east)`` [m/s] (floats or (N,) arrays): the current the laws
        used with that command (the model of relative motion in it, with ``current_model``);
        None: still water. The first call only sets the time. Disabled: nothing moves (the
        sample is held).
        """
        now_ns = int(now_ns)
        if not self.config.current_model:
            current = None
        if self._now_ns is not None and self.state is not None and self.config.enabled \
                and now_ns > self._now_ns:
            dt = (now_ns - self._now_ns) * 1e-9
            tau = np.asarray(tau, dtype=float).reshape(self.count, 2)
            if current is not None:
                current = tuple(np.broadcast_to(np.asarray(c, dtype=float), (self.count,))
                                for c in current)
            if self.count == 1:
                # One vehicle: the plant's float path (the same values as the array path,
                # several times faster), on a (6,) state.
                x, tau, bias = self.state[0], tau[0], self.bias[0]
                if current is not None:
                    current = (current[0][0], current[1][0])
            else:
                x, bias = self.state, self.bias
            half = 0.5 * dt
            k1 = self._derivative(x, tau, bias, current)
            k2 = self._derivative(x + half * k1, tau, bias, current)
            k3 = self._derivative(x + half * k2, tau, bias, current)
            k4 = self._derivative(x + dt * k3, tau, bias, current)
            x = (x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)).reshape(self.count,
                                                                           STATE_SIZE)
            x[:, 2] = wrap_angle(x[:, 2])
            # A vehicle without a sample yet keeps its (unused) placeholder; one whose
            # prediction is no longer finite has no estimate until its next sample.
            self.has_sample = self.has_sample & np.all(np.isfinite(x), axis=1)
            self.state = np.where(self.has_sample[:, None], x, self.state)
        self._now_ns = now_ns
        if self.config.enabled and self.state is not None and self._history_ns > 0:
            self._history.append((now_ns, self.state - self._corrections))
            while self._history and self._history[0][0] < now_ns - self._history_ns:
                self._history.popleft()

    def _at(self, stamp_ns: int) -> np.ndarray:
        """
        Return the estimate for ``stamp_ns``.

        The one kept for the newest stamp at or before it, with the corrections made since
        (the present estimate without a history).
        """
        if not self._history:
            return self.state
        best = self._history[0][1]
        for stamp, x in reversed(self._history):     # newest first: no latency, no search
            if stamp <= stamp_ns:
                best = x
                break
        return best + self._corrections

    def _gated_times(self, innovation: np.ndarray, dt: np.ndarray,
                     old: np.ndarray) -> np.ndarray:
        """Return the time constants (N, 6) after the innovation gate (module notes)."""
        columns = list(GATED_COLUMNS)
        design = self._times[columns]
        weight = -np.expm1(-dt[:, None] / design)
        square = np.square(innovation[:, columns])
        mean = self._mean_square + weight * (square - self._mean_square)
        self._mean_square = np.where(old[:, None], mean, self._mean_square)
        factor = np.clip(self._gate_limit / np.maximum(self._mean_square, 1e-300),
                         GATE_SHORTEST, 1.0)
        times = np.broadcast_to(self._times, (self.count, STATE_SIZE)).copy()
        times[:, columns] = design * factor
        return times

    def correct(self, stamp_ns: int, z: np.ndarray, valid: Optional[np.ndarray] = None) -> None:
        """
        Take one odometry sample ``z`` (N, 6) taken at ``stamp_ns`` (``valid``: which vehicles).

        Vehicles without an estimate are initialised to the sample; disabled: the estimate is
        the sample.
        """
        z = np.asarray(z, dtype=float).reshape(self.count, STATE_SIZE)
        valid = np.ones(self.count, dtype=bool) if valid is None else np.asarray(valid, bool)
        stamp_ns = int(stamp_ns)
        fresh = valid & ~self.has_sample
        if self.state is None:
            self.state = np.array(z)
        if not self.config.enabled:
            self.state = np.where(valid[:, None], z, self.state)
        else:
            old = valid & self.has_sample
            if old.any():
                innovation = z - self._at(stamp_ns)
                innovation[:, 2] = wrap_angle(innovation[:, 2])
                dt = (stamp_ns - self._last_sample_ns) * 1e-9
                dt = np.where(old, np.maximum(dt, 0.0), 0.0)
                times = self._times
                if self.config.innovation_gate:
                    times = self._gated_times(innovation, dt, old)
                gain = -np.expm1(-dt[:, None] / times)
                step = np.where(old[:, None], gain * innovation, 0.0)
                self._corrections = self._corrections + step
                x = self.state + step
                x[:, 2] = wrap_angle(x[:, 2])
                self.state = x
                if self.config.bias_time > 0:
                    # The surge and sway innovations turned into the earth frame: a current or
                    # a push is fixed there, and stays learnt while the vehicle turns.
                    rate = dt[:, None] / (self._times[[3, 4, 5]] * self.config.bias_time)
                    du, dv = rate[:, 0] * innovation[:, 3], rate[:, 1] * innovation[:, 4]
                    cos_psi, sin_psi = np.cos(x[:, 2]), np.sin(x[:, 2])
                    change = np.column_stack((cos_psi * du - sin_psi * dv,
                                              sin_psi * du + cos_psi * dv,
                                              rate[:, 2] * innovation[:, 5]))
                    self.bias = self.bias + np.where(old[:, None], change, 0.0)
            self.state = np.where(fresh[:, None], z, self.state)
        self._last_sample_ns = np.where(valid, stamp_ns, self._last_sample_ns)
        self.has_sample = self.has_sample | valid


__all__ = ['ESTIMATOR_NUMBERS', 'EstimatorConfig', 'GATE_RATIO', 'GATE_SHORTEST',
           'GATED_COLUMNS', 'StateEstimator', 'TIME_CONSTANTS']
