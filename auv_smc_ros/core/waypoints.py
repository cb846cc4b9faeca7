"""
The way-point transition sigma, eqs. (42)-(44), as a small state machine.

Indices here are 0-based: ``sigma = 0`` is the paper's p_1 and ``sigma = n - 1`` its p_n.
"""

from dataclasses import dataclass
import enum
from typing import List, Sequence

from auv_smc_ros.core.errors import ConfigError
import numpy as np

#: Largest number of way-points a mission accepts (bounds message sizes and memory).
MAX_WAYPOINTS = 10000


@dataclass(frozen=True, eq=False)
class Mission:
    """
    A sequence of way-points with their acceptance balls.

    Parameters
    ----------
    waypoints : ndarray, shape (n, 2)
        p_1 .. p_n in the earth-fixed frame [m].
    acceptance_radius : float
        eps_i of the intermediate balls B_eps_i(p_i), i < n [m].
    final_radius : float
        eps_n of the final neighbourhood, used by the DP law at p_n [m].

    """

    waypoints: np.ndarray
    acceptance_radius: float = 1.0
    final_radius: float = 0.5

    def __post_init__(self) -> None:
        """Validate shape, finiteness and radii; store a read-only copy of the points."""
        points = np.array(self.waypoints, dtype=float)
        if points.ndim != 2 or points.shape[1] != 2 or points.shape[0] == 0:
            raise ConfigError('mission.waypoints must be a non-empty list of [x, y] pairs, '
                              f'got shape {points.shape}')
        if points.shape[0] > MAX_WAYPOINTS:
            raise ConfigError(f'mission.waypoints has {points.shape[0]} points; '
                              f'at most {MAX_WAYPOINTS} are accepted')
        bad = np.argwhere(~np.isfinite(points))
        if bad.size:
            i, j = bad[0]
            raise ConfigError(f'mission.waypoints[{i}][{j}] must be finite, '
                              f'got {points[i, j]!r}')
        for name in ('acceptance_radius', 'final_radius'):
            value = float(getattr(self, name))
            if not np.isfinite(value) or value <= 0.0:
                raise ConfigError(f'mission.{name} must be a finite number > 0, got {value!r}')
            object.__setattr__(self, name, value)
        points.setflags(write=False)
        object.__setattr__(self, 'waypoints', points)

    def __eq__(self, other: object) -> bool:
        """Compare way-points element-wise and the radii exactly."""
        if not isinstance(other, Mission):
            return NotImplemented
        return (np.array_equal(self.waypoints, other.waypoints)
                and self.acceptance_radius == other.acceptance_radius
                and self.final_radius == other.final_radius)

    def __hash__(self) -> int:
        """Hash the way-points' bytes and the radii."""
        return hash((self.waypoints.tobytes(), self.acceptance_radius, self.final_radius))

    @property
    def n(self) -> int:
        """Return the number of way-points."""
        return int(self.waypoints.shape[0])

    def radius(self, sigma: int) -> float:
        """Ball radius of way-point ``sigma``: eps_i for i < n, eps_n for the last one."""
        return self.final_radius if sigma >= self.n - 1 else self.acceptance_radius

    def remaining(self, sigma: int) -> np.ndarray:
        """Way-points still to visit, the current one first (what the ``plan`` topic carries)."""
        return self.waypoints[sigma:]


def advance(position: Sequence[float], sigma: int, mission: Mission) -> int:
    """
    Transition function eta of (43), applied until the current ball does not hold the vehicle.

    The paper's eta moves one index per sample; here it is repeated within a sample, so that a
    vehicle already inside the next ball (consecutive duplicate points, overlapping balls) goes
    straight on rather than steering for one sample towards a point it has reached. The last
    index n - 1 is absorbing.

    Parameters
    ----------
    position : sequence of 2 floats
        Vehicle position (x, y) [m].
    sigma : int
        Current index, 0 <= sigma < n.
    mission : Mission
        The way-points and radii.

    Returns
    -------
    int
        The new index.

    """
    if not 0 <= sigma < mission.n:
        raise ValueError(f'sigma must be in [0, {mission.n - 1}], got {sigma!r}')
    px, py = float(position[0]), float(position[1])
    last = mission.n - 1
    while sigma < last:
        wx, wy = mission.waypoints[sigma]
        if np.hypot(px - wx, py - wy) > mission.acceptance_radius:
            break
        sigma += 1
    return sigma


def advance_batch(positions: np.ndarray, sigma: np.ndarray, mission: Mission) -> np.ndarray:
    """Vectorised :func:`advance` for N vehicles: ``positions`` (N, 2), ``sigma`` (N,) ints."""
    sigma = np.array(sigma, dtype=np.int64)
    last = mission.n - 1
    for _ in range(mission.n):
        active = sigma < last
        if not np.any(active):
            break
        targets = mission.waypoints[sigma]
        inside = np.hypot(positions[:, 0] - targets[:, 0],
                          positions[:, 1] - targets[:, 1]) <= mission.acceptance_radius
        step = active & inside
        if not np.any(step):
            break
        sigma = sigma + step
    return sigma


class WaypointSupervisor:
    """Holds sigma for a mission and records when it advances (the supervisor node's core)."""

    def __init__(self, mission: Mission) -> None:
        self.mission = mission
        self.sigma = 0
        self.switch_times: List[float] = []

    def update(self, t: float, position: Sequence[float]) -> int:
        """Apply (42)-(43) at time ``t`` [s] for the measured position; return sigma."""
        new_sigma = advance(position, self.sigma, self.mission)
        self.switch_times.extend([float(t)] * (new_sigma - self.sigma))
        self.sigma = new_sigma
        return new_sigma

    @property
    def plan(self) -> np.ndarray:
        """Remaining way-points, current first (44)."""
        return self.mission.remaining(self.sigma)

    @property
    def at_final(self) -> bool:
        """Tell whether p_n is the current way-point (the DP law has taken over)."""
        return self.sigma == self.mission.n - 1


class ResumeMode(enum.Enum):
    """Where a supervisor that starts a mission with no plan on offer puts sigma."""

    FIRST = 'first'                #: p_1, the mission from its start
    NEAREST_LEG = 'nearest_leg'    #: the end of the leg nearest to the vehicle (after a crash)

    @classmethod
    def parse(cls, value) -> 'ResumeMode':
        """Parse a mode name, raising ConfigError naming the value."""
        if isinstance(value, cls):
            return value
        try:
            return cls(str(value))
        except ValueError:
            raise ConfigError(f'resume must be one of {[m.value for m in cls]}, '
                              f'got {value!r}') from None


def nearest_leg_index(position: Sequence[float], mission: Mission) -> int:
    """
    Return the index of the way-point that ends the leg (p_k, p_k+1) nearest to ``position``.

    A supervisor respawned after a crash has lost sigma; the vehicle is on (or near) the leg it
    was flying, so resuming towards that leg's end point goes on with the mission instead of
    flying back to p_1. Before the first way-point (the projection on the first leg falls
    before p_1) the answer is 0. Ambiguous for paths that cross themselves: the nearest leg wins.

    Parameters
    ----------
    position : sequence of 2 floats
        Vehicle position (x, y) [m].
    mission : Mission
        The way-points.

    Returns
    -------
    int
        0 <= index < n.

    """
    if mission.n == 1:
        return 0
    p = np.asarray(position, dtype=float)[:2]
    start, end = mission.waypoints[:-1], mission.waypoints[1:]
    direction = end - start
    length2 = np.einsum('ij,ij->i', direction, direction)
    raw = np.einsum('ij,ij->i', p - start, direction) / np.where(length2 > 0, length2, 1.0)
    along = np.clip(np.where(length2 > 0, raw, 0.0), 0.0, 1.0)
    closest = start + along[:, None] * direction
    leg = int(np.argmin(np.hypot(closest[:, 0] - p[0], closest[:, 1] - p[1])))
    if leg == 0 and raw[0] < 0.0:
        return 0
    return leg + 1
