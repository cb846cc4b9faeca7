"""
The controller's copy of the propeller and rudder: the wrench they exert, predicted.

With REMUS actuators the command (tau_u, tau_r) is what the law asks, not what the hull feels:
the allocator inverts the actuator model at the measured speed, the rpm and the rudder angle it
commands are clipped, the propeller follows with its first-order lag (1 s) and the rudder with
its servo, and the rudder's side force is a by-product. The current observer
(:mod:`~auv_smc_ros.core.control.current_observer`) predicts the motion from the forces; fed the
command, it takes every difference between the commanded and the exerted surge force for a
current: from rest in a 0.3 m/s cross current its estimate reaches 2.9 m/s within 3 s (the
propeller is still spinning up, the rpm command clipped), the laws cancel the model terms of
that current (105 N m RMS of yaw moment asked where the rudder gives 5.6) and the
directionally unstable plant spins out (``remus_survey`` towards 90 and 270 deg, issue 22).

:class:`ActuatorPrediction` runs the actuator model the allocator inverts
(:mod:`~auv_smc_ros.core.model.actuators`) on the controller's side: from each command and the
measurement it was computed at, the allocation (at the controller's current estimate, its own
belief of the water speed), the propeller speed after its lag and the servo's angle (rate-limited
first-order lag), both exact for the set-point held over the period; and at the
next measurement it returns the wrench of that predicted state at the previous measurement:
the forces applied over the interval, as the observer's forward-Euler prediction takes them.
A vehicle that measures its propeller speed and fin angle would use those instead; this needs
nothing but the commands. The propeller starts stopped and the rudder neutral, as the plant.
Floats for one vehicle, arrays (N,) for the batch, with the same operations.
"""

from typing import Optional, Tuple

from auv_smc_ros.core.model.actuators import (actuator_wrench, allocate, relative_from_ground,
                                              RemusActuators)
import numpy as np

#: Longest interval [s] over which the prediction is carried (the observer's MAX_GAP): after a
#: longer gap the propeller and rudder are taken as stopped and neutral again.
MAX_INTERVAL = 1.0


def _relative(x: np.ndarray, current):
    """
    Return ``(u_r, v_r, r)`` of the measurement ``x`` in the current ``(V_north, V_east)``.

    :func:`~auv_smc_ros.core.model.actuators.relative_from_ground` for one vehicle or one
    current; per-vehicle estimates (arrays) for the batch.
    """
    if current is None or np.ndim(current[0]) == 0:
        return relative_from_ground(x, None if current is None
                                    else (float(current[0]), float(current[1])))
    psi, u, v, r = x[:, 2], x[:, 3], x[:, 4], x[:, 5]
    vn, ve = np.asarray(current[0], dtype=float), np.asarray(current[1], dtype=float)
    cos_psi, sin_psi = np.cos(psi), np.sin(psi)
    return u - (vn * cos_psi + ve * sin_psi), v - (ve * cos_psi - vn * sin_psi), r


class ActuatorPrediction:
    """
    The propeller speed and rudder angle the controller's commands give, and their wrench.

    Parameters
    ----------
    actuators : RemusActuators
        The actuator model (the allocator's: what it inverts).

    """

    def __init__(self, actuators: RemusActuators) -> None:
        self.actuators = actuators
        self.rpm = None      #: predicted propeller speed [rpm] at the last measurement
        self.rudder = None   #: predicted rudder angle [rad] at the last measurement
        self.x = None        #: the last measurement
        self.t = None        #: its time [s]

    def reset(self) -> None:
        """Forget everything: the next measurement starts stopped and neutral."""
        self.rpm = self.rudder = self.x = self.t = None

    def applied(self, x: np.ndarray, t, tau, current: Optional[Tuple[object, object]]):
        """
        Return the wrench ``(X, N, Y)`` [N, N m, N] exerted since the last measurement.

        Parameters
        ----------
        x : ndarray, shape (6,) or (N, 6)
            The new measurement.
        t : float or ndarray (N,)
            Its time [s].
        tau : array_like, shape (2,) or (N, 2)
            The command applied since the last measurement ``[tau_u, tau_r]`` [N, N m].
        current : (V_north, V_east), optional
            The controller's current estimate at the last measurement [m/s]: where the
            allocation and the wrench take the water speed.

        Returns
        -------
        tuple
            ``(X, N, Y)`` of the predicted propeller speed and rudder angle at the last
            measurement's water-relative velocity (zeros at the first measurement), stacked
            along the last axis.

        """
        x = np.array(x, dtype=float)
        tau = np.asarray(tau, dtype=float)
        many = x.ndim > 1
        if self.x is None:
            zeros = np.zeros(x.shape[:-1])
            self.rpm, self.rudder = (zeros.copy(), zeros.copy()) if many else (0.0, 0.0)
            self.x, self.t = x, t
            return np.zeros(x.shape[:-1] + (3,))
        u_r, v_r, r = _relative(self.x, current)
        wrench = actuator_wrench(self.rpm, self.rudder, u_r, v_r, r, self.actuators)
        applied = np.stack((np.asarray(wrench.X, dtype=float), np.asarray(wrench.N, dtype=float),
                            np.asarray(wrench.Y, dtype=float)), axis=-1)
        dt = np.asarray(t, dtype=float) - np.asarray(self.t, dtype=float)
        if not many:
            dt = float(dt)
            if not 0.0 < dt <= MAX_INTERVAL:
                if dt != 0.0:
                    self.rpm, self.rudder = 0.0, 0.0
                    self.x, self.t = x, t
                return applied
        alloc = allocate(tau[..., 0], tau[..., 1], u_r, v_r, r, self.actuators)
        rpm, rudder = self._advance(alloc.rpm, alloc.rudder, np.clip(dt, 0.0, MAX_INTERVAL)
                                    if many else dt)
        if many:
            step = (dt > 0.0) & (dt <= MAX_INTERVAL)
            restart = ~step & (dt != 0.0)
            self.rpm = np.where(step, rpm, np.where(restart, 0.0, self.rpm))
            self.rudder = np.where(step, rudder, np.where(restart, 0.0, self.rudder))
            self.x = np.where((dt == 0.0)[..., None], self.x, x)
            self.t = np.where(dt == 0.0, self.t, t)
        else:
            self.rpm, self.rudder, self.x, self.t = rpm, rudder, x, t
        return applied

    def _advance(self, rpm_cmd, rudder_cmd, dt):
        """Return the propeller speed and rudder angle after ``dt`` [s] with the set-points."""
        prop = self.actuators.propeller
        rpm_cmd = np.clip(rpm_cmd, -prop.max_rpm, prop.max_rpm)
        rpm = rpm_cmd + (self.rpm - rpm_cmd) * np.exp(-dt / prop.time_constant)
        rudder = servo_angle(self.rudder, rudder_cmd, dt, self.actuators)
        if np.ndim(rpm) == 0:
            return float(rpm), float(rudder)
        return rpm, rudder


def servo_angle(delta, command, dt, actuators: RemusActuators):
    """
    Return the rudder angle [rad] ``dt`` [s] after ``delta`` with the set-point ``command``.

    The servo of :func:`~auv_smc_ros.core.model.actuators.actuator_rates` solved exactly:
    ``delta_dot = clip((delta_c - delta) / T, +-rate)`` slews at the rate limit while the error
    is above ``rate T``, then closes it as a first-order lag (the set-point clipped to the
    angle limit first). Floats or arrays.
    """
    rudder = actuators.rudder
    lag, rate = rudder.time_constant, rudder.max_rate
    command = np.clip(command, -rudder.max_angle, rudder.max_angle)
    error = command - np.asarray(delta, dtype=float)
    size, sign = np.abs(error), np.sign(error)
    knee = rate * lag
    slew_time = np.maximum(size - knee, 0.0) / rate
    slewing = np.asarray(delta, dtype=float) + sign * rate * dt
    decay = np.exp(-np.maximum(dt - slew_time, 0.0) / lag)
    settled = command - sign * np.minimum(size, knee) * decay
    return np.where(dt < slew_time, slewing, settled)


__all__ = ['ActuatorPrediction', 'MAX_INTERVAL', 'servo_angle']
