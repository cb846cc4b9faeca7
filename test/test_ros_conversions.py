"""Message conversions and the serialised-stamp fast path of the plan."""

from auv_smc_ros.nodes.conversions import (header_stamp_and_body, odometry_to_state,
                                           path_to_points, points_to_path, state_to_odometry,
                                           time_to_ns, with_header_stamp, wrench_command,
                                           wrench_to_tau)
from builtin_interfaces.msg import Time
from nav_msgs.msg import Path
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

POINTS = np.array([[3.0, 0.0], [6.0, 0.5], [9.0, -1.0]])


def test_state_round_trip_and_reused_message():
    state = np.array([1.5, -2.0, 3.0, 0.4, -0.1, 0.05])
    fresh = state_to_odometry(state, 1_234_567_890_123)
    assert odometry_to_state(fresh) == pytest.approx(state, abs=1e-15)
    reused = state_to_odometry([0.0] * 6, 5)
    state_to_odometry(state, 1_234_567_890_123, out=reused)
    assert serialize_message(reused) == serialize_message(fresh)
    assert time_to_ns(fresh.header.stamp) == 1_234_567_890_123


def test_wrench_fields_and_reuse():
    msg = wrench_command(12.5, -3.25, Time(sec=4, nanosec=5))
    assert wrench_to_tau(msg).tolist() == [12.5, -3.25]
    again = wrench_command(1.0, 2.0, Time(sec=9), out=msg)
    assert again is msg and wrench_to_tau(msg).tolist() == [1.0, 2.0]


def test_plan_stamp_fast_path():
    first = serialize_message(points_to_path(POINTS, 10_000_000))
    stamp, body = header_stamp_and_body(first)
    assert stamp == 10_000_000
    restamped = with_header_stamp(first, 7_020_000_000)
    stamp2, body2 = header_stamp_and_body(restamped)
    assert stamp2 == 7_020_000_000 and body2 == body
    msg = deserialize_message(restamped, Path)
    assert time_to_ns(msg.header.stamp) == 7_020_000_000
    np.testing.assert_array_equal(path_to_points(msg), POINTS)
    # the poses keep headers of their own: restamping the Path leaves them alone
    assert time_to_ns(msg.poses[0].header.stamp) == 10_000_000
    other = serialize_message(points_to_path(POINTS[1:], 10_000_000))
    assert header_stamp_and_body(other)[1] != body


def test_fast_path_refuses_what_it_cannot_read():
    assert header_stamp_and_body(b'\x00\x00\x00\x00' + bytes(12)) == \
        (None, b'\x00\x00\x00\x00' + bytes(12))
    assert header_stamp_and_body(b'\x00\x01')[0] is None
    with pytest.raises(ValueError):
        with_header_stamp(b'\x00\x00\x00\x00' + bytes(12), 5)
