"""
What a failed goal does: hold, or surface (a mission's ``on_failure``).

The supervisor declares the goal failed after ``max_failed_approaches`` consecutive failed
approaches of the current way-point (:mod:`~auv_smc_ros.core.guidance.waypoints`); the plan is
then empty. :class:`FailureAction` says what the vehicle does from there:

* ``hold`` (the default, as before): the controller's zero wrench for an empty plan
  (:func:`~auv_smc_ros.core.control.command.hold_output`: tau_u = tau_r = 0; with the REMUS
  actuators the allocator's 0 rpm and a neutral rudder). On the 6-DOF plant the diving law
  goes on holding the failed leg's depth reference with tau_q (or the stern planes, whose
  allocation adds the thrust for their drag) while the vehicle slows; below its authority
  speed it holds the pitch level and the buoyant vehicle rises.
* ``surface``: no thrust and the stern planes set to rise. On the 3-DOF plant that is the same
  command as ``hold`` (zero thrust, zero yaw moment: the 3-DOF allocator's 0 rpm and neutral
  rudder for a zero wrench); on the 6-DOF plant the diving law is off: ideal actuators get
  ``(tau_u, tau_q, tau_r) = 0`` (no pitch moment: an ideal actuator has no planes to set), the
  REMUS actuators the propeller stopped, the rudder neutral and the stern planes at their limit
  nose up (:func:`~auv_smc_ros.core.model.sixdof_allocation.surface_allocation`), so the
  vehicle's remaining way pitches it up and its buoyancy (B - W = 3.34 N) takes it to the
  surface.

The supervisor node takes it as its ``on_failure`` parameter and tells the controller on
``failure_action`` (docs/interfaces.md); a scenario as ``mission.on_failure``.
"""

import enum

from auv_smc_ros.core.errors import parse_choice


class FailureAction(enum.Enum):
    """What the vehicle does once its goal has failed (module docstring)."""

    HOLD = 'hold'         #: the empty plan's zero wrench (the diving law on, in 6 DOF)
    SURFACE = 'surface'   #: no thrust, the stern planes to rise

    @classmethod
    def parse(cls, value, where: str = 'mission.on_failure') -> 'FailureAction':
        """Parse an action name, raising ConfigError naming the field and the value."""
        return parse_choice(cls, value, where)


def surfacing(action: FailureAction, failed: bool) -> bool:
    """Tell whether a vehicle surfaces now: its goal has failed and the action is surface."""
    return bool(failed) and action is FailureAction.SURFACE


__all__ = ['FailureAction', 'surfacing']
