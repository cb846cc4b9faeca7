"""
Geodetic goals of the supervisor: ``goal_geo`` and ``waypoints_geo`` about a datum (issue 24).

Real surveys are planned in latitude and longitude. With a **datum** set (parameters
``datum.latitude``, ``datum.longitude`` [deg] and ``datum.altitude`` [m], WGS-84: the origin of
the supervisor's world frame ``frame_id``, i.e. of its odometry; a geodetic scenario's
``mission.datum`` sets them), the supervisor takes

* ``goal_geo`` (``geographic_msgs/GeoPoseStamped``): one DP goal at that latitude and
  longitude, as ``goal_pose`` takes one in ``frame_id``;
* ``waypoints_geo`` (``geographic_msgs/GeoPath``): a way-point mission, as ``waypoints``.

Each point is converted into the datum's local tangent plane with pymap3d's exact ellipsoidal
transform (:func:`~auv_smc_ros.core.guidance.geodetic.point_to_local`, the conversion of the
scenarios' ``geodetic_waypoints``): x north, y east in the core's NED frame, which the plan then
goes out in in the node's ``frame_convention`` (ENU: x east, y north) and ``frame_prefix``, as
for a local goal. The supervisor's goals are planar (``goal_pose``'s z is not used either): the
altitude is checked (NaN, the message's "unspecified", or finite within
+-:data:`~auv_smc_ros.core.guidance.geodetic.MAX_DATUM_ALTITUDE` m) and not used, the horizontal
position is taken at the datum's altitude. The header's frame id (WGS-84 is implied), the stamp
and the orientation are not used.

Refusals (one logged line naming the field and the value; the mission in progress is kept and
``refused_goals`` counts it): no datum set; a latitude or longitude that is not finite or
outside +-90 / +-180 deg; a point farther than
:data:`~auv_smc_ros.core.guidance.geodetic.MAX_RANGE` (100 km) from the datum, where the tangent
plane the laws fly in has left the ellipsoid by 785 m (plan a longer survey about several
datums); an empty path or one of more than
:data:`~auv_smc_ros.core.guidance.waypoints.MAX_WAYPOINTS` poses (the bound of every goal).

Where ``geographic_msgs`` is not importable (no wheel on PyPI: ``python -m auv_smc_ros
interfaces build`` builds it; on a ROS machine ``ros-jazzy-geographic-msgs``), the supervisor
starts without these two topics and logs one warning.
"""

import math
from typing import Any, Dict, Optional, Sequence, Tuple

from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.guidance.geodetic import Datum, MAX_DATUM_ALTITUDE, point_to_local
from auv_smc_ros.core.guidance.waypoints import MAX_WAYPOINTS
from auv_smc_ros.nodes import qos
from auv_smc_ros.nodes.params import ParamSpec
import numpy as np

#: The topics (relative: they take the node's namespace) and their QoS, as goal_pose / waypoints.
GOAL_TOPIC, PATH_TOPIC = 'goal_geo', 'waypoints_geo'

DATUM_SPECS = [
    ParamSpec('datum.latitude', math.nan, 'WGS-84 latitude of the origin of frame_id (the datum '
              'of goal_geo and waypoints_geo) [deg, north positive]; NaN (unset, with '
              'datum.longitude): no geodetic goals'),
    ParamSpec('datum.longitude', math.nan, 'WGS-84 longitude of the datum [deg, east '
              'positive]; NaN (unset, with datum.latitude): no geodetic goals'),
    ParamSpec('datum.altitude', 0.0, 'height of the datum above the WGS-84 ellipsoid [m] (the '
              'goals are planar, at this height)', -MAX_DATUM_ALTITUDE, MAX_DATUM_ALTITUDE),
]


def datum_from_values(values: Dict[str, Any]) -> Optional[Datum]:
    """
    Return the datum of the ``datum.*`` parameter values; None when it is unset.

    Unset is latitude and longitude both NaN; otherwise ValueError names the parameter and the
    value (``datum.latitude must be within +-90, got 91.0``).
    """
    latitude, longitude, altitude = (float(values[f'datum.{name}'])
                                     for name in ('latitude', 'longitude', 'altitude'))
    if math.isnan(latitude) and math.isnan(longitude):
        return None
    try:
        return Datum(latitude, longitude, altitude)
    except ConfigError as err:
        raise ValueError(str(err).replace('datum: ', 'datum.', 1)) from None


def geo_point_to_local(position, datum: Datum, where: str) -> Tuple[float, float]:
    """
    Return a ``geographic_msgs/GeoPoint`` as ``(north, east)`` [m] about ``datum``.

    Parameters
    ----------
    position : geographic_msgs.msg.GeoPoint
        Latitude and longitude [deg], altitude [m] (NaN: unspecified; not used, but checked).
    datum : Datum
        The origin of the local frame.
    where : str
        The field, for the error (``poses[3].pose.position``).

    Raises
    ------
    ConfigError
        A value out of range or not finite, or a point beyond the tangent plane's bound.

    """
    altitude = float(position.altitude)
    if not (math.isnan(altitude) or abs(altitude) <= MAX_DATUM_ALTITUDE):
        raise ConfigError(f'{where}: altitude must be NaN (unspecified) or within '
                          f'+-{MAX_DATUM_ALTITUDE:g} m, got {altitude!r}')
    north, east, _ = point_to_local(position.latitude, position.longitude, datum, where)
    return float(north), float(east)


def geo_poses_to_local(poses: Sequence, datum: Optional[Datum], field: str) -> np.ndarray:
    """
    Return the positions of ``geographic_msgs/GeoPoseStamped`` messages as NED points (n, 2).

    ``field`` names the poses in the errors: ``'pose'`` for one GeoPoseStamped, ``'poses'``
    for a GeoPath's (then ``poses[i].pose.position``). ConfigError says why a goal is refused.
    """
    if datum is None:
        raise ConfigError('no datum is set (datum.latitude, datum.longitude are NaN): '
                          'geodetic goals need the origin of the local frame')
    count = len(poses)
    if count == 0:
        raise ConfigError(f'{field} is empty')
    if count > MAX_WAYPOINTS:
        raise ConfigError(f'{field} has {count} poses; at most {MAX_WAYPOINTS} are accepted')
    names = [f'{field}.position'] if field == 'pose' else \
        [f'{field}[{i}].pose.position' for i in range(count)]
    return np.array([geo_point_to_local(p.position if field == 'pose' else p.pose.position,
                                        datum, name) for p, name in zip(poses, names)])


def geographic_types() -> Optional[Tuple[type, type]]:
    """Return ``(GeoPoseStamped, GeoPath)``, or None where geographic_msgs is not installed."""
    try:
        from geographic_msgs.msg import GeoPath, GeoPoseStamped   # no wheel on PyPI
    except ImportError:
        return None
    return GeoPoseStamped, GeoPath


class GeoGoals:
    """
    The ``goal_geo`` and ``waypoints_geo`` subscriptions of one supervisor node.

    Each accepted goal becomes the supervisor's mission through its ``start_mission`` (NED
    points, as every goal ends); a refused one is logged and counted in ``refused_goals``.
    """

    def __init__(self, node) -> None:
        self.node = node
        types = geographic_types()
        self.available = types is not None
        if types is None:
            node.get_logger().warning(
                f'geographic_msgs is not installed: no {GOAL_TOPIC} / {PATH_TOPIC} topics '
                '(python -m auv_smc_ros interfaces build, or install ros-jazzy-geographic-msgs)')
            return
        pose_type, path_type = types
        node.boundary.subscription(pose_type, GOAL_TOPIC, self.on_goal, qos.STREAM)
        node.boundary.subscription(path_type, PATH_TOPIC, self.on_path, qos.LATCHED)

    def _start(self, poses: Sequence, field: str, topic: str, single: bool) -> bool:
        node = self.node
        try:
            points = geo_poses_to_local(poses, node.settings.datum, field)
        except ConfigError as err:
            node.refused_goals += 1
            node.get_logger().error(f'{topic} refused: {err}; mission kept')
            return False
        return node.start_mission(points[:1] if single else points, f'{topic} topic')

    def on_goal(self, msg) -> None:
        """Start a single-point (DP) mission at a GeoPoseStamped's latitude and longitude."""
        self._start([msg.pose], 'pose', GOAL_TOPIC, True)

    def on_path(self, msg) -> None:
        """Start the way-point mission of a GeoPath."""
        self._start(msg.poses, 'poses', PATH_TOPIC, False)


__all__ = ['DATUM_SPECS', 'datum_from_values', 'GeoGoals', 'geo_point_to_local',
           'geo_poses_to_local', 'geographic_types', 'GOAL_TOPIC', 'PATH_TOPIC']
