"""
Issue 23: a FollowWaypoints goal of 10^6 poses is refused before rclpy converts it to Python.

rclpy converted every pose of a goal request to Python objects before the goal callback (and
its count check) ran: 30 s or more of the supervisor's only thread. The goal requests now go
through nodes/goal_size_guard.py, which reads the sizes from the C message first. Checked on the
guard (its layout check, what it converts and what it refuses) and on the supervisor as
``ros2 run`` starts it: the goal is answered ``accepted: false`` with the reason in the log,
and the plan keeps following the odometry while it comes in (under 1 s of CPU spent on it).
"""

import os
from pathlib import Path
import struct
import subprocess
import sys
import threading
import time

from auv_smc_ros.nodes.goal_size_guard import RequestGuard, UnconvertedGoal
from auv_smc_ros.nodes.nav2_actions import _count_refusal
import pytest

ROOT = Path(__file__).resolve().parents[1]
MILLION = 10 ** 6
REASON = 'poses has 1000000 poses; at most 10000 are accepted'


def _serialised(request_type, count: int) -> bytes:
    """Return a serialised request of ``count`` poses (x = 1.5) without building them all."""
    from geometry_msgs.msg import PoseStamped
    from rclpy.serialization import serialize_message

    def of(n):
        request = request_type()
        request.goal_id.uuid = list(range(16))
        request.goal.poses = [PoseStamped() for _ in range(n)]
        for pose in request.goal.poses:
            pose.pose.position.x = 1.5
        return serialize_message(request)
    none, one, two = of(0), of(1), of(2)
    # The count is the last 4 bytes of the empty request; a pose after the first is 72 bytes.
    return none[:-4] + struct.pack('<I', count) + one[len(none):] + \
        two[len(one):] * (count - 1)


@pytest.fixture
def request_type(ros_interfaces):
    from nav2_msgs.action import FollowWaypoints
    return FollowWaypoints.Impl.SendGoalService.Request


def test_the_guard_converts_a_goal_within_the_limits(request_type):
    from rclpy.serialization import deserialize_message
    guard = RequestGuard.checked(request_type, _count_refusal)
    assert guard is not None
    for count in (0, 1, 3, 10000):
        taken = deserialize_message(_serialised(request_type, count), guard.request_type)
        assert isinstance(taken, request_type)
        assert len(taken.goal.poses) == count and list(taken.goal_id.uuid) == list(range(16))
        assert all(pose.pose.position.x == 1.5 for pose in taken.goal.poses)
    assert guard.refused == 0


@pytest.mark.parametrize('count, loops, reason', [
    (MILLION, 0, REASON),
    (10001, 0, 'poses has 10001 poses'),
    (2, 2 ** 32 - 1, 'number_of_loops 4294967295 make 8589934592 way-points'),
])
def test_the_guard_refuses_a_goal_by_its_size_without_converting_it(
        request_type, count, loops, reason):
    from rclpy.serialization import deserialize_message
    guard = RequestGuard.checked(request_type, _count_refusal)
    data = bytearray(_serialised(request_type, count))
    data[4 + 16:4 + 20] = struct.pack('<I', loops)      # number_of_loops
    start = time.perf_counter()
    taken = deserialize_message(bytes(data), guard.request_type)
    took_s = time.perf_counter() - start
    assert isinstance(taken.goal, UnconvertedGoal) and reason in taken.goal.reason
    assert (taken.goal.count, taken.goal.number_of_loops) == (count, loops)
    assert list(taken.goal_id.uuid) == list(range(16)) and guard.refused == 1
    # rmw's deserialisation into the C message is all that is left (rclpy's conversion of
    # 10^6 poses took 30-190 s): a loose bound, the machine may be loaded.
    assert took_s < 10.0, took_s


def test_a_guard_for_another_layout_is_not_made(ros_interfaces):
    from nav2_msgs.action import NavigateToPose
    assert RequestGuard.checked(NavigateToPose.Impl.SendGoalService.Request,
                                _count_refusal) is None


class _Odometry:
    """Publish odometry at 20 Hz from a thread; note the wall time of each plan received."""

    def __init__(self, context):
        from nav_msgs.msg import Odometry, Path
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        self.node = Node('guard_odometry', context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.arrivals = []
        latched = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.node.create_subscription(Path, 'plan', lambda _: self.arrivals.append(
            time.monotonic()), latched)
        self.pub = self.node.create_publisher(Odometry, 'odom', 10)
        self.Odometry = Odometry
        self.count = 0
        self.node.create_timer(0.05, self.tick)
        self.running = True
        self.thread = threading.Thread(target=self.spin, daemon=True)
        self.thread.start()

    def tick(self):
        self.count += 1
        msg = self.Odometry()
        msg.header.frame_id, msg.child_frame_id = 'odom_ned', 'base_link_frd'
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(self.count * 50_000_000,
                                                                1_000_000_000)
        msg.pose.pose.orientation.w = 1.0
        self.pub.publish(msg)

    def spin(self):
        while self.running:
            self.executor.spin_once(timeout_sec=0.05)

    def close(self):
        self.running = False
        self.thread.join(timeout=10.0)
        self.executor.shutdown()
        self.node.destroy_node()


def _largest_gap(arrivals, start, end):
    times = [t for t in arrivals if start <= t <= end]
    return max((b - a for a, b in zip(times, times[1:])), default=float('inf'))


def test_the_supervisor_refuses_a_million_poses_and_keeps_following_the_odometry(
        interface_prefix, tmp_path):
    import rclpy
    from rclpy.context import Context
    env = interface_prefix.environment(dict(os.environ))
    log_path = tmp_path / 'supervisor.log'
    with open(log_path, 'w') as log:
        supervisor = subprocess.Popen(
            [sys.executable, '-m', 'auv_smc_ros.nodes.supervisor', '--ros-args',
             '--params-file', str(ROOT / 'config' / 'supervisor.yaml'),
             '-p', 'publish_every_update:=true'],
            stdout=log, stderr=subprocess.STDOUT, env=env)
    interface_prefix.activate()
    context = Context()
    rclpy.init(context=context)
    odometry = _Odometry(context)
    try:
        deadline = time.monotonic() + 60.0
        while len(odometry.arrivals) < 20 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert len(odometry.arrivals) >= 20, log_path.read_text()
        cpu_before = _cpu_seconds(supervisor.pid)
        sender = subprocess.run([sys.executable, str(ROOT / 'test' / 'stack' / 'big_goal.py'),
                                 str(MILLION)], capture_output=True, text=True, env=env,
                                timeout=180)
        assert sender.returncode == 0, sender.stdout + sender.stderr
        assert 'accepted: False' in sender.stdout, sender.stdout
        time.sleep(1.0)
        end = time.monotonic()
        cpu_s = _cpu_seconds(supervisor.pid) - cpu_before
        # The sender's own conversion and serialisation come first (a few seconds): the plan
        # kept following the odometry from the sender's start to the answer and after.
        gap = _largest_gap(odometry.arrivals, end - 1.0 - _seconds(sender.stdout), end)
        # The work is bounded: under 1 s of the supervisor's CPU (every thread, the 20 Hz
        # odometry included; 0.44 s measured), where rclpy's conversion took 30 s or more. The
        # longest wait for a plan is wall time on a shared machine (0.87-1.40 s measured at
        # load 16-19 on 2 cores: rmw's deserialisation into the C message), hence its loose bound.
        assert cpu_s < 1.0, (cpu_s, gap, sender.stdout)
        assert gap < 3.0, (gap, cpu_s, sender.stdout)
        text = log_path.read_text()
        assert f'follow_waypoints goal rejected: {REASON}; mission kept' in text, text
        assert supervisor.poll() is None
    finally:
        odometry.close()
        context.try_shutdown()
        interface_prefix.deactivate()
        supervisor.terminate()
        supervisor.wait(timeout=30)
    text = log_path.read_text()
    assert 'Traceback' not in text and 'internal error' not in text, text
    assert supervisor.returncode == 0, text


def _cpu_seconds(pid: int) -> float:
    """Return the CPU time (user and system, every thread) of process ``pid`` so far [s]."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def _seconds(output: str) -> float:
    """Return the sender's time from its start to the answer (its two lines) [s]."""
    sent = float(output.split('sent ', 1)[1].split(' in ', 1)[1].split(' s', 1)[0])
    answered = float(output.split('accepted: ', 1)[1].split(' in ', 1)[1].split(' s', 1)[0])
    return sent + answered
