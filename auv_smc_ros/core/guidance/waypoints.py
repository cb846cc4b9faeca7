"""
The way-point transition sigma, eqs. (42)-(44), with the missed-way-point rule: the mission.

The mission (:class:`Mission`, :class:`MissRule`, :class:`Passing`), the ball test (43) alone
(:func:`advance`) and the events are defined here; the rule below is written once, in
:mod:`~auv_smc_ros.core.guidance.sigma_rule`, and held for one vehicle by
:class:`~auv_smc_ros.core.guidance.supervisor.WaypointSupervisor` and for N by
:class:`~auv_smc_ros.core.guidance.batch_progress.BatchProgress`; where a supervisor that lost
sigma resumes is :mod:`~auv_smc_ros.core.guidance.resume`.

Indices here are 0-based: ``sigma = 0`` is the paper's p_1 and ``sigma = n - 1`` its p_n.

The paper's sigma advances only when the vehicle enters the ball of the current way-point
(43). A vehicle that cannot turn tightly enough (a fin-steered REMUS at 0.5 m/s turns in about
32 m) passes beside a 1 m ball and, since the law keeps steering for the point, circles it
forever. :class:`MissRule` adds what MOOS-IvP's waypoint behaviour (``capture_line``,
``slip_radius``) and Fossen's R_switch do, so that an intermediate way-point the vehicle has
passed is given up (a *miss*, logged and counted) and sigma goes on:

* **capture line**: the vehicle crossed the plane (a line, in the horizontal plane) through
  p_i normal to the leg (p_i-1, p_i) (for p_1 the leg starts where the vehicle was when the
  mission started), i.e. it went from behind that line to beyond it;
* **slip radius**: the vehicle came within ``slip_radius`` of p_i and the distance has grown
  again by ``recede_margin`` since the closest approach.

Neither rule fires for a vehicle that circles on its turning circle beside the point (the
circle need not contain the point, so it crosses no capture line and never comes near), nor at
the final point p_n, which has no next point and whose DP law may take the vehicle round it.
So every *failed approach* of the current point is counted too: the distance grew by
``recede_margin`` after a closest approach outside the point's ball (eps_i, or eps_n +
BALL_TOLERANCE for p_n), and after ``max_failed_approaches`` consecutive ones the goal is
declared **failed**: the plan becomes empty and the vehicle holds (zero command), or surfaces
(``Mission.on_failure``, :mod:`~auv_smc_ros.core.guidance.failure`). Entering the
ball resets the count (and leaving it again starts no failed approach until the vehicle has
turned back towards the point); ``max_failed_approaches: 0`` neither counts nor fails.

With a ball margin (``Mission.ball_margin`` > 0, a navigation solution: issue 15) sigma
advances when the tested position is within eps_i - margin; a vehicle that was within eps_i but
not within the smaller radius when it crosses the capture line has passed its closest approach
inside the ball: the way-point counts as REACHED there (not missed).

**Fly-over way-points** (``Mission.passing: fly_over``, issue 15). The paper's way-points are
*fly-by*: sigma advances as the ball is entered, and the vehicle turns for the next point from
the ball's edge. On a navigation solution whose position is off by a drift of a few tenths of a
metre, the true position is then inside eps_i only as often as that error allows (the measured
ball edge is the true one shifted by the error). A fly-over way-point (the aviation term: a
point the aircraft must overfly before it turns) is passed over instead: once the tested
position is within eps_i, the point the laws steer for (the first point of :attr:`plan`)
becomes the *aim point* ``p_i + eps_i d``, d the unit vector from the position at the entry to
p_i, so the vehicle goes straight through the ball rather than chasing p_i (whose bearing turns
ever faster as the distance shrinks: the vehicle would circle it); sigma advances when the
tested position crosses the *pass line*, the line through p_i normal to d. The true position is
then within the navigation error of p_i. A vehicle that crosses the pass line outside eps_i
(pushed off it) approaches p_i again (the aim is dropped; the miss rule goes on as before).
With fly-over the ball margin does not apply (refused).

The rule's defaults leave the paper's missions unchanged (the vehicle enters every ball before
it reaches any capture line, and settles on the final circle without receding): see
``test/test_core_waypoints.py``.
"""

from dataclasses import dataclass, field
import enum
import math
from typing import NamedTuple, Sequence

from auv_smc_ros.core.bounds import MAX_POSITION
from auv_smc_ros.core.errors import ConfigError, parse_choice
from auv_smc_ros.core.guidance.failure import FailureAction
import numpy as np

#: Largest number of way-points a mission accepts (bounds message sizes and memory).
MAX_WAYPOINTS = 10000

#: Tolerance added to eps_n when judging that the final ball is reached [m] (the metrics'
#: ``time_to_ball`` and ``reached``, and the failed-approach rule).
BALL_TOLERANCE = 0.05


class Passing(enum.Enum):
    """How the supervisor passes an intermediate way-point (module notes)."""

    FLY_BY = 'fly_by'      #: sigma advances as the ball is entered (43) (the paper)
    FLY_OVER = 'fly_over'  #: through the ball to the aim point; sigma advances at the pass line

    @classmethod
    def parse(cls, value) -> 'Passing':
        """Parse a passing name, raising ConfigError naming the value."""
        return parse_choice(cls, value, 'mission.passing')


def check_passing(passing: Passing, ball_margin: float) -> None:
    """Refuse a ball margin with fly-over way-points (ConfigError naming both)."""
    if passing is Passing.FLY_OVER and ball_margin > 0.0:
        raise ConfigError(f'mission.ball_margin {ball_margin!r} applies to fly_by way-points; '
                          f'fly_over ones are passed at their pass line (set it to 0)')


@dataclass(frozen=True)
class MissRule:
    """
    When an intermediate way-point counts as passed without its ball, and when a goal fails.

    Parameters
    ----------
    capture_line : bool
        Give up p_i once the vehicle has crossed the line through p_i normal to the leg.
    slip_radius : float
        Give up p_i once the vehicle has been within this distance of it [m] and has moved
        away again by ``recede_margin``; 0 turns the rule off.
    recede_margin : float
        Growth of the distance after the closest approach that counts as moving away [m]
        (hysteresis against noise; the slip rule and the failed approaches).
    max_failed_approaches : int
        Consecutive failed approaches of the current way-point after which the goal is
        declared failed and the vehicle holds; 0 never gives up (and counts nothing).

    """

    capture_line: bool = True
    slip_radius: float = 0.0
    recede_margin: float = 1.0
    max_failed_approaches: int = 3

    def __post_init__(self) -> None:
        """Validate the values, naming the field."""
        if not isinstance(self.capture_line, (bool, np.bool_)):
            raise ConfigError(f'mission.capture_line must be true or false, '
                              f'got {self.capture_line!r}')
        object.__setattr__(self, 'capture_line', bool(self.capture_line))
        for name in ('slip_radius', 'recede_margin'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or value < 0:
                raise ConfigError(f'mission.{name} must be a finite number >= 0, got {value!r}')
            object.__setattr__(self, name, float(value))
        if self.recede_margin <= 0:
            raise ConfigError(f'mission.recede_margin must be > 0, got {self.recede_margin!r}')
        value = self.max_failed_approaches
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
            raise ConfigError(f'mission.max_failed_approaches must be an integer >= 0, '
                              f'got {value!r}')
        object.__setattr__(self, 'max_failed_approaches', int(value))


#: The rule of the paper: sigma moves only when a ball is entered, and a goal never fails.
PAPER_RULE = MissRule(capture_line=False, slip_radius=0.0, max_failed_approaches=0)


@dataclass(frozen=True, eq=False)
class Mission:
    """
    A sequence of way-points with their acceptance balls.

    Parameters
    ----------
    waypoints : ndarray, shape (n, 2)
        p_1 .. p_n in the earth-fixed frame [m], each coordinate within
        +-:data:`~auv_smc_ros.core.bounds.MAX_POSITION`.
    acceptance_radius : float
        eps_i of the intermediate balls B_eps_i(p_i), i < n [m].
    final_radius : float
        eps_n of the final neighbourhood, used by the DP law at p_n [m].
    rule : MissRule
        The missed-way-point and failed-goal rule.
    ball_window : float
        The supervisor's tests read the mean of the measured positions of the last
        ``ball_window`` seconds instead of the latest one [s]; 0 (default, the paper): the
        latest. On noisy odometry one sample inside the ball then does not switch the
        way-point (issue 15).
    ball_margin : float
        The supervisor switches from an intermediate way-point when the tested position is
        within ``acceptance_radius - ball_margin`` (:attr:`switch_radius`) [m], in
        [0, acceptance_radius); 0 (default, the paper): within eps_i. On a navigation
        solution whose position is off by a drift, a margin of the declared accuracy keeps
        the true position inside eps_i when sigma advances (issue 15). The metrics keep
        eps_i on the true state. Fly-by passing only.
    passing : Passing or str
        ``fly_by`` (default, the paper) or ``fly_over`` (module notes).
    on_failure : FailureAction or str
        What a failed goal does: ``hold`` (default) or ``surface``
        (:mod:`~auv_smc_ros.core.guidance.failure`).

    """

    waypoints: np.ndarray
    acceptance_radius: float = 1.0
    final_radius: float = 0.5
    rule: MissRule = field(default_factory=MissRule)
    ball_window: float = 0.0
    ball_margin: float = 0.0
    passing: Passing = Passing.FLY_BY
    on_failure: FailureAction = FailureAction.HOLD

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
        far = np.argwhere(np.abs(points) > MAX_POSITION)
        if far.size:
            i, j = far[0]
            raise ConfigError(f'mission.waypoints[{i}][{j}] is {float(points[i, j])!r} m, beyond '
                              f'the bound +-{MAX_POSITION:g} m (not a mission)')
        for name in ('acceptance_radius', 'final_radius'):
            value = float(getattr(self, name))
            if not np.isfinite(value) or value <= 0.0:
                raise ConfigError(f'mission.{name} must be a finite number > 0, got {value!r}')
            object.__setattr__(self, name, value)
        if not isinstance(self.rule, MissRule):
            raise ConfigError(f'mission.rule must be a MissRule, got {self.rule!r}')
        value = float(self.ball_window)
        if not np.isfinite(value) or value < 0.0:
            raise ConfigError(f'mission.ball_window must be a finite number >= 0, got {value!r}')
        object.__setattr__(self, 'ball_window', value)
        value = float(self.ball_margin)
        if not np.isfinite(value) or not 0.0 <= value < self.acceptance_radius:
            raise ConfigError(f'mission.ball_margin must be a finite number in [0, '
                              f'acceptance_radius {self.acceptance_radius:g}), got {value!r}')
        object.__setattr__(self, 'ball_margin', value)
        object.__setattr__(self, 'passing', Passing.parse(self.passing))
        check_passing(self.passing, value)
        object.__setattr__(self, 'on_failure', FailureAction.parse(self.on_failure))
        points.setflags(write=False)
        object.__setattr__(self, 'waypoints', points)

    def __eq__(self, other: object) -> bool:
        """Compare way-points element-wise, the radii and the rule exactly."""
        if not isinstance(other, Mission):
            return NotImplemented
        return (np.array_equal(self.waypoints, other.waypoints)
                and self.acceptance_radius == other.acceptance_radius
                and self.final_radius == other.final_radius and self.rule == other.rule
                and self.ball_window == other.ball_window
                and self.ball_margin == other.ball_margin and self.passing is other.passing
                and self.on_failure is other.on_failure)

    def __hash__(self) -> int:
        """Hash the way-points' bytes, the radii, the rule, the ball test, passing, failure."""
        return hash((self.waypoints.tobytes(), self.acceptance_radius, self.final_radius,
                     self.rule, self.ball_window, self.ball_margin, self.passing,
                     self.on_failure))

    @property
    def n(self) -> int:
        """Return the number of way-points."""
        return int(self.waypoints.shape[0])

    def radius(self, sigma: int) -> float:
        """Ball radius of way-point ``sigma``: eps_i for i < n, eps_n for the last one."""
        return self.final_radius if sigma >= self.n - 1 else self.acceptance_radius

    @property
    def switch_radius(self) -> float:
        """Radius of the supervisor's test of an intermediate way-point: eps_i - margin [m]."""
        return self.acceptance_radius - self.ball_margin

    @property
    def fly_over(self) -> bool:
        """Tell whether the intermediate way-points are fly-over ones."""
        return self.passing is Passing.FLY_OVER

    @property
    def tracks_entry(self) -> bool:
        """Tell whether the supervisor records the entry into eps_i (ball margin, fly-over)."""
        return self.ball_margin > 0.0 or self.fly_over

    def remaining(self, sigma: int) -> np.ndarray:
        """Way-points still to visit, the current one first (the ``plan``, but for fly-over)."""
        return self.waypoints[sigma:]


def advance(position: Sequence[float], sigma: int, mission: Mission) -> int:
    """
    Transition function eta of (43), applied until the current ball does not hold the vehicle.

    The paper's eta moves one index per sample; here it is repeated within a sample, so that a
    vehicle already inside the next ball (consecutive duplicate points, overlapping balls) goes
    straight on rather than steering for one sample towards a point it has reached. The last
    index n - 1 is absorbing. (The ball test only; the supervisor,
    :mod:`~auv_smc_ros.core.guidance.sigma_rule`, adds the missed-way-point rule.)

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
        if np.hypot(px - wx, py - wy) > mission.switch_radius:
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
                          positions[:, 1] - targets[:, 1]) <= mission.switch_radius
        step = active & inside
        if not np.any(step):
            break
        sigma = sigma + step
    return sigma


class EventKind(enum.Enum):
    """What happened to a way-point."""

    REACHED = 'reached'                  #: its ball was entered (43)
    MISSED = 'missed'                    #: passed without entering its ball (MissRule)
    FAILED_APPROACH = 'failed_approach'  #: closest approach outside the ball, moving away
    GOAL_FAILED = 'goal_failed'          #: max_failed_approaches reached: empty plan, hold


class WaypointEvent(NamedTuple):
    """One event of a mission: time [s], way-point index (0-based), kind, distance [m]."""

    t: float
    index: int
    kind: EventKind
    distance: float


class GoalStatus(enum.Enum):
    """State of the mission as the supervisor sees it."""

    ACTIVE = 'active'    #: a way-point is current
    FAILED = 'failed'    #: a way-point could not be reached: empty plan, hold


def approach_radius(mission: Mission, final: bool) -> float:
    """Distance within which an approach has succeeded [m]: eps_n + BALL_TOLERANCE, or eps_i."""
    return mission.final_radius + BALL_TOLERANCE if final else mission.acceptance_radius
