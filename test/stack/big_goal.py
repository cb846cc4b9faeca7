"""
Send one FollowWaypoints goal of N poses, built in C, and print the server's answer.

``python big_goal.py N [ACTION]`` (nav2_msgs importable: the built test interfaces). rclpy would
take about as long to convert a Python goal of 10^6 poses as the server did (30 s or more), so
the request is made with one pose and its C message is given N default poses
(``geometry_msgs__msg__PoseStamped__Sequence__init``) as rclpy converts it, just before it is
serialised and sent. Prints ``sent N poses in S s`` and then ``accepted: True|False in S s`` (or
``no answer``); exit status 0 once answered.
"""

import contextlib
import ctypes
import sys
import time

from geometry_msgs.msg import PoseStamped
from nav2_msgs.action import FollowWaypoints
import rclpy
from rclpy.action import ActionClient
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

_CONVERT_FROM_PY = ctypes.CFUNCTYPE(ctypes.c_bool, ctypes.py_object, ctypes.c_void_p)
_CALL_CONVERT_FROM_PY = ctypes.PYFUNCTYPE(ctypes.c_bool, ctypes.py_object, ctypes.c_void_p)


class _Sequence(ctypes.Structure):
    _fields_ = [('data', ctypes.c_void_p), ('size', ctypes.c_size_t),
                ('capacity', ctypes.c_size_t)]


class _Request(ctypes.Structure):
    """FollowWaypoints_SendGoal_Request: goal_id, number_of_loops, goal_index, poses."""

    _fields_ = [('goal_id', ctypes.c_uint8 * 16), ('number_of_loops', ctypes.c_uint32),
                ('goal_index', ctypes.c_uint32), ('poses', _Sequence)]


def _capsule_pointer(capsule) -> int:
    name = ctypes.pythonapi.PyCapsule_GetName
    name.restype, name.argtypes = ctypes.c_char_p, [ctypes.py_object]
    pointer = ctypes.pythonapi.PyCapsule_GetPointer
    pointer.restype, pointer.argtypes = ctypes.c_void_p, [ctypes.py_object, ctypes.c_char_p]
    return pointer(capsule, name(capsule))


@contextlib.contextmanager
def poses_in_c(count: int):
    """Within the block, a FollowWaypoints request converted to C gets ``count`` poses."""
    meta = type(FollowWaypoints.Impl.SendGoalService.Request)
    original = meta._CONVERT_FROM_PY
    convert = _CALL_CONVERT_FROM_PY(_capsule_pointer(original))
    library = ctypes.CDLL('libgeometry_msgs__rosidl_generator_c.so')
    init = library.geometry_msgs__msg__PoseStamped__Sequence__init
    init.restype, init.argtypes = ctypes.c_bool, [ctypes.c_void_p, ctypes.c_size_t]
    fini = library.geometry_msgs__msg__PoseStamped__Sequence__fini
    fini.restype, fini.argtypes = None, [ctypes.c_void_p]
    offset = _Request.poses.offset

    @_CONVERT_FROM_PY
    def fill(message, address):
        if not convert(message, address):
            return False
        fini(address + offset)
        return init(address + offset, count)

    new_capsule = ctypes.pythonapi.PyCapsule_New
    new_capsule.restype = ctypes.py_object
    new_capsule.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_void_p]
    meta._CONVERT_FROM_PY = new_capsule(ctypes.cast(fill, ctypes.c_void_p).value, b'fill', None)
    try:
        yield
    finally:
        meta._CONVERT_FROM_PY = original


def main(argv) -> int:
    """Send the goal, wait up to 120 s for the answer; print both."""
    count = int(argv[1])
    action = argv[2] if len(argv) > 2 else 'follow_waypoints'
    rclpy.init()
    node = Node('big_goal_client')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    client = ActionClient(node, FollowWaypoints, action)
    if not client.wait_for_server(timeout_sec=30.0):
        print('no server', flush=True)
        return 1
    pose = PoseStamped()
    pose.header.frame_id = 'odom_ned'
    start = time.monotonic()
    with poses_in_c(count):
        future = client.send_goal_async(FollowWaypoints.Goal(poses=[pose]))
    sent = time.monotonic()
    print(f'sent {count} poses in {sent - start:.2f} s', flush=True)
    executor.spin_until_future_complete(future, timeout_sec=120.0)
    if not future.done():
        print('no answer', flush=True)
        return 1
    print(f'accepted: {future.result().accepted} in {time.monotonic() - sent:.2f} s',
          flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv))
