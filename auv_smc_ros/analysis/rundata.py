"""
One recorded run, from a trajectory CSV or an MCAP bag, as a :class:`RunData`.

Two sources give the same arrays:

* a CSV of ``python -m auv_smc_ros simulate --trajectory FILE.csv`` (columns
  :data:`~auv_smc_ros.core.simulation.simulate.TRAJECTORY_COLUMNS`); the way-points are not in the
  file, so each one that was current is recovered from the logged error coordinates,
  ``p_sigma = (x + e cos(psi + beta), y + e sin(psi + beta))`` (the inverse of eq. (3)), unless
  they are given;
* an MCAP bag of the ROS nodes (topics matched by their last name component, so ``/auv/odom``
  is ``odom``): ``odom`` gives t and the state, ``wrench_cmd`` the command answering each
  odometry stamp, ``plan`` the remaining way-points. The mission is the first non-empty plan;
  at an odometry stamp the plan in effect is the last one stamped at or before it, and
  ``sigma = n - len(plan)``; an empty plan (or none yet) is idle, ``sigma = -1``. e and beta
  are computed from the odometry and the current plan point with eq. (3). A bag of a run with
  the navigation model active (issue 15) also holds ``odom/truth`` (the true state at every
  control instant) and ``control_tick``: then the state is the truth, and the plan in effect at
  an instant is the last one stamped at or before the odometry the controller had seen (the
  tick's ``time_ref``).

  A bag of an identification trial (``trial --nodes``, or one a team records at sea) has no
  plan: ``sigma`` is then the trial segment, from the trial node's reports on ``/diagnostics``
  (key ``trial_segment``, reported at each change, stamped with the first odometry of the new
  segment; -1 before the first and once the trial is over). Its ``actuator_cmd``
  (sensor_msgs/JointState, :mod:`~auv_smc_ros.nodes.actuator_io`: the propeller speed and
  rudder angle commands answering each odometry stamp) gives :attr:`RunData.actuators`; a bag
  holds no measurement of the actual propeller speed and rudder angle, so they are
  *reconstructed* from the commands through the actuator model's first-order lags and rudder
  rate limit (:func:`reconstruct_actuators`; the model's time constants, limits and slew rate,
  from rest at the first sample, as the simulator starts), and the actuators' wrench from them
  at the odometry velocity (still water). Where ``wrench_cmd`` is absent, ``tau`` is that
  wrench, as in a trajectory CSV of ``actuators: remus``.

Times are seconds from the first sample. Every problem with the file is a
:class:`RunDataError` with a one-line message naming it. A 6-DOF bag: :mod:`.depth_bag`.
"""

from dataclasses import dataclass
import functools
import os
from pathlib import Path
from typing import Dict, List, Optional, Tuple, Union

from auv_smc_ros.analysis.depth_bag import bag_depth_columns
from auv_smc_ros.bag.errors import BagError
from auv_smc_ros.bag.player import open_bag
from auv_smc_ros.bag.schema import normalize_type_name
from auv_smc_ros.bag.sqlite import is_sqlite
from auv_smc_ros.core.errors import ConfigError, InputError, ScenarioNotFoundError
from auv_smc_ros.core.geometry import error_coordinates
from auv_smc_ros.core.model.actuators import actuator_rates, actuator_wrench, RemusActuators
from auv_smc_ros.core.model.integrate import rk4_step
from auv_smc_ros.core.model.sixdof import PlantKind
from auv_smc_ros.core.model.vehicle import STATE_SIZE
from auv_smc_ros.core.resources import format_bytes, open_regular
from auv_smc_ros.core.runlog import IDLE, PlanLog, scenario_from_metadata, sigma_of_plan
from auv_smc_ros.core.simulation.depth_trajectory import DEPTH_COLUMNS, STERN_COLUMNS
from auv_smc_ros.core.simulation.simulate import ACTUATOR_COLUMNS, TRAJECTORY_COLUMNS
from auv_smc_ros.nodes.actuator_io import actuator_values, PROPELLER_JOINT, RUDDER_JOINT
from auv_smc_ros.nodes.conversions import (
    odometry_to_state, path_to_points, time_to_ns, wrench_to_tau)
from auv_smc_ros.nodes.messages import deserialize, message_class
import numpy as np
from rclpy.serialization import deserialize_message

#: eps_n used when neither the file nor the caller gives it [m] (the paper's 0.5 m).
DEFAULT_FINAL_RADIUS = 0.5
#: eps_i used when neither the file nor the caller gives it [m] (the paper's 1 m).
DEFAULT_ACCEPTANCE_RADIUS = 1.0

_MCAP_MAGIC = b'\x89MCAP0\r\n'
#: Largest trajectory CSV read [bytes]: parsed into Python floats, it takes about ten times that.
MAX_CSV_BYTES = 128 << 20
_TOPIC_TYPES = {'odom': 'nav_msgs/msg/Odometry', 'wrench_cmd': 'geometry_msgs/msg/WrenchStamped',
                'plan': 'nav_msgs/msg/Path', 'odom/truth': 'nav_msgs/msg/Odometry',
                'control_tick': 'sensor_msgs/msg/TimeReference',
                'actuator_cmd': 'sensor_msgs/msg/JointState'}
#: Topics read when they have this type and skipped otherwise (another stack's topic of the
#: same name is not an error): the actuator commands and the trial node's reports.
_OPTIONAL_TOPICS = ('actuator_cmd', 'diagnostics')
_DIAGNOSTICS_TYPE = 'diagnostic_msgs/msg/DiagnosticArray'
#: The key of the trial node's segment in its /diagnostics status.
TRIAL_SEGMENT_KEY = 'trial_segment'
#: Longest RK4 step of the actuator reconstruction [s] (the simulator's default).
RECONSTRUCTION_STEP = 0.01

PathLike = Union[str, Path]


class RunDataError(InputError):
    """A run file is missing, of an unknown kind, or not what it claims to be (one line)."""


def _readonly(array: np.ndarray, dtype=float) -> np.ndarray:
    out = np.array(array, dtype=dtype)
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class RunData:
    """
    The samples of one run, row k at time ``t[k]``, whatever the source.

    Parameters
    ----------
    t : ndarray, shape (K,)
        Time from the first sample [s].
    state : ndarray, shape (K, 6)
        ``[x, y, psi, u, v, r]`` [m, m, rad, m/s, m/s, rad/s], x north, y east (NED).
    tau : ndarray, shape (K, 2)
        Command ``(tau_u [N], tau_r [N m])`` applied from ``t[k]``; NaN where none is known.
    e, beta : ndarray, shape (K,)
        Distance [m] and bearing [rad] of the current way-point, eq. (3); NaN while idle.
    sigma : ndarray, shape (K,)
        Current way-point index (0-based), :data:`IDLE` while no way-point is active, n once
        the goal was declared failed (trajectory CSV; in a bag the empty plan is idle).
    waypoints : ndarray, shape (n, 2)
        The mission [m]; a row is NaN when the point could not be recovered.
    final_radius : float
        eps_n of the final neighbourhood [m].
    acceptance_radius : float
        eps_i of the intermediate balls [m].
    source : str
        Where the data came from.
    actuators : ndarray, shape (K, 8), optional
        With ``actuators: remus``: the columns
        :data:`~auv_smc_ros.core.simulation.simulate.ACTUATOR_COLUMNS` (a trajectory CSV; a
        bag with ``actuator_cmd``: the commands, and the states and wrench reconstructed
        from them, see the module notes).
    frame_id : str
        The world frame of the positions (the odometry's ``header.frame_id`` in a bag): the
        plots name their axes from it (``odom_ned``: x north, y east; ``odom``: x east,
        y north).
    goals : tuple of (float, ndarray)
        Every goal of a bag with several (:meth:`~auv_smc_ros.core.runlog.PlanLog.goals`):
        the time [s, from the first sample] it arrived and its way-points; empty otherwise.
    depth : ndarray, shape (K, 12), optional
        A 6-DOF run's depth columns
        (:data:`~auv_smc_ros.core.simulation.depth_trajectory.DEPTH_COLUMNS`: z, phi, theta, w,
        p, q, tau_q, z_ref, z_target, theta_ref, diving_mode, loitering).
    stern : ndarray, shape (K, 4), optional
        With the REMUS actuators, the stern planes' columns
        (:data:`~auv_smc_ros.core.simulation.depth_trajectory.STERN_COLUMNS`).

    """

    t: np.ndarray
    state: np.ndarray
    tau: np.ndarray
    e: np.ndarray
    beta: np.ndarray
    sigma: np.ndarray
    waypoints: np.ndarray
    final_radius: float = DEFAULT_FINAL_RADIUS
    acceptance_radius: float = DEFAULT_ACCEPTANCE_RADIUS
    source: str = ''
    actuators: Optional[np.ndarray] = None
    frame_id: str = 'odom_ned'
    goals: Tuple[Tuple[float, np.ndarray], ...] = ()
    depth: Optional[np.ndarray] = None
    stern: Optional[np.ndarray] = None

    def __post_init__(self) -> None:
        """Check the shapes and store read-only copies (the inputs are never changed)."""
        t = _readonly(self.t).reshape(-1)
        count = t.size
        shapes = {'state': (count, STATE_SIZE), 'tau': (count, 2), 'e': (count,),
                  'beta': (count,), 'sigma': (count,)}
        for name, shape in shapes.items():
            value = _readonly(getattr(self, name), np.int64 if name == 'sigma' else float)
            if value.shape != shape:
                raise RunDataError(f'{self.source or "run"}: {name} has shape {value.shape}, '
                                   f'expected {shape}')
            object.__setattr__(self, name, value)
        object.__setattr__(self, 't', t)
        object.__setattr__(self, 'waypoints', _readonly(self.waypoints).reshape(-1, 2))
        object.__setattr__(self, 'goals', tuple(
            (float(when), _readonly(points).reshape(-1, 2)) for when, points in self.goals))
        for name in ('final_radius', 'acceptance_radius'):
            value = float(getattr(self, name))
            if not (np.isfinite(value) and value > 0):
                raise RunDataError(f'{name} must be a finite number > 0, got {value!r}')
            object.__setattr__(self, name, value)
        if count == 0:
            raise RunDataError(f'{self.source or "run"}: no samples')
        if self.actuators is not None:
            value = _readonly(self.actuators)
            if value.shape != (count, len(ACTUATOR_COLUMNS)):
                raise RunDataError(f'{self.source or "run"}: actuators has shape {value.shape}, '
                                   f'expected {(count, len(ACTUATOR_COLUMNS))}')
            object.__setattr__(self, 'actuators', value)
        for name, names in (('depth', DEPTH_COLUMNS), ('stern', STERN_COLUMNS)):
            if getattr(self, name) is not None:
                value = _readonly(getattr(self, name))
                if value.shape != (count, len(names)):
                    raise RunDataError(f'{self.source or "run"}: {name} has shape '
                                       f'{value.shape}, expected {(count, len(names))}')
                object.__setattr__(self, name, value)

    @property
    def n(self) -> int:
        """Return the number of way-points of the mission."""
        return int(self.waypoints.shape[0])

    def radius(self, index: int) -> float:
        """Ball radius of way-point ``index`` [m]: eps_i, or eps_n for the last one."""
        return self.final_radius if index >= self.n - 1 else self.acceptance_radius

    def switch_times(self) -> np.ndarray:
        """Return the distinct times [s] at which sigma advanced to a later way-point."""
        before, after = self.sigma[:-1], self.sigma[1:]
        advanced = np.flatnonzero((before >= 0) & (after > before) & (after < max(self.n, 1)))
        return self.t[advanced + 1].copy()

    def misses(self) -> List[Tuple[float, int]]:
        """
        Return ``(t, index)`` of every way-point sigma passed while outside its ball.

        The test of :func:`~auv_smc_ros.core.simulation.metrics.missed_waypoints`: at the sample
        where sigma passed way-point j, the vehicle was farther than eps_i from it.
        """
        out = []
        known = np.all(np.isfinite(self.waypoints), axis=1)
        for k in np.flatnonzero(np.diff(self.sigma) > 0) + 1:
            for j in range(max(int(self.sigma[k - 1]), 0), min(int(self.sigma[k]), self.n - 1)):
                if known[j] and np.hypot(self.state[k, 0] - self.waypoints[j, 0],
                                         self.state[k, 1] - self.waypoints[j, 1]) \
                        > self.acceptance_radius:
                    out.append((float(self.t[k]), j))
        return out

    def goal_failed_time(self) -> Optional[float]:
        """Return when the goal was declared failed (sigma = n in a trajectory CSV), or None."""
        failed = np.flatnonzero(self.sigma >= self.n) if self.n else np.empty(0, dtype=int)
        return float(self.t[failed[0]]) if failed.size else None


def load_run(path: PathLike, *, waypoints=None, final_radius: Optional[float] = None,
             acceptance_radius: Optional[float] = None,
             namespace: Optional[str] = None,
             actuators: Optional[RemusActuators] = None) -> RunData:
    """
    Read a run from a trajectory CSV or an MCAP bag (a rosbag2 directory with one .mcap too).

    Parameters
    ----------
    path : str or Path
        The file.
    waypoints : array_like, shape (n, 2), optional
        The mission [m] (default: from the file, see the module notes).
    final_radius, acceptance_radius : float, optional
        eps_n and eps_i [m] (default :data:`DEFAULT_FINAL_RADIUS`,
        :data:`DEFAULT_ACCEPTANCE_RADIUS`).
    namespace : str, optional
        The vehicle's namespace in a bag holding several (``/auv``).
    actuators : RemusActuators, optional
        The actuator model through which a bag's ``actuator_cmd`` is reconstructed (default
        the nominal REMUS 100's).

    Returns
    -------
    RunData

    Raises
    ------
    RunDataError
        If the file is missing, neither CSV nor MCAP, or lacks what a run needs.

    """
    path = Path(path)
    radii = {'final_radius': DEFAULT_FINAL_RADIUS if final_radius is None else final_radius,
             'acceptance_radius': (DEFAULT_ACCEPTANCE_RADIUS if acceptance_radius is None
                                   else acceptance_radius)}
    if path.is_dir() or path.suffix.lower() == '.db3' or is_sqlite(path):
        # A bag directory, a sqlite3 bag.
        return _from_bag(path, waypoints, namespace, radii, actuators)
    try:
        with open_regular(path, 'run file (trajectory CSV or MCAP bag)') as stream:
            head = stream.read(len(_MCAP_MAGIC))
            size = os.fstat(stream.fileno()).st_size
    except ScenarioNotFoundError:
        raise RunDataError(f'{path}: no such file') from None
    except ConfigError as err:   # a FIFO, a directory, a device: never opened for reading
        raise RunDataError(str(err)) from None
    except OSError as err:
        raise RunDataError(f'{path}: cannot read ({err.strerror or err})') from None
    if head == _MCAP_MAGIC:
        return _from_bag(path, waypoints, namespace, radii, actuators)
    if path.suffix.lower() == '.mcap':
        raise RunDataError(f'{path}: not an MCAP file (no MCAP magic at the start)')
    if size > MAX_CSV_BYTES:
        raise RunDataError(f'{path}: a trajectory CSV of {format_bytes(size)} is larger than the '
                           f'{format_bytes(MAX_CSV_BYTES)} read (memory budget)')
    return _from_csv(path, waypoints, radii)


def _from_csv(path: Path, waypoints, radii: Dict[str, float]) -> RunData:
    try:
        with open(path, 'r', encoding='utf-8') as stream:
            header = stream.readline()
            rows = stream.read()
    except UnicodeDecodeError:
        raise RunDataError(f'{path}: neither a trajectory CSV nor an MCAP bag') from None
    columns = [c.strip() for c in header.strip().split(',')]
    missing = [c for c in TRAJECTORY_COLUMNS if c not in columns]
    if missing:
        raise RunDataError(f'{path}: not a trajectory CSV: missing column(s) '
                           f'{", ".join(missing)} (expected {",".join(TRAJECTORY_COLUMNS)})')
    lines = [line for line in rows.splitlines() if line.strip()]
    if not lines:
        raise RunDataError(f'{path}: trajectory CSV has no rows')
    try:
        table = np.array([[float(v) for v in line.split(',')] for line in lines])
    except ValueError as err:
        raise RunDataError(f'{path}: trajectory CSV has a non-numeric value ({err})') from None
    if table.ndim != 2 or table.shape[1] != len(columns):
        raise RunDataError(f'{path}: trajectory CSV rows must have {len(columns)} values')
    col = {name: table[:, columns.index(name)] for name in TRAJECTORY_COLUMNS}
    state = np.column_stack([col[n] for n in ('x', 'y', 'psi', 'u', 'v', 'r')])
    sigma = col['sigma']
    if not np.all(np.isfinite(sigma)) or np.any(sigma != np.round(sigma)):
        raise RunDataError(f'{path}: sigma must hold integer way-point indices')
    sigma = sigma.astype(np.int64)
    if waypoints is None:
        waypoints = recover_waypoints(state, col['e'], col['beta'], sigma)
    tau = np.column_stack((col['tau_u'], col['tau_r']))
    extra = {}
    for name, names in (('actuators', ACTUATOR_COLUMNS), ('depth', DEPTH_COLUMNS),
                        ('stern', STERN_COLUMNS)):
        if all(c in columns for c in names):
            extra[name] = np.column_stack([table[:, columns.index(c)] for c in names])
    return RunData(col['time'] - col['time'][0], state, tau, col['e'], col['beta'], sigma,
                   waypoints, source=str(path), **extra, **radii)


def recover_waypoints(state: np.ndarray, e: np.ndarray, beta: np.ndarray,
                      sigma: np.ndarray) -> np.ndarray:
    """
    Recover the way-points from logged error coordinates (inverse of eq. (3)).

    Parameters
    ----------
    state : ndarray, shape (K, 6)
        ``[x, y, psi, u, v, r]``.
    e, beta : ndarray, shape (K,)
        Distance [m] and bearing [rad] of the current way-point.
    sigma : ndarray, shape (K,)
        Current way-point index.

    Returns
    -------
    ndarray, shape (max(sigma) + 1, 2)
        The median position of each way-point over the samples it was current [m]; NaN for
        indices that never were (skipped in one sample).

    """
    state, e, beta = np.asarray(state, float), np.asarray(e, float), np.asarray(beta, float)
    sigma = np.asarray(sigma, dtype=np.int64)
    count = int(sigma.max()) + 1 if sigma.size and sigma.max() >= 0 else 0
    points = np.full((count, 2), np.nan)
    angle = state[:, 2] + beta
    targets = np.column_stack((state[:, 0] + e * np.cos(angle), state[:, 1] + e * np.sin(angle)))
    for index in range(count):
        rows = (sigma == index) & np.all(np.isfinite(targets), axis=1)
        if np.any(rows):
            points[index] = np.median(targets[rows], axis=0)
    return points


def _split_topic(topic: str) -> Tuple[str, str]:
    namespace, _, name = topic.rpartition('/')
    if name == 'truth' and namespace.rpartition('/')[2] == 'odom':   # <ns>/odom/truth
        namespace, name = namespace.rpartition('/')[0], 'odom/truth'
    return namespace or '/', name


def _normalize_namespace(namespace: str) -> str:
    return '/' + namespace.strip('/')


#: The message class of a type name, looked up once per type (the look-up of
#: :func:`~auv_smc_ros.nodes.messages.message_class` costs more than deserialising an Odometry).
_message_class = functools.lru_cache(maxsize=64)(message_class)


def _deserialize(data: bytes, type_name: str):
    """Deserialize a bag message (as :func:`~auv_smc_ros.nodes.messages.deserialize`)."""
    cls = _message_class(type_name)
    try:
        return deserialize_message(bytes(data), cls)
    except Exception:  # noqa: B902 - rclpy raises several types for bad CDR
        return deserialize(data, type_name)   # its BagError names the type and the reason


def _read_bag(path: Path,
              wanted: Optional[str]) -> Tuple[Dict[str, Dict[str, list]], list, dict]:
    """Return the messages of each namespace by topic name, the /diagnostics, the metadata."""
    found: Dict[str, Dict[str, list]] = {}
    reports = []
    try:
        source = open_bag(path)
        if source.damaged:
            # A truncated bag is refused (one line naming the damage and the recover command):
            # plotting part of a run as if it were the whole run would mislead.
            raise RunDataError(f'{source.damaged[0]}: truncated MCAP file (no footer: was the '
                               'recorder killed?); python -m auv_smc_ros recover '
                               f'{source.damaged[0]} rewrites it complete')
        for message in source.messages():
            space, name = _split_topic(message.topic)
            type_name = normalize_type_name(message.type_name)
            if name == 'diagnostics':
                if type_name == _DIAGNOSTICS_TYPE:
                    reports.append(_deserialize(message.data, message.type_name))
                continue
            if name not in _TOPIC_TYPES or (wanted is not None and space != wanted):
                continue
            if type_name != _TOPIC_TYPES[name]:
                if name in _OPTIONAL_TOPICS:
                    continue
                raise RunDataError(f'{path}: topic {message.topic} has type '
                                   f'{message.type_name}, expected {_TOPIC_TYPES[name]}')
            found.setdefault(space, {k: [] for k in _TOPIC_TYPES})[name].append(
                _deserialize(message.data, message.type_name))
    except BagError as err:
        raise RunDataError(str(err).splitlines()[0]) from None
    return found, reports, source.metadata


def _from_bag(path: Path, waypoints, namespace: Optional[str], radii: Dict[str, float],
              actuators: Optional[RemusActuators] = None) -> RunData:
    wanted = None if namespace is None else _normalize_namespace(namespace)
    found, reports, metadata = _read_bag(path, wanted)
    spaces = sorted(s for s, topics in found.items() if topics['odom'])
    if not spaces:
        where = '' if wanted is None else f' under namespace {wanted}'
        raise RunDataError(f'{path}: no odom (nav_msgs/msg/Odometry) messages{where}')
    if len(spaces) > 1:
        raise RunDataError(f'{path}: odom in several namespaces ({", ".join(spaces)}); '
                           'choose one with --namespace')
    topics = found[spaces[0]]
    truth = topics['odom/truth']
    samples = truth if truth else topics['odom']
    odom_ns = np.array([time_to_ns(m.header.stamp) for m in samples], dtype=np.int64)
    state = np.array([odometry_to_state(m) for m in samples])
    # The odometry the controller had seen at each instant (tick time_ref; -1: none yet).
    seen = {int(s): int(s) for s in odom_ns}
    if truth and topics['control_tick']:
        seen = {time_to_ns(m.header.stamp): time_to_ns(m.time_ref) if m.source == 'odom'
                else -1 for m in topics['control_tick']}
    commands = {time_to_ns(m.header.stamp): wrench_to_tau(m) for m in topics['wrench_cmd']}
    tau = np.array([commands.get(int(s), (np.nan, np.nan)) for s in odom_ns], dtype=float)
    plans = PlanLog((time_to_ns(m.header.stamp), path_to_points(m)) for m in topics['plan'])
    if waypoints is None:
        waypoints = plans.first_nonempty()
    waypoints = np.asarray(waypoints, dtype=float).reshape(-1, 2)
    sigma = np.full(odom_ns.size, IDLE, dtype=np.int64)
    targets = np.full((odom_ns.size, 2), np.nan)
    for k, stamp in enumerate(odom_ns):
        plan = plans.at(seen.get(int(stamp), int(stamp)))
        if len(plan):
            sigma[k] = sigma_of_plan(plan, waypoints)
            targets[k] = plan[0]
    if not topics['plan']:
        sigma = trial_segments(reports, spaces[0], odom_ns)
    e, beta = error_coordinates(state, targets)
    t = (odom_ns - odom_ns[0]) * 1e-9
    table = None
    if topics['actuator_cmd']:
        table = _actuator_table(path, topics['actuator_cmd'], odom_ns, t, state,
                                actuators or RemusActuators())
        if not topics['wrench_cmd']:
            tau = table[:, 4:6].copy()
    goals = tuple(((stamp - odom_ns[0]) * 1e-9, points) for stamp, points in plans.goals())
    scenario, depth = _recorded_scenario(metadata, path), None
    if scenario is not None and scenario.plant_kind is PlantKind.SIX_DOF:   # depth.png
        depth = bag_depth_columns(scenario, t, samples, odom_ns, topics['wrench_cmd'],
                                  topics['plan'], topics['actuator_cmd'])
    return RunData(t, state, tau, e, beta, sigma, waypoints, source=str(path),
                   frame_id=samples[0].header.frame_id or 'odom_ned', goals=goals,
                   actuators=table, depth=None if depth is None else depth[0],
                   stern=None if depth is None else depth[1], **radii)


def _recorded_scenario(metadata, path: Path):
    """Return the bag's recorded scenario (None: none, or one that no longer loads)."""
    try:
        return scenario_from_metadata(metadata, str(path))
    except ConfigError:
        return None


def trial_segments(reports, namespace: str, odom_ns: np.ndarray) -> np.ndarray:
    """
    Return the trial segment at each odometry stamp from the trial node's reports.

    ``reports`` are DiagnosticArray messages; the statuses holding :data:`TRIAL_SEGMENT_KEY`
    of a node in ``namespace`` count. At a stamp the segment is that of the latest report
    stamped at or before it; -1 (:data:`IDLE`) before the first.
    """
    changes = []
    for array in reports:
        stamp = time_to_ns(array.header.stamp)
        for status in array.status:
            space = _normalize_namespace(str(status.name).rpartition('/')[0])
            values = {v.key: v.value for v in status.values}
            if space != namespace or TRIAL_SEGMENT_KEY not in values:
                continue
            try:
                changes.append((stamp, int(values[TRIAL_SEGMENT_KEY])))
            except ValueError:
                continue   # not a number: not one of ours
    sigma = np.full(odom_ns.size, IDLE, dtype=np.int64)
    if not changes:
        return sigma
    changes.sort(key=lambda c: c[0])
    stamps = np.array([c[0] for c in changes], dtype=np.int64)
    values = np.array([c[1] for c in changes], dtype=np.int64)
    index = np.searchsorted(stamps, odom_ns, side='right') - 1
    sigma[index >= 0] = values[index[index >= 0]]
    return sigma


def _actuator_table(path: Path, messages, odom_ns: np.ndarray, t: np.ndarray,
                    state: np.ndarray, actuators: RemusActuators) -> np.ndarray:
    """Return the :data:`ACTUATOR_COLUMNS` rows of a bag's ``actuator_cmd`` (see the notes)."""
    by_stamp = {}
    for msg in messages:
        values, reason = actuator_values(msg, (PROPELLER_JOINT, RUDDER_JOINT))
        if values is None:
            raise RunDataError(f'{path}: actuator_cmd at {time_to_ns(msg.header.stamp)} ns: '
                               f'{reason}')
        by_stamp[time_to_ns(msg.header.stamp)] = values
    command = np.zeros((odom_ns.size, 2))
    held = (0.0, 0.0)   # before the first command: stopped, neutral
    for k, stamp in enumerate(odom_ns):
        held = by_stamp.get(int(stamp), held)   # a sample without an answer: the last held
        command[k] = held
    actual = reconstruct_actuators(t, command, actuators)
    wrench = actuator_wrench(actual[:, 0], actual[:, 1], state[:, 3], state[:, 4], state[:, 5],
                             actuators)
    # Saturated: at the limit (to the rounding of the rpm -> rad/s -> rpm round trip).
    limit = 1.0 - 1e-12
    return np.column_stack((command, actual, wrench.X, wrench.N,
                            np.abs(command[:, 0]) >= actuators.propeller.max_rpm * limit,
                            np.abs(command[:, 1]) >= actuators.rudder.max_angle * limit)
                           ).astype(float)


def _actuator_derivative(t: float, x: np.ndarray, command: np.ndarray,
                         actuators: RemusActuators) -> np.ndarray:
    return np.array(actuator_rates(float(x[0]), float(x[1]), float(command[0]),
                                   float(command[1]), actuators))


def reconstruct_actuators(t: np.ndarray, command: np.ndarray, actuators: RemusActuators,
                          initial=(0.0, 0.0)) -> np.ndarray:
    """
    Return the propeller speed [rpm] and rudder angle [rad] the commands give at each sample.

    The model of :func:`~auv_smc_ros.core.model.actuators.actuator_rates` (the propeller's
    first-order lag, the rudder servo's lag and slew-rate limit, the commands clipped to their
    limits) integrated by RK4 with each row's command held until the next sample, in steps of
    at most :data:`RECONSTRUCTION_STEP`, from ``initial`` (rest) at ``t[0]``: what the
    simulator integrates, so a simulated run is reconstructed to rounding.

    Parameters
    ----------
    t : ndarray, shape (K,)
        Sample times [s], increasing.
    command : ndarray, shape (K, 2)
        ``[n_c [rpm], delta_c [rad]]`` in force from each sample.
    actuators : RemusActuators
        The model (its time constants, limits and slew rate).
    initial : pair of float
        The state at ``t[0]``.

    """
    t = np.asarray(t, dtype=float)
    command = np.asarray(command, dtype=float).reshape(-1, 2)
    out = np.empty((t.size, 2))
    x = np.array(initial, dtype=float)
    for k in range(t.size):
        out[k] = x
        if k + 1 < t.size:
            dt = float(t[k + 1] - t[k])
            steps = max(1, int(np.ceil(dt / RECONSTRUCTION_STEP - 1e-9)))
            h = dt / steps
            for i in range(steps):
                x = rk4_step(_actuator_derivative, float(t[k]) + i * h, x, command[k], h,
                             actuators)
    return out


__all__ = ['DEFAULT_ACCEPTANCE_RADIUS', 'DEFAULT_FINAL_RADIUS', 'IDLE', 'load_run',
           'reconstruct_actuators', 'recover_waypoints', 'RunData', 'RunDataError',
           'trial_segments', 'TRIAL_SEGMENT_KEY']
