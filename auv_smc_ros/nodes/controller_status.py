"""
What the controller reports on ``/diagnostics``: its level, message and values.

:func:`controller_status` composes one report of a
:class:`~auv_smc_ros.nodes.controller.ControllerNode` (mode, e, beta, S1, S2, the last
command, the fault counters, the command ages and missed deadlines, the limits in force, the
frames); the node publishes it.
"""

from typing import Dict, Tuple

from auv_smc_ros.core.control.smc import ControlMode
from auv_smc_ros.nodes import diagnostics


def controller_status(node, level=diagnostics.OK,
                      message=None) -> Tuple[bytes, str, Dict[str, object]]:
    """
    Return ``(level, message, values)`` of a report of the controller ``node``.

    ``level`` and ``message``: what the caller reports (an error, a clipped command); without
    one, the first of: disabled, odometry rejected, a stale current input, missed deadlines or
    stale odometry, odometry slower than declared; the frames' level when higher. The
    counters reported since the last report are marked as reported.
    """
    out = node.last_output
    mode = ControlMode.HOLD if out is None else ControlMode(int(out.mode))
    if not node.enabled:
        message = message or 'disabled: zero wrench'
    if node.surfacing:
        message = message or 'goal failed: surfacing (zero thrust, zero yaw moment)'
    if level == diagnostics.OK and node.rejected_odometry > node.rejections_reported:
        level = diagnostics.WARN
        message = message or f'odometry rejected: {node.last_rejection}'
    node.rejections_reported = node.rejected_odometry
    if level == diagnostics.OK and node.stale_warning is not None:
        level, message = diagnostics.WARN, message or node.stale_warning
        node.stale_warning = None
    late_message, timing = node.timing.report(node.deadline())
    if level == diagnostics.OK and late_message is not None:
        level, message = diagnostics.WARN, message or late_message
    declared = node.settings.odom_rate
    slow = node.odom_rate_monitor.slower_than(declared)
    if slow is not None and level == diagnostics.OK:
        level = diagnostics.WARN
        message = message or (f'odometry at {slow:.1f} Hz, slower than the declared '
                              f'{declared:g} Hz')
    action = node.failure_action
    values = {'mode': mode.name, 'enabled': node.enabled, 'commands': node.commands,
              'failure_action': '' if action is None else action.value,
              'rejected_odometry': node.rejected_odometry,
              'rejected_plans': node.rejected_plans,
              'nonfinite_commands': node.nonfinite_commands,
              'clipped_surge': node.clipped_surge, 'clipped_yaw': node.clipped_yaw,
              'clipping': bool(node.clipped_surge or node.clipped_yaw),
              'bounded_commands': node.bounded_commands, 'clock_jumps': node.clock_jumps,
              'current_source': node.current_source,
              'rejected_current_inputs': node.rejected_current_inputs,
              'stale_current_inputs': node.stale_current_inputs,
              **timing, 'max_surge_force': float(node.settings.limits.max_surge_force),
              'max_yaw_torque': float(node.settings.limits.max_yaw_torque)}
    rate = node.odom_rate_monitor.rate()
    if rate is not None:
        values['odom_rate_measured'] = float(rate)
    if node.current_used is not None:
        values.update(current_north=float(node.current_used[0]),
                      current_east=float(node.current_used[1]))
    if out is not None:
        values.update(e=float(out.e), beta=float(out.beta), S1=float(out.s1),
                      S2=float(out.s2), tau_u=float(node.last_tau[0]),
                      tau_r=float(node.last_tau[1]))
    if node.sixdof is not None:
        values.update(node.sixdof.values())
    boundary_level, boundary_message, boundary_values = node.boundary.diagnostic()
    values.update(boundary_values)
    if boundary_level > level:
        level, message = boundary_level, boundary_message
    return level, message or mode.name, values
