"""
Sane bounds on what the laws and the plant are given and what they give back.

Finite is not enough: a position of 1e200 m or a yaw rate of 1e300 rad/s is finite, but no
vehicle is there, and the laws' squares of such numbers overflow. Every input the nodes, the
scenarios and the re-run accept is held to these bounds (refused beyond them with the field,
the value and the bound), and every command is held to :func:`command_bound`.

* :data:`MAX_POSITION`: |x|, |y| of odometry, way-points, goals, plans and initial states:
  1e7 m, a quarter of the Earth's circumference. A local ``odom`` frame is never that large;
  UTM northings and eastings (below 1e7 m) still fit.
* :data:`MAX_SPEED`: |u|, |v| 50 m/s, twenty times a REMUS 100's top speed (2.5 m/s) and above
  any underwater vehicle's.
* :data:`MAX_YAW_RATE`: |r| 10 rad/s (573 deg/s); the paper's runs stay below 0.8 rad/s.
* The 6-DOF plant (:func:`check_sixdof_state`): |z| :data:`MAX_DEPTH` 11 km (the deepest ocean;
  above the surface as far), |w| :data:`MAX_SPEED`, |p|, |q| :data:`MAX_YAW_RATE`, |roll|
  :data:`MAX_ROLL` 90 deg (a REMUS beyond it is capsized), |pitch| :data:`MAX_PITCH` 80 deg (the
  largest pitch limit a scenario's depth envelope accepts).
* :func:`command_bound`: the surge force and yaw torque that accelerate the vehicle by
  :data:`MAX_SURGE_ACCELERATION` (100 m/s^2, about 10 g) and :data:`MAX_YAW_ACCELERATION`
  (100 rad/s^2) from rest: 3141 N and 833 N m for the REMUS 100, 70 and 40 times the largest
  command of the paper's runs (43 N, 21 N m). The controller's commands are clipped to it
  whatever the actuator limits (it is the default limit), the simulator clips the wrench it
  receives to its own vehicle's bound.
"""

import math
from typing import NamedTuple, Optional, Sequence

#: Largest accepted |x|, |y| of a position [m].
MAX_POSITION = 1e7
#: Largest accepted |u|, |v| [m/s].
MAX_SPEED = 50.0
#: Largest accepted |r| [rad/s].
MAX_YAW_RATE = 10.0
#: Largest accepted |z| of a 6-DOF position [m] (NED, down).
MAX_DEPTH = 11000.0
#: Largest accepted |roll| [rad] and |pitch| [rad] of a 6-DOF attitude.
MAX_ROLL = math.radians(90.0)
MAX_PITCH = math.radians(80.0)
#: Surge acceleration from rest that sets the default surge force bound [m/s^2].
MAX_SURGE_ACCELERATION = 100.0
#: Yaw acceleration from rest that sets the default yaw torque bound [rad/s^2].
MAX_YAW_ACCELERATION = 100.0

#: Bound of each state component ``[x, y, psi, u, v, r]`` (psi: any finite angle).
STATE_BOUNDS = (MAX_POSITION, MAX_POSITION, math.inf, MAX_SPEED, MAX_SPEED, MAX_YAW_RATE)
_STATE_UNITS = ('m', 'm', 'rad', 'm/s', 'm/s', 'rad/s')


class OutOfBounds(NamedTuple):
    """A value beyond its bound (or not finite): which, how much, and a sentence."""

    field: str
    value: float
    reason: str

    def __str__(self) -> str:
        """Return the sentence (it names the field, the value and the bound)."""
        return self.reason


def check_value(name: str, value: float, bound: float, unit: str) -> Optional[OutOfBounds]:
    """Return None when ``value`` is finite and ``|value| <= bound``, else the reason."""
    value = float(value)
    if not math.isfinite(value):
        return OutOfBounds(name, value, f'{name} is {value!r} (not finite)')
    if abs(value) > bound:
        return OutOfBounds(name, value, f'{name} is {value!r} {unit}, beyond the bound '
                           f'+-{bound:g} {unit}')
    return None


def check_position(name: str, x: float, y: float) -> Optional[OutOfBounds]:
    """Check one (x, y) position [m]; ``name`` is its field (``.x``, ``.y`` are appended)."""
    return (check_value(f'{name}.x', x, MAX_POSITION, 'm')
            or check_value(f'{name}.y', y, MAX_POSITION, 'm'))


def check_state(state: Sequence[float], names: Optional[Sequence[str]] = None
                ) -> Optional[OutOfBounds]:
    """
    Check a state ``[x, y, psi, u, v, r]`` against :data:`STATE_BOUNDS`.

    Parameters
    ----------
    state : sequence of 6 floats
        The state [m, m, rad, m/s, m/s, rad/s].
    names : sequence of 6 str, optional
        Field names for the message (default ``x, y, psi, u, v, r``).

    Returns
    -------
    OutOfBounds or None
        The first component that is not finite or beyond its bound.

    """
    values = state.tolist() if hasattr(state, 'tolist') else list(state)
    if len(values) == 6 and abs(values[0]) <= MAX_POSITION and abs(values[1]) <= MAX_POSITION \
            and math.isfinite(values[2]) and abs(values[3]) <= MAX_SPEED \
            and abs(values[4]) <= MAX_SPEED and abs(values[5]) <= MAX_YAW_RATE:
        return None   # the common case, in one expression (the plant checks every step)
    names = names or ('x', 'y', 'psi', 'u', 'v', 'r')
    for name, value, bound, unit in zip(names, values, STATE_BOUNDS, _STATE_UNITS):
        problem = check_value(name, value, bound, unit)
        if problem is not None:
            return problem
    return None


def command_bound(vehicle) -> tuple:
    """
    Return the default bound ``(|tau_u| [N], |tau_r| [N m])`` of a vehicle's commands.

    The force and torque that give :data:`MAX_SURGE_ACCELERATION` and
    :data:`MAX_YAW_ACCELERATION` from rest, eq. (2): ``(m - X_udot) * 100`` and
    ``(Iz - N_rdot) * 100`` (3141 N and 833 N m for the REMUS 100).
    """
    return (float(vehicle.inv_M1) * MAX_SURGE_ACCELERATION,
            float(vehicle.inv_M3) * MAX_YAW_ACCELERATION)


#: Bound of each 6-DOF state component ``[x, y, z, phi, theta, psi, u, v, w, p, q, r]``.
SIXDOF_STATE_BOUNDS = (MAX_POSITION, MAX_POSITION, MAX_DEPTH, MAX_ROLL, MAX_PITCH, math.inf,
                       MAX_SPEED, MAX_SPEED, MAX_SPEED, MAX_YAW_RATE, MAX_YAW_RATE,
                       MAX_YAW_RATE)
_SIXDOF_UNITS = ('m', 'm', 'm', 'rad', 'rad', 'rad', 'm/s', 'm/s', 'm/s', 'rad/s', 'rad/s',
                 'rad/s')
_SIXDOF_NAMES = ('x', 'y', 'z', 'phi', 'theta', 'psi', 'u', 'v', 'w', 'p', 'q', 'r')


def check_sixdof_state(state: Sequence[float], names: Optional[Sequence[str]] = None
                       ) -> Optional[OutOfBounds]:
    """
    Check a 6-DOF state ``[x, y, z, phi, theta, psi, u, v, w, p, q, r]`` against its bounds.

    Returns the first component that is not finite or beyond :data:`SIXDOF_STATE_BOUNDS`
    (``names``: the field names for the message, default the state's), else None.
    """
    values = state.tolist() if hasattr(state, 'tolist') else list(state)
    names = names or _SIXDOF_NAMES
    for name, value, bound, unit in zip(names, values, SIXDOF_STATE_BOUNDS, _SIXDOF_UNITS):
        problem = check_value(name, value, bound, unit)
        if problem is not None:
            return problem
    return None
