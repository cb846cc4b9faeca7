"""Geodetic way-points about a datum (issue 24 item 6)."""

import math

from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.guidance.geodetic import Datum, to_geodetic, to_local
import numpy as np
import pytest

#: WGS-84 semi-major axis [m] and first eccentricity squared.
A_WGS84, E2_WGS84 = 6378137.0, 6.69437999014e-3
DATUM = Datum(41.5241, -70.6711)     # off Woods Hole, where the REMUS was developed


def meridian_radius(lat_deg):
    s = math.sin(math.radians(lat_deg))
    return A_WGS84 * (1.0 - E2_WGS84) / (1.0 - E2_WGS84 * s * s) ** 1.5


def normal_radius(lat_deg):
    s = math.sin(math.radians(lat_deg))
    return A_WGS84 / math.sqrt(1.0 - E2_WGS84 * s * s)


def test_small_offsets_agree_with_the_ellipsoid_radii():
    # An independent check of the transform: 150 m north and 100 m east of the datum from the
    # meridian and prime-vertical radii of curvature (good to a few mm at this range).
    dlat = math.degrees(150.0 / meridian_radius(DATUM.latitude))
    dlon = math.degrees(100.0 / (normal_radius(DATUM.latitude)
                                 * math.cos(math.radians(DATUM.latitude))))
    local = to_local([[DATUM.latitude + dlat, DATUM.longitude + dlon]], DATUM)
    np.testing.assert_allclose(local, [[150.0, 100.0]], atol=0.01)


def test_round_trip_to_a_millimetre_and_depths():
    survey = np.array([[150.0, 0.0], [150.0, 100.0], [0.0, 100.0], [-2000.0, 3000.0]])
    geodetic = to_geodetic(survey, DATUM)
    np.testing.assert_allclose(to_local(geodetic.tolist(), DATUM), survey, atol=1e-3)
    deep = to_local([[DATUM.latitude, DATUM.longitude, 10.0]], DATUM)
    np.testing.assert_allclose(deep, [[0.0, 0.0, 10.0]], atol=1e-6)
    back = to_geodetic(deep, DATUM)
    np.testing.assert_allclose(back, [[DATUM.latitude, DATUM.longitude, 10.0]], atol=1e-6)


@pytest.mark.parametrize('points, match', [
    ([[91.0, 0.0]], r'waypoints\[0\]: latitude'),
    ([[41.5, -70.6], [41.5, float('nan')]], r'waypoints\[1\]: longitude'),
    ([[1e300, 0.0]], 'latitude'),
    ([[-41.5241, 109.3289]], r'from the datum'),         # the antipode
    ([[42.5241, -70.6711]], r'1\.11\d*e\+05 m from the datum'),   # 111 km north
    ([[41.5, 'x']], 'must be a number'),
    ([[41.5]], r'\[latitude, longitude\]'),
    ([], 'no way-points'),
])
def test_bad_points_are_refused_naming_the_way_point(points, match):
    with pytest.raises(ConfigError, match=match):
        to_local(points, DATUM)


def test_datum_checks():
    assert Datum(-0.0, -0.0).latitude == 0.0
    with pytest.raises(ConfigError, match='latitude'):
        Datum(float('inf'), 0.0)
    with pytest.raises(ConfigError, match='missing'):
        Datum.from_mapping({'latitude': 1.0})
    with pytest.raises(ConfigError, match='unknown keys'):
        Datum.from_mapping({'latitude': 1.0, 'longitude': 2.0, 'lat': 3})
    assert Datum.from_mapping(DATUM.as_mapping()) == DATUM


def test_a_geodetic_mission_flies_as_its_local_one(tmp_path):
    import yaml
    from auv_smc_ros.core.scenario import load_scenario, parse_scenario, scenario_to_mapping
    local = load_scenario('ros_waypoints').with_overrides(duration=30.0)
    mapping = scenario_to_mapping(local)
    mission = mapping['mission']
    mission['geodetic_waypoints'] = to_geodetic(np.asarray(mission.pop('waypoints')),
                                                DATUM).tolist()
    mission['datum'] = DATUM.as_mapping()
    path = tmp_path / 'geo.yaml'
    path.write_text(yaml.safe_dump(mapping))
    geo = load_scenario(str(path))
    np.testing.assert_allclose(geo.mission.waypoints, local.mission.waypoints, atol=0.01)
    a, b = local.run(), geo.run()
    np.testing.assert_allclose(b.state[:, :2], a.state[:, :2], atol=0.01)
    for broken, match in ((dict(mission, waypoints=[[0, 0]]), 'both'),
                          ({k: v for k, v in mission.items() if k != 'datum'}, 'need'),
                          (dict({k: v for k, v in mission.items()
                                 if k != 'geodetic_waypoints'}, waypoints=[[1, 1]]),
                           'without')):
        with pytest.raises(ConfigError, match=match):
            parse_scenario(dict(mapping, mission=broken), 'geo.yaml')


def test_a_geodetic_scenario_keeps_its_datum_through_its_mapping():
    # The datum of mission.datum is the scenario's (the supervisor's datum.* parameters come
    # from it: test_ros_geo_goals.py); the mapping writes the mission back in latitude and
    # longitude, and reads back to the same local way-points.
    from auv_smc_ros.core.scenario import load_scenario, parse_scenario, scenario_to_mapping
    local = load_scenario('ros_waypoints')
    mapping = scenario_to_mapping(local)
    mission = mapping['mission']
    mission['geodetic_waypoints'] = to_geodetic(np.asarray(mission.pop('waypoints')),
                                                DATUM).tolist()
    mission['datum'] = DATUM.as_mapping()
    geo = parse_scenario(mapping, 'geo.yaml')
    assert geo.datum == DATUM and local.datum is None
    again = scenario_to_mapping(geo)
    assert again['mission']['datum'] == DATUM.as_mapping() and 'waypoints' not in \
        again['mission']
    back = parse_scenario(again, 'again.yaml')
    assert back.datum == DATUM
    np.testing.assert_allclose(back.mission.waypoints, local.mission.waypoints, atol=1e-6)
    with pytest.raises(ConfigError, match='datum must be a Datum'):
        local.with_overrides(datum=(41.0, -70.0))
