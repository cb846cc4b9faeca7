"""
Issue 23: each node executable stopped by SIGTERM or SIGINT at any moment exits 0, quietly.

10 stops per executable in the suite, 70 in all (``AUV_SMC_ROS_STOPS=50`` for the 350 stops of
the soak, about 6.5 min; every node spun by ``common.run_node``: the five nodes of the stack,
the allocator and the trial node; recorder and player have their own loops), each process
started as ``ros2 run`` starts it (the console script's two lines) with the package's config
files, in a namespace of its own, several at once. The moment is drawn from a seeded generator:
half of the stops come 0-3 s after the start (imports, start-up), half 0-2 s after the node's
"ready" line while this test drives it: odometry at 20 Hz, and for the lifecycle nodes
transitions (configure, activate, deactivate, cleanup) at about 5 Hz, for the supervisors
FollowWaypoints goals at about 2 Hz, so a stop can come mid-transition and mid-goal. The signal
(SIGTERM or SIGINT) is drawn too. Every stop must end with status 0 and no "internal error",
traceback or KeyboardInterrupt; only a signal within the interpreter's own start-up, before
any code of the package ran, may end the process as Python does (``_verdict``).
"""

import os
from pathlib import Path
import random
import signal
import subprocess
import sys
import time

import pytest
from test_faults_signals_early import _verdict

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / 'config'
STOPS = int(os.environ.get('AUV_SMC_ROS_STOPS', '10'))
AT_ONCE = 5
FILES = {'simulator': ('remus100.yaml', 'simulator.yaml'), 'supervisor': ('supervisor.yaml',),
         'controller': ('remus100.yaml', 'controller.yaml'), 'allocator': (), 'trial': ()}
KINDS = ('simulator', 'controller', 'supervisor', 'managed_controller', 'managed_supervisor',
         'allocator', 'trial')


class _Stop:
    """One process, its moment and its signal."""

    def __init__(self, kind: str, index: int, rng: random.Random, workdir: Path, env):
        self.kind, self.namespace = kind, f'/stop_{kind}_{index}'
        self.after_ready = bool(index % 2)
        self.delay_s = rng.uniform(0.0, 2.0 if self.after_ready else 3.0)
        self.number = rng.choice((signal.SIGTERM, signal.SIGINT))
        self.log = workdir / f'{kind}_{index}.log'
        base = kind.replace('managed_', '')
        args = ['--ros-args', '-r', f'__ns:={self.namespace}']
        for name in FILES[base]:
            args += ['--params-file', str(CONFIG / name)]
        code = (f'import sys; from auv_smc_ros.nodes.entry_points import {kind}; '
                f'sys.exit({kind}())')
        with open(self.log, 'w') as out:
            self.process = subprocess.Popen([sys.executable, '-c', code] + args, stdout=out,
                                            stderr=subprocess.STDOUT, env=env,
                                            cwd=str(workdir))
        self.started = time.monotonic()
        self.ready_at = None
        self.signalled = False

    def due(self, now: float) -> bool:
        if self.signalled:
            return False
        if self.after_ready:
            if self.ready_at is None and 'ready' in self.log.read_text():
                self.ready_at = now
            base = self.ready_at
        else:
            base = self.started
        return base is not None and now - base >= self.delay_s


class _Driver:
    """Odometry, lifecycle transitions and goals for the processes of a batch."""

    def __init__(self, context, rng: random.Random):
        from nav_msgs.msg import Odometry
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        self.node = Node('stop_driver', context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.rng, self.Odometry = rng, Odometry
        self.entities = {}
        self.ticks = 0

    def attach(self, stop: _Stop) -> None:
        from lifecycle_msgs.srv import ChangeState
        from nav2_msgs.action import FollowWaypoints
        from rclpy.action import ActionClient
        node, ns = self.node, stop.namespace
        entities = {'odom': node.create_publisher(self.Odometry, f'{ns}/odom', 10)}
        if stop.kind.startswith('managed_'):
            name = stop.kind.replace('managed_', '')
            entities['change'] = node.create_client(ChangeState, f'{ns}/{name}/change_state')
        if stop.kind.endswith('supervisor'):
            entities['goals'] = ActionClient(node, FollowWaypoints, f'{ns}/follow_waypoints')
        self.entities[stop] = entities

    def detach(self, stop: _Stop) -> None:
        entities = self.entities.pop(stop)
        self.node.destroy_publisher(entities['odom'])
        if 'change' in entities:
            self.node.destroy_client(entities['change'])
        if 'goals' in entities:
            entities['goals'].destroy()

    def tick(self) -> None:
        from geometry_msgs.msg import PoseStamped
        from lifecycle_msgs.msg import Transition
        from lifecycle_msgs.srv import ChangeState
        from nav2_msgs.action import FollowWaypoints
        self.ticks += 1
        cycle = (Transition.TRANSITION_CONFIGURE, Transition.TRANSITION_ACTIVATE,
                 Transition.TRANSITION_DEACTIVATE, Transition.TRANSITION_CLEANUP)
        for entities in self.entities.values():
            msg = self.Odometry()
            msg.header.frame_id, msg.child_frame_id = 'odom_ned', 'base_link_frd'
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(self.ticks * 50_000_000,
                                                                    1_000_000_000)
            msg.pose.pose.orientation.w = 1.0
            entities['odom'].publish(msg)
            change = entities.get('change')
            if change is not None and change.service_is_ready() and self.rng.random() < 0.25:
                step = entities.setdefault('step', 0)
                entities['step'] = step + 1
                change.call_async(ChangeState.Request(
                    transition=Transition(id=cycle[step % len(cycle)])))
            goals = entities.get('goals')
            if goals is not None and goals.server_is_ready() and self.rng.random() < 0.1:
                pose = PoseStamped()
                pose.header.frame_id = 'odom_ned'
                pose.pose.position.x = self.rng.uniform(-20.0, 20.0)
                pose.pose.position.y = self.rng.uniform(-20.0, 20.0)
                goals.send_goal_async(FollowWaypoints.Goal(poses=[pose]))

    def close(self) -> None:
        for stop in list(self.entities):
            self.detach(stop)
        self.executor.shutdown()
        self.node.destroy_node()


def _batch(stops, driver: _Driver, wall_s: float = 120.0):
    """Drive and signal a batch of processes; return their exit codes."""
    for stop in stops:
        driver.attach(stop)
    deadline = time.monotonic() + wall_s
    next_tick = time.monotonic()
    while time.monotonic() < deadline and any(s.process.poll() is None for s in stops):
        now = time.monotonic()
        if now >= next_tick:
            driver.tick()
            next_tick = now + 0.05
        for stop in stops:
            if stop.due(now) or (stop.process.poll() is None and stop.after_ready
                                 and now - stop.started > 60.0 and not stop.signalled):
                stop.process.send_signal(stop.number)
                stop.signalled = True
        driver.executor.spin_once(timeout_sec=0.01)
    codes = []
    for stop in stops:
        if stop.process.poll() is None:
            stop.process.kill()
        codes.append(stop.process.wait())
        driver.detach(stop)
    return codes


@pytest.mark.parametrize('kind', KINDS)
def test_stops_at_random_moments_exit_0(kind, interface_prefix, tmp_path):
    import rclpy
    from rclpy.context import Context
    env = interface_prefix.environment(dict(os.environ))
    interface_prefix.activate()
    context = Context()
    rclpy.init(context=context)
    rng = random.Random(2300 + KINDS.index(kind))
    driver = _Driver(context, random.Random(rng.random()))
    results = []
    try:
        for first in range(0, STOPS, AT_ONCE):
            stops = [_Stop(kind, i, rng, tmp_path, env) for i in range(first, first + AT_ONCE)]
            codes = _batch(stops, driver)
            results += [(s, code) for s, code in zip(stops, codes)]
    finally:
        driver.close()
        context.try_shutdown()
        interface_prefix.deactivate()
    verdicts = [(s.number, round(s.delay_s, 2), s.after_ready,
                 _verdict(code, s.log.read_text(), s.number)) for s, code in results]
    bad = [v for v in verdicts if v[3] not in ('clean', 'python')]
    assert len(results) == STOPS and not bad, bad
    # The moments reached the running node: the stops after "ready" were clean stops of it.
    assert all(v[3] == 'clean' for v in verdicts if v[2]), verdicts
