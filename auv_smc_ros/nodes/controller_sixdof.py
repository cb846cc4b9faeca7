"""
The controller node's 6-DOF path (``plant: 6dof``): the diving law's tau_q beside tau_u, tau_r.

Thin: the command of an instant is :class:`~auv_smc_ros.core.control.sixdof_command.SixDofLaws`'
(the offline loop's own, so that lockstep equals :func:`~auv_smc_ros.core.simulation.
sixdof_loop.simulate_sixdof`), on the 6-DOF odometry (:mod:`~auv_smc_ros.nodes.
sixdof_conversions`), the plan's way-points with their depths (pose z, NED down) and the leg
of :class:`~auv_smc_ros.core.control.sixdof_command.LegTracker` (the leg's start: the way-point
before the plan's first, or the vehicle's position when a new mission's plan arrives). The
diving law's model takes the current only when it is a given input (``current_input``), as
offline. This module also keeps the figures the node reports on ``/diagnostics``: the depth
error, the largest |pitch| and |roll| seen, how often the pitch moment was at the diving law's
``max_moment`` (the stern planes' demand saturated; the allocator reports the planes' own
clipping), and :func:`attitude_rejection` refuses an absurd roll or pitch in odometry.
"""

import math
from typing import Dict, Optional

from auv_smc_ros.core.bounds import MAX_PITCH, MAX_ROLL
from auv_smc_ros.core.control.command import Command
from auv_smc_ros.core.control.sixdof_command import LegTracker, SixDofLaws
from auv_smc_ros.core.validation import Rejection
from auv_smc_ros.nodes.sixdof_conversions import quaternion_to_euler
import numpy as np


def attitude_rejection(msg) -> Optional[Rejection]:
    """Return the Rejection of an odometry roll beyond 90 deg or pitch beyond 80 deg, or None."""
    o = msg.pose.pose.orientation
    phi, theta, _ = quaternion_to_euler(o.x, o.y, o.z, o.w)
    for name, value, bound in (('roll', phi, MAX_ROLL), ('pitch', theta, MAX_PITCH)):
        if abs(value) > bound:
            return Rejection(f'pose.pose.orientation ({name})', value,
                             f'pose.pose.orientation: {name} {math.degrees(value):.6g} deg, '
                             f'beyond the bound +-{math.degrees(bound):g} deg')
    return None


class SixDofControl:
    """The 6-DOF laws of a controller node and what it reports of them (module docstring)."""

    def __init__(self, settings) -> None:
        self.legs = LegTracker()
        self.laws = self._laws(settings)
        self.tau_q = 0.0
        self.last = None          # the last SixDofCommand
        self.max_pitch = self.max_roll = 0.0
        self.commands = self.moment_saturated = 0
        self.depth_error_squares = 0.0

    @staticmethod
    def _laws(settings) -> SixDofLaws:
        depth = settings.depth
        return SixDofLaws(settings.config, depth.diving_gains, depth.vehicle, depth.glide,
                          depth.station, settings.final_radius, settings.limits,
                          depth.initial_depth or 0.0)

    def reconfigure(self, settings) -> None:
        """Take new settings (gains, limits), keeping the loiter state of the mission."""
        old, self.laws = self.laws, self._laws(settings)
        self.laws.loitering, self.laws.depth_reference = old.loitering, old.depth_reference
        self.laws.arc, self.laws.arc_start, self.laws.last_xy = old.arc, old.arc_start, \
            old.last_xy

    def hold(self) -> None:
        """Hold a zero pitch moment (the controller is disabled, timed out or has no state)."""
        self.tau_q = 0.0

    def command(self, t: float, state: np.ndarray, plan: np.ndarray, plan_depths: np.ndarray,
                current, given: bool, baseline) -> Optional[Command]:
        """
        Return the horizontal Command at ``t`` (tau_q in :attr:`tau_q`); None: no leg yet.

        ``given``: ``current`` is a current input (the diving law's model takes it).
        """
        plan3 = np.column_stack((plan, plan_depths)) if len(plan) else np.empty((0, 3))
        if self.legs.update(plan3, state[:3]):
            self.laws.new_mission(float(state[2]))
        if self.legs.leg is None:
            self.tau_q = 0.0
            return None
        step = self.laws.command(t, state, plan, plan_depths, self.legs.leg, current,
                                 current if given else None, baseline)
        self.last, self.tau_q = step, float(step.tau[1])
        self.commands += 1
        self.moment_saturated += abs(self.tau_q) >= self.laws.diving.max_moment
        error = float(step.dive.depth_error)
        self.depth_error_squares += error * error if math.isfinite(error) else 0.0
        self.max_roll = max(self.max_roll, abs(float(state[3])))
        self.max_pitch = max(self.max_pitch, abs(float(state[4])))
        return step.command

    def values(self) -> Dict[str, object]:
        """Return the figures for ``/diagnostics`` (degrees for the angles)."""
        values: Dict[str, object] = {
            'plant': '6dof', 'tau_q': self.tau_q,
            'max_abs_pitch_deg': math.degrees(self.max_pitch),
            'max_abs_roll_deg': math.degrees(self.max_roll),
            'pitch_moment_saturated_fraction': self.moment_saturated / max(self.commands, 1),
            'depth_error_rms': math.sqrt(self.depth_error_squares / max(self.commands, 1))}
        step = self.last
        if step is not None:
            values.update(depth_error=float(step.dive.depth_error),
                          depth_reference=float(step.reference.depth),
                          depth_target=float(step.reference.target),
                          pitch_reference_deg=math.degrees(float(step.dive.pitch_reference)),
                          diving_mode=int(step.dive.mode), loitering=bool(step.loitering))
        return values


__all__ = ['attitude_rejection', 'SixDofControl']
