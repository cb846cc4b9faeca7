"""
Current observer: an estimate of the ocean current from the odometry and the commands.

A vehicle without a water-track sensor measures only its ground velocity (DVL bottom-track,
INS). In a current the water-relative velocity ``nu_r = nu - R(psi)^T V_c`` sets the
hydrodynamic forces, so the ground accelerations carry the current: in steady transit the
sway velocity is the cross component of the current, and the surge force balances the drag
of the water speed, not of the ground speed. The observer integrates the controller's
nominal model in the current it believes in and corrects that belief with what it predicted
wrong (a Luenberger observer with the current as a constant state):

    nu_hat_dot = f(nu, psi, tau, V_hat) + L (nu - nu_hat)              (surge, sway)
    V_hat_dot  = omega^2 R(psi) J^-1 (nu - nu_hat)

with ``f`` the nominal surge and sway accelerations of
:func:`~auv_smc_ros.core.model.vehicle.relative_forces`, ``L = 2 zeta omega`` and ``J =
diag(M1 |X_u|, M2 |Y_v|)`` the sensitivity of those accelerations to the body-frame current.
For a constant current and the nominal model, each body axis of the error then obeys
``e'' + 2 zeta omega e' + omega^2 e = 0`` (up to the small Coriolis coupling ``a3 r``): the
estimate converges with the chosen bandwidth, whatever the vehicle does.

With model uncertainty the surge estimate is biased (surge drag and an along-track current
are not separable from surge force and speed alone: +-20 % on X_u moves it by up to 0.2 u_r);
the observer then still makes the nominal surge and sway models predict the measured
accelerations, which is what the laws need (the estimate acts as a disturbance observer).

Discretisation: at each control instant ``t_k`` the prediction from ``t_k-1`` uses the state
measured there and the command applied since (forward Euler, what a controller can do on
line), then the innovation corrects the estimate; the result feeds the law of ``t_k``. Same
stamp again (a resent odometry): no update. A gap longer than :data:`MAX_GAP`, or time going
back, restarts the velocity prediction from the measurement (the current estimate stays).
Everything broadcasts over a leading vehicle axis (floats for one vehicle, arrays for the
batch) with the same floating point operations, so the batch equals the single runs.
"""

from typing import NamedTuple, Optional, Tuple

from auv_smc_ros.core.control.actuator_prediction import ActuatorPrediction
from auv_smc_ros.core.control.config import ControllerConfig, CurrentEstimator, CurrentWrench
from auv_smc_ros.core.geometry import columns, math_for
from auv_smc_ros.core.model.actuators import RemusActuators
from auv_smc_ros.core.model.vehicle import relative_forces
import numpy as np

#: Longest time between two updates [s] over which the velocity prediction is carried; after
#: a longer gap (odometry lost, controller paused) it restarts from the measurement.
MAX_GAP = 1.0


class ObserverState(NamedTuple):
    """The observer's memory (floats for one vehicle, arrays (N,) for many)."""

    u_hat: object      #: predicted surge ground velocity at ``t`` [m/s]
    v_hat: object      #: predicted sway ground velocity at ``t`` [m/s]
    v_north: object    #: current estimate, north [m/s]
    v_east: object     #: current estimate, east [m/s]
    x: np.ndarray      #: the state measured at ``t``
    t: object          #: time of the last update [s] (float, or (N,) per vehicle)


def observer_start(x: np.ndarray, t: float,
                   current: Tuple[float, float] = (0.0, 0.0)) -> ObserverState:
    """Start the observer at the measurement ``x`` of time ``t`` with a current guess [m/s]."""
    x = np.array(x, dtype=float)
    u, v = columns(x, 3, 4)
    v_north, v_east = current
    if x.ndim > 1:
        shape = x.shape[:-1]
        v_north = np.broadcast_to(np.asarray(v_north, dtype=float), shape).copy()
        v_east = np.broadcast_to(np.asarray(v_east, dtype=float), shape).copy()
        u, v = u.copy(), v.copy()
        t = np.broadcast_to(np.asarray(t, dtype=float), shape).copy() if np.ndim(t) \
            else float(t)
    else:
        v_north, v_east = float(v_north), float(v_east)
        t = float(t)
    return ObserverState(u, v, v_north, v_east, x, t)


def observer_update(state: ObserverState, x: np.ndarray, t, tau: np.ndarray,
                    config: ControllerConfig) -> ObserverState:
    """
    Advance the observer to the measurement ``x`` of time ``t``.

    Parameters
    ----------
    state : ObserverState
        The observer after the previous measurement.
    x : ndarray, shape (6,) or (N, 6)
        The new measurement (ground velocity).
    t : float or ndarray (N,)
        Its time [s] (per vehicle when the measurements of N vehicles have their own stamps;
        NaN: no measurement yet).
    tau : array_like, shape (2,) or (N, 2), or (3,) or (N, 3)
        The command applied since the previous measurement ``[tau_u, tau_r]`` [N, N m], or
        the wrench the actuators exerted ``[X, N, Y]`` [N, N m, N] (Y: their sway force).
    config : ControllerConfig
        Nominal model and ``current`` settings (bandwidth, damping, max_speed).

    Returns
    -------
    ObserverState
        A new state (the inputs are not modified).

    """
    x = np.array(x, dtype=float)
    if np.ndim(t) or np.ndim(state.t):
        return _update_per_vehicle(state, x, np.asarray(t, dtype=float), tau, config)
    dt = float(t) - state.t
    if dt == 0.0:
        return state
    if not 0.0 < dt <= MAX_GAP:   # time went back (a restarted source), a long gap, NaN
        return observer_start(x, t, (state.v_north, state.v_east))
    u_hat, v_hat, v_north, v_east = _step(state, x, dt, tau, config)
    return ObserverState(u_hat, v_hat, v_north, v_east, x, float(t))


def _step(state: ObserverState, x: np.ndarray, dt, tau, config: ControllerConfig):
    """Prediction over ``dt`` from the previous measurement, then the correction at ``x``."""
    vehicle, settings = config.vehicle, config.current
    m = math_for(x)
    omega = settings.bandwidth
    gain_l = 2.0 * settings.damping * omega
    # Prediction from the previous measurement over the step, in the estimated current.
    psi0, u0, v0, r0 = columns(state.x, 2, 3, 4, 5)
    cos0, sin0 = m.cos(psi0), m.sin(psi0)
    v_north, v_east = state.v_north, state.v_east
    u_c = v_north * cos0 + v_east * sin0
    v_c = v_east * cos0 - v_north * sin0
    force_x, force_y, _ = relative_forces(vehicle, u0, v0, r0, (u_c, v_c, 0.0, 0.0))
    tau = np.asarray(tau, dtype=float)
    tau_u = float(tau[0]) if tau.ndim == 1 else tau[..., 0]
    if tau.shape[-1] > 2:   # the actuators' sway force (the rudder's), core/control/actuator_...
        force_y = force_y + (float(tau[2]) if tau.ndim == 1 else tau[..., 2])
    u_hat = state.u_hat + dt * (vehicle.M1 * (force_x + tau_u) + gain_l * (u0 - state.u_hat))
    v_hat = state.v_hat + dt * (vehicle.M2 * force_y + gain_l * (v0 - state.v_hat))
    # Correction of the current with the innovation, rotated to the earth frame.
    psi, u, v = columns(x, 2, 3, 4)
    cos_psi, sin_psi = m.cos(psi), m.sin(psi)
    scale = dt * omega * omega
    du = scale * (u - u_hat) / (vehicle.M1 * abs(vehicle.X_u))
    dv = scale * (v - v_hat) / (vehicle.M2 * abs(vehicle.Y_v))
    v_north = v_north + (cos_psi * du - sin_psi * dv)
    v_east = v_east + (sin_psi * du + cos_psi * dv)
    v_north, v_east = clip_speed(v_north, v_east, settings.max_speed)
    return u_hat, v_hat, v_north, v_east


def _update_per_vehicle(state: ObserverState, x: np.ndarray, t: np.ndarray, tau,
                        config: ControllerConfig) -> ObserverState:
    """:func:`observer_update` of N vehicles whose measurements have their own times."""
    shape = x.shape[:-1]
    t = np.broadcast_to(t, shape)
    with np.errstate(invalid='ignore'):
        dt = t - state.t
        same = dt == 0.0
        step = (dt > 0.0) & (dt <= MAX_GAP)
    restart = ~same & ~step
    u_hat, v_hat, v_north, v_east = _step(state, x, np.where(step, dt, 0.0), tau, config)
    u, v = x[..., 3], x[..., 4]
    keep = ~step
    u_hat = np.where(step, u_hat, np.where(restart, u, state.u_hat))
    v_hat = np.where(step, v_hat, np.where(restart, v, state.v_hat))
    v_north = np.where(keep, state.v_north, v_north)
    v_east = np.where(keep, state.v_east, v_east)
    return ObserverState(u_hat, v_hat, v_north, v_east,
                         np.where(same[..., None], state.x, x), np.where(same, state.t, t))


def clip_speed(v_north, v_east, max_speed: float):
    """Scale ``(v_north, v_east)`` [m/s] down to ``max_speed`` where it is faster."""
    if np.ndim(v_north) == 0:
        speed = float(np.hypot(v_north, v_east))   # numpy's, as for many vehicles
        if speed > max_speed:
            factor = max_speed / speed
            return v_north * factor, v_east * factor
        return v_north, v_east
    speed = np.hypot(v_north, v_east)
    factor = np.where(speed > max_speed, max_speed / np.maximum(speed, 1e-300), 1.0)
    return v_north * factor, v_east * factor


class CurrentTracker:
    """
    The controller's current estimate over a run: the observer, or nothing.

    One per controller (the node, the offline loop, ``rerun``; the batch holds N vehicles in
    one). :meth:`update` takes each accepted measurement with the command applied since the
    previous one and returns the estimate the law of that instant uses (None with
    ``current.estimator: none``). With ``actuators`` (the REMUS model the allocator inverts)
    and ``current.wrench: actuators`` the observer predicts with the wrench the controller's
    :class:`~auv_smc_ros.core.control.actuator_prediction.ActuatorPrediction` says the
    propeller and rudder exerted, instead of the command.
    """

    def __init__(self, config: ControllerConfig,
                 actuators: Optional[RemusActuators] = None) -> None:
        self.config = config
        self.state: Optional[ObserverState] = None
        self.prediction = None
        if actuators is not None and config.current.wrench is CurrentWrench.ACTUATORS:
            self.prediction = ActuatorPrediction(actuators)

    @property
    def enabled(self) -> bool:
        """Tell whether there is an estimator at all."""
        return self.config.current.estimator is CurrentEstimator.OBSERVER

    def reset(self) -> None:
        """Forget everything (the next measurement starts the observer from zero current)."""
        self.state = None
        if self.prediction is not None:
            self.prediction.reset()

    def update(self, x: np.ndarray, t: float, tau_applied) -> Optional[Tuple[object, object]]:
        """Take the measurement ``x`` at ``t`` [s]; return ``(V_north, V_east)`` or None."""
        if not self.enabled:
            return None
        if self.prediction is not None:
            tau_applied = self.prediction.applied(x, t, tau_applied, self.estimate)
        if self.state is None:
            self.state = observer_start(x, t)
        else:
            self.state = observer_update(self.state, x, t, tau_applied, self.config)
        return self.estimate

    @property
    def estimate(self) -> Optional[Tuple[object, object]]:
        """Return the current estimate ``(V_north, V_east)`` [m/s], or None."""
        if self.state is None:
            return None
        return self.state.v_north, self.state.v_east


__all__ = ['clip_speed', 'CurrentTracker', 'MAX_GAP', 'observer_start', 'observer_update',
           'ObserverState']
