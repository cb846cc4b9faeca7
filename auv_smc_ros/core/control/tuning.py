"""
The controller and supervisor chosen against a declared navigation accuracy (issue 15).

The paper's design assumes the exact state. :func:`tune_for_navigation` derives, from the
navigation solution's declared error model (a :class:`~auv_smc_ros.core.estimation.navigation.
NavigationConfig`: position white noise and drift, rate, latency), the settings measured to
fly on it; each choice and its figure are in docs/usage.md ("Flying on a navigation solution"):

* the controller reads a state estimate (:mod:`auv_smc_ros.core.estimation.estimator`, the time
  constants of :data:`NAVIGATION_ESTIMATOR`, the position's ``clip(100 s/m x white, 5, 20)`` s:
  the more precise the position samples, the more they are trusted against the dead reckoning;
  the heading's and yaw rate's shortened in proportion to their declared noise density below
  medium noise's, :func:`yaw_time_constants`; its history covers the latency): it runs at the
  control rate between odometry samples and filters the noise the boundary layer amplifies;
* with a declared current, the current observer's bandwidth
  :data:`CURRENT_OBSERVER_BANDWIDTH` (2 rad/s instead of 0.5): the estimator predicts in the
  observer's estimate of the current, and the vehicle starts in an unknown one; at 0.5 rad/s
  the estimate settles in about 13 s, longer than a leg, and in a cross current every run gave
  up way-point 1 (the estimate 0.57 m and 11.6 deg off within 6 s on the exact state at low
  noise with the yaw channels at 3 s and 1 s; 0.15 m and 3.2 deg at 2 rad/s; at medium noise
  reached 9 % -> 90 % across the current). In still water the bandwidth is kept as written;
* with a declared current, fly-over way-points (medium, high noise) and way-points before the
  goal, the estimator's heading, yaw-rate and velocity time constants
  :data:`FLY_OVER_CURRENT_TIMES` (0.3, 0.1, 0.3 s instead of 3, 1, 2 s): on those it trusted its
  nominal yaw and sway model over the odometry for seconds and turned late at the corners
  (issue 22; ros_waypoints at medium noise in a 0.3 m/s current, reached (nav.) along it
  47.5 % -> 62.5 %, 40 runs); DP alone and the fly-by levels keep theirs;
* boundary layers ``phi = clip(1.8 sigma_p, 0.3, 0.5)`` for both laws instead of 0.05
  (``sigma_p`` = sqrt(white^2 + drift^2), the declared position accuracy per axis [m]): the
  command's response to the estimate's residual noise is ``(D + W) / (M phi)`` per unit of S;
* the DP surge reference settles ``settle = min(3 sigma_p, eps / 2)`` inside the goal's
  neighbourhood instead of on its edge;
* the near-goal region: below ``radius = min(sigma_p, 0.4 (eps - settle))`` the Lemma-1 branch,
  blended into the laws over a band of the same width (instead of a switch at 1e-6 m);
* the supervisor's ball test reads the mean position of the last :data:`BALL_WINDOW_SAMPLES`
  odometry samples (at least one control period), whose declared accuracy per axis is
  ``sigma_t = sqrt(drift^2 + white^2 / BALL_WINDOW_SAMPLES)`` (:func:`tested_sigma`), and
  the intermediate way-points are passed so that the *true* position is inside eps_i:

  - when ``BALL_MARGIN_PER_SIGMA sigma_t <= BALL_MARGIN_CAP eps_i`` (low noise) they stay
    fly-by, switched within ``eps_i - margin``, ``margin = min(BALL_MARGIN_PER_SIGMA sigma_t,
    BALL_MARGIN_CAP eps_i, eps_i - BALL_MIN_SIGMAS sigma_t)`` (:func:`ball_margin`; a vehicle
    within eps_i that crosses the capture line first has reached it there): the true position
    is inside eps_i when sigma advances, and the vehicle turns for the next point early;
  - otherwise (medium, high) no margin that fits in the ball is enough (a margin of 0.6 eps_i,
    3.5 sigma_t = 0.77 m wanted, left 98.8 % of the medium-noise way-point runs with the true
    position in every ball; larger ones made the vehicle circle the points) and they are
    **fly-over** (:class:`~auv_smc_ros.core.guidance.waypoints.Passing`): once the windowed
    position is within eps_i the vehicle steers through the ball to an aim point beyond p_i and
    sigma advances at the line through p_i normal to its course, where the true position is within
    the navigation error of p_i: 100 % (docs/usage.md, "Flying on a navigation solution"). The cost
    is a later turn (it starts over p_i, not at the ball's edge).

Idempotent: tuning a tuned design again gives the same design. A declared model that is not
active (the exact state) leaves the design unchanged.
"""

from dataclasses import replace
import enum
import math
from typing import Tuple

from auv_smc_ros.core.control.config import ControllerConfig
from auv_smc_ros.core.errors import parse_choice
from auv_smc_ros.core.estimation.estimator import EstimatorConfig
from auv_smc_ros.core.estimation.navigation import NavigationConfig
from auv_smc_ros.core.guidance.waypoints import Mission, Passing

#: Estimator time constants [s]: position 20 (see POSITION_TIME), heading 3, velocity 2, yaw
#: rate 1, bias 8.
NAVIGATION_ESTIMATOR = EstimatorConfig(True, position_time=20.0, heading_time=3.0,
                                       velocity_time=2.0, yaw_rate_time=1.0, bias_time=8.0,
                                       history=1.0)
#: Boundary layer of both laws on a navigation solution: ``clip(PHI_PER_SIGMA sigma_p, ...)``.
NAVIGATION_PHI = (0.3, 0.5)
PHI_PER_SIGMA = 1.8
#: The position time constant: ``clip(POSITION_TIME_PER_NOISE white, ...)`` [s].
POSITION_TIME = (5.0, 20.0)
POSITION_TIME_PER_NOISE = 100.0
#: The current observer's natural frequency with a declared current [rad/s] (the paper's
#: design: 0.5): it settles to 1 % in about 3.3 s instead of 13 s, within a leg; the largest
#: measured (0.5, 1, 1.5, 2, 3) that keeps the low-noise DP's TV of tau_r within x10.
CURRENT_OBSERVER_BANDWIDTH = 2.0
#: Noise densities of heading [deg s^0.5] and yaw rate [deg/s s^0.5] for which the heading and
#: yaw-rate time constants of NAVIGATION_ESTIMATOR hold (medium noise: 0.5 deg, 0.3 deg/s at
#: 20 Hz); see :func:`yaw_time_constants`.
YAW_REFERENCE_DENSITY = {'heading_time': 0.5 * math.sqrt(0.05),
                         'yaw_rate_time': 0.3 * math.sqrt(0.05)}
#: Fly-over (medium, high noise) with a declared current and way-points before the goal: the
#: estimator's heading, yaw-rate and velocity time constants [s] (issue 22: on the 3 / 1 / 2 s
#: of NAVIGATION_ESTIMATOR the estimator trusts the nominal yaw and sway model over the
#: odometry for seconds and turns late at the corners; measured, ros_waypoints at medium noise
#: along a 0.3 m/s current, 40 runs: reached (nav.) 47.5 % -> 62.5 %).
FLY_OVER_CURRENT_TIMES = {'heading_time': 0.3, 'yaw_rate_time': 0.1, 'velocity_time': 0.3}
#: Odometry samples the supervisor's ball test averages.
BALL_WINDOW_SAMPLES = 5
#: Ball margin: this many declared standard deviations of the tested (windowed) position ...
BALL_MARGIN_PER_SIGMA = 3.5
#: ... at most this fraction of eps_i ...
BALL_MARGIN_CAP = 0.6
#: ... and the switch radius at least this many sigma_t.
BALL_MIN_SIGMAS = 1.5


class Tuning(enum.Enum):
    """How a scenario's controller is derived from its declared navigation accuracy."""

    NONE = 'none'              #: as written (the paper's design)
    NAVIGATION = 'navigation'  #: :func:`tune_for_navigation` of the scenario's navigation

    @classmethod
    def parse(cls, value) -> 'Tuning':
        """Parse a tuning name, raising ConfigError naming the value."""
        return parse_choice(cls, value, 'tuning')


def declared_position_sigma(navigation: NavigationConfig) -> float:
    """Return the declared 1-sigma position accuracy per axis [m]: white and drift together."""
    return math.hypot(navigation.position_noise, navigation.position_drift)


def tune_for_navigation(controller: ControllerConfig, mission: Mission,
                        navigation: NavigationConfig, control_period: float,
                        declared_current=None) -> Tuple[ControllerConfig, Mission]:
    """
    Return the controller and mission (ball window, fly-over) chosen for ``navigation``.

    Parameters
    ----------
    controller : ControllerConfig
        The design to start from (its gains other than those listed are kept).
    mission : Mission
        The mission (eps_n sets the settle margin; the ball window and fly-over are set).
    navigation : NavigationConfig
        The declared navigation accuracy and timing.
    control_period : float
        T_c [s] (the odometry period when the rate is 0).
    declared_current : (float, float), optional
        The scenario's declared current (V_north, V_east) [m/s]: with one, the estimator
        predicts in the current the laws use (``estimator.current_model``); in still water
        not (the current observer's estimate is then model error and noise, 0.05-0.1 m/s at
        medium noise, which only adds prediction error), and the current observer's
        bandwidth is :data:`CURRENT_OBSERVER_BANDWIDTH` (in still water as given).

    """
    if not navigation.active:
        return controller, mission
    sigma = declared_position_sigma(navigation)
    eps = mission.final_radius
    settle = min(3.0 * sigma, 0.5 * eps)
    radius = max(min(sigma, 0.4 * (eps - settle)), 1e-6)
    phi = min(max(PHI_PER_SIGMA * sigma, NAVIGATION_PHI[0]), NAVIGATION_PHI[1])
    position_time = min(max(POSITION_TIME_PER_NOISE * navigation.position_noise,
                            POSITION_TIME[0]), POSITION_TIME[1])
    history = max(NAVIGATION_ESTIMATOR.history, 2.0 * navigation.latency)
    period = 1.0 / navigation.rate if navigation.rate > 0 else control_period
    yaw_times = yaw_time_constants(navigation, period)
    tuned = replace(
        controller,
        dp=replace(controller.dp, phi=phi, settle=settle),
        waypoint=replace(controller.waypoint, phi=phi),
        lemma1_radius=radius, lemma1_blend=radius,
        estimator=replace(NAVIGATION_ESTIMATOR, position_time=position_time, history=history,
                          current_model=declared_current is not None,
                          innovation_gate=controller.estimator.innovation_gate,
                          innovation_sigma=innovation_sigma(navigation), **yaw_times))
    if declared_current is not None:
        tuned = replace(tuned, current=replace(tuned.current,
                                               bandwidth=CURRENT_OBSERVER_BANDWIDTH))
    window = (BALL_WINDOW_SAMPLES - 0.5) * period
    eps_i = mission.acceptance_radius
    if BALL_MARGIN_PER_SIGMA * tested_sigma(navigation) <= BALL_MARGIN_CAP * eps_i:
        return tuned, replace(mission, ball_window=window,
                              ball_margin=ball_margin(navigation, eps_i))
    if declared_current is not None and mission.n > 1:   # way-points to fly over (not DP)
        tuned = replace(tuned, estimator=replace(tuned.estimator, **FLY_OVER_CURRENT_TIMES))
    return tuned, replace(mission, ball_window=window, ball_margin=0.0,
                          passing=Passing.FLY_OVER)


def yaw_time_constants(navigation: NavigationConfig, period: float) -> dict:
    """
    Return the estimator's heading and yaw-rate time constants for ``navigation`` [s].

    A Kalman filter's steady correction time constant of a channel is ``sqrt(R / Q)``: at a
    given model error ``Q`` proportional to the channel's noise density ``sigma sqrt(period)``
    (``period`` the odometry period [s]). :data:`NAVIGATION_ESTIMATOR`'s constants are those of
    the densities :data:`YAW_REFERENCE_DENSITY` (medium noise); a more accurate channel is
    trusted in proportion, a less accurate one keeps them (measured to hold there), and none
    goes below one odometry period.
    """
    own = {'heading_time': navigation.heading_noise_deg * math.sqrt(period),
           'yaw_rate_time': navigation.yaw_rate_noise_deg * math.sqrt(period)}
    return {name: max(getattr(NAVIGATION_ESTIMATOR, name)
                      * min(own[name] / YAW_REFERENCE_DENSITY[name], 1.0), period)
            for name in own}


def innovation_sigma(navigation: NavigationConfig) -> tuple:
    """
    Return the declared 1-sigma noise of heading [rad], u, v [m/s], r [rad/s] (at least 1e-4).

    What the estimator's innovation gate expects its innovations to be
    (:mod:`~auv_smc_ros.core.estimation.estimator`).
    """
    values = (math.radians(navigation.heading_noise_deg), navigation.velocity_noise,
              navigation.velocity_noise, math.radians(navigation.yaw_rate_noise_deg))
    return tuple(max(v, 1e-4) for v in values)


def tested_sigma(navigation: NavigationConfig) -> float:
    """Return the declared accuracy per axis of the windowed position the ball test reads [m]."""
    return math.sqrt(navigation.position_drift ** 2
                     + navigation.position_noise ** 2 / BALL_WINDOW_SAMPLES)


def ball_margin(navigation: NavigationConfig, acceptance_radius: float) -> float:
    """
    Return the fly-by ball margin of the declared accuracy [m] (module notes).

    ``min(BALL_MARGIN_PER_SIGMA sigma_t, BALL_MARGIN_CAP eps_i, eps_i - BALL_MIN_SIGMAS
    sigma_t)``, not below 0, ``sigma_t`` = :func:`tested_sigma`.
    """
    sigma_t = tested_sigma(navigation)
    return max(min(BALL_MARGIN_PER_SIGMA * sigma_t, BALL_MARGIN_CAP * acceptance_radius,
                   acceptance_radius - BALL_MIN_SIGMAS * sigma_t), 0.0)


__all__ = ['ball_margin', 'BALL_MARGIN_CAP', 'BALL_MARGIN_PER_SIGMA', 'BALL_MIN_SIGMAS',
           'BALL_WINDOW_SAMPLES', 'CURRENT_OBSERVER_BANDWIDTH', 'declared_position_sigma',
           'FLY_OVER_CURRENT_TIMES', 'innovation_sigma',
           'tested_sigma', 'NAVIGATION_ESTIMATOR', 'NAVIGATION_PHI', 'PHI_PER_SIGMA',
           'POSITION_TIME', 'POSITION_TIME_PER_NOISE', 'tune_for_navigation', 'Tuning',
           'YAW_REFERENCE_DENSITY', 'yaw_time_constants']
