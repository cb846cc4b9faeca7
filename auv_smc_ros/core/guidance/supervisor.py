"""
The way-point supervisor of one vehicle: sigma, the plan the laws steer for, the events.

:class:`WaypointSupervisor` holds one vehicle's state of the sigma rule of
:mod:`~auv_smc_ros.core.guidance.sigma_rule` (the one source, run here as plain Python; the
rule itself is described in :mod:`~auv_smc_ros.core.guidance.waypoints`), the windowed ball
test (``Mission.ball_window``) and the record of the mission's events. The supervisor node and
the offline loop use it; :class:`~auv_smc_ros.core.guidance.batch_progress.BatchProgress` is
the same for N vehicles (bit for bit).
"""

from collections import deque
from typing import Deque, List, Optional, Sequence, Tuple

from auv_smc_ros.core.guidance import sigma_rule
from auv_smc_ros.core.guidance.failure import surfacing
from auv_smc_ros.core.guidance.sigma_rule import (event_capacity, EVENT_FIELDS, rule_parameters,
                                                  S_AIM_X, S_AIM_Y, S_AIMING, S_APPROACHES,
                                                  S_FAILED, S_SIGMA, STATE_SIZE)
from auv_smc_ros.core.guidance.waypoints import EventKind, GoalStatus, Mission, WaypointEvent
import numpy as np

#: The :class:`~auv_smc_ros.core.guidance.waypoints.EventKind` of each ``E_*`` of the rule.
EVENT_KINDS = (EventKind.REACHED, EventKind.MISSED, EventKind.FAILED_APPROACH,
               EventKind.GOAL_FAILED)

#: Samples within this of the window's start are outside it [s]: stamps computed as k T_c and
#: as k * (T_c in ns) * 1e-9 may differ in the last bit, and the window must not.
WINDOW_GUARD = 1e-6


def window_mean(samples: Sequence[Tuple[float, float]]) -> Tuple[float, float]:
    """Mean of positions, summed oldest first (the batch sums in the same order)."""
    sum_x = sum_y = 0.0
    for px, py in samples:
        sum_x += px
        sum_y += py
    return sum_x / len(samples), sum_y / len(samples)


def record_events(t: float, buffer, count: int, events: List[WaypointEvent],
                  switch_times: List[float]) -> None:
    """Append the ``count`` events of a sample at ``t`` [s] from the rule's buffer."""
    for k in range(count):
        at = k * EVENT_FIELDS
        kind = EVENT_KINDS[int(buffer[at])]
        events.append(WaypointEvent(float(t), int(buffer[at + 1]), kind,
                                    float(buffer[at + 2])))
        if kind is EventKind.REACHED or kind is EventKind.MISSED:
            switch_times.append(float(t))


class WaypointSupervisor:
    """
    Holds sigma for a mission, applies (42)-(43) and the :class:`~.waypoints.MissRule`.

    The supervisor node's core, also used by the offline loop; records the events.
    """

    def __init__(self, mission: Mission, sigma: int = 0) -> None:
        self.mission = mission
        self.switch_times: List[float] = []
        self.events: List[WaypointEvent] = []
        self._rule = rule_parameters(mission)
        self._xs = mission.waypoints[:, 0].tolist()
        self._ys = mission.waypoints[:, 1].tolist()
        self._state = [0.0] * STATE_SIZE
        sigma_rule.start(self._state, int(sigma))
        self._buffer = [0.0] * (EVENT_FIELDS * event_capacity(mission.n))
        self._recent: Deque[Tuple[float, Tuple[float, float]]] = deque()

    @property
    def sigma(self) -> int:
        """Return the current way-point's index (0-based; it stays once the goal has failed)."""
        return int(self._state[S_SIGMA])

    @property
    def status(self) -> GoalStatus:
        """Return whether the goal is active or has failed."""
        return GoalStatus.FAILED if self._state[S_FAILED] != 0.0 else GoalStatus.ACTIVE

    @property
    def failed_approaches(self) -> int:
        """Return the consecutive failed approaches of the current way-point."""
        return int(self._state[S_APPROACHES])

    def tested_position(self, t: float, position: Sequence[float]) -> Tuple[float, float]:
        """
        Return what the tests read at ``t`` for a new measured ``position``.

        The position itself, or with ``mission.ball_window`` > 0 the mean of the positions
        measured in the last ``ball_window`` seconds (this one included).
        """
        point = (float(position[0]), float(position[1]))
        window = self.mission.ball_window
        if window <= 0:
            return point
        self._recent.append((float(t), point))
        start = float(t) - window + WINDOW_GUARD
        while self._recent[0][0] <= start:
            self._recent.popleft()
        return window_mean([p for _, p in self._recent])

    @property
    def missed(self) -> List[int]:
        """Return the indices of the way-points given up, in order."""
        return [e.index for e in self.events if e.kind is EventKind.MISSED]

    def resume_at(self, sigma: int) -> None:
        """Make way-point ``sigma`` current (a respawned supervisor), restarting its tracking."""
        if not 0 <= sigma < self.mission.n:
            raise ValueError(f'sigma must be in [0, {self.mission.n - 1}], got {sigma!r}')
        sigma_rule.resume(self._state, int(sigma))

    def update(self, t: float, position: Sequence[float]) -> int:
        """
        Apply (42)-(43) and the miss rule at time ``t`` [s] for the measured position.

        Returns sigma (which stays ``n - 1`` once the goal has failed; see :attr:`status`).
        """
        if self._state[S_FAILED] != 0.0:
            return self.sigma
        px, py = self.tested_position(t, position)
        count = sigma_rule.update(self._state, px, py, self._xs, self._ys, self._rule,
                                  self._buffer)
        if count:
            record_events(t, self._buffer, count, self.events, self.switch_times)
        return self.sigma

    @property
    def plan(self) -> np.ndarray:
        """
        Return what the laws steer for: the remaining way-points, current first (44).

        Empty once the goal has failed. While a fly-over way-point's ball is entered its first
        point is the aim point beyond p_i (:attr:`remaining` keeps p_i).
        """
        remaining = self.remaining
        aim = self.aim
        if aim is None or not len(remaining):
            return remaining
        plan = np.array(remaining)
        plan[0] = aim
        return plan

    @property
    def remaining(self) -> np.ndarray:
        """Remaining way-points of the mission, current first; empty once the goal has failed."""
        if self.failed:
            return self.mission.waypoints[:0]
        return self.mission.remaining(self.sigma)

    @property
    def aim(self) -> Optional[Tuple[float, float]]:
        """Return the fly-over aim point (x, y) [m] while one is set, else None."""
        if self._state[S_AIMING] == 0.0:
            return None
        return (self._state[S_AIM_X], self._state[S_AIM_Y])

    @property
    def at_final(self) -> bool:
        """Tell whether p_n is the current way-point (the DP law has taken over)."""
        return self.sigma == self.mission.n - 1 and not self.failed

    @property
    def failed(self) -> bool:
        """Return True once the goal has been given up; the vehicle then holds or surfaces."""
        return self._state[S_FAILED] != 0.0

    @property
    def surfacing(self) -> bool:
        """Tell whether the goal has failed with ``mission.on_failure: surface``."""
        return surfacing(self.mission.on_failure, self.failed)


def trajectory_sigma(sigma: int, supervisor: WaypointSupervisor) -> int:
    """Return the sigma a trajectory logs: ``n`` once the goal has failed (no point current)."""
    return supervisor.mission.n if supervisor.failed else sigma
