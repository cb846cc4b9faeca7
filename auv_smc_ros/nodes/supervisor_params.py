"""
The supervisor's parameters and their validation: the mission, its balls, miss rule and envelope.

:data:`SPECS` declares every parameter (default, description, range);
:class:`SupervisorSettings` turns a set of values into the validated settings the node runs
with, or raises ValueError naming the parameter and the value (the node then refuses the
change and keeps the settings in force).
"""

import math
from typing import Any, Dict

from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.guidance.failure import FailureAction
from auv_smc_ros.core.guidance.feasibility import Envelope, InfeasiblePolicy
from auv_smc_ros.core.guidance.resume import ResumeMode
from auv_smc_ros.core.guidance.waypoints import check_passing, Mission, MissRule, Passing
from auv_smc_ros.core.model.currents import declared_current
from auv_smc_ros.nodes.boundary import frame_specs, frames_from_values
from auv_smc_ros.nodes.geo_goals import datum_from_values, DATUM_SPECS
from auv_smc_ros.nodes.goal_frames import check_map_to_odom
from auv_smc_ros.nodes.params import ParamSpec
from auv_smc_ros.nodes.sixdof_params import depth_settings, sixdof_specs
import numpy as np


class SupervisorSettings:
    """Validated supervisor parameters."""

    def __init__(self, values: Dict[str, Any]) -> None:
        flat = [float(v) for v in values['waypoints']]
        if len(flat) % 2:
            raise ValueError(f'waypoints must hold x1, y1, x2, y2, ... (an even count), got '
                             f'{len(flat)} values')
        self.acceptance_radius = float(values['acceptance_radius'])
        self.final_radius = float(values['final_radius'])
        for name in ('acceptance_radius', 'final_radius'):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0:
                raise ValueError(f'{name} must be a finite number > 0, got {value!r}')
        self.rule = MissRule(bool(values['capture_line']), float(values['slip_radius']),
                             float(values['recede_margin']),
                             int(values['max_failed_approaches']))
        self.ball_window = float(values['ball_window'])
        if not math.isfinite(self.ball_window) or self.ball_window < 0:
            raise ValueError(f'ball_window must be a finite number >= 0, got '
                             f'{values["ball_window"]!r}')
        self.ball_margin = float(values['ball_margin'])
        if not math.isfinite(self.ball_margin) or not \
                0.0 <= self.ball_margin < self.acceptance_radius:
            raise ValueError(f'ball_margin must be a finite number in [0, acceptance_radius '
                             f'{self.acceptance_radius:g}), got {values["ball_margin"]!r}')
        try:
            self.passing = Passing.parse(values['passing'])
            check_passing(self.passing, self.ball_margin)
        except ConfigError as err:
            raise ValueError(str(err).replace('mission.', '')) from None
        self.on_failure = FailureAction.parse(values['on_failure'], 'on_failure')
        self.waypoints = np.array(flat, dtype=float).reshape(-1, 2)
        if self.waypoints.size:
            Mission(self.waypoints, self.acceptance_radius, self.final_radius, self.rule,
                    self.ball_window, self.ball_margin, self.passing)
        self.max_stamp_jump = float(values['max_stamp_jump'])
        if not math.isfinite(self.max_stamp_jump) or self.max_stamp_jump <= 0:
            raise ValueError(f'max_stamp_jump must be a finite number > 0, got '
                             f'{self.max_stamp_jump!r}')
        self.frames = frames_from_values(values)
        self.frame_id = self.frames.world
        self.map_to_odom = check_map_to_odom(values['map_to_odom']) \
            if values['publish_map_to_odom'] else None
        if self.frames.enu:   # the parameter is in the node's convention, the core in NED
            self.waypoints = self.waypoints[:, ::-1].copy()
        self.publish_every_update = bool(values['publish_every_update'])
        self.resume = ResumeMode.parse(values['resume'])
        self.diagnostics_period = float(values['diagnostics_period'])
        if not self.diagnostics_period > 0:
            raise ValueError(f'diagnostics_period must be > 0, got {self.diagnostics_period!r}')
        self.infeasible = InfeasiblePolicy.parse(values['infeasible'])
        max_speed = float(values['envelope.max_speed'])
        self.envelope = Envelope(
            float(values['envelope.transit_speed']), float(values['envelope.turning_radius']),
            float(values['envelope.final_speed']),
            float(values['envelope.final_turning_radius']),
            float(values['envelope.stopping_distance']),
            math.inf if max_speed == 0.0 else max_speed, 'envelope parameters',
            float(values['envelope.advance']), float(values['envelope.transfer']),
            float(values['envelope.final_advance']), float(values['envelope.final_transfer']))
        self.declared_current = declared_current(values['declared_current'])
        self.datum = datum_from_values(values)   # None: no geodetic goals (geo_goals.py)
        # plant 6dof: the way-points' depths, the depth envelope, the glide, the station.
        self.depth = depth_settings(values)
        self.waypoint_depths = np.array([float(v) for v in values['waypoint_depths']])
        if self.waypoint_depths.size and self.waypoint_depths.size != len(self.waypoints):
            raise ValueError(f'waypoint_depths must hold one depth per way-point '
                             f'({len(self.waypoints)}), got {self.waypoint_depths.size} values')
        if self.depth is not None and self.waypoints.size and not self.waypoint_depths.size:
            self.waypoint_depths = np.full(len(self.waypoints), self.depth.planar_depth)


SPECS = [
    ParamSpec('waypoints', [], 'mission way-points x1, y1, x2, y2, ... in frame_id [m]; '
              'setting it starts that mission'),
    ParamSpec('acceptance_radius', 1.0, 'eps_i of the intermediate way-point balls [m]',
              0.0, 1e6),
    ParamSpec('final_radius', 0.5, 'eps_n of the final way-point [m]', 0.0, 1e6),
    ParamSpec('ball_window', 0.0, 'the ball test reads the mean position of the odometry of the '
              'last ball_window seconds [s]; 0: the latest sample (the paper)', 0.0, 3600.0),
    ParamSpec('ball_margin', 0.0, 'switch from an intermediate way-point within '
              'acceptance_radius - ball_margin [m] (the declared navigation accuracy: the true '
              'position inside eps_i when sigma advances); 0: within eps_i (the paper)',
              0.0, 1e6),
    ParamSpec('passing', 'fly_by', 'how intermediate way-points are passed: fly_by (sigma '
              'advances in the ball, the paper) or fly_over (through the ball to an aim point '
              'beyond the way-point, then the first pose of the plan; sigma advances at the '
              'line through the way-point normal to the course: on a navigation solution)'),
    ParamSpec('capture_line', True, 'give up an intermediate way-point once the vehicle has '
              'crossed the line through it normal to the leg (missed way-point)'),
    ParamSpec('slip_radius', 0.0, 'give up an intermediate way-point once the vehicle has '
              'been this close and moves away again by recede_margin [m]; 0: off', 0.0, 1e6),
    ParamSpec('recede_margin', 1.0, 'growth of the distance after a closest approach that '
              'counts as moving away [m] (slip rule, failed approaches)',
              1e-6, 1e6),
    ParamSpec('max_failed_approaches', 3, 'consecutive failed approaches of the current '
              'way-point after which the goal is declared failed and the vehicle holds (empty '
              'plan); 0: never',
              0, 1000000),
    ParamSpec('on_failure', FailureAction.HOLD.value, 'what a goal declared failed does: hold '
              '(the empty plan: the controller holds a zero wrench) or surface (no thrust, the '
              'stern planes set to rise; on a 3-DOF vehicle the same zero wrench); told to the '
              'controller on failure_action. Applies to missions started after it is set'),
    ParamSpec('publish_every_update', False, 'publish plan on every odometry (lockstep), not '
              'only when it changes'),
    ParamSpec('diagnostics_period', 1.0, 'period of /diagnostics [s, node clock]', 0.0, 3600.0),
    ParamSpec('resume', ResumeMode.FIRST.value, 'with a waypoints parameter and no plan on '
              'offer at start-up: first (from p_1) or nearest_leg (towards the end of the leg '
              'nearest to the vehicle: for a supervisor respawned after a crash)'),
    ParamSpec('max_stamp_jump', 5.0, 'odometry stamped more than this ahead of the last '
              'accepted one is rejected [s]', 0.0, 1e9),
    ParamSpec('infeasible', InfeasiblePolicy.REFUSE.value, 'a goal whose balls the vehicle '
              'cannot enter (the envelope.* parameters): refuse (keep the mission in progress), '
              'warn (fly it) or adapt (enlarge the balls)'),
    ParamSpec('envelope.transit_speed', 0.5, 'commanded speed on the legs [m/s]', 0.0, 100.0),
    ParamSpec('envelope.turning_radius', 0.0, 'turning radius at the transit speed [m] (of a '
              'turning trial: tactical diameter - transfer); 0 (and every envelope value 0): no '
              'feasibility check', 0.0, 1e6),
    ParamSpec('envelope.advance', 0.0, 'turning trial at the transit speed: forward distance '
              'run by 90 deg of heading change [m]; 0: an instantaneous turn (= the radius)',
              0.0, 1e6),
    ParamSpec('envelope.transfer', 0.0, 'turning trial at the transit speed: lateral distance '
              'at 90 deg [m]; 0: = the radius', 0.0, 1e6),
    ParamSpec('envelope.final_speed', 0.5, 'speed on the last leg (DP law) [m/s]', 0.0, 100.0),
    ParamSpec('envelope.final_turning_radius', 0.0, 'turning radius at the final speed [m]',
              0.0, 1e6),
    ParamSpec('envelope.final_advance', 0.0, 'turning trial at the final speed: advance [m]; '
              '0: = the radius', 0.0, 1e6),
    ParamSpec('envelope.final_transfer', 0.0, 'turning trial at the final speed: transfer [m]; '
              '0: = the radius', 0.0, 1e6),
    ParamSpec('envelope.stopping_distance', 0.0, 'distance to stop from the final speed [m]',
              0.0, 1e6),
    ParamSpec('envelope.max_speed', 0.0, 'top speed through the water [m/s]; 0: no limit',
              0.0, 100.0),
    ParamSpec('declared_current', [], 'the current the feasibility check assumes: [] or '
              '[speed, direction_deg] (towards, from north)'),
    ParamSpec('map_frame', 'map', 'the global frame above odom (REP-105), with frame_prefix; '
              'a leading "/" takes the name without the prefix (a map the fleet shares)',
              read_only=True),
    ParamSpec('map_to_odom', [0.0, 0.0, 0.0], 'the map_frame -> odom transform [x m, y m, yaw '
              'rad] (REP-105 ENU: east, north, anticlockwise from east): goals in map_frame '
              'are transformed with it, and it is published on /tf_static when no other node '
              'gives odom a parent within 1 s of start-up', read_only=True),
    ParamSpec('publish_map_to_odom', True, 'use and publish map_to_odom; false: map -> odom '
              'only from TF (a localisation node)', read_only=True),
    ParamSpec('waypoint_depths', [], 'plant 6dof: the depth of each way-point of waypoints '
              '[m, positive down, in either frame convention]; []: depth.planar_depth for '
              'all'),
] + DATUM_SPECS + frame_specs('world frame of odom, plan and markers; goals in other frames '
                              'are transformed into it (TF)', 'expected child_frame_id of odom') \
    + sixdof_specs()
