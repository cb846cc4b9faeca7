"""
Validation of measured samples: pure functions the nodes call (no rclpy).

* :func:`validate_odometry`: a measured sample is usable (finite fields within the bounds of
  :mod:`auv_smc_ros.core.bounds`, unit quaternion, a stamp that neither goes backwards nor
  jumps far ahead of the last accepted one), else the reason naming the field and its value.
* :class:`OdometryGate` and :class:`RateMonitor`: the same check with the last accepted stamp
  kept, and the measured rate of a stream.

The checks of a way-point list are in :mod:`auv_smc_ros.core.guidance.points`, the command guard
in :mod:`auv_smc_ros.core.control.command`.
"""

from collections import deque
import math
from typing import Mapping, NamedTuple, Optional, Sequence

from auv_smc_ros.core.bounds import (check_value, MAX_DEPTH, MAX_POSITION, MAX_SPEED,
                                     MAX_YAW_RATE)

#: Largest accepted deviation of the odometry quaternion's norm from 1.
QUATERNION_TOLERANCE = 1e-3

#: The bound and unit of each odometry field the nodes read (:mod:`auv_smc_ros.core.bounds`).
ODOMETRY_BOUNDS = {
    'pose.pose.position.x': (MAX_POSITION, 'm'), 'pose.pose.position.y': (MAX_POSITION, 'm'),
    'twist.twist.linear.x': (MAX_SPEED, 'm/s'), 'twist.twist.linear.y': (MAX_SPEED, 'm/s'),
    'twist.twist.angular.z': (MAX_YAW_RATE, 'rad/s'),
    # The 6-DOF plant's (the controller reads them with plant: 6dof).
    'pose.pose.position.z': (MAX_DEPTH, 'm'), 'twist.twist.linear.z': (MAX_SPEED, 'm/s'),
    'twist.twist.angular.x': (MAX_YAW_RATE, 'rad/s'),
    'twist.twist.angular.y': (MAX_YAW_RATE, 'rad/s'),
}


class Rejection(NamedTuple):
    """Why an input was refused: the offending field, its value and a sentence."""

    field: str
    value: object
    reason: str

    def __str__(self) -> str:
        """Return the sentence (it names the field and the value)."""
        return self.reason


def validate_odometry(fields: Mapping[str, float], quaternion: Sequence[float], stamp_ns: int,
                      last_stamp_ns: Optional[int], max_stamp_jump_s: float,
                      quaternion_tolerance: float = QUATERNION_TOLERANCE
                      ) -> Optional[Rejection]:
    """
    Check one odometry sample; return None when it is usable, else the :class:`Rejection`.

    Parameters
    ----------
    fields : mapping of str to float
        The numeric fields the controller reads, by message field name
        (``pose.pose.position.x``, ..., ``twist.twist.angular.z``) [m, m/s, rad/s]; those of
        :data:`ODOMETRY_BOUNDS` must be within their bound.
    quaternion : sequence of 4 floats
        Orientation ``(x, y, z, w)``; its norm must be 1 within ``quaternion_tolerance``.
    stamp_ns : int
        Header stamp of the sample [ns].
    last_stamp_ns : int or None
        Stamp of the last accepted sample [ns] (None: no baseline, any stamp is accepted). An
        equal stamp is accepted (the lockstep simulator resends overdue odometry).
    max_stamp_jump_s : float
        Largest accepted step forward from ``last_stamp_ns`` [s].
    quaternion_tolerance : float
        Largest accepted ``|norm - 1|``.

    Returns
    -------
    Rejection or None
        The first problem found, naming the field and its value.

    """
    names = ('x', 'y', 'z', 'w')
    for name, value in list(fields.items()) + [
            (f'pose.pose.orientation.{n}', q) for n, q in zip(names, quaternion)]:
        if not math.isfinite(float(value)):
            return Rejection(name, value, f'{name} is {float(value)!r} (not finite)')
        bound = ODOMETRY_BOUNDS.get(name)
        if bound is not None:
            problem = check_value(name, value, *bound)
            if problem is not None:
                return Rejection(name, value, problem.reason)
    norm = math.sqrt(sum(float(q) * float(q) for q in quaternion))
    if abs(norm - 1.0) > quaternion_tolerance:
        return Rejection('pose.pose.orientation', norm,
                         f'pose.pose.orientation has norm {norm!r}, not 1 '
                         f'(tolerance {quaternion_tolerance!r})')
    if last_stamp_ns is not None:
        step_s = (int(stamp_ns) - int(last_stamp_ns)) * 1e-9
        if step_s < 0.0:
            return Rejection('header.stamp', stamp_ns * 1e-9,
                             f'header.stamp {stamp_ns * 1e-9!r} s goes backwards (last '
                             f'accepted {last_stamp_ns * 1e-9!r} s)')
        if step_s > max_stamp_jump_s:
            return Rejection('header.stamp', stamp_ns * 1e-9,
                             f'header.stamp {stamp_ns * 1e-9!r} s jumps {step_s!r} s ahead of '
                             f'the last accepted {last_stamp_ns * 1e-9!r} s (max_stamp_jump '
                             f'{max_stamp_jump_s!r} s)')
    return None


class OdometryGate:
    """
    :func:`validate_odometry` with the stamp baseline kept: the last accepted stamp.

    ``resync_after`` consecutive samples refused only for their stamp (a restarted odometry
    source counting from 0 again, a clock that was set) make the next such sample the new
    baseline, with ``resynchronised`` set; an isolated bad stamp stays refused.

    Parameters
    ----------
    max_stamp_jump_s : float
        Largest accepted step forward from the last accepted stamp [s].
    resync_after : int
        Consecutive stamp refusals after which the stamps are re-synchronised.

    """

    def __init__(self, max_stamp_jump_s: float, resync_after: int = 10) -> None:
        self.max_stamp_jump_s = float(max_stamp_jump_s)
        self.resync_after = int(resync_after)
        self.last_stamp_ns: Optional[int] = None
        self.stamp_refusals = 0
        self.resynchronised = False

    def reset(self) -> None:
        """Forget the baseline: the next finite sample is accepted whatever its stamp."""
        self.last_stamp_ns = None
        self.stamp_refusals = 0

    def check(self, fields: Mapping[str, float], quaternion: Sequence[float],
              stamp_ns: int) -> Optional[Rejection]:
        """Validate one sample (see :func:`validate_odometry`); accepted: it is the baseline."""
        self.resynchronised = False
        rejection = validate_odometry(fields, quaternion, stamp_ns, self.last_stamp_ns,
                                      self.max_stamp_jump_s)
        if rejection is not None and rejection.field == 'header.stamp':
            self.stamp_refusals += 1
            if self.stamp_refusals <= self.resync_after:
                return rejection
            self.resynchronised = True
        elif rejection is not None:
            return rejection
        self.stamp_refusals = 0
        self.last_stamp_ns = int(stamp_ns)
        return None


class RateMonitor:
    """
    The measured rate of a stream of stamps (odometry), over its last ``count`` samples.

    A controller declares the odometry rate it was tuned for; this says when the samples come
    slower (issue 15: the controller warns with the measured rate).
    """

    def __init__(self, count: int = 20) -> None:
        self.count = int(count)
        self._stamps: deque = deque(maxlen=self.count)

    def add(self, stamp_ns: int) -> None:
        """Record one sample's stamp [ns] (repeated or older stamps are ignored)."""
        if self._stamps and int(stamp_ns) <= self._stamps[-1]:
            return
        self._stamps.append(int(stamp_ns))

    def reset(self) -> None:
        """Forget the samples (after an odometry timeout)."""
        self._stamps.clear()

    def rate(self) -> Optional[float]:
        """Return the rate [Hz] over the window, or None before it is full."""
        if len(self._stamps) < self.count:
            return None
        return (len(self._stamps) - 1) / ((self._stamps[-1] - self._stamps[0]) * 1e-9)

    def slower_than(self, declared_hz: float, tolerance: float = 0.8) -> Optional[float]:
        """Return the measured rate when it is below ``tolerance`` x ``declared_hz``, else None."""
        rate = self.rate()
        if declared_hz > 0 and rate is not None and rate < tolerance * declared_hz:
            return rate
        return None
