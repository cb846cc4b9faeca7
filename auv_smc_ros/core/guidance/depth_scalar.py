"""
The depth reference of a leg and the loiter's aim point in plain floats, for the compiled batch.

The glide (G1) of :mod:`~auv_smc_ros.core.guidance.depth` (:func:`glide_shape`,
:func:`glide_length`, :func:`glide_profile`, :func:`leg_reference`, :func:`glide_reference`,
:func:`along_track`, the flight-path angle of
:class:`~auv_smc_ros.core.guidance.depth.DepthReference` and its rate) and the loiter's vector
field of :func:`~auv_smc_ros.core.guidance.station.loiter_aim`, written as functions of floats
and tuples (no dataclass, no NamedTuple), in the same operations in the same order, so that
``numba.njit`` compiles them (:mod:`~auv_smc_ros.core.simulation.compiled`) and, run as plain
Python, they give those modules' numbers bit for bit. The glide is ``(max_slope, blend)``:
``GlidePath.max_slope`` and ``GlidePath.blend``; a reference is the tuple ``(depth, slope,
curvature, along_rate, target)`` of ``DepthReference``'s fields.

Those modules stay the source the nodes and the offline loop run; a test
(``test/test_core_sixdof_batch.py``) compares every function here with its original on a grid
of inputs, so a change there that is not made here fails loudly.
"""

import math

#: Below this horizontal leg length [m] a leg has no direction (depth.MIN_LEG_LENGTH).
MIN_LEG_LENGTH = 1e-6
#: Below this horizontal speed [m/s] the path asks for no flight-path angle (depth.MIN_SPEED).
MIN_SPEED = 1e-6


def glide_shape(change: float, max_slope: float, blend: float) -> tuple:
    """Return ``(peak slope, ramp length, total length)`` of the glide for ``|dz|`` [m]."""
    if change >= max_slope * blend:
        return max_slope, blend, change / max_slope + blend
    peak = math.sqrt(change * max_slope / blend)
    ramp = peak * blend / max_slope
    return peak, ramp, 2.0 * ramp


def glide_length(change: float, max_slope: float, blend: float) -> float:
    """Return the horizontal distance [m] the glide needs for a depth change [m]."""
    change = abs(change)
    if change == 0.0:
        return 0.0
    return glide_shape(change, max_slope, blend)[2]


def glide_profile(s: float, change: float, max_slope: float, blend: float) -> tuple:
    """Return ``(G, dG/ds, d2G/ds2)`` at along-track distance ``s`` [m], signed by change."""
    magnitude = abs(change)
    if magnitude == 0.0 or s <= 0.0:
        return 0.0, 0.0, 0.0
    sign = 1.0 if change > 0.0 else -1.0
    peak, ramp, total = glide_shape(magnitude, max_slope, blend)
    rate = peak / ramp
    if s >= total:
        return sign * magnitude, 0.0, 0.0
    if s < ramp:
        return sign * 0.5 * rate * s * s, sign * rate * s, sign * rate
    remaining = total - s
    if remaining < ramp:
        return (sign * (magnitude - 0.5 * rate * remaining * remaining), sign * rate * remaining,
                -sign * rate)
    return sign * (0.5 * peak * ramp + peak * (s - ramp)), sign * peak, 0.0


def leg_reference(px: float, py: float, vx: float, vy: float, x0: float, y0: float, z0: float,
                  x1: float, y1: float, z1: float, max_slope: float, blend: float) -> tuple:
    """
    Return the reference ``(depth, slope, curvature, along_rate, target)`` of a leg (G1).

    The vehicle at ``(px, py)`` [m] with the horizontal ground velocity ``(vx, vy)`` [m/s], the
    leg from ``(x0, y0, z0)`` to ``(x1, y1, z1)`` [m].
    """
    dx, dy = x1 - x0, y1 - y0
    length = math.hypot(dx, dy)
    if length < MIN_LEG_LENGTH:
        return z1, 0.0, 0.0, 0.0, z1
    tx, ty = dx / length, dy / length
    s = (px - x0) * tx + (py - y0) * ty
    s_dot = vx * tx + vy * ty
    return glide_reference(s, z0, z1, s_dot, max_slope, blend)


def glide_reference(s: float, z0: float, z1: float, along_rate: float, max_slope: float,
                    blend: float) -> tuple:
    """
    Return the reference of a glide from ``z0`` to ``z1`` [m] at distance ``s`` [m] along it.

    ``along_rate``: ds/dt [m/s]; exactly ``z1`` once ``s`` is past :func:`glide_length`
    (depth.glide_reference: a leg's, or the loiter's helix along the arc flown).
    """
    offset, slope, curvature = glide_profile(s, z1 - z0, max_slope, blend)
    depth = z1 if s >= glide_length(z1 - z0, max_slope, blend) else z0 + offset
    return depth, slope, curvature, along_rate, z1


def along_track(px: float, py: float, x0: float, y0: float, x1: float, y1: float) -> float:
    """
    Return the along-track distance [m] of ``(px, py)`` on the leg ``(x0, y0) -> (x1, y1)``.

    ``inf`` for a leg shorter than :data:`MIN_LEG_LENGTH` (depth.along_track).
    """
    dx, dy = x1 - x0, y1 - y0
    length = math.hypot(dx, dy)
    if length < MIN_LEG_LENGTH:
        return math.inf
    tx, ty = dx / length, dy / length
    return (px - x0) * tx + (py - y0) * ty


def path_angle(slope: float, along_rate: float, horizontal_speed: float) -> float:
    """Return the flight-path angle that follows the reference [rad] (positive climbing)."""
    if horizontal_speed <= MIN_SPEED:
        return 0.0
    return -math.atan(slope * along_rate / horizontal_speed)


def path_angle_rate(slope: float, curvature: float, along_rate: float,
                    horizontal_speed: float) -> float:
    """Return the rate of :func:`path_angle` from the curvature, U_h held [rad/s]."""
    if horizontal_speed <= MIN_SPEED:
        return 0.0
    ratio = slope * along_rate / horizontal_speed
    return -(curvature * along_rate * along_rate / horizontal_speed) / (1.0 + ratio * ratio)


def loiter_aim(px: float, py: float, heading: float, cx: float, cy: float, radius: float,
               ahead: float, clockwise: bool) -> tuple:
    """
    Return the loiter's aim point ``(x, y)`` [m] (station.loiter_aim).

    The circle of ``radius`` [m] around ``(cx, cy)``, the aim ``ahead`` metres along the
    field's course (``Station.aim_distance``), clockwise or not.
    """
    dx, dy = px - cx, py - cy
    sense = 1.0 if clockwise else -1.0
    distance = math.hypot(dx, dy)
    if distance < 1e-9:
        polar = heading - sense * 0.5 * math.pi
    else:
        polar = math.atan2(dy, dx)
    course = polar + sense * (0.5 * math.pi + math.atan((distance - radius) / radius))
    return px + ahead * math.cos(course), py + ahead * math.sin(course)


#: The functions :mod:`~auv_smc_ros.core.simulation.compiled` compiles.
COMPILED = ('glide_shape', 'glide_length', 'glide_profile', 'glide_reference', 'leg_reference',
            'along_track', 'path_angle', 'path_angle_rate', 'loiter_aim')

__all__ = ['along_track', 'glide_length', 'glide_profile', 'glide_reference', 'glide_shape',
           'leg_reference', 'loiter_aim', 'MIN_LEG_LENGTH', 'MIN_SPEED', 'path_angle',
           'path_angle_rate']
