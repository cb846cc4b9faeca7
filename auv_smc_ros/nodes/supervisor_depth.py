"""
The supervisor's way-point depths on the 6-DOF plant (``plant: 6dof``).

A goal's depths (its poses' z in the core's NED, down: ENU z up at the boundary; the
``waypoint_depths`` parameter for the ``waypoints`` parameter) go with its way-points:
:func:`goal_depths` keeps those of the way-points left once consecutive duplicates are
collapsed, and checks them against the vehicle's depth envelope (the ``depth`` parameter's):
a way-point above the surface or below the maximum depth is refused whatever the policy, in one
line naming it (:func:`~auv_smc_ros.core.guidance.depth_envelope.check_depth_limits`); one
shallower than the least depth or a leg too steep for the pitch limit
(:func:`~auv_smc_ros.core.guidance.depth_envelope.check_depths`, from the vehicle's last
position and depth) goes through the ``infeasible`` policy as the horizontal problems do
(:func:`~auv_smc_ros.core.guidance.depth_envelope.apply_depth_policy`). The plan then carries
each remaining way-point's depth as its pose z (:func:`plan_depths`).
"""

from typing import List, Optional, Sequence, Tuple

from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.guidance.depth_envelope import (apply_depth_policy, check_depth_limits,
                                                      check_depths)
from auv_smc_ros.core.guidance.waypoints import Mission
import numpy as np


def goal_depths(settings, points: np.ndarray, dropped: Sequence[int],
                depths: Optional[Sequence[float]], mission: Mission, source: str,
                start: Optional[Tuple[float, float, float]]
                ) -> Tuple[Tuple[float, ...], List[str]]:
    """
    Return the depths of ``mission``'s way-points and the lines to warn (module docstring).

    Parameters
    ----------
    settings : SupervisorSettings
        The ``depth`` section (envelope, glide, station) and the ``infeasible`` policy.
    points : ndarray, shape (n, 2)
        The goal's way-points before collapsing.
    dropped : sequence of int
        The indices of the way-points collapsed (duplicates of the one before).
    depths : sequence of float, optional
        Their depths [m] (None: ``depth.planar_depth`` for all).
    mission : Mission
        The mission built from the collapsed way-points.
    source : str
        Where the goal came from (for the messages).
    start : (x, y, z), optional
        The vehicle's last position and depth (None before the first odometry: the first
        leg's glide is not judged).

    Raises
    ------
    ConfigError
        A way-point above the surface or below the maximum depth (one line naming it).
    InfeasibleMissionError
        With ``infeasible: refuse``, the depth problems.

    """
    depth = settings.depth
    n = len(points)
    given = np.full(n, depth.planar_depth) if depths is None or not len(depths) \
        else np.asarray(depths, dtype=float).reshape(-1)
    if given.size != n:
        raise ConfigError(f'goal from {source}: {given.size} depths for {n} way-points')
    keep = np.ones(n, dtype=bool)
    keep[list(dropped)] = False
    kept = tuple(float(z) for z in given[keep])
    check_depth_limits(mission.waypoints, kept, depth.envelope, where=f'goal from {source}: '
                       'way-point')
    first = mission.waypoints[0]
    origin = start if start is not None else (float(first[0]), float(first[1]), kept[0])
    problems = check_depths(origin, mission.waypoints, kept,
                            [mission.radius(j) for j in range(mission.n)], depth.envelope,
                            depth.glide, depth.station.loiters)
    return apply_depth_policy(kept, problems, settings.infeasible, f'goal from {source}')


def plan_depths(depths: Sequence[float], remaining: int) -> np.ndarray:
    """Return the depths of the plan's ``remaining`` way-points (the mission's last ones)."""
    depths = np.asarray(depths, dtype=float).reshape(-1)
    return depths[depths.size - remaining:] if remaining else np.empty(0)


__all__ = ['goal_depths', 'plan_depths']
