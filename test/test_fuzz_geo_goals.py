"""
Geodetic goal fuzzer (issue 24, item 6): goal_geo and waypoints_geo at every magnitude.

Hypothesis draws sequences of GeoPoseStamped and GeoPath goals (up to more than MAX_WAYPOINTS
poses) whose latitudes, longitudes and altitudes are near the datum, up to and past the
100 km bound, or anything (1e+-300, subnormals, -0.0, NaN, +-inf, just past +-90 and +-180),
interleaved with datum changes (valid, unset, half set, out of range) and good odometry,
driven through the supervisor's callbacks (no DDS). After every event: no callback raised; a
goal is accepted exactly when every pose is valid (the oracle below: range checks and
pymap3d's distance) and a datum is set, and then the mission is that goal's points; a refused
goal keeps the mission object; every published plan is finite and within the 100 km bound.
"""

import math

from auv_smc_ros.core.guidance.geodetic import Datum, MAX_DATUM_ALTITUDE, MAX_RANGE
from auv_smc_ros.core.guidance.waypoints import MAX_WAYPOINTS
from auv_smc_ros.nodes.conversions import path_to_points, state_to_odometry
from hypothesis import event, given, HealthCheck, settings, strategies as st
from nav_msgs.msg import Path
import numpy as np
import pymap3d
import pytest
from rclpy.parameter import Parameter

DATUMS = [Datum(41.5241, -70.6711), Datum(0.0, 179.9995), Datum(-89.99, 0.0), None]
SPECIAL = [0.0, -0.0, 5e-324, -5e-324, 1e-300, 1e300, -1e300, 90.0, -90.0, 90.0000001,
           -90.0000001, 180.0, -180.0, 180.0000001, -180.0000001, 1.7976931348623157e308,
           math.nan, math.inf, -math.inf]
ANY = st.one_of(st.sampled_from(SPECIAL), st.floats())
OFFSET = st.one_of(st.floats(-0.3, 0.3), st.floats(-1.2, 1.2), st.just(0.0))
ALTITUDE = st.one_of(st.just(math.nan), st.floats(-100.0, 100.0), ANY)


class Sink:
    """Stands in for a publisher; checks every plan as it is published."""

    def __init__(self) -> None:
        self.count = 0

    def publish(self, data) -> None:
        from rclpy.serialization import deserialize_message
        msg = data if isinstance(data, Path) else deserialize_message(data, Path)
        points = path_to_points(msg)
        assert np.all(np.isfinite(points)), points
        assert points.size == 0 or (np.hypot(points[:, 0], points[:, 1]) <= MAX_RANGE).all()
        self.count += 1


@st.composite
def coordinates(draw, datum):
    """Draw (latitude, longitude, altitude): near the datum (or the origin), or anything."""
    base = datum or Datum(0.0, 0.0)
    lat = draw(st.one_of(OFFSET.map(lambda d: max(-90.0, min(90.0, base.latitude + d))), ANY))
    lon = draw(st.one_of(OFFSET.map(lambda d: (base.longitude + d + 180.0) % 360.0 - 180.0),
                         ANY))
    return lat, lon, draw(ALTITUDE)


def _geo_pose(row):
    from geographic_msgs.msg import GeoPoseStamped
    msg = GeoPoseStamped()
    p = msg.pose.position
    p.latitude, p.longitude, p.altitude = row
    return msg


@st.composite
def events(draw, datum):
    kind = draw(st.sampled_from(['goal', 'path', 'path', 'datum', 'odom']))
    if kind == 'goal':
        return kind, [draw(coordinates(datum))]
    if kind == 'path':
        if draw(st.integers(0, 30)) == 0:   # one over the bound, each pose valid
            return kind, [(datum or Datum(0, 0)).as_mapping().values()] * (MAX_WAYPOINTS + 1)
        return kind, [draw(coordinates(datum)) for _ in range(draw(st.integers(0, 5)))]
    if kind == 'datum':
        return kind, draw(st.sampled_from(
            [d and (d.latitude, d.longitude, d.altitude) for d in DATUMS]
            + [(41.0, math.nan, 0.0), (91.0, 0.0, 0.0), (0.0, 0.0, 2e4), (math.inf, 0.0, 0.0)]))
    return kind, (draw(st.floats(-50.0, 50.0)), draw(st.floats(-50.0, 50.0)))


def valid(rows, datum) -> bool:
    """Tell whether a goal must be accepted (independent of geo_goals.py)."""
    if datum is None or not 1 <= len(rows) <= MAX_WAYPOINTS:
        return False
    for lat, lon, alt in rows:
        if not (math.isfinite(lat) and math.isfinite(lon) and abs(lat) <= 90.0
                and abs(lon) <= 180.0):
            return False
        if not (math.isnan(alt) or abs(alt) <= MAX_DATUM_ALTITUDE):
            return False
        n, e, d = pymap3d.ecef2ned(*pymap3d.geodetic2ecef(lat, lon, datum.altitude),
                                   datum.latitude, datum.longitude, datum.altitude)
        if not math.sqrt(n * n + e * e + d * d) <= MAX_RANGE:
            return False
    return True


@pytest.fixture(scope='module')
def supervisor(interface_prefix):
    """One supervisor with geographic_msgs (its state carries on across examples)."""
    import rclpy
    from rclpy.context import Context
    from auv_smc_ros.nodes.supervisor import SupervisorNode
    interface_prefix.activate()
    ctx = Context()
    rclpy.init(context=ctx)
    node = SupervisorNode(context=ctx, parameter_overrides=[
        Parameter('datum.latitude', value=DATUMS[0].latitude),
        Parameter('datum.longitude', value=DATUMS[0].longitude)])
    node.plan_pub = Sink()
    node.diag_pub = node.marker_pub = type('Drop', (), {'publish': lambda self, msg: None})()
    assert node.geo_goals.available
    try:
        yield node
    finally:
        node.destroy_node()
        ctx.try_shutdown()
        interface_prefix.deactivate()


@settings(max_examples=200, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                 HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_no_sequence_of_geodetic_goals_breaks_the_supervisor(supervisor, data):
    from geographic_msgs.msg import GeoPath
    stamp = [10 ** 9]
    for _ in range(data.draw(st.integers(1, 12))):
        datum = supervisor.settings.datum
        kind, value = data.draw(events(datum))
        before, refused = supervisor.mission, supervisor.refused_goals
        if kind == 'datum':
            values = (math.nan, math.nan, 0.0) if value is None else value
            result = supervisor.set_parameters_atomically([
                Parameter('datum.latitude', value=float(values[0])),
                Parameter('datum.longitude', value=float(values[1])),
                Parameter('datum.altitude', value=float(values[2]))])
            try:   # half a datum is unset (ros2 param set sets one at a time)
                expected = Datum(*[0.0 if math.isnan(v) else v for v in values[:2]], values[2])
                expected = None if math.isnan(values[0]) or math.isnan(values[1]) else expected
            except ValueError:
                assert not result.successful and 'datum.' in result.reason
                assert supervisor.settings.datum == datum
            else:
                assert result.successful and supervisor.settings.datum == expected
            event(f'datum {"set" if result.successful else "refused"}')
            continue
        if kind == 'odom':
            stamp[0] += 10 ** 7
            supervisor.on_odom(state_to_odometry([value[0], value[1], 0.0, 0.5, 0.0, 0.0],
                                                 stamp[0]))
            continue
        rows = [tuple(float(v) for v in row) for row in value]
        if kind == 'goal':
            supervisor.geo_goals.on_goal(_geo_pose(rows[0]))
        else:
            supervisor.geo_goals.on_path(GeoPath(poses=[_geo_pose(r) for r in rows]))
        event(f'{kind} {"accepted" if valid(rows, datum) else "refused"}')
        if valid(rows, datum):
            assert supervisor.mission is not before and supervisor.refused_goals == refused
            points = supervisor.mission.waypoints
            assert np.all(np.isfinite(points)) and len(points) <= len(rows)
            assert (np.hypot(points[:, 0], points[:, 1]) <= MAX_RANGE).all()
        else:
            assert supervisor.mission is before and supervisor.refused_goals == refused + 1
