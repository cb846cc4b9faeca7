"""
Messages <-> the 6-DOF plant's core types (``plant: 6dof``). No control logic here.

Conventions (the 3-DOF ones of :mod:`~auv_smc_ros.nodes.conversions`, with the rest of the
vehicle; NED/FRD in the core, converted to ENU/FLU at the boundary as every message is):

* ``odom`` (nav_msgs/Odometry): position x, y and z (depth, down), the orientation quaternion
  of the z-y-x Euler angles (phi roll, theta pitch, psi yaw), twist linear (u, v, w) and
  angular (p, q, r) in the body frame;
* ``wrench_cmd`` (geometry_msgs/WrenchStamped): force.x = tau_u [N], torque.y = tau_q [N m]
  (the pitch moment: positive nose up in FRD), torque.z = tau_r [N m];
* ``plan`` / ``waypoints`` (nav_msgs/Path): the way-points' positions with z their depth.

A yaw beyond (-pi, pi] comes back wrapped (a quaternion holds no turns).
"""

import math
from typing import Optional, Sequence, Tuple

from auv_smc_ros.nodes.conversions import (BODY_FRAME, NS_PER_S, odometry_fields, points_to_path,
                                           WORLD_FRAME)
from builtin_interfaces.msg import Time
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry, Path
import numpy as np


def euler_to_quaternion(phi: float, theta: float,
                        psi: float) -> Tuple[float, float, float, float]:
    """Return (x, y, z, w) of the z-y-x rotation by yaw psi, pitch theta, roll phi [rad]."""
    cr, sr = math.cos(0.5 * phi), math.sin(0.5 * phi)
    cp, sp = math.cos(0.5 * theta), math.sin(0.5 * theta)
    cy, sy = math.cos(0.5 * psi), math.sin(0.5 * psi)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy)


def quaternion_to_euler(x: float, y: float, z: float,
                        w: float) -> Tuple[float, float, float]:
    """Return the z-y-x Euler angles (phi, theta, psi) [rad] of a unit quaternion."""
    phi = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    theta = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    psi = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return phi, theta, psi


def sixdof_to_odometry(state: Sequence[float], stamp_ns: int, frame_id: str = WORLD_FRAME,
                       child_frame_id: str = BODY_FRAME,
                       out: Optional[Odometry] = None) -> Odometry:
    """Build the ``odom`` message of a 6-DOF state (into ``out`` when given)."""
    x, y, z, phi, theta, psi, u, v, w, p, q, r = (float(s) for s in state)
    msg = Odometry() if out is None else out
    ns = int(stamp_ns)
    msg.header.stamp.sec, msg.header.stamp.nanosec = ns // NS_PER_S, ns % NS_PER_S
    msg.header.frame_id = frame_id
    msg.child_frame_id = child_frame_id
    position = msg.pose.pose.position
    position.x, position.y, position.z = x, y, z
    o = msg.pose.pose.orientation
    o.x, o.y, o.z, o.w = euler_to_quaternion(phi, theta, psi)
    linear, angular = msg.twist.twist.linear, msg.twist.twist.angular
    linear.x, linear.y, linear.z = u, v, w
    angular.x, angular.y, angular.z = p, q, r
    return msg


def odometry_to_sixdof(msg: Odometry) -> np.ndarray:
    """Return the 6-DOF state ``[x, y, z, phi, theta, psi, u, v, w, p, q, r]`` of ``odom``."""
    position, o = msg.pose.pose.position, msg.pose.pose.orientation
    linear, angular = msg.twist.twist.linear, msg.twist.twist.angular
    phi, theta, psi = quaternion_to_euler(o.x, o.y, o.z, o.w)
    return np.array([position.x, position.y, position.z, phi, theta, psi, linear.x, linear.y,
                     linear.z, angular.x, angular.y, angular.z])


def sixdof_odometry_fields(msg: Odometry):
    """Return the numeric fields a 6-DOF node reads (by field name) and the quaternion."""
    fields, quaternion = odometry_fields(msg)
    t = msg.twist.twist
    fields.update({'pose.pose.position.z': msg.pose.pose.position.z,
                   'twist.twist.linear.z': t.linear.z, 'twist.twist.angular.x': t.angular.x,
                   'twist.twist.angular.y': t.angular.y})
    return fields, quaternion


def sixdof_wrench(tau_u: float, tau_q: float, tau_r: float, stamp: Time,
                  frame_id: str = BODY_FRAME,
                  out: Optional[WrenchStamped] = None) -> WrenchStamped:
    """Build a ``wrench_cmd``: force.x tau_u [N], torque.y tau_q, torque.z tau_r [N m]."""
    msg = WrenchStamped() if out is None else out
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.wrench.force.x = float(tau_u)
    msg.wrench.torque.y = float(tau_q)
    msg.wrench.torque.z = float(tau_r)
    return msg


def wrench_to_sixdof_tau(msg: WrenchStamped) -> np.ndarray:
    """Return ``[tau_u, tau_q, tau_r]`` of a ``wrench_cmd``."""
    return np.array([msg.wrench.force.x, msg.wrench.torque.y, msg.wrench.torque.z])


def points3_to_path(points, stamp_ns: int = 0, frame_id: str = WORLD_FRAME) -> Path:
    """Build a nav_msgs/Path of (x, y, z) points (z the depth, down)."""
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    msg = points_to_path(points[:, :2], stamp_ns, frame_id)
    for pose, z in zip(msg.poses, points[:, 2]):
        pose.pose.position.z = float(z)
    return msg


def path_to_points3(msg: Path) -> np.ndarray:
    """Return the (n, 3) array of the (x, y, z) positions of a nav_msgs/Path."""
    return np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z]
                     for p in msg.poses], dtype=float).reshape(-1, 3)


__all__ = ['euler_to_quaternion', 'odometry_to_sixdof', 'path_to_points3', 'points3_to_path',
           'quaternion_to_euler', 'sixdof_odometry_fields', 'sixdof_to_odometry',
           'sixdof_wrench', 'wrench_to_sixdof_tau']
