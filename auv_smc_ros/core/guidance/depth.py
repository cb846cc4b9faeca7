"""
Depth references: a pitch-limited glide path per leg, and depth hold.

A leg runs from its start point ``(x0, y0)`` at depth ``z0`` to its way-point ``(x1, y1)`` at
``z1`` (NED, z positive down) [m]. Its reference depth is a function of the along-track distance
``s = (p - p0) . t`` [m] of the vehicle's horizontal position ``p`` (``t`` the leg's unit
direction), so it follows the vehicle's progress whatever its speed or a current:

    z_ref(s) = z0 + sign(z1 - z0) G(s)                                           (G1)

with ``G`` a glide whose slope ``dG/ds`` ramps linearly from 0 to ``S`` over ``blend`` metres,
stays at ``S = tan(max_angle)`` and ramps back to 0 at the new depth (a smooth start and
level-off: the slope and the flight-path angle it asks for are continuous). A depth change too
small to reach ``S`` gets a triangular slope profile of peak ``sqrt(|dz| S / blend)``. The
glide starts at ``s = 0`` and needs :func:`glide_length` metres; on a shorter leg the vehicle
reaches the way-point before the new depth (:func:`short_legs` lists those legs for a check).

The flight-path angle the path asks for is ``gamma_path = -atan(z_ref_dot / U_h)`` (positive
climbing; ``-atan(dz_ref/ds)`` on the leg's course, :meth:`DepthReference.path_angle`); the
diving controller
(:mod:`auv_smc_ros.core.control.diving`) adds a bounded correction for the depth error, so the
pitch it commands stays within ``max_angle`` plus that bound plus the angle of attack.
"""

from dataclasses import dataclass
import math
from typing import List, NamedTuple, Sequence, Tuple

from auv_smc_ros.core.errors import ConfigError

#: Below this horizontal leg length [m] a leg has no direction: its reference is its end depth.
MIN_LEG_LENGTH = 1e-6
#: Below this horizontal speed [m/s] the path asks for no flight-path angle.
MIN_SPEED = 1e-6


@dataclass(frozen=True)
class GlidePath:
    """
    How the reference depth of a leg changes (G1).

    Parameters
    ----------
    max_angle : float
        Largest glide-path angle below or above the horizontal [rad], in (0, 60 deg).
    blend : float
        Horizontal distance over which the slope ramps up at the start and down at the
        level-off [m], > 0.

    """

    max_angle: float = math.radians(20.0)
    blend: float = 10.0

    def __post_init__(self) -> None:
        """Validate both values (ConfigError naming the field)."""
        for name in ('max_angle', 'blend'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or value <= 0.0:
                raise ConfigError(f'glide.{name} must be a finite number > 0, got {value!r}')
            object.__setattr__(self, name, float(value))
        if self.max_angle >= math.radians(60.0):
            raise ConfigError(f'glide.max_angle must be below 60 deg, got '
                              f'{math.degrees(self.max_angle)!r} deg')

    @property
    def max_slope(self) -> float:
        """Return S = tan(max_angle) [-]."""
        return math.tan(self.max_angle)


class DepthReference(NamedTuple):
    """The reference of the diving controller at one instant (NED: z and its slope down)."""

    depth: float          #: z_ref [m]
    slope: float          #: dz_ref/ds [-] (positive: descending)
    curvature: float      #: d2z_ref/ds2 [1/m]
    along_rate: float     #: ds/dt, the vehicle's horizontal speed along the leg [m/s]
    target: float         #: the leg's end depth z1 [m]

    @property
    def rate(self) -> float:
        """Return ``z_ref_dot = slope * s_dot`` [m/s]."""
        return self.slope * self.along_rate

    def path_angle(self, horizontal_speed: float) -> float:
        """
        Return the flight-path angle that follows the reference [rad] (positive climbing).

        ``-atan(z_ref_dot / U_h)`` with U_h the vehicle's horizontal ground speed [m/s]: on the
        leg's course ``-atan(slope)``; across it level; flying back along it, the opposite
        climb. Its magnitude never exceeds ``atan(|slope|)`` (``|s_dot| <= U_h``).
        """
        if horizontal_speed <= MIN_SPEED:
            return 0.0
        return -math.atan(self.rate / horizontal_speed)

    def path_angle_rate(self, horizontal_speed: float) -> float:
        """Return the rate of :meth:`path_angle` from the curvature, U_h held [rad/s]."""
        if horizontal_speed <= MIN_SPEED:
            return 0.0
        ratio = self.rate / horizontal_speed
        return -(self.curvature * self.along_rate * self.along_rate / horizontal_speed) \
            / (1.0 + ratio * ratio)


def hold_reference(depth: float) -> DepthReference:
    """Return the reference of a depth hold at ``depth`` [m] (DP, a level leg's end)."""
    return DepthReference(float(depth), 0.0, 0.0, 0.0, float(depth))


def _shape(change: float, path: GlidePath) -> Tuple[float, float, float]:
    """Return ``(peak slope, ramp length, total length)`` of the glide for ``|dz|``."""
    slope, blend = path.max_slope, path.blend
    if change >= slope * blend:
        return slope, blend, change / slope + blend
    peak = math.sqrt(change * slope / blend)
    ramp = peak * blend / slope
    return peak, ramp, 2.0 * ramp


def glide_length(change: float, path: GlidePath) -> float:
    """Return the horizontal distance [m] the glide (G1) needs for a depth change [m]."""
    change = abs(float(change))
    if change == 0.0:
        return 0.0
    return _shape(change, path)[2]


def glide_profile(s: float, change: float, path: GlidePath) -> Tuple[float, float, float]:
    """
    Return ``(G, dG/ds, d2G/ds2)`` of (G1) at along-track distance ``s`` [m], signed by change.

    ``change`` is ``z1 - z0`` [m]; before the leg start (s < 0) the profile is 0, after the
    glide it is the whole change.
    """
    magnitude = abs(float(change))
    if magnitude == 0.0 or s <= 0.0:
        return 0.0, 0.0, 0.0
    sign = 1.0 if change > 0.0 else -1.0
    peak, ramp, total = _shape(magnitude, path)
    rate = peak / ramp                      # d2G/ds2 on the ramps [1/m]
    if s >= total:
        return sign * magnitude, 0.0, 0.0
    if s < ramp:
        return sign * 0.5 * rate * s * s, sign * rate * s, sign * rate
    remaining = total - s
    if remaining < ramp:
        return (sign * (magnitude - 0.5 * rate * remaining * remaining), sign * rate * remaining,
                -sign * rate)
    return sign * (0.5 * peak * ramp + peak * (s - ramp)), sign * peak, 0.0


def leg_reference(position: Sequence[float], velocity: Sequence[float],
                  start: Sequence[float], end: Sequence[float],
                  path: GlidePath) -> DepthReference:
    """
    Return the depth reference (G1) of a leg for the vehicle at a horizontal position.

    Parameters
    ----------
    position : (x, y)
        The vehicle's horizontal position [m].
    velocity : (x_dot, y_dot)
        Its horizontal ground velocity in {n} [m/s].
    start, end : (x, y, z)
        The leg's start and end points with their depths [m].
    path : GlidePath
        The glide's angle and blend.

    """
    dx, dy = float(end[0]) - float(start[0]), float(end[1]) - float(start[1])
    z0, z1 = float(start[2]), float(end[2])
    length = math.hypot(dx, dy)
    if length < MIN_LEG_LENGTH:
        return hold_reference(z1)
    tx, ty = dx / length, dy / length
    s = (float(position[0]) - float(start[0])) * tx + (float(position[1]) - float(start[1])) * ty
    s_dot = float(velocity[0]) * tx + float(velocity[1]) * ty
    return glide_reference(s, z0, z1, s_dot, path)


def glide_reference(s: float, z0: float, z1: float, along_rate: float,
                    path: GlidePath) -> DepthReference:
    """
    Return the reference (G1) of a glide from ``z0`` to ``z1`` [m] at distance ``s`` along it.

    ``s`` [m] is measured along the leg (:func:`leg_reference`) or along the arc flown (the
    loiter's helix, :func:`along_track`); ``along_rate`` is ds/dt [m/s]. Exactly ``z1`` once
    ``s`` is past :func:`glide_length`.
    """
    offset, slope, curvature = glide_profile(s, z1 - z0, path)
    depth = z1 if s >= glide_length(z1 - z0, path) else z0 + offset   # exactly z1 once level
    return DepthReference(depth, slope, curvature, float(along_rate), z1)


def along_track(position: Sequence[float], start: Sequence[float],
                end: Sequence[float]) -> float:
    """
    Return the along-track distance ``s`` [m] of a horizontal position on the leg start -> end.

    ``(p - p0) . t`` with ``t`` the leg's unit direction; ``inf`` for a leg shorter than
    :data:`MIN_LEG_LENGTH` (its reference is its end depth at once, as :func:`leg_reference`'s).
    Where a loiter at the goal continues the final leg's glide along its circle (a helix with
    the leg's depth, slope and curvature at the instant the loiter begins).
    """
    dx, dy = float(end[0]) - float(start[0]), float(end[1]) - float(start[1])
    length = math.hypot(dx, dy)
    if length < MIN_LEG_LENGTH:
        return math.inf
    tx, ty = dx / length, dy / length    # as leg_reference's: the same s, bit for bit
    return ((float(position[0]) - float(start[0])) * tx
            + (float(position[1]) - float(start[1])) * ty)


def leg_points(start: Sequence[float], waypoints: Sequence[Sequence[float]],
               depths: Sequence[float], sigma: int) -> Tuple[tuple, tuple]:
    """
    Return the start and end ``(x, y, z)`` of leg ``sigma`` of a mission.

    Leg 0 starts at ``start`` (the vehicle's initial position and depth); leg ``j`` at
    way-point ``j - 1``. ``sigma`` beyond the last way-point (a finished or failed goal): the
    last leg.
    """
    n = len(waypoints)
    if len(depths) != n:
        raise ConfigError(f'a depth per way-point is needed: {n} way-points, {len(depths)} '
                          'depths')
    j = min(max(int(sigma), 0), n - 1)
    end = (float(waypoints[j][0]), float(waypoints[j][1]), float(depths[j]))
    if j == 0:
        return (float(start[0]), float(start[1]), float(start[2])), end
    return (float(waypoints[j - 1][0]), float(waypoints[j - 1][1]), float(depths[j - 1])), end


def short_legs(start: Sequence[float], waypoints: Sequence[Sequence[float]],
               depths: Sequence[float], path: GlidePath) -> List[Tuple[int, float, float]]:
    """
    List the legs on which the glide does not reach the new depth before the way-point.

    Returns ``(leg index, glide length needed [m], leg length [m])`` for each; empty when every
    depth change fits its leg at ``path.max_angle``.
    """
    found = []
    for j in range(len(waypoints)):
        a, b = leg_points(start, waypoints, depths, j)
        needed = glide_length(b[2] - a[2], path)
        length = math.hypot(b[0] - a[0], b[1] - a[1])
        if needed > length:
            found.append((j, needed, length))
    return found


__all__ = ['along_track', 'DepthReference', 'glide_length', 'glide_profile', 'glide_reference',
           'GlidePath', 'hold_reference', 'leg_points', 'leg_reference', 'MIN_LEG_LENGTH',
           'MIN_SPEED', 'short_legs']
