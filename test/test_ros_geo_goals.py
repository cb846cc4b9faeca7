"""
Geodetic goals through the supervisor node (issue 24, item 6): goal_geo and waypoints_geo.

A GeoPoseStamped on ``goal_geo`` and a GeoPath on ``waypoints_geo``, about the ``datum.*``
parameters, give the plan (read on the supervisor's ``plan`` topic, over DDS) of the equivalent
local goal on ``goal_pose`` / ``waypoints`` to 1 cm, in NED and in ENU with a namespace's
frame prefix; bad input (NaN, 1e300, a latitude just past the pole, too far, too many poses, no
datum) is refused in one line naming the field and the value and the mission kept; the
extremes (-0.0, longitude -180 across the antimeridian, latitude 90) are accepted; without
geographic_msgs the node starts without the topics and logs one warning.
"""

import math
import time

from auv_smc_ros.core.guidance.geodetic import Datum, MAX_RANGE, to_geodetic
from auv_smc_ros.core.guidance.waypoints import MAX_WAYPOINTS
from auv_smc_ros.nodes import qos
from auv_smc_ros.nodes.conversions import path_to_points, points_to_path
from auv_smc_ros.nodes.geo_goals import GOAL_TOPIC, PATH_TOPIC
from auv_smc_ros.nodes.supervisor import SupervisorNode
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

DATUM = Datum(41.5241, -70.6711, 0.0)     # off Woods Hole
#: A survey in the datum's NED frame [m]: north, east.
SURVEY = np.array([[150.0, 0.0], [150.0, 100.0], [-40.0, 100.0], [-40.0, -2500.0]])
#: WGS-84 semi-major axis [m] and first eccentricity squared (independent of pymap3d).
A_WGS84, E2_WGS84 = 6378137.0, 6.69437999014e-3


def _datum_params(datum=DATUM):
    return [Parameter('datum.latitude', value=float(datum.latitude)),
            Parameter('datum.longitude', value=float(datum.longitude)),
            Parameter('datum.altitude', value=float(datum.altitude))]


def _spin_until(executor, condition, timeout=10.0):
    deadline = time.monotonic() + timeout
    while not condition() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.02)
    return condition()


class Client:
    """A node that sends goals to one supervisor and keeps the plans it publishes."""

    def __init__(self, supervisor, node, executor) -> None:
        self.supervisor, self.node, self.executor = supervisor, node, executor
        self.plans = []
        self._pubs = {}
        node.create_subscription(Path, 'plan', self.plans.append, qos.LATCHED)

    def send(self, msg_type, topic, msg):
        if topic not in self._pubs:
            self._pubs[topic] = pub = self.node.create_publisher(
                msg_type, topic, qos.LATCHED if topic in ('waypoints', PATH_TOPIC)
                else qos.STREAM)
            assert _spin_until(self.executor, lambda: pub.get_subscription_count() > 0)
        self._pubs[topic].publish(msg)

    def plan_after(self, msg_type, topic, msg):
        """Send a goal and return the next plan the supervisor publishes (over DDS)."""
        known = len(self.plans)
        self.send(msg_type, topic, msg)
        assert _spin_until(self.executor, lambda: len(self.plans) > known), 'no plan'
        return self.plans[-1]

    def refused_after(self, msg_type, topic, msg):
        """Send a goal that must be refused: the count goes up, the mission stays."""
        before, mission = self.supervisor.refused_goals, self.supervisor.mission
        self.send(msg_type, topic, msg)
        assert _spin_until(self.executor, lambda: self.supervisor.refused_goals == before + 1)
        assert self.supervisor.mission is mission


@pytest.fixture
def geo_client(ros_interfaces, ros_context):
    """Yield ``make(params, namespace) -> Client`` (geographic_msgs importable); all destroyed."""
    made = []
    executor = SingleThreadedExecutor(context=ros_context)

    def make(params=(), namespace=''):
        supervisor = SupervisorNode(context=ros_context, namespace=namespace,
                                    parameter_overrides=list(params))
        node = Node('geo_client', context=ros_context, namespace=namespace)
        made.extend([supervisor, node])
        executor.add_node(supervisor)
        executor.add_node(node)
        client = Client(supervisor, node, executor)
        assert _spin_until(executor, lambda: client.plans)   # the idle plan (latched)
        return client
    try:
        yield make
    finally:
        executor.shutdown()
        for node in made:
            node.destroy_node()


def _geo_types():
    from geographic_msgs.msg import GeoPath, GeoPoseStamped
    return GeoPoseStamped, GeoPath


def geo_pose(latitude, longitude, altitude=math.nan):
    GeoPoseStamped, _ = _geo_types()
    msg = GeoPoseStamped()
    msg.header.frame_id = 'wgs84'
    p = msg.pose.position
    p.latitude, p.longitude, p.altitude = float(latitude), float(longitude), float(altitude)
    return msg


def geo_path(rows):
    _, GeoPath = _geo_types()
    return GeoPath(poses=[geo_pose(*row) for row in rows])


def _local(points_ned, convention):
    """Return NED way-points in the node's convention (ENU: x east, y north)."""
    points = np.asarray(points_ned, dtype=float)
    return points[:, ::-1].copy() if convention == 'enu' else points


CONVENTIONS = [('ned', '', 'odom_ned'), ('enu', '/auv2', 'auv2/odom')]


@pytest.mark.parametrize('convention, namespace, frame', CONVENTIONS)
def test_a_geo_pose_gives_the_plan_of_the_local_goal(geo_client, convention, namespace, frame):
    client = geo_client(_datum_params() + [Parameter('frame_convention', value=convention)],
                        namespace)
    target = SURVEY[1:2]   # 150 m north, 100 m east
    lat, lon = to_geodetic(target, DATUM)[0]
    geo_plan = client.plan_after(type(geo_pose(0, 0)), GOAL_TOPIC, geo_pose(lat, lon, 3.0))
    local = PoseStamped()
    local.header.frame_id = frame
    local.pose.position.x, local.pose.position.y = _local(target, convention)[0]
    local_plan = client.plan_after(PoseStamped, 'goal_pose', local)
    assert geo_plan.header.frame_id == local_plan.header.frame_id == frame
    np.testing.assert_allclose(path_to_points(geo_plan), path_to_points(local_plan), atol=0.01)
    np.testing.assert_allclose(path_to_points(geo_plan), _local(target, convention), atol=0.01)
    # The same point from the ellipsoid's radii of curvature (not pymap3d): a few mm here.
    s = math.sin(math.radians(DATUM.latitude))
    meridian = A_WGS84 * (1.0 - E2_WGS84) / (1.0 - E2_WGS84 * s * s) ** 1.5
    normal = A_WGS84 / math.sqrt(1.0 - E2_WGS84 * s * s)
    north = math.radians(lat - DATUM.latitude) * meridian
    east = math.radians(lon - DATUM.longitude) * normal * math.cos(math.radians(DATUM.latitude))
    np.testing.assert_allclose(path_to_points(geo_plan), _local([[north, east]], convention),
                               atol=0.01)


@pytest.mark.parametrize('convention, namespace, frame', CONVENTIONS)
def test_a_geo_path_gives_the_plan_of_the_local_path(geo_client, convention, namespace, frame):
    client = geo_client(_datum_params() + [Parameter('frame_convention', value=convention)],
                        namespace)
    rows = to_geodetic(SURVEY, DATUM).tolist()
    geo_plan = client.plan_after(type(geo_path(rows)), PATH_TOPIC, geo_path(rows))
    assert client.supervisor.mission.n == len(SURVEY)
    local_plan = client.plan_after(Path, 'waypoints',
                                   points_to_path(_local(SURVEY, convention), frame_id=frame))
    assert geo_plan.header.frame_id == local_plan.header.frame_id == frame
    assert len(geo_plan.poses) == len(SURVEY)
    np.testing.assert_allclose(path_to_points(geo_plan), path_to_points(local_plan), atol=0.01)
    np.testing.assert_allclose(path_to_points(geo_plan), _local(SURVEY, convention), atol=0.01)
    np.testing.assert_allclose(client.supervisor.mission.waypoints, SURVEY, atol=0.01)


def _pose_type():
    return _geo_types()[0]


def _path_type():
    return _geo_types()[1]


@pytest.mark.parametrize('make_msg, words', [
    (lambda: geo_pose(math.nan, DATUM.longitude), 'pose.position: latitude must be within '
     '+-90, got nan'),
    (lambda: geo_pose(DATUM.latitude, 1e300), 'pose.position: longitude must be within +-180, '
     'got 1e+300'),
    (lambda: geo_pose(90.0000001, DATUM.longitude), 'latitude must be within +-90, got '
     '90.0000001'),
    (lambda: geo_pose(DATUM.latitude, -180.0000001), 'longitude must be within +-180, got '
     '-180.0000001'),
    (lambda: geo_pose(DATUM.latitude, math.inf, math.nan), 'got inf'),
    (lambda: geo_pose(DATUM.latitude, DATUM.longitude, math.inf), 'pose.position: altitude '
     'must be NaN (unspecified) or within +-10000 m, got inf'),
    (lambda: geo_pose(DATUM.latitude, DATUM.longitude, -1e300), 'got -1e+300'),
    (lambda: geo_pose(DATUM.latitude + 1.0, DATUM.longitude), 'm from the datum; at most '
     f'{MAX_RANGE:g} m'),
    (lambda: geo_pose(-DATUM.latitude, DATUM.longitude + 180.0 - 360.0 * (DATUM.longitude > 0)),
     'm from the datum'),   # the antipode
    (lambda: geo_path([]), 'waypoints_geo refused: poses is empty'),
    (lambda: geo_path([[DATUM.latitude, DATUM.longitude], [DATUM.latitude, math.nan],
                       [math.nan, math.nan]]),
     'poses[1].pose.position: longitude must be within +-180, got nan'),   # the first bad one
    (lambda: geo_path([[DATUM.latitude, DATUM.longitude, 5.0], [DATUM.latitude, 0.0, math.nan],
                       [DATUM.latitude, DATUM.longitude, 1e300]]),
     'poses[1].pose.position: (41.5241, 0.0) is'),   # too far, before the bad altitude
    (lambda: geo_path([[DATUM.latitude, DATUM.longitude, 5.0]] * 3
                      + [[DATUM.latitude, DATUM.longitude, -math.inf]]),
     'poses[3].pose.position: altitude must be NaN (unspecified) or within +-10000 m, got -inf'),
    (lambda: geo_path([[DATUM.latitude, DATUM.longitude]] * (MAX_WAYPOINTS + 1)),
     f'poses has {MAX_WAYPOINTS + 1} poses; at most {MAX_WAYPOINTS} are accepted'),
])
def test_bad_geo_goals_are_refused_in_one_line_and_the_mission_kept(geo_client, capfd,
                                                                    make_msg, words):
    client = geo_client(_datum_params())
    client.plan_after(_path_type(), PATH_TOPIC, geo_path(to_geodetic(SURVEY, DATUM).tolist()))
    mission = client.supervisor.mission
    msg = make_msg()
    topic = PATH_TOPIC if isinstance(msg, _path_type()) else GOAL_TOPIC
    capfd.readouterr()
    client.refused_after(type(msg), topic, msg)
    err = capfd.readouterr().err
    lines = [line for line in err.splitlines() if f'{topic} refused' in line]
    assert len(lines) == 1 and words in lines[0] and lines[0].endswith('mission kept'), err
    assert client.supervisor.mission is mission and mission.n == len(SURVEY)


def test_two_bad_goals_in_a_row_then_a_good_one_is_accepted(geo_client, capfd):
    client = geo_client(_datum_params())
    first = client.plan_after(_pose_type(), GOAL_TOPIC, geo_pose(DATUM.latitude, DATUM.longitude))
    np.testing.assert_allclose(path_to_points(first), [[0.0, 0.0]], atol=1e-6)
    client.refused_after(_pose_type(), GOAL_TOPIC, geo_pose(math.nan, 1e300, -math.inf))
    client.refused_after(_path_type(), PATH_TOPIC, geo_path([[90.0000001, -180.0]]))
    err = capfd.readouterr().err
    assert 'goal_geo refused: pose.position: latitude must be within +-90, got nan' in err
    assert 'waypoints_geo refused: poses[0].pose.position: latitude must be within +-90, ' \
        'got 90.0000001' in err
    lat, lon = to_geodetic(SURVEY[:1], DATUM)[0]
    good = client.plan_after(_pose_type(), GOAL_TOPIC, geo_pose(lat, lon))
    np.testing.assert_allclose(path_to_points(good), SURVEY[:1], atol=0.01)
    assert client.supervisor.refused_goals == 2


@pytest.mark.parametrize('datum, goal, expected', [
    # -0.0 is 0.0: the datum itself.
    (Datum(0.0, 0.0), (-0.0, -0.0), (0.0, 0.0)),
    # Longitude -180 is the meridian of +180: 0.0005 deg east across the antimeridian, on the
    # equator (a * dlon).
    (Datum(0.0, 179.9995), (0.0, -180.0), (0.0, A_WGS84 * math.radians(0.0005))),
    # Latitude 90 (the pole, longitude irrelevant but in range): 0.0005 deg north of the datum
    # at the pole's meridian radius a / sqrt(1 - e2).
    (Datum(89.9995, 0.0), (90.0, 180.0),
     (A_WGS84 / math.sqrt(1.0 - E2_WGS84) * math.radians(0.0005), 0.0)),
])
def test_the_extremes_are_accepted(geo_client, datum, goal, expected):
    client = geo_client(_datum_params(datum))
    plan = client.plan_after(_pose_type(), GOAL_TOPIC, geo_pose(*goal))
    np.testing.assert_allclose(path_to_points(plan), [expected], atol=0.01)


def test_no_datum_refuses_then_a_datum_set_at_run_time_is_used(geo_client, capfd):
    client = geo_client()
    assert client.supervisor.settings.datum is None
    client.refused_after(_pose_type(), GOAL_TOPIC, geo_pose(DATUM.latitude, DATUM.longitude))
    assert 'goal_geo refused: no datum is set (datum.latitude and datum.longitude NaN)' in \
        capfd.readouterr().err
    # ros2 param set sets one parameter at a time: half a datum is accepted, and unset.
    assert client.supervisor.set_parameters_atomically([Parameter('datum.latitude',
                                                                  value=41.0)]).successful
    assert client.supervisor.settings.datum is None
    client.refused_after(_pose_type(), GOAL_TOPIC, geo_pose(DATUM.latitude, DATUM.longitude))
    assert 'goal_geo refused: no datum is set (datum.longitude NaN)' in capfd.readouterr().err
    # Out of range is refused by the parameter service, naming the parameter and the value.
    for name, value, words in (('datum.latitude', 91.0, 'within +-90, got 91.0'),
                               ('datum.longitude', -180.5, 'within +-180, got -180.5'),
                               ('datum.longitude', math.inf, 'within +-180, got inf')):
        bad = client.supervisor.set_parameters_atomically([Parameter(name, value=value)])
        assert not bad.successful and f'{name} must be {words}' in bad.reason, bad.reason
    assert client.supervisor.settings.datum is None
    assert client.supervisor.set_parameters_atomically(_datum_params()).successful
    assert client.supervisor.settings.datum == DATUM
    lat, lon = to_geodetic(SURVEY[2:3], DATUM)[0]
    plan = client.plan_after(_pose_type(), GOAL_TOPIC, geo_pose(lat, lon))
    np.testing.assert_allclose(path_to_points(plan), SURVEY[2:3], atol=0.01)


def test_a_half_set_datum_at_start_up_is_one_warning_and_no_datum(geo_client, capfd):
    capfd.readouterr()
    client = geo_client([Parameter('datum.longitude', value=-70.0)])
    assert client.supervisor.settings.datum is None
    err = capfd.readouterr().err
    assert [line for line in err.splitlines() if 'datum.latitude' in line and 'WARN' in line
            and 'no geodetic goals until it is' in line], err
    client.refused_after(_pose_type(), GOAL_TOPIC, geo_pose(DATUM.latitude, DATUM.longitude))
    assert 'no datum is set (datum.latitude NaN)' in capfd.readouterr().err


def test_without_geographic_msgs_the_node_starts_without_the_topics(ros_context, capfd):
    with pytest.raises(ImportError):
        import geographic_msgs.msg  # noqa: F401 (not built into this process)
    supervisor = SupervisorNode(context=ros_context, parameter_overrides=_datum_params())
    try:
        assert not supervisor.geo_goals.available
        topics = {s.topic_name for s in supervisor.subscriptions}
        assert '/waypoints' in topics and '/goal_pose' in topics
        assert not topics & {f'/{GOAL_TOPIC}', f'/{PATH_TOPIC}'}
    finally:
        supervisor.destroy_node()
    err = capfd.readouterr().err
    warnings = [line for line in err.splitlines() if 'geographic_msgs' in line]
    assert len(warnings) == 1 and 'WARN' in warnings[0] and 'goal_geo' in warnings[0], err


def _geodetic_scenario(duration):
    from auv_smc_ros.core.scenario import load_scenario, parse_scenario, scenario_to_mapping
    local = load_scenario('ros_waypoints').with_overrides(duration=duration)
    mapping = scenario_to_mapping(local)
    mission = mapping['mission']
    mission['geodetic_waypoints'] = to_geodetic(np.asarray(mission.pop('waypoints')),
                                                DATUM).tolist()
    mission['datum'] = DATUM.as_mapping()
    return local, parse_scenario(mapping, 'geo.yaml')


def _fly_by_topic(scenario, msg_type, topic, msg):
    from auv_smc_ros.harness import Harness
    with Harness(scenario, send_mission=False) as harness:
        client = Node('geo_client', context=harness.context)
        harness.executor.add_node(client)
        harness.nodes.append(client)
        pub = client.create_publisher(msg_type, topic, qos.LATCHED)
        harness._spin_until(lambda: pub.get_subscription_count() > 0, 10.0, topic)
        pub.publish(msg)
        harness._spin_until(lambda: harness.supervisor.mission is not None, 10.0, 'the goal')
        return harness.supervisor.settings.datum, harness.run()


def test_a_geodetic_scenario_sets_the_datum_and_a_geo_path_flies_as_the_local_path(
        ros_interfaces):
    # The scenario's mission.datum reaches the supervisor's datum.* (the harness's parameters);
    # the scenario's geodetic way-points sent on waypoints_geo fly, through the three nodes in
    # lockstep, as its local way-points sent on waypoints: the same trajectory to 1 cm.
    from auv_smc_ros.nodes.scenario_params import node_parameters
    local, geo = _geodetic_scenario(30.0)
    assert geo.datum == DATUM and local.datum is None
    supervisor = node_parameters(geo, 'lockstep', send_mission=False)['supervisor']
    assert {k: v for k, v in supervisor.items() if k.startswith('datum.')} == {
        'datum.latitude': DATUM.latitude, 'datum.longitude': DATUM.longitude,
        'datum.altitude': DATUM.altitude}
    assert not any(k.startswith('datum.') for k in node_parameters(local, 'lockstep')
                   ['supervisor'])
    rows = to_geodetic(local.mission.waypoints, DATUM).tolist()
    datum, by_geo = _fly_by_topic(geo, _path_type(), PATH_TOPIC, geo_path(rows))
    none, by_local = _fly_by_topic(local, Path, 'waypoints',
                                   points_to_path(local.mission.waypoints))
    assert datum == DATUM and none is None
    assert by_geo.t.size == by_local.t.size > 1000
    np.testing.assert_allclose(by_geo.state[:, :2], by_local.state[:, :2], atol=0.01)
    assert by_geo.metrics['switch_times'] == pytest.approx(by_local.metrics['switch_times'],
                                                           abs=0.05)
    assert len(by_geo.metrics['switch_times']) >= 2


def test_on_the_6dof_plant_a_geo_path_altitude_is_the_depth_below_the_datum(geo_client,
                                                                            capfd):
    # plant 6dof: depth = datum.altitude - altitude (here datum 2 m above the ellipsoid); a
    # path whose altitudes are all unspecified flies at depth.planar_depth; a mix is refused
    # naming the first unspecified pose, as is a pose below the maximum depth.
    from auv_smc_ros.core.scenario import load_scenario
    from auv_smc_ros.core.scenario.depth import initial_depth
    from auv_smc_ros.nodes.sixdof_conversions import path_to_points3
    from auv_smc_ros.nodes.sixdof_params import depth_parameter
    scenario = load_scenario('ros_3d')
    datum = Datum(DATUM.latitude, DATUM.longitude, 2.0)
    params = _datum_params(datum) + [
        Parameter('plant', value='6dof'),
        Parameter('depth', value=depth_parameter(scenario.depth, initial_depth(scenario))),
        Parameter('infeasible', value='warn')]
    client = geo_client(params)
    latlon = to_geodetic(SURVEY[:2], datum)
    rows = [(lat, lon, alt) for (lat, lon), alt in zip(latlon, (-3.0, -6.5))]
    plan = path_to_points3(client.plan_after(_geo_types()[1], PATH_TOPIC, geo_path(rows)))
    np.testing.assert_allclose(plan[:, :2], SURVEY[:2], rtol=0, atol=0.01)
    assert plan[:, 2].tolist() == pytest.approx([5.0, 8.5], abs=1e-9)
    unset = [(lat, lon) for lat, lon in latlon]
    plan = path_to_points3(client.plan_after(_geo_types()[1], PATH_TOPIC, geo_path(unset)))
    assert plan[:, 2].tolist() == pytest.approx([scenario.depth.planar_depth] * 2)
    capfd.readouterr()
    client.refused_after(_geo_types()[1], PATH_TOPIC, geo_path([rows[0], unset[1]]))
    client.refused_after(_geo_types()[1], PATH_TOPIC,
                         geo_path([rows[0], (latlon[1][0], latlon[1][1], -500.0)]))
    err = capfd.readouterr().err
    assert 'poses[1].position.altitude is NaN (unspecified) while other poses give one' in err
    assert 'below the vehicle' in err
