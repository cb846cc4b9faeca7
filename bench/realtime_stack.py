"""
The real-time stack as a user starts it: three node processes, CPU hogs, goals through Nav2.

What ``ros2 run`` (or ``simulated_mission.launch.xml``) starts: the simulator in real time
(``config/simulator.yaml``), the supervisor and the controller on its ``/clock``
(``use_sim_time``), each ``python -m auv_smc_ros.nodes.<node>`` with the package's parameter
files; here with :class:`CpuHogs` (busy-loop subprocesses) beside them. A client node in this
process sends NavigateToPose goals one after the other (as nav2_simple_commander's
``goToPose``), waits for each result, and watches what goes over the topics: the largest
command (``wrench_cmd``), the largest yaw rate (``odom``) and the nodes' ``/diagnostics``.
:func:`offline_goals` flies the same goals offline (the pure core, same chain of start states)
for the reference figures; :func:`~realtime_stops.sigterm_stops` stops node processes with
SIGTERM (or SIGINT) at random moments and counts the "internal error" lines.

Used by ``realtime_load.py`` (the bench item) and ``test/test_ros_realtime_load.py``. The
nav2_msgs of ``test/interfaces`` are built (cached) and made importable by :func:`nav2_prefix`.
"""

import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import time
from typing import Dict, List, Optional, Sequence

import numpy as np
from realtime_stops import BUG_MARKERS, sigterm_stops, stop_processes

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / 'config'
#: The nodes of the stack, in start order.
NODES = ('simulator', 'supervisor', 'controller')
#: Goals of the 20-goal run [m, NED]: hops of 3 to 8 m in every direction from the origin.
GOALS = ((6.0, 0.0), (6.0, 5.0), (1.0, 7.0), (-3.0, 3.0), (-3.0, -3.0), (2.0, -5.0),
         (7.0, -2.0), (4.0, 3.0), (0.0, 0.0), (-5.0, 1.0), (-2.0, 6.0), (3.0, 9.0),
         (8.0, 6.0), (5.0, 1.0), (0.0, -4.0), (-4.0, -6.0), (-7.0, -1.0), (-3.0, 2.0),
         (1.0, 2.0), (0.0, 0.0))
STATUS_SUCCEEDED = 4
#: The counters of the nodes' /diagnostics a run reports.
COUNTERS = ('missed_deadlines', 'stale_odometry', 'missed_periods', 'skipped_periods',
            'dropped_time', 'late_commands', 'stale_commands', 'command_timeouts',
            'plant_faults', 'clipped_wrenches', 'clipped_surge', 'clipped_yaw', 'commands',
            'steps', 'real_time_ratio', 'max_surge_force', 'max_yaw_torque', 't')


def nav2_prefix():
    """Build (or take from the cache) nav2_msgs and make it importable; return the prefix."""
    sys.path.insert(0, str(ROOT / 'test'))
    from interfaces import build
    prefix = build.ensure_built()
    prefix.activate()
    return prefix


class CpuHogs:
    """``count`` busy-loop subprocesses for the duration of a ``with`` block."""

    def __init__(self, count: int = 2) -> None:
        self.count = int(count)
        self.processes: List[subprocess.Popen] = []

    def __enter__(self) -> 'CpuHogs':
        self.processes = [subprocess.Popen([sys.executable, '-c', 'while True: pass'])
                          for _ in range(self.count)]
        return self

    def __exit__(self, *exc) -> None:
        for process in self.processes:
            process.kill()
        for process in self.processes:
            process.wait()


def node_command(name: str, params: Sequence[str] = ()) -> List[str]:
    """Return the command line of one node of the stack (its config files, ``-p`` params)."""
    files = {'simulator': ('remus100.yaml', 'simulator.yaml'),
             'supervisor': ('supervisor.yaml',),
             'controller': ('remus100.yaml', 'controller.yaml')}[name]
    # As ros2 run starts it: the entry point handles stop signals before the imports.
    args = [sys.executable, '-m', 'auv_smc_ros.nodes.entry_points', name, '--ros-args']
    for file in files:
        args += ['--params-file', str(CONFIG / file)]
    if name != 'simulator':
        args += ['-p', 'use_sim_time:=true']
    for param in params:
        args += ['-p', param]
    return args


class Stack:
    """
    The three node processes and a client node (NavigateToPose goals, topic statistics).

    Parameters
    ----------
    workdir : Path
        Where the nodes' logs go.
    real_time_factor : float
        The simulator's ``real_time_factor``.
    env : dict
        The nodes' environment (with nav2_msgs on the paths, the ROS domain).
    params : dict of str to list of str, optional
        Extra ``NAME:=VALUE`` per node.

    """

    def __init__(self, workdir: Path, real_time_factor: float, env: Dict[str, str],
                 params: Optional[Dict[str, Sequence[str]]] = None) -> None:
        self.workdir = Path(workdir)
        self.factor = float(real_time_factor)
        self.env = dict(env, PYTHONUNBUFFERED='1')
        self.params = dict(params or {})
        self.processes: Dict[str, subprocess.Popen] = {}
        self.names = NODES
        self.logs: Dict[str, Path] = {}
        self.max_tau = [0.0, 0.0]
        self.max_r = 0.0
        self.position = None
        self.odom_t = math.nan
        self.diagnostics: Dict[str, Dict[str, str]] = {}
        self.reports: Dict[str, List[Dict[str, str]]] = {}
        self.warnings: List[str] = []

    # Processes ---------------------------------------------------------------------------
    def start_node(self, name: str, log_name: Optional[str] = None) -> subprocess.Popen:
        """Start one node process (its output in ``workdir/<log_name>.log``)."""
        params = list(self.params.get(name, ()))
        if name == 'simulator':
            params.append(f'real_time_factor:={self.factor!r}')
        path = self.workdir / f'{log_name or name}.log'
        log = open(path, 'w')
        process = subprocess.Popen(node_command(name, params), stdout=log,
                                   stderr=subprocess.STDOUT, env=self.env, cwd=str(ROOT))
        log.close()
        self.processes[name] = process
        self.logs[name] = path
        return process

    def __enter__(self) -> 'Stack':
        import rclpy
        from rclpy.context import Context
        for name in NODES:
            self.start_node(name)
        self.context = Context()
        rclpy.init(context=self.context)
        self._client_node()
        return self

    def __exit__(self, *exc) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()
        self.exit_codes = stop_processes(list(self.processes.values()))

    def _client_node(self) -> None:
        from auv_smc_ros.nodes import qos
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import WrenchStamped
        from nav2_msgs.action import NavigateToPose
        from nav_msgs.msg import Odometry
        from rclpy.action import ActionClient
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        self.NavigateToPose = NavigateToPose
        self.node = Node('load_client', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.node.create_subscription(WrenchStamped, 'wrench_cmd', self._on_wrench, qos.STREAM)
        self.node.create_subscription(Odometry, 'odom', self._on_odom, qos.ODOM_INPUT)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diagnostics,
                                      qos.DIAGNOSTICS)
        self.navigate = ActionClient(self.node, NavigateToPose, 'navigate_to_pose')

    def _on_wrench(self, msg) -> None:
        self.max_tau[0] = max(self.max_tau[0], abs(msg.wrench.force.x))
        self.max_tau[1] = max(self.max_tau[1], abs(msg.wrench.torque.z))

    def _on_odom(self, msg) -> None:
        self.max_r = max(self.max_r, abs(msg.twist.twist.angular.z))
        self.position = (msg.pose.pose.position.x, msg.pose.pose.position.y)
        self.odom_t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9

    def _on_diagnostics(self, msg) -> None:
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            self.diagnostics[status.name] = values
            self.reports.setdefault(status.name, []).append(values)
            if status.level != b'\x00':
                self.warnings.append(f'{status.name}: {status.message}')

    def figures(self) -> dict:
        """
        Return what the nodes reported: the worst and median command age p99, the counters.

        Each report's ``command_age_p99`` covers the node's last 1000 commands (10 s at
        100 Hz); the counters are the last report's (the nodes count from their start).
        """
        out = {}
        for node in ('/simulator', '/controller'):
            reports = self.reports.get(node, [])
            ages = [float(r['command_age_p99']) for r in reports
                    if math.isfinite(float(r.get('command_age_p99', 'nan')))]
            last = reports[-1] if reports else {}
            out[node.strip('/')] = {
                'reports': len(reports),
                'command_age_p99_worst_s': max(ages) if ages else math.nan,
                'command_age_p99_median_s': percentile(ages, 50),
                **{key: float(last[key]) for key in COUNTERS if key in last}}
        return out

    def spin_until(self, condition, wall_s: float) -> bool:
        """Spin the client until ``condition()`` or ``wall_s`` seconds; return the condition."""
        deadline = time.monotonic() + wall_s
        while not condition() and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.02)
        return bool(condition())

    def wait_ready(self, wall_s: float = 60.0) -> None:
        """Wait for the action server and the first odometry; RuntimeError naming the logs."""
        if not self.spin_until(lambda: self.navigate.server_is_ready()
                               and self.position is not None, wall_s):
            raise RuntimeError(f'the stack did not come up in {wall_s} s: '
                               + self.log_tail())

    def log_tail(self, chars: int = 1500) -> str:
        """Return the end of every node's log."""
        return '\n'.join(f'--- {name}\n{path.read_text()[-chars:]}'
                         for name, path in self.logs.items() if path.exists())

    # Goals -------------------------------------------------------------------------------
    def go_to(self, x: float, y: float, limit_sim_s: float = 90.0) -> dict:
        """Send one NavigateToPose goal, wait for its result; return status and wall time."""
        started, sim_started = time.monotonic(), self.odom_t
        sent = self.navigate.send_goal_async(self.NavigateToPose.Goal(pose=_pose(x, y)))
        wall_limit = limit_sim_s / self.factor + 10.0
        if not self.spin_until(sent.done, 10.0) or not sent.result().accepted:
            return {'goal': [x, y], 'status': 'not accepted', 'wall_s': 0.0}
        result = sent.result().get_result_async()
        self.spin_until(result.done, wall_limit)
        wall = time.monotonic() - started
        if not result.done():
            cancel = sent.result().cancel_goal_async()
            self.spin_until(lambda: cancel.done() and result.done(), 5.0)
            return {'goal': [x, y], 'status': 'timed out', 'wall_s': wall}
        status = result.result().status
        return {'goal': [x, y], 'status': 'succeeded' if status == STATUS_SUCCEEDED
                else f'status {status}: {result.result().result.error_msg}',
                'wall_s': wall, 'sim_s': self.odom_t - sim_started, 'end': list(self.position)}

    def bug_lines(self) -> List[str]:
        """Return the lines of the nodes' logs that report a bug."""
        lines = []
        for path in self.logs.values():
            if path.exists():
                lines += [line for line in path.read_text().splitlines()
                          if any(marker in line for marker in BUG_MARKERS)]
        return lines


def offline_goals(goals: Sequence[Sequence[float]], limit_s: float = 90.0,
                  limits=None) -> dict:
    """
    Fly ``goals`` offline one after the other (ros_dp, 100 Hz), as the stack flies them.

    Each goal starts from the state where the previous one was reached (in its ball, as the
    supervisor's success), with the controller's actuator ``limits`` (default: the node's
    default, the vehicle's); returns per goal the time taken and the largest |tau_u|, |tau_r|
    and |r|.
    """
    from auv_smc_ros.core.control.command import vehicle_limits
    from auv_smc_ros.core.guidance.goal_plan import BALL_TOLERANCE
    from auv_smc_ros.core.guidance.waypoints import Mission
    from auv_smc_ros.core.scenario import load_scenario
    base = load_scenario('ros_dp').with_overrides(
        limits=vehicle_limits() if limits is None else limits)
    state = np.zeros(6)
    rows = []
    for goal in goals:
        mission = Mission(np.array([goal], dtype=float), base.mission.acceptance_radius,
                          base.mission.final_radius)
        run = base.with_overrides(mission=mission, initial_state=tuple(state),
                                  duration=float(limit_s)).run()
        distance = np.hypot(run.state[:, 0] - goal[0], run.state[:, 1] - goal[1])
        inside = np.nonzero(distance <= mission.final_radius + BALL_TOLERANCE)[0]
        end = int(inside[0]) if inside.size else len(run.t) - 1
        rows.append({'goal': list(goal), 'reached': bool(inside.size),
                     't_s': float(run.t[end]),
                     'max_tau_u': float(np.abs(run.tau[:end + 1, 0]).max()),
                     'max_tau_r': float(np.abs(run.tau[:end + 1, 1]).max()),
                     'max_r': float(np.abs(run.state[:end + 1, 5]).max())})
        state = run.state[end].copy()
    return {'goals': rows, 'max_r': max(r['max_r'] for r in rows),
            'max_tau_u': max(r['max_tau_u'] for r in rows),
            'max_tau_r': max(r['max_tau_r'] for r in rows)}


def load_run(workdir: Path, factor: float, goals: Sequence[Sequence[float]], env: Dict[str, str],
             stops: int = 0, hogs: int = 2, limit_sim_s: float = 90.0, seed: int = 0,
             sigint_stops: int = 0, max_delay_s: float = 3.0) -> dict:
    """
    Fly ``goals`` through the three-process stack at ``factor`` beside ``hogs`` CPU hogs.

    Then, with a long goal in progress, ``stops`` SIGTERM stops and ``sigint_stops`` SIGINT
    stops (:func:`~realtime_stops.sigterm_stops`, delays up to ``max_delay_s``).
    Returns the goals' results, the largest command and yaw rate seen on the topics, the
    nodes' /diagnostics figures, the same goals offline, the bug lines of the logs, the stops,
    the exit codes of the final SIGTERM and the load averages before and after.
    """
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    offline = offline_goals(goals, limit_s=limit_sim_s)
    before = load_average()
    started = time.monotonic()
    with CpuHogs(hogs):
        with Stack(workdir, factor, env) as stack:
            stack.wait_ready()
            results = [stack.go_to(x, y, limit_sim_s) for x, y in goals]
            figures = stack.figures()
            max_tau, max_r = list(stack.max_tau), stack.max_r
            bugs = stack.bug_lines()
            stopped = interrupted = None
            if stops or sigint_stops:
                stack.navigate.send_goal_async(stack.NavigateToPose.Goal(
                    pose=_pose(40.0, 40.0)))   # keeps the stack busy while nodes are stopped
            if stops:
                stopped = sigterm_stops(stack, stops, seed=seed, max_delay_s=max_delay_s,
                                        restart_last=False)
            if sigint_stops:
                interrupted = sigterm_stops(stack, sigint_stops, seed=seed + 1,
                                            sig=signal.SIGINT, max_delay_s=max_delay_s,
                                            first_turn=(stops + 1) // 2, restart_last=False)
            during = load_average()
        exit_codes = stack.exit_codes
    bugs_at_exit = [line for line in stack.bug_lines() if line not in bugs]
    return {'real_time_factor': factor, 'hogs': hogs, 'goals': results,
            'succeeded': sum(r['status'] == 'succeeded' for r in results),
            'max_tau_u': max_tau[0], 'max_tau_r': max_tau[1], 'max_r': max_r,
            'offline': offline, 'nodes': figures, 'bug_lines': bugs + bugs_at_exit,
            'stops': stopped, 'sigint_stops': interrupted, 'exit_codes': exit_codes,
            'wall_s': time.monotonic() - started,
            'load_average': {'before': before, 'end': during, 'after': load_average()}}


def _pose(x: float, y: float):
    from geometry_msgs.msg import PoseStamped
    pose = PoseStamped()
    pose.header.frame_id = 'odom_ned'
    pose.pose.position.x, pose.pose.position.y = float(x), float(y)
    pose.pose.orientation.w = 1.0
    return pose


def load_average() -> List[float]:
    """Return the 1, 5 and 15 minute load averages (empty where the OS has none)."""
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except OSError:
        return []


def percentile(values: Sequence[float], q: float) -> float:
    """Return the ``q``-th percentile of ``values`` (NaN for none)."""
    return float(np.percentile(values, q)) if len(values) else math.nan
