"""Error coordinates of the coordinate transformation, eqs. (3) and (5)."""

from typing import Tuple

import numpy as np


def wrap_angle(angle):
    """Wrap an angle [rad] to the interval (-pi, pi]."""
    wrapped = np.mod(np.asarray(angle, dtype=float) + np.pi, 2.0 * np.pi) - np.pi
    wrapped = np.where(wrapped == -np.pi, np.pi, wrapped)
    return wrapped if np.ndim(wrapped) else float(wrapped)


def error_coordinates(x: np.ndarray, target: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """
    Distance ``e`` [m] and bearing ``beta`` [rad] of the target, eq. (3).

    ``beta`` is the angle of the vector from the vehicle to the target measured from the body
    x axis, in the proper quadrant: ``beta = wrap(atan2(yd - y, xd - x) - psi)`` in (-pi, pi]
    (PAPER_NOTES). At ``e = 0`` the bearing is undefined; it is returned as ``wrap(-psi)``
    (atan2(0, 0) = 0), and the laws then take the Lemma-1 branch.

    Parameters
    ----------
    x : ndarray, shape (..., 6)
        State ``[x, y, psi, u, v, r]``.
    target : ndarray, shape (..., 2)
        Target ``(xd, yd)`` [m].

    """
    dx = target[..., 0] - x[..., 0]
    dy = target[..., 1] - x[..., 1]
    e = np.hypot(dx, dy)
    beta = wrap_angle(np.arctan2(dy, dx) - x[..., 2])
    return e, beta


def error_rates(x: np.ndarray, e, beta, e_safe) -> Tuple[np.ndarray, np.ndarray]:
    """
    ``e_dot`` [m/s] and ``beta_dot`` [rad/s] of the transformed kinematics, eq. (5).

    ``e_safe`` replaces ``e`` in the divisions (the caller keeps it away from zero).
    """
    u, v, r = x[..., 3], x[..., 4], x[..., 5]
    cos_b, sin_b = np.cos(beta), np.sin(beta)
    e_dot = -u * cos_b - v * sin_b
    beta_dot = (u * sin_b - v * cos_b) / e_safe - r
    return e_dot, beta_dot
