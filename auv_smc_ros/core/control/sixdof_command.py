"""
The command of one control instant on the 6-DOF plant: the horizontal laws, then the diving law.

One source for the offline loop (:func:`~auv_smc_ros.core.simulation.sixdof_loop.
simulate_sixdof`) and the controller node with ``plant: 6dof``
(:mod:`~auv_smc_ros.nodes.controller_sixdof`), so that a lockstep run through the nodes equals
the offline one, as :func:`~auv_smc_ros.core.control.command.command_for_plan` is for the 3-DOF
plant. At an instant, given the 6-DOF state, the remaining way-points with their depths (the
``plan``, current first), the current leg ``(a, b)`` (``(x, y, z)`` of its start and end) and
the current (the observer's estimate or the current input; ``given`` the input only):

1. the paper's horizontal laws (:func:`~auv_smc_ros.core.control.command.control_for_plan`,
   unchanged) on the horizontal state of :func:`~auv_smc_ros.core.model.sixdof.horizontal_state`,
   or, while the goal is held by loitering (:class:`~auv_smc_ros.core.guidance.station.Station`),
   the way-point law at the loiter speed towards the aim point of
   :func:`~auv_smc_ros.core.guidance.station.loiter_aim`; with ``loiter`` the DP approach keeps
   at least the loiter speed (its ``steerage_speed`` raised to it);
2. the non-finite guard and the limits of :func:`~auv_smc_ros.core.control.command.limit_command`
   (the actuator limits and the default bound of the nominal 3-DOF vehicle);
3. the depth reference: the leg's glide path
   (:func:`~auv_smc_ros.core.guidance.depth.leg_reference`), or while loitering the final leg's
   glide continued along the arc flown on the circle
   (:func:`~auv_smc_ros.core.guidance.depth.glide_reference` of the leg's along-track distance
   where the loiter began plus the arc: depth, slope and curvature continuous), then a hold;
4. the diving law (:func:`~auv_smc_ros.core.control.diving.diving_law`) with the limited
   tau_u, tau_r and ``given`` (still water without an input).

The loiter state (loitering, the arc flown, the last reference depth) lives in
:class:`SixDofLaws`; :meth:`SixDofLaws.new_mission` resets it. :class:`LegTracker` finds the
current leg from the sequence of plans (the controller node sees plans, not sigma).
"""

from dataclasses import replace
import math
from typing import NamedTuple, Optional, Sequence, Tuple

from auv_smc_ros.core.bounds import command_bound
from auv_smc_ros.core.control.command import (ActuatorLimits, Command, control_for_plan,
                                              limit_command)
from auv_smc_ros.core.control.config import ControllerConfig
from auv_smc_ros.core.control.diving import diving_law, DivingGains, DivingOutput
from auv_smc_ros.core.control.smc import ControlOutput, waypoint_control
from auv_smc_ros.core.guidance.depth import (along_track, DepthReference, glide_reference,
                                             GlidePath, leg_reference)
from auv_smc_ros.core.guidance.station import loiter_aim, Station
from auv_smc_ros.core.guidance.waypoints import BALL_TOLERANCE
from auv_smc_ros.core.model import sixdof_scalar as scalar
from auv_smc_ros.core.model.sixdof import horizontal_state
from auv_smc_ros.core.model.sixdof_vehicle import SixDofVehicle
import numpy as np

Point3 = Tuple[float, float, float]


class SixDofCommand(NamedTuple):
    """The command of one instant on the 6-DOF plant and its terms."""

    tau: np.ndarray            #: (3,) tau_u [N], tau_q [N m], tau_r [N m]
    command: Command           #: the limited horizontal command (clipping and guard flags)
    output: ControlOutput      #: the horizontal law's output (e, beta, S1, S2, mode)
    dive: DivingOutput         #: the diving law's output
    reference: DepthReference  #: the depth reference the diving law tracked
    loitering: bool            #: the goal is held by loitering


def velocity_ne(state: Sequence[float]) -> Tuple[float, float]:
    """Return the ground velocity (north, east) [m/s] of a 6-DOF state (a tuple of 12)."""
    rot = scalar.rotation(state[3], state[4], state[5])
    u, v, w = state[6], state[7], state[8]
    return rot[0] * u + rot[1] * v + rot[2] * w, rot[3] * u + rot[4] * v + rot[5] * w


class SixDofLaws:
    """
    The horizontal laws, the loiter and the diving law of one vehicle (module docstring).

    Parameters
    ----------
    controller : ControllerConfig
        The horizontal laws' gains and nominal 3-DOF model.
    diving : DivingGains
        The diving law's gains and limits.
    nominal : SixDofVehicle
        The 6-DOF model the diving law cancels.
    glide : GlidePath
        The glide path of a leg that changes depth.
    station : Station
        How the goal is held (stop, or loiter at its depth).
    final_radius : float
        eps_n [m] of the mission.
    limits : ActuatorLimits, optional
        The horizontal commands' limits (default none).
    start_depth : float
        The reference depth before the first instant [m] (the start's).

    """

    def __init__(self, controller: ControllerConfig, diving: DivingGains,
                 nominal: SixDofVehicle, glide: GlidePath, station: Station,
                 final_radius: float, limits: Optional[ActuatorLimits] = None,
                 start_depth: float = 0.0) -> None:
        self.controller, self.diving, self.nominal = controller, diving, nominal
        self.glide, self.station, self.final_radius = glide, station, float(final_radius)
        self.limits = ActuatorLimits() if limits is None else limits
        self.bound = command_bound(controller.vehicle)
        self.loiter_laws = replace(controller, waypoint=replace(controller.waypoint,
                                                                u_d=station.speed))
        self.final_laws = controller if not station.loiters else replace(controller, dp=replace(
            controller.dp, steerage_speed=max(controller.dp.steerage_speed, station.speed)))
        self.new_mission(start_depth)

    def new_mission(self, start_depth: float) -> None:
        """Forget the loiter of the previous mission; the reference depth is ``start_depth``."""
        self.loitering = False
        self.depth_reference = float(start_depth)   # the last reference depth [m]
        self.arc, self.arc_start, self.last_xy = 0.0, 0.0, None

    def _horizontal(self, t: float, h: np.ndarray, plan: np.ndarray, current,
                    baseline) -> ControlOutput:
        """Return the horizontal laws' output: the plan's law, or the loiter's."""
        station = self.station
        if station.loiters and plan.shape[0] == 1 and not self.loitering:
            goal = plan[0]
            reach = self.final_radius + BALL_TOLERANCE
            self.loitering = math.hypot(h[0] - goal[0], h[1] - goal[1]) <= reach
        if self.loitering and plan.shape[0] == 1:
            aim = np.array(loiter_aim(h[:2], h[2], plan[0], station))
            return waypoint_control(h, aim, self.loiter_laws, current)
        laws = self.final_laws if plan.shape[0] == 1 else self.controller
        return control_for_plan(h, plan, self.final_radius, laws, current, baseline, t)

    def _loiter_reference(self, state: tuple, goal_depth: float,
                          leg: Tuple[Point3, Point3]) -> DepthReference:
        """Return the loiter's depth reference: the final leg's glide along the arc, then z_n."""
        if self.last_xy is None:   # the loiter begins where the final leg's glide is
            a, b = leg
            self.arc_start, self.arc = a[2], max(along_track(state[:2], a, b), 0.0)
        else:
            self.arc += math.hypot(state[0] - self.last_xy[0], state[1] - self.last_xy[1])
        self.last_xy = (state[0], state[1])
        return glide_reference(self.arc, self.arc_start, goal_depth,
                               math.hypot(*velocity_ne(state)), self.glide)

    def command(self, t: float, x: np.ndarray, plan: np.ndarray, plan_depths: Sequence[float],
                leg: Tuple[Point3, Point3], current=None, given=None,
                baseline=None) -> SixDofCommand:
        """
        Return the command at ``t`` for the 6-DOF state ``x`` (module docstring).

        Parameters
        ----------
        t : float
            The instant [s] (of the measurement).
        x : array_like, shape (12,)
            The 6-DOF state ``[x, y, z, phi, theta, psi, u, v, w, p, q, r]``.
        plan : array_like, shape (m, 2)
            The remaining way-points, current first (empty: a zero horizontal wrench).
        plan_depths : sequence of float
            Their depths [m] (NED, down).
        leg : ((x, y, z), (x, y, z))
            The current leg's start and end (its end the current way-point).
        current : (V_north, V_east), optional
            The current the horizontal laws use [m/s].
        given : (V_north, V_east), optional
            The current the diving law's model uses (a current input; None: still water).
        baseline : IlosTracker, optional
            The ILOS tracker of ``controller_type: ilos``.

        """
        x = np.asarray(x, dtype=float)
        plan = np.asarray(plan, dtype=float).reshape(-1, 2)
        h = horizontal_state(x)
        with np.errstate(all='ignore'):
            out = self._horizontal(t, h, plan, current, baseline)
        command = limit_command(out.tau_u, out.tau_r, self.limits, out, self.bound)
        tau_u, tau_r = float(command.tau_u), float(command.tau_r)
        state = tuple(x.tolist())
        loitering = self.loitering and plan.shape[0] == 1
        if loitering:
            reference = self._loiter_reference(state, float(plan_depths[0]), leg)
        else:
            a, b = leg
            reference = leg_reference(state[:2], velocity_ne(state), a, b, self.glide)
        self.depth_reference = reference.depth
        dive = diving_law(state, reference, tau_u, tau_r, self.nominal, self.diving,
                          None if given is None else (float(given[0]), float(given[1])))
        return SixDofCommand(np.array((tau_u, dive.tau_q, tau_r)), command, out, dive,
                             reference, self.loitering)


class LegTracker:
    """
    The current leg of a mission from the plans the supervisor sends (the controller node's).

    A plan that is the tail of the previous one (sigma advanced, or way-points missed) starts
    its leg at the way-point before its first in the previous plan; a plan whose first pose
    alone changed (``passing: fly_over``'s aim point beyond the way-point) keeps the leg; any
    other non-empty plan is
    a new mission, whose first leg starts at the vehicle's position and depth when it arrives
    (offline: the start). An empty plan (no mission, a failed goal) keeps the last leg.
    """

    def __init__(self) -> None:
        self.plan = np.empty((0, 3))
        self.leg: Optional[Tuple[Point3, Point3]] = None

    def update(self, plan: np.ndarray, position: Sequence[float]) -> bool:
        """Take the plan ``(m, 3)`` in force at ``position`` (x, y, z); True: a new mission."""
        plan = np.asarray(plan, dtype=float).reshape(-1, 3)
        previous = self.plan
        if plan.shape == previous.shape and (np.array_equal(plan, previous) or (
                plan.shape[0] > 1 and np.array_equal(plan[1:], previous[1:]))):
            return False      # the same plan, or its first pose a fly-over's aim point
        self.plan = plan.copy()
        if plan.shape[0] == 0:
            return False
        end = tuple(float(v) for v in plan[0])
        m, n = plan.shape[0], previous.shape[0]
        if 0 < m < n and np.array_equal(previous[n - m:], plan):
            self.leg = (tuple(float(v) for v in previous[n - m - 1]), end)
            return False
        self.leg = ((float(position[0]), float(position[1]), float(position[2])), end)
        return True


def replay_references(laws: SixDofLaws, t: Sequence[float], states: np.ndarray,
                      plans: Sequence[np.ndarray], baseline=None) -> np.ndarray:
    """
    Return the depth references of a recorded run: the laws replayed on its states and plans.

    Row k: z_ref [m], the leg's end depth [m], theta_d [rad], the diving mode and the loiter
    flag at ``t[k]`` for the state ``states[k]`` (12) and the plan in force ``plans[k]``
    ((m, 3), depths as z), the leg found by :class:`LegTracker`; NaN before the first leg.
    The references do not depend on the current, so they are the run's (to rounding).
    """
    legs = LegTracker()
    out = np.full((len(t), 5), np.nan)
    for k, (when, x, plan) in enumerate(zip(t, states, plans)):
        if legs.update(plan, x[:3]):
            laws.new_mission(float(x[2]))
        if legs.leg is None:
            continue
        with np.errstate(all='ignore'):
            step = laws.command(float(when), x, plan[:, :2], plan[:, 2], legs.leg, None, None,
                                baseline)
        out[k] = (step.reference.depth, step.reference.target, step.dive.pitch_reference,
                  step.dive.mode, step.loitering)
    return out


__all__ = ['LegTracker', 'replay_references', 'SixDofCommand', 'SixDofLaws', 'velocity_ne']
