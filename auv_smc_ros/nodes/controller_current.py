"""
The controller node's current input: an external current taken from ``current_input``.

:func:`take_current_input` checks a geometry_msgs/TwistStamped in the earth frame (twist.linear.x
north, .y east [m/s]) with :func:`~auv_smc_ros.core.model.currents.check_earth_vector` (finite,
horizontal, within ``current.max_speed``, in the controller's frame) and an irrotational twist,
and keeps it with its arrival time on the node clock; a refused one is logged naming the field
and the value, counted, and the last good current stays.
"""

from auv_smc_ros.core.model.currents import check_earth_vector


def take_current_input(node, msg) -> None:
    """Take an external current (earth frame) on ``node``; refuse a bad one (module docstring)."""
    linear, angular = msg.twist.linear, msg.twist.angular
    settings = node.settings
    v_north, v_east, v_down = node.boundary.vector_in(linear.x, linear.y, linear.z)
    reason = check_earth_vector(v_north, v_east, v_down, msg.header.frame_id,
                                settings.frame_id, where='twist.linear',
                                max_speed=settings.config.current.max_speed)
    if reason is None and (angular.x, angular.y, angular.z) != (0.0, 0.0, 0.0):
        reason = (f'twist.angular is {[angular.x, angular.y, angular.z]!r}: a current is '
                  'irrotational (angular must be 0)')
    if reason is not None:
        node.rejected_current_inputs += 1
        node._log.error('current_input', f'current_input refused: {reason}; keeping the '
                        'last good current')
        return
    node.current_input = (float(v_north), float(v_east), node.get_clock().now())
    if node._stale_reported:
        node._stale_reported = False
        node.get_logger().info('current_input: using the current given on the topic')


__all__ = ['take_current_input']
