"""
Geodetic missions: way-points in latitude and longitude about a datum (issue 24).

Real surveys are planned in latitude and longitude. The laws fly in a local tangent plane: the
mission's NED frame has its origin at a **datum** ``(latitude, longitude, altitude)`` on the
WGS-84 ellipsoid, x north, y east (``odom_ned``). :func:`to_local` converts way-points with
pymap3d's ``geodetic2ned`` (the exact ellipsoidal transform through ECEF, not a flat-earth
approximation), :func:`to_geodetic` converts back; both check every value and name the
way-point that is wrong. Way-points farther than :data:`MAX_RANGE` from the datum are refused:
the laws fly in the datum's tangent plane, which leaves the ellipsoid with the distance.

Depths: the way-points are at the datum's altitude (the planar missions); a third column, when
given, is a depth below the datum [m, positive down] and comes out as the NED z.
"""

from dataclasses import dataclass
import math
from typing import Mapping, Optional, Sequence

from auv_smc_ros.core.bounds import MAX_POSITION
from auv_smc_ros.core.errors import ConfigError
import numpy as np
import pymap3d

#: Largest |altitude| of a datum accepted [m] (a sea-level mission; bounds a typo).
MAX_DATUM_ALTITUDE = 10_000.0
#: Farthest way-point from the datum [m]: at 100 km the ellipsoid falls 785 m below the tangent
#: plane the laws fly in; plan a longer survey with datums along it.
MAX_RANGE = 100_000.0


def _coordinate(where: str, name: str, value, limit: float) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f'{where}: {name} must be a number, got {value!r}') from None
    if not (math.isfinite(number) and -limit <= number <= limit):
        raise ConfigError(f'{where}: {name} must be within +-{limit:g}, got {value!r}')
    return number


@dataclass(frozen=True)
class Datum:
    """
    The origin of a mission's local NED frame on the WGS-84 ellipsoid.

    Parameters
    ----------
    latitude, longitude : float
        Geodetic latitude and longitude [deg].
    altitude : float
        Ellipsoidal height [m] (0 for a mission at the surface of the ellipsoid).

    """

    latitude: float
    longitude: float
    altitude: float = 0.0

    def __post_init__(self) -> None:
        """Check the datum (one line naming the bad value)."""
        object.__setattr__(self, 'latitude', _coordinate('datum', 'latitude', self.latitude,
                                                         90.0))
        object.__setattr__(self, 'longitude', _coordinate('datum', 'longitude', self.longitude,
                                                          180.0))
        object.__setattr__(self, 'altitude', _coordinate('datum', 'altitude', self.altitude,
                                                         MAX_DATUM_ALTITUDE))

    @classmethod
    def from_mapping(cls, data, where: str = 'datum') -> 'Datum':
        """Read ``{latitude, longitude[, altitude]}`` (degrees, metres)."""
        if not isinstance(data, Mapping):
            raise ConfigError(f'{where} must be a mapping with latitude and longitude, '
                              f'got {data!r}')
        unknown = sorted(set(map(str, data)) - {'latitude', 'longitude', 'altitude'})
        missing = [k for k in ('latitude', 'longitude') if k not in data]
        if unknown or missing:
            raise ConfigError(f'{where}: unknown keys {unknown}, missing {missing} (keys: '
                              'latitude, longitude, altitude)')
        return cls(data['latitude'], data['longitude'], data.get('altitude', 0.0))

    def as_mapping(self) -> dict:
        """Return the datum as a mapping (the inverse of :meth:`from_mapping`)."""
        return {'latitude': self.latitude, 'longitude': self.longitude,
                'altitude': self.altitude}


def to_local(points: Sequence[Sequence[float]], datum: Datum,
             where: str = 'waypoints') -> np.ndarray:
    """
    Return geodetic way-points ``[[lat, lon(, depth)], ...]`` in the datum's NED frame.

    The result has shape (n, 2) ``[north, east]`` [m], or (n, 3) with the depth column
    ``[north, east, down]``; the input is not modified. ``ConfigError`` names the way-point of a
    bad value or of a point beyond :data:`~auv_smc_ros.core.bounds.MAX_POSITION`.
    """
    rows = list(points) if isinstance(points, (list, tuple)) else np.asarray(points).tolist()
    if not rows:
        raise ConfigError(f'{where}: no way-points')
    width = len(rows[0]) if isinstance(rows[0], (list, tuple)) else 0
    if width not in (2, 3) or any(not isinstance(r, (list, tuple)) or len(r) != width
                                  for r in rows):
        raise ConfigError(f'{where}: each way-point must be [latitude, longitude] or '
                          '[latitude, longitude, depth], all alike')
    names = [f'{where}[{i}]' for i in range(len(rows))]
    checked = [[_coordinate(name, label, value, limit)
                for value, (label, limit) in zip(row, _COLUMNS)]
               for row, name in zip(rows, names)]   # row by row: the first bad one is named
    columns = list(zip(*checked))
    local = points_to_local(columns[0], columns[1], datum, names,
                            columns[2] if width == 3 else None)
    return local[:, :width]


#: The columns of a geodetic point: name and largest magnitude.
_COLUMNS = (('latitude', 90.0), ('longitude', 180.0), ('depth', MAX_DATUM_ALTITUDE))


def points_to_local(latitudes: Sequence[float], longitudes: Sequence[float], datum: Datum,
                    names: Sequence[str], depths: Optional[Sequence[float]] = None
                    ) -> np.ndarray:
    """
    Return geodetic points in the datum's NED frame, shape (n, 3): ``[north, east, down]`` [m].

    Vectorised (one pymap3d call for all the points: a 10000-point goal costs milliseconds).

    Parameters
    ----------
    latitudes, longitudes : sequence of float
        WGS-84 latitude and longitude [deg] (within +-90 and +-180).
    datum : Datum
        The origin of the local frame.
    names : sequence of str
        What each point is, for the error of the first bad one (``ConfigError``:
        ``'{name}: latitude must be within +-90, got nan'``; a point farther than
        :data:`MAX_RANGE` from the datum: ``'{name}: (lat, lon) is 1.1e+05 m from the datum;
        at most 100000 m ...'``).
    depths : sequence of float, optional
        Depths below the datum [m, positive down]; None: at the datum's altitude (down is then
        the fall of the ellipsoid below the tangent plane, which a planar mission drops).

    """
    values = [np.asarray(latitudes, dtype=float).ravel(),
              np.asarray(longitudes, dtype=float).ravel()]
    if depths is not None:
        values.append(np.asarray(depths, dtype=float).ravel())
    bad = np.zeros(values[0].shape, dtype=bool)
    for column, (_, limit) in zip(values, _COLUMNS):
        bad |= ~(np.abs(column) <= limit)   # NaN is bad too
    if bad.any():
        i = int(np.argmax(bad))
        for column, (label, limit) in zip(values, _COLUMNS):
            _coordinate(names[i], label, float(column[i]), limit)   # raises for the bad one
    lat, lon = values[0], values[1]
    below = values[2] if depths is not None else np.zeros_like(lat)
    north, east, down = (np.asarray(v, dtype=float).ravel() for v in pymap3d.geodetic2ned(
        lat, lon, datum.altitude - below, datum.latitude, datum.longitude, datum.altitude))
    distance = np.hypot(np.hypot(north, east), down - below)
    bound = min(MAX_RANGE, MAX_POSITION)
    far = ~(distance <= bound)
    if far.any():
        i = int(np.argmax(far))
        raise ConfigError(f'{names[i]}: ({float(lat[i])!r}, {float(lon[i])!r}) is '
                          f'{float(distance[i]):.4g} m from the datum; at most {bound:g} m (the '
                          'tangent plane of the datum)')
    return np.column_stack((north, east, down))


def point_to_local(latitude, longitude, datum: Datum, where: str = 'point',
                   depth=None) -> np.ndarray:
    """
    Return one geodetic point in the datum's NED frame: ``[north, east, down]`` [m].

    As :func:`points_to_local` (``where`` names the point in the error); the values may be any
    objects (a value that is not a number is refused by name).
    """
    lat = _coordinate(where, 'latitude', latitude, 90.0)
    lon = _coordinate(where, 'longitude', longitude, 180.0)
    below = None if depth is None else [_coordinate(where, 'depth', depth, MAX_DATUM_ALTITUDE)]
    return points_to_local([lat], [lon], datum, [where], below)[0]


def to_geodetic(points: np.ndarray, datum: Datum) -> np.ndarray:
    """Return local NED points ``[[north, east(, down)]]`` [m] as ``[[lat, lon(, depth)]]``."""
    array = np.asarray(points, dtype=float)
    if array.ndim != 2 or array.shape[1] not in (2, 3) or not np.all(np.isfinite(array)):
        raise ConfigError(f'local points must be finite, shape (n, 2) or (n, 3), got '
                          f'{array.shape}')
    down = array[:, 2] if array.shape[1] == 3 else np.zeros(array.shape[0])
    lat, lon, height = pymap3d.ned2geodetic(array[:, 0], array[:, 1], down, datum.latitude,
                                            datum.longitude, datum.altitude)
    columns = [np.asarray(lat, dtype=float), np.asarray(lon, dtype=float)]
    if array.shape[1] == 3:
        columns.append(datum.altitude - np.asarray(height, dtype=float))
    return np.column_stack(columns)


__all__ = ['Datum', 'MAX_DATUM_ALTITUDE', 'MAX_RANGE', 'point_to_local', 'points_to_local',
           'to_geodetic', 'to_local']
