"""
Error coordinates of the coordinate transformation, eqs. (3) and (5).

One vehicle (state of shape ``(6,)``) is computed with Python floats, many (``(N, 6)``) with
numpy arrays: numpy's per-call overhead on scalars is what a single controller pays otherwise.
:data:`FLOAT_MATH` stands in for the few numpy functions the laws use, so the formulas are
written once. The results are bit for bit those of numpy's array loops (the batch equals the
single runs): ``math.cos``, ``math.sin`` and Python's ``%`` agree with numpy's, while numpy's
``tanh``, ``arctan2`` and ``hypot`` differ from :mod:`math`'s in the last bit for some inputs,
so those stay numpy calls.
"""

import math
from typing import Tuple

import numpy as np


class _FloatMath:
    """The numpy functions the laws use, for plain floats (one vehicle)."""

    pi = math.pi
    cos, sin = staticmethod(math.cos), staticmethod(math.sin)

    @staticmethod
    def tanh(value: float) -> float:
        """Return numpy's tanh as a float."""
        return float(np.tanh(value))

    @staticmethod
    def where(condition, a, b):
        """Return ``a if condition else b``."""
        return a if condition else b

    @staticmethod
    def clip(value, low, high):
        """Return ``value`` limited to [low, high] (NaN stays NaN, as np.clip)."""
        return low if value < low else high if value > high else value

    @staticmethod
    def any(condition) -> bool:  # noqa: A003 (stands in for numpy.any)
        """Return ``bool(condition)``."""
        return bool(condition)

    @staticmethod
    def wrap(angle: float) -> float:
        """Wrap to (-pi, pi], as :func:`wrap_angle` (Python's % is numpy's floor mod)."""
        wrapped = (angle + math.pi) % (2.0 * math.pi) - math.pi
        return math.pi if wrapped == -math.pi else wrapped


#: Float stand-in of numpy for one vehicle.
FLOAT_MATH = _FloatMath()


def math_for(x: np.ndarray):
    """Return :data:`FLOAT_MATH` for one vehicle (``x.ndim == 1``), else numpy."""
    return FLOAT_MATH if x.ndim == 1 else np


def columns(x: np.ndarray, *indices: int) -> list:
    """Return the components ``x[..., i]``: floats for one vehicle, column views for many."""
    if x.ndim == 1:
        values = x.tolist()
        return [values[i] for i in indices]
    return [x[..., i] for i in indices]


def wrap_angle(angle):
    """Wrap an angle [rad] to the interval (-pi, pi]."""
    if isinstance(angle, float):
        return FLOAT_MATH.wrap(angle)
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
    if x.ndim == 1 and np.ndim(target) == 1:
        px, py, psi = columns(x, 0, 1, 2)
        xd, yd = target.tolist() if isinstance(target, np.ndarray) else map(float, target)
        dx, dy = xd - px, yd - py
        return float(np.hypot(dx, dy)), FLOAT_MATH.wrap(float(np.arctan2(dy, dx)) - psi)
    dx = target[..., 0] - x[..., 0]
    dy = target[..., 1] - x[..., 1]
    e = np.hypot(dx, dy)
    beta = wrap_angle(np.arctan2(dy, dx) - x[..., 2])
    return e, beta


def error_rates(x: np.ndarray, e, beta, e_safe, cos_sin=None) -> Tuple[np.ndarray, np.ndarray]:
    """
    ``e_dot`` [m/s] and ``beta_dot`` [rad/s] of the transformed kinematics, eq. (5).

    ``e_safe`` replaces ``e`` in the divisions (the caller keeps it away from zero);
    ``cos_sin`` is ``(cos(beta), sin(beta))`` when the caller has them already.
    """
    u, v, r = columns(x, 3, 4, 5)
    if cos_sin is None:
        m = math_for(x)
        cos_sin = m.cos(beta), m.sin(beta)
    cos_b, sin_b = cos_sin
    e_dot = -u * cos_b - v * sin_b
    beta_dot = (u * sin_b - v * cos_b) / e_safe - r
    return e_dot, beta_dot
