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
transform (:func:`~auv_smc_ros.core.guidance.geodetic.points_to_local`, the conversion of the
scenarios' ``geodetic_waypoints``): x north, y east in the core's NED frame, which the plan then
goes out in in the node's ``frame_convention`` (ENU: x east, y north) and ``frame_prefix``, as
for a local goal. The altitude is checked (NaN, the message's "unspecified", or finite within
+-:data:`~auv_smc_ros.core.guidance.geodetic.MAX_DATUM_ALTITUDE` m); on the 3-DOF plant it is
not used (the horizontal position is taken at the datum's altitude), on the 6-DOF plant
(``plant: 6dof``) a pose's depth is ``datum.altitude - altitude`` (:func:`goal_depths_of`; every
altitude NaN: ``depth.planar_depth``), checked against the depth envelope as a local goal's.
The header's frame id (WGS-84 is implied), the stamp and the orientation are not used.

Refusals (one logged line naming the field and the value; the mission in progress is kept and
``refused_goals`` counts it): no datum set (``datum.latitude`` or ``datum.longitude`` NaN: the
one named; ``ros2 param set`` sets them one at a time, so a half-set datum is unset, with one
warning at start-up, not an error); a latitude or longitude that is not finite or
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
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.guidance.geodetic import Datum, MAX_DATUM_ALTITUDE, points_to_local
from auv_smc_ros.core.guidance.waypoints import MAX_WAYPOINTS
from auv_smc_ros.nodes import qos
from auv_smc_ros.nodes.params import ParamSpec
import numpy as np

#: The topics (relative: they take the node's namespace) and their QoS, as goal_pose / waypoints.
GOAL_TOPIC, PATH_TOPIC = 'goal_geo', 'waypoints_geo'

DATUM_SPECS = [
    ParamSpec('datum.latitude', math.nan, 'WGS-84 latitude of the origin of frame_id (the datum '
              'of goal_geo and waypoints_geo) [deg, north positive]; NaN (unset): no '
              'geodetic goals'),
    ParamSpec('datum.longitude', math.nan, 'WGS-84 longitude of the datum [deg, east '
              'positive]; NaN (unset): no geodetic goals'),
    ParamSpec('datum.altitude', 0.0, 'height of the datum above the WGS-84 ellipsoid [m] (the '
              'goals are planar, at this height)', -MAX_DATUM_ALTITUDE, MAX_DATUM_ALTITUDE),
]


def unset_datum_names(values: Dict[str, Any]) -> List[str]:
    """Return the names of the datum's coordinates that are unset (NaN) in ``values``."""
    return [f'datum.{name}' for name in ('latitude', 'longitude')
            if math.isnan(float(values[f'datum.{name}']))]


def datum_from_values(values: Dict[str, Any]) -> Optional[Datum]:
    """
    Return the datum of the ``datum.*`` parameter values; None while it is unset.

    Unset is latitude or longitude NaN (``ros2 param set`` sets one at a time: the datum is
    complete, and used, once both are); a value out of range raises ValueError naming the
    parameter and the value (``datum.latitude must be within +-90, got 91.0``).
    """
    latitude, longitude, altitude = (float(values[f'datum.{name}'])
                                     for name in ('latitude', 'longitude', 'altitude'))
    try:
        datum = Datum(0.0 if math.isnan(latitude) else latitude,
                      0.0 if math.isnan(longitude) else longitude, altitude)
    except ConfigError as err:
        raise ValueError(str(err).replace('datum: ', 'datum.', 1)) from None
    return None if unset_datum_names(values) else datum


def geo_points_to_local(positions: Sequence, datum: Datum, names: Sequence[str]) -> np.ndarray:
    """
    Return ``geographic_msgs/GeoPoint`` messages as ``[[north, east], ...]`` [m] about ``datum``.

    Parameters
    ----------
    positions : sequence of geographic_msgs.msg.GeoPoint
        Latitude and longitude [deg], altitude [m] (NaN: unspecified; not used, but checked).
    datum : Datum
        The origin of the local frame.
    names : sequence of str
        The field of each point, for the error (``poses[3].pose.position``).

    Raises
    ------
    ConfigError
        For the first bad point: a value out of range or not finite, or a point beyond the
        tangent plane's bound (:func:`~auv_smc_ros.core.guidance.geodetic.points_to_local`).

    """
    count = len(positions)
    latitudes = np.fromiter((p.latitude for p in positions), dtype=float, count=count)
    longitudes = np.fromiter((p.longitude for p in positions), dtype=float, count=count)
    altitudes = np.fromiter((p.altitude for p in positions), dtype=float, count=count)
    bad_altitude = ~(np.isnan(altitudes) | (np.abs(altitudes) <= MAX_DATUM_ALTITUDE))
    if bad_altitude.any():
        i = int(np.argmax(bad_altitude))   # its latitude and longitude are named first
        points_to_local(latitudes[:i + 1], longitudes[:i + 1], datum, names)
        raise ConfigError(f'{names[i]}: altitude must be NaN (unspecified) or within '
                          f'+-{MAX_DATUM_ALTITUDE:g} m, got {float(altitudes[i])!r}')
    return points_to_local(latitudes, longitudes, datum, names)[:, :2]


def geo_poses_to_local(poses: Sequence, datum: Optional[Datum], field: str,
                       unset: Sequence[str] = ('datum.latitude', 'datum.longitude')
                       ) -> np.ndarray:
    """
    Return the positions of ``geographic_msgs/GeoPoseStamped`` messages as NED points (n, 2).

    ``field`` names the poses in the errors: ``'pose'`` for one GeoPoseStamped, ``'poses'``
    for a GeoPath's (then ``poses[i].pose.position``); ``unset`` names the datum's unset
    parameters (when ``datum`` is None). ConfigError says why a goal is refused.
    """
    if datum is None:
        raise ConfigError(f'no datum is set ({" and ".join(unset)} NaN): geodetic goals need '
                          'the origin of the local frame')
    count = len(poses)
    if count == 0:
        raise ConfigError(f'{field} is empty')
    if count > MAX_WAYPOINTS:
        raise ConfigError(f'{field} has {count} poses; at most {MAX_WAYPOINTS} are accepted')
    if field == 'pose':
        return geo_points_to_local([poses[0].position], datum, ['pose.position'])
    return geo_points_to_local([p.pose.position for p in poses], datum,
                               [f'{field}[{i}].pose.position' for i in range(count)])


def goal_depths_of(poses: Sequence, datum) -> Union[None, List[float], str]:
    """
    Return the depths [m] of geodetic poses on the 6-DOF plant: ``datum.altitude - altitude``.

    Every altitude NaN (unspecified): None (the supervisor's ``depth.planar_depth``); every
    one finite: their depths below the datum; a mix: the refusal's text (``[i]`` naming the
    first unspecified pose).
    """
    altitudes = [float(getattr(p, 'pose', p).position.altitude) for p in poses]   # stamped or not
    unset = [i for i, a in enumerate(altitudes) if math.isnan(a)]
    if len(unset) == len(altitudes):
        return None
    if unset:
        return (f'[{unset[0]}].position.altitude is NaN (unspecified) while other poses give '
                'one: give every pose an altitude or none')
    return [datum.altitude - a for a in altitudes]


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
        unset = unset_datum_names(node.params.values)
        if len(unset) == 1:
            node.get_logger().warning(f'{unset[0]} is not set (NaN): no geodetic goals until it '
                                      'is')
        node.boundary.subscription(pose_type, GOAL_TOPIC, self.on_goal, qos.STREAM)
        node.boundary.subscription(path_type, PATH_TOPIC, self.on_path, qos.LATCHED)

    def _start(self, poses: Sequence, field: str, topic: str, single: bool) -> bool:
        node = self.node
        try:
            points = geo_poses_to_local(poses, node.settings.datum, field,
                                        unset_datum_names(node.params.values))
        except ConfigError as err:
            node.refused_goals += 1
            node.get_logger().error(f'{topic} refused: {err}; mission kept')
            return False
        depths = None
        if node.settings.depth is not None:   # plant 6dof: depth = datum altitude - altitude
            depths = goal_depths_of(poses[:1] if single else poses, node.settings.datum)
            if isinstance(depths, str):
                node.refused_goals += 1
                node.get_logger().error(f'{topic} refused: {field}{depths}; mission kept')
                return False
        return node.start_mission(points[:1] if single else points, f'{topic} topic',
                                  depths=depths)

    def on_goal(self, msg) -> None:
        """Start a single-point (DP) mission at a GeoPoseStamped's latitude and longitude."""
        self._start([msg.pose], 'pose', GOAL_TOPIC, True)

    def on_path(self, msg) -> None:
        """Start the way-point mission of a GeoPath."""
        self._start(msg.poses, 'poses', PATH_TOPIC, False)


__all__ = ['DATUM_SPECS', 'datum_from_values', 'GeoGoals', 'geo_points_to_local',
           'geo_poses_to_local', 'geographic_types', 'goal_depths_of', 'GOAL_TOPIC',
           'PATH_TOPIC', 'unset_datum_names']
