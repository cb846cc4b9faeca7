"""
A FollowWaypoints goal refused by its size before rclpy converts it to Python objects.

rclpy's ``ActionServer`` takes a goal request from rcl as a C message and converts all of it to
Python objects (the request type's ``_CONVERT_TO_PY``) before the goal callback sees it: a goal
of 10^6 poses held the supervisor's only thread for 30 s or more (190 s on a loaded machine),
and only then did the count check (``nav2_actions``) refuse it. :class:`BoundedGoalServer`
takes goal requests with a stand-in type (:class:`RequestGuard`): the real type's C functions
(type support, create, destroy) and a converter of its own that first reads, with ``ctypes``,
the C message's ``goal_index``, ``number_of_loops`` and the length of ``poses``. A request the
size rule refuses is not converted: the goal callback gets an :class:`UnconvertedGoal` carrying
the reason, and refuses it as any other bad goal (logged, counted, ``accepted: false``).

What is left is rmw's own deserialisation of the sample into the C message (C code, before any
Python code can look at it: about 1 s for 10^6 poses on a loaded machine, see docs/faults.md).

The C layout read here is Jazzy's ``nav2_msgs/action/FollowWaypoints_SendGoal_Request``
(``goal_id``: 16 bytes; ``goal``: ``uint32 number_of_loops``, ``uint32 goal_index``, the
``poses`` sequence: data, size, capacity). :meth:`RequestGuard.checked` verifies it once, on a
request serialised by rclpy, before the guard is used; when it does not match (another
definition of the action) there is no guard and rclpy takes the goals itself.
"""

import ctypes
from dataclasses import dataclass
from typing import Callable, Optional

from geometry_msgs.msg import PoseStamped
from rclpy.action import ActionServer
from rclpy.serialization import deserialize_message, serialize_message
from rclpy.type_support import check_for_type_support

#: A message type's ``_CONVERT_TO_PY``: ``PyObject *convert(void *ros_message)``.
_CONVERTER = ctypes.CFUNCTYPE(ctypes.py_object, ctypes.c_void_p)
#: The same, called with the GIL held (the generated converter builds Python objects).
_CALL_CONVERTER = ctypes.PYFUNCTYPE(ctypes.py_object, ctypes.c_void_p)

_capsule_name = ctypes.pythonapi.PyCapsule_GetName
_capsule_name.restype, _capsule_name.argtypes = ctypes.c_char_p, [ctypes.py_object]
_capsule_pointer = ctypes.pythonapi.PyCapsule_GetPointer
_capsule_pointer.restype = ctypes.c_void_p
_capsule_pointer.argtypes = [ctypes.py_object, ctypes.c_char_p]
_new_capsule = ctypes.pythonapi.PyCapsule_New
_new_capsule.restype = ctypes.py_object
_new_capsule.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_void_p]


class _Sequence(ctypes.Structure):
    """A rosidl_runtime_c sequence: data, size, capacity."""

    _fields_ = [('data', ctypes.c_void_p), ('size', ctypes.c_size_t),
                ('capacity', ctypes.c_size_t)]


class _Goal(ctypes.Structure):
    """``nav2_msgs__action__FollowWaypoints_Goal`` (Jazzy)."""

    _fields_ = [('number_of_loops', ctypes.c_uint32), ('goal_index', ctypes.c_uint32),
                ('poses', _Sequence)]


class _SendGoalRequest(ctypes.Structure):
    """``nav2_msgs__action__FollowWaypoints_SendGoal_Request``: the goal id, the goal."""

    _fields_ = [('goal_id', ctypes.c_uint8 * 16), ('goal', _Goal)]


@dataclass(frozen=True)
class UnconvertedGoal:
    """A goal left in its C message: why it is refused, and the sizes read from it."""

    reason: str
    count: int = 0
    goal_index: int = 0
    number_of_loops: int = 0


@dataclass(frozen=True)
class _UnconvertedRequest:
    """What rclpy's goal handling reads of a request: its ``goal_id`` and ``goal``."""

    goal_id: object     #: unique_identifier_msgs/UUID
    goal: UnconvertedGoal


#: The size rule: ``(count, goal_index, number_of_loops)`` -> the reason to refuse, or None.
SizeRule = Callable[[int, int, int], Optional[str]]


class RequestGuard:
    """
    A stand-in for a FollowWaypoints ``SendGoal`` request type that converts only what passes.

    Parameters
    ----------
    request_type : type
        ``FollowWaypoints.Impl.SendGoalService.Request``.
    refusal : callable
        The size rule: ``(count, goal_index, number_of_loops)`` -> reason or None.

    """

    def __init__(self, request_type, refusal: SizeRule) -> None:
        check_for_type_support(request_type)     # (the capsules are set on first use)
        meta = type(request_type)
        capsule = meta._CONVERT_TO_PY
        self._convert = _CALL_CONVERTER(_capsule_pointer(capsule, _capsule_name(capsule)))
        self._uuid_type = type(request_type().goal_id)
        self._refusal = refusal
        self.refused = 0
        self._callback = _CONVERTER(self._take)     # kept alive as long as the guard
        stand_in = type('BoundedSendGoalRequest', (), {
            '_TYPE_SUPPORT': meta._TYPE_SUPPORT,
            '_CREATE_ROS_MESSAGE': meta._CREATE_ROS_MESSAGE,
            '_DESTROY_ROS_MESSAGE': meta._DESTROY_ROS_MESSAGE,
            '_CONVERT_TO_PY': _new_capsule(ctypes.cast(self._callback, ctypes.c_void_p).value,
                                           b'auv_smc_ros.bounded_convert_to_py', None)})
        #: What rclpy's ``take_goal_request`` is given in place of the request type.
        self.request_type = stand_in()

    def _take(self, address: int):
        """Convert the C request at ``address`` unless the size rule refuses it."""
        try:
            request = _SendGoalRequest.from_address(address)
            goal = request.goal
            sizes = (int(goal.poses.size), int(goal.goal_index), int(goal.number_of_loops))
            reason = self._refusal(*sizes)
            if reason is None:
                return self._convert(address)
            self.refused += 1
            return _UnconvertedRequest(self._uuid_type(uuid=list(request.goal_id)),
                                       UnconvertedGoal(reason, *sizes))
        except BaseException as err:  # noqa: B902 - a ctypes callback must not raise
            return _UnconvertedRequest(self._uuid_type(), UnconvertedGoal(
                f'the goal request could not be read ({type(err).__name__}: {err})'[:300]))

    @classmethod
    def checked(cls, request_type, refusal: SizeRule) -> Optional['RequestGuard']:
        """Return a guard whose C layout was verified on a request rclpy serialised, or None."""
        try:
            probe = cls(request_type, lambda *sizes: 'probe {} {} {}'.format(*sizes))
            request = request_type()
            request.goal_id.uuid = list(range(16))
            request.goal.number_of_loops, request.goal.goal_index = 7, 2
            request.goal.poses = [PoseStamped() for _ in range(3)]
            request.goal.poses[2].pose.position.x = 1.5
            data = serialize_message(request)
            seen = deserialize_message(data, probe.request_type)
            if not isinstance(seen, _UnconvertedRequest) \
                    or seen.goal.reason != 'probe 3 2 7' \
                    or list(seen.goal_id.uuid) != list(range(16)):
                return None
            passed = cls(request_type, lambda *sizes: None)
            if deserialize_message(data, passed.request_type) != request:
                return None
        except Exception:  # noqa: B902 - any failure of the check: no guard
            return None
        return cls(request_type, refusal)


class BoundedGoalServer(ActionServer):
    """
    An rclpy ``ActionServer`` whose goal requests go through a :class:`RequestGuard`.

    ``size_rule`` is the guard's rule; without a verified guard (:meth:`RequestGuard.checked`)
    this is rclpy's server unchanged (``guard`` is None). The goal callback receives an
    :class:`UnconvertedGoal` for each request the rule refused.
    """

    def __init__(self, node, action_type, action_name, *args, size_rule: SizeRule,
                 **kwargs) -> None:
        self.guard = None      # (before rclpy's init adds the server to the node's waitables)
        super().__init__(node, action_type, action_name, *args, **kwargs)
        self.guard = RequestGuard.checked(action_type.Impl.SendGoalService.Request, size_rule)

    def take_data(self):
        """Take what is ready as rclpy does; a goal request through the guard."""
        if self.guard is None or not self._is_goal_request_ready:
            return super().take_data()
        self._is_goal_request_ready = False     # rclpy takes the rest (cancel, result, expiry)
        data = super().take_data()
        with self._lock:
            taken = self._handle.take_goal_request(self.guard.request_type)
        if all(taken):     # (None, None) when the take failed
            data['goal'] = taken
        return data


__all__ = ['BoundedGoalServer', 'RequestGuard', 'SizeRule', 'UnconvertedGoal']
