"""
Frame conventions at the nodes' boundary: NED/FRD (the paper's) or ENU/FLU (REP-105), checked.

The core works in the paper's frames: the earth-fixed {n} is North-East-Down and the body {b}
Forward-Starboard-Down (REP-103's suffix convention: ``odom_ned`` / ``base_link_frd``; this
package's default body frame keeps the name ``base_link_fsd`` of the REP-156 draft). Most ROS
stacks (robot_localization, Nav2, RViz defaults) speak REP-105: ``odom`` East-North-Up and
``base_link`` Forward-Left-Up. A node with ``frame_convention: enu`` converts every message it
receives from ENU/FLU to NED/FRD before the core sees it, and every message it sends back, so the
same vehicle flies the same trajectory in either convention (to rounding):

=============================  ==========================  ==========================
quantity                       NED / FRD (core)            ENU / FLU (REP-105)
=============================  ==========================  ==========================
position x, y, z               north, east, down           east, north, up
yaw psi                        from north, clockwise       pi/2 - psi (from east, ccw)
body velocity u, v, w          forward, starboard, down    u, -v, -w
body rates p, q, r             about forward, stbd, down   p, -q, -r
wrench force x / torque z      tau_u / tau_r               tau_u / -tau_r
=============================  ==========================  ==========================

The map is its own inverse: ``x_enu = y_ned, y_enu = x_ned, z_enu = -z_ned``; for rotations the
same change of axes is applied on both sides (world and body), ``R_enu = T R_ned B`` with ``T``
swapping x and y and negating z, ``B = diag(1, -1, -1)``.

:class:`FrameGate` compares the frame ids a node receives with its own and refuses what does
not match, with the reason (counted for ``/diagnostics``); an empty frame id is taken as the
node's own (many publishers leave it empty), once with a warning.
"""

import copy
from dataclasses import dataclass
import enum
import math
from typing import Dict, Optional

from auv_smc_ros.core.errors import parse_choice

#: World and body frame ids of each convention.
NED_WORLD, NED_BODY = 'odom_ned', 'base_link_fsd'
ENU_WORLD, ENU_BODY = 'odom', 'base_link'


class FrameConvention(enum.Enum):
    """The axes a node's messages use (the core always uses NED/FRD)."""

    NED = 'ned'   #: x north, y east, z down; body forward, starboard, down (the paper's)
    ENU = 'enu'   #: x east, y north, z up; body forward, left, up (REP-105)

    @classmethod
    def parse(cls, value, where: str = 'frame_convention') -> 'FrameConvention':
        """Return the convention named ``value`` (``ned`` or ``enu``), or raise ConfigError."""
        return parse_choice(cls, value, where)


@dataclass(frozen=True)
class Frames:
    """A node's convention and its world and body frame ids."""

    convention: FrameConvention = FrameConvention.NED
    world: str = NED_WORLD
    body: str = NED_BODY

    @property
    def enu(self) -> bool:
        """Tell whether messages are ENU/FLU (and need converting for the core)."""
        return self.convention is FrameConvention.ENU


def frames_for(convention, world: str = '', body: str = '') -> Frames:
    """Return the :class:`Frames` of a convention; empty ids take the convention's defaults."""
    convention = FrameConvention.parse(convention)
    default_world, default_body = (ENU_WORLD, ENU_BODY) if convention is FrameConvention.ENU \
        else (NED_WORLD, NED_BODY)
    return Frames(convention, world or default_world, body or default_body)


# -- the change of axes (its own inverse) -------------------------------------------------------
def _swap_point(point) -> None:
    point.x, point.y, point.z = point.y, point.x, -point.z


def _flip_body(vector) -> None:
    vector.y, vector.z = -vector.y, -vector.z


def _convert_quaternion(q) -> None:
    """
    Apply ``R -> T R B`` to the rotation of quaternion ``q`` (in place).

    ``T`` (swap x and y, negate z) is the rotation by pi about ``(1, 1, 0) / sqrt(2)``,
    quaternion ``q_T = (s, s, 0, 0)`` with ``s = sqrt(1/2)``; ``B`` is the rotation by pi about
    x, ``q_B = (1, 0, 0, 0)``. The result is ``-(q_T * q * q_B)`` (the same rotation; the sign
    keeps the w of a yaw-only quaternion of yaw psi equal to cos((pi/2 - psi) / 2)).
    """
    s = math.sqrt(0.5)
    x, y, z, w = q.x, q.y, q.z, q.w
    # q_T * q: scalar -(s x + s y), vector (s w + s z, s w - s z, s (y - x)).
    w1 = -s * (x + y)
    v1x, v1y, v1z = s * (w + z), s * (w - z), s * (y - x)
    # (w1, v1) * q_B = (w1, v1z, -v1y | -v1x) as (x, y, z | w); negated.
    q.x, q.y, q.z, q.w = -w1, -v1z, v1y, v1x


def convert_odometry(msg, frames: Frames):
    """
    Return a copy of an Odometry with pose and twist in the other convention.

    Frame ids are set to ``frames`` (the world and body frame ids of the result's convention
    are the caller's business: pass the frames the result is in).
    """
    out = copy.deepcopy(msg)
    _swap_point(out.pose.pose.position)
    _convert_quaternion(out.pose.pose.orientation)
    _flip_body(out.twist.twist.linear)
    _flip_body(out.twist.twist.angular)
    out.header.frame_id = frames.world
    out.child_frame_id = frames.body
    return out


def convert_path(msg, frame_id: str):
    """Return a copy of a nav_msgs/Path with its poses in the other convention."""
    out = copy.deepcopy(msg)
    out.header.frame_id = frame_id
    for pose in out.poses:
        _swap_point(pose.pose.position)
        _convert_quaternion(pose.pose.orientation)
        pose.header.frame_id = frame_id
    return out


def convert_pose(msg, frame_id: str):
    """Return a copy of a geometry_msgs/PoseStamped in the other convention."""
    out = copy.deepcopy(msg)
    out.header.frame_id = frame_id
    _swap_point(out.pose.position)
    _convert_quaternion(out.pose.orientation)
    return out


def convert_wrench(msg, frame_id: str):
    """Return a copy of a geometry_msgs/WrenchStamped in the other body convention (FRD/FLU)."""
    out = copy.deepcopy(msg)
    out.header.frame_id = frame_id
    _flip_body(out.wrench.force)
    _flip_body(out.wrench.torque)
    return out


class FrameGate:
    """
    Check the frame ids of received messages against a node's :class:`Frames`.

    :meth:`check` returns None when the id matches (or is empty: taken as the node's own, with
    one warning per topic) and else the reason, counting the refusal per topic
    (:attr:`refused`, for ``/diagnostics``).
    """

    def __init__(self, logger=None) -> None:
        self._logger = logger
        self.refused: Dict[str, int] = {}
        self.last_refusal: Optional[str] = None
        self._warned_empty = set()

    def check(self, topic: str, field: str, frame_id: str, expected: str) -> Optional[str]:
        """Return None if ``frame_id`` is ``expected`` (or empty), else the reason (counted)."""
        if frame_id == expected:
            return None
        if not frame_id:
            if topic not in self._warned_empty and self._logger is not None:
                self._warned_empty.add(topic)
                self._logger.warning(f'{topic}: empty {field}: taken as {expected!r}')
            return None
        self.refused[topic] = self.refused.get(topic, 0) + 1
        self.last_refusal = (f'{topic}: {field} {frame_id!r} is not {expected!r} '
                             '(check frame_convention and the frame ids)')
        return self.last_refusal

    @property
    def total_refused(self) -> int:
        """Return the number of messages refused for their frame, all topics."""
        return sum(self.refused.values())


__all__ = ['convert_odometry', 'convert_path', 'convert_pose', 'convert_wrench', 'ENU_BODY',
           'ENU_WORLD', 'FrameConvention', 'FrameGate', 'Frames', 'frames_for', 'NED_BODY',
           'NED_WORLD']
