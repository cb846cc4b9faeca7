"""
Re-run the controller on a recorded bag and compare its commands with the recorded ones.

The recorded (``python -m auv_smc_ros rerun BAG``) ``odom`` and ``plan`` go through a fresh
controller built from the current code and parameters, offline (no DDS, no ``rclpy.init``;
the messages are deserialized with ``rclpy.serialization``), and each recorded ``wrench_cmd``
is compared with what the controller node's command path
(:func:`auv_smc_ros.core.validation.command_for_plan`: the law, the non-finite guard and the
actuator limits) gives now.

Matching rules (ARCHITECTURE.md, "Time"):

* a ``wrench_cmd`` answers the ``odom`` with the same ``header.stamp``;
* the plan in effect is the latest ``plan`` (nav_msgs/Path, remaining way-points, current
  first) whose ``header.stamp`` is not later than that stamp (the supervisor stamps a plan with
  the odometry stamp that triggered it: on every odometry in lockstep, only when it changes in
  real time and on a vehicle); no plan yet or an empty plan means hold (zero wrench);
* in real time (the bag's ``mode`` is not ``lockstep``) the controller answers each odometry at
  once with the plan it has received last. It says which on ``plan_in_force``
  (sensor_msgs/TimeReference, one when its plan changes: ``header.stamp`` the first command
  with it, ``time_ref`` the plan's stamp, as ``control_tick``'s ``time_ref`` names the
  odometry); when the bag has that topic, each command is judged with the plan it names,
  exactly. Without it (an older bag, a foreign controller) a command may match any plan
  stamped within :data:`IN_FLIGHT_WINDOW_NS` before or after the plan of its stamp (that plan
  was in flight; at the first odometry: no plan yet, a zero wrench; or a late answer
  overtaken, a burst of goal changes under load), the nearest first; such commands are counted
  in a note. In lockstep the controller waits for the plan of the stamp: no other plan is
  accepted;
* odometry that the controller's gate rejects (:class:`~auv_smc_ros.core.validation.
  OdometryGate`, in recording order, default ``max_stamp_jump``) is answered with the command
  held, not with the law, as the node does;
* topics are matched by their last name component (``/auv/odom`` is an ``odom``); with several
  namespaces, ``--namespace`` chooses.

The controller configuration comes from ``--scenario``, ``--params-file`` or the bag's
metadata record, in this order (:mod:`auv_smc_ros.analysis.rerun_config`); ``--dp-radius``
overrides the final radius.

Exit status: 0 every command within ``--tolerance``, 1 some above, 2 the bag or the options
cannot be used (one line on stderr; a truncated bag is refused: ``recover`` it first).
"""

import bisect
from dataclasses import dataclass, field
import math
from typing import Any, Dict, List, Optional, Tuple

from auv_smc_ros.analysis.rerun_config import (CONTROLLER_SECTIONS, controller_source,
                                               ControllerSource, load_params_file, RerunError)
from auv_smc_ros.bag.player import open_bag
from auv_smc_ros.bag.schema import normalize_type_name
from auv_smc_ros.core.control.command import ActuatorLimits, command_for_plan
from auv_smc_ros.core.control.current_observer import CurrentTracker
from auv_smc_ros.core.estimation.estimator import StateEstimator
from auv_smc_ros.core.guidance.los import IlosTracker
from auv_smc_ros.core.runlog import METADATA_NAME, MODE_KEY, PlanLog
from auv_smc_ros.nodes.conversions import (
    odometry_to_state, path_to_points, time_to_ns, wrench_to_tau)
from auv_smc_ros.nodes.messages import deserialize
import numpy as np

__all__ = ['CONTROLLER_SECTIONS', 'ControllerSource', 'controller_source', 'find_topics',
           'format_result', 'load_params_file', 'rerun', 'RerunError', 'RerunResult']

#: The controller's default ``max_stamp_jump`` [s] (the gate the recorded odometry goes through).
DEFAULT_MAX_STAMP_JUMP = 5.0
#: The recorded topics, by last name component.
ODOM, PLAN, WRENCH = 'odom', 'plan', 'wrench_cmd'
#: The simulator's control instants of a navigation run (the controller answers them).
TICK = 'control_tick'
#: The controller's record of the plan its commands use (a TimeReference when it changes).
PLAN_IN_FORCE = 'plan_in_force'
#: How far from a command's stamp the plan it used may be stamped, in real time without
#: ``plan_in_force`` [ns]: the controller's default ``max_odom_age`` (it answers no older
#: odometry, and no plan is stamped later than the newest odometry).
IN_FLIGHT_WINDOW_NS = 500_000_000
#: Their message types.
EXPECTED_TYPES = {ODOM: 'nav_msgs/msg/Odometry', PLAN: 'nav_msgs/msg/Path',
                  WRENCH: 'geometry_msgs/msg/WrenchStamped'}


@dataclass
class RerunResult:
    """
    Outcome of a re-run.

    ``max_diff`` is ``[tau_u, tau_r]`` (largest absolute difference, N and N m), ``worst`` the
    index (in the bag's ``wrench_cmd`` order) and stamp [ns] of the largest difference per
    channel.
    """

    compared: int
    max_diff: Tuple[float, float]
    worst: Tuple[Tuple[int, int], Tuple[int, int]]
    tolerance: float
    namespace: str
    origin: str
    unmatched: int = 0
    commands: int = 0
    plans: int = 0
    notes: List[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """Tell whether every difference is within the tolerance."""
        return all(d <= self.tolerance for d in self.max_diff)


# -- topics ------------------------------------------------------------------------------------
def _split(name: str) -> Tuple[str, str]:
    namespace, _, last = name.rpartition('/')
    return namespace or '/', last


def find_topics(names, namespace: Optional[str] = None) -> Tuple[str, Dict[str, str]]:
    """
    Find the ``odom``, ``plan`` and ``wrench_cmd`` topics of one namespace.

    Parameters
    ----------
    names : iterable of str
        The bag's topic names.
    namespace : str, optional
        ``'/auv'``; needed when several namespaces have a ``wrench_cmd``.

    Returns
    -------
    tuple
        The namespace and ``{'odom': name, 'plan': name, 'wrench_cmd': name}`` (a missing
        ``plan`` is left out).

    Raises
    ------
    RerunError
        If there is no (or, without ``namespace``, more than one) ``wrench_cmd``, or no
        ``odom`` next to it.

    """
    by_namespace: Dict[str, Dict[str, str]] = {}
    for name in names:
        ns, last = _split(name)
        if last in (ODOM, PLAN, WRENCH):
            by_namespace.setdefault(ns, {})[last] = name
    if namespace is not None:
        wanted = '/' + namespace.strip('/') if namespace.strip('/') else '/'
        if wanted not in by_namespace or WRENCH not in by_namespace[wanted]:
            raise RerunError(f'no {wanted.rstrip("/")}/{WRENCH} topic in the bag (it has '
                             f'{sorted(n for t in by_namespace.values() for n in t.values())})')
        candidates = [wanted]
    else:
        candidates = sorted(ns for ns, topics in by_namespace.items() if WRENCH in topics)
        if not candidates:
            raise RerunError(f'no {WRENCH} topic in the bag: nothing to compare with')
        if len(candidates) > 1:
            raise RerunError(f'{WRENCH} in several namespaces {candidates}; choose one with '
                             '--namespace')
    chosen = candidates[0]
    topics = by_namespace[chosen]
    if ODOM not in topics:
        raise RerunError(f'no {ODOM} topic next to {topics[WRENCH]}: nothing to re-run')
    return chosen, topics


# -- the re-run --------------------------------------------------------------------------------
def rerun(path, controller: Optional[ControllerSource] = None, *, namespace: Optional[str] = None,
          tolerance: float = 1e-9, **source_options) -> RerunResult:
    """
    Re-run the controller on a bag.

    Parameters
    ----------
    path : str or os.PathLike
        An ``.mcap`` file or a bag directory.
    controller : ControllerSource, optional
        The configuration; default: :func:`controller_source` with ``source_options``
        (``scenario``, ``params_file``, ``dp_radius``) and the bag's metadata.
    namespace : str, optional
        See :func:`find_topics`.
    tolerance : float
        Largest accepted absolute difference per channel (N, N m).

    Returns
    -------
    RerunResult

    Raises
    ------
    RerunError
        If the bag has no usable topics or no command answers a recorded odometry.
    auv_smc_ros.bag.errors.BagError
        If the bag cannot be read.

    """
    source, chosen, topics = _open_recording(path, namespace)
    if controller is None:
        controller = controller_source(metadata=source.metadata, bag_name=str(path),
                                       **source_options)
    limits = controller.limits if controller.limits is not None else ActuatorLimits()
    tick_topic = _tick_topic(source.topics, chosen)
    if tick_topic is not None:
        return _rerun_ticks(path, source, chosen, topics, tick_topic, controller, limits,
                            tolerance)
    return _rerun_odometry(path, source, chosen, topics, controller, limits, tolerance)


def _open_recording(path, namespace: Optional[str]):
    """Open the bag (a truncated one is refused); return it, the namespace and its topics."""
    source = open_bag(path)
    if source.damaged:
        # Comparing part of a run as if it were all of it would hide the loss: refuse.
        raise RerunError(f'{source.damaged[0]}: truncated MCAP file (no footer: was the '
                         f'recorder killed?); python -m auv_smc_ros recover '
                         f'{source.damaged[0]} rewrites it complete')
    chosen, topics = find_topics(source.topics, namespace)
    for kind, name in topics.items():
        recorded = normalize_type_name(source.topics[name].type_name or '?')
        if recorded != EXPECTED_TYPES[kind]:
            raise RerunError(f'{path}: topic {name} has type {recorded}, expected '
                             f'{EXPECTED_TYPES[kind]}')
    return source, chosen, topics


class _Differences:
    """The largest absolute difference per channel (tau_u, tau_r) and where it was."""

    def __init__(self) -> None:
        self.max_diff = [0.0, 0.0]
        self.worst = [(-1, 0), (-1, 0)]

    def add(self, index: int, stamp: int, values, recorded) -> None:
        """Compare the command ``values`` with the ``recorded`` one (#``index``, ``stamp``)."""
        for channel, value in enumerate(values):
            diff = abs(float(value) - float(recorded[channel]))
            if not math.isfinite(diff):
                diff = math.inf
            if diff > self.max_diff[channel] or self.worst[channel][0] < 0:
                self.max_diff[channel] = diff
                self.worst[channel] = (index, stamp)

    def result(self, **counts) -> RerunResult:
        """Return the re-run's result with these differences and ``counts`` (the rest)."""
        return RerunResult(max_diff=(self.max_diff[0], self.max_diff[1]),
                           worst=(self.worst[0], self.worst[1]), **counts)


def _read_odometry_run(source, topics: Dict[str, str], events_topic: Optional[str]):
    """
    Return the recorded odometry and commands of a run without control ticks.

    The odometry as states by stamp (the last of a stamp recorded twice) and as messages in
    recording order, the plans, the commands in recording order, the count of odometry
    stamps recorded more than once and the ``plan_in_force`` events (command stamp, plan
    stamp; None without the topic).
    """
    odom: Dict[int, np.ndarray] = {}
    odom_order: List[Any] = []
    plans = PlanLog()
    commands: List[Tuple[int, np.ndarray]] = []
    events: Optional[List[Tuple[int, int]]] = None if events_topic is None else []
    duplicates = 0
    names = list(topics.values()) + ([] if events_topic is None else [events_topic])
    for message in source.messages(names):
        kind = _split(message.topic)[1]
        msg = deserialize(message.data, message.type_name)
        stamp = time_to_ns(msg.header.stamp)
        if message.topic == events_topic:
            events.append((stamp, time_to_ns(msg.time_ref)))
        elif kind == ODOM:
            duplicates += stamp in odom
            odom[stamp] = odometry_to_state(msg)
            odom_order.append(msg)
        elif kind == PLAN:
            plans.add(stamp, path_to_points(msg))
        else:
            commands.append((stamp, wrench_to_tau(msg)))
    return odom, odom_order, plans, commands, duplicates, events


class _OdometryReplay:
    """
    The controller node's command path, answering recorded odometry in stamp order.

    Its current observer sees every answered odometry with the command that was applied since
    the previous one (the recorded command); its estimator (when enabled) is predicted with
    that command and corrected by the sample, as the node answers odometry. ``asynchronous``
    (real time): the plan ``events`` name (``plan_in_force``: command stamp, plan stamp), or
    without them any plan in flight before or after the plan of its stamp
    (:meth:`~auv_smc_ros.core.runlog.PlanLog.in_flight_at`); ``in_flight`` counts the
    commands whose plan was not the plan of their stamp (-1: an earlier one, 1: a later one).
    """

    def __init__(self, controller: ControllerSource, limits: ActuatorLimits, plans: PlanLog,
                 asynchronous: bool, tolerance: float,
                 events: Optional[List[Tuple[int, int]]] = None) -> None:
        self.controller, self.limits, self.plans = controller, limits, plans
        self.asynchronous, self.tolerance = asynchronous, tolerance
        self.events = sorted(events or [])
        self._event_stamps = [stamp for stamp, _ in self.events]
        config = controller.config
        self.estimator = StateEstimator(config.estimator, config.vehicle)
        self.tracker = CurrentTracker(config, controller.actuators)
        self.baseline = IlosTracker(config)     # controller_type: ilos
        self.applied = np.zeros(2)
        self.applied_current = None       # the current of the last law (the estimator's model)
        self.held = (0.0, 0.0)
        self.in_flight = {-1: 0, 1: 0}

    def answer(self, stamp: int, state: np.ndarray, rejected: bool, recorded) -> tuple:
        """Return the command for the odometry of ``stamp``; ``recorded`` is then applied."""
        if rejected:
            values = self.held          # answered at once with the previous command, no law
        else:
            current = self.tracker.update(state, stamp * 1e-9, self.applied)
            if self.controller.config.estimator.enabled:
                # The controller node's estimator: predicted with the command applied, then
                # corrected by this sample (the node answers odometry the same way).
                self.estimator.predict(stamp, self.applied, self.applied_current)
                self.estimator.correct(stamp, state)
                state = self.estimator.state[0]
            self.applied_current = current
            values = self._law(stamp, state, current, recorded)
            self.held = values
        self.applied = recorded
        return values

    def candidates(self, stamp: int) -> List[Tuple[int, np.ndarray]]:
        """Return the plans the command of ``stamp`` may have used, ``(offset, plan)``."""
        if not self.asynchronous:
            return [(0, self.plans.at(stamp))]
        if self.events and stamp >= self.events[0][0]:
            plan_stamp = self.events[bisect.bisect_right(self._event_stamps, stamp) - 1][1]
            offset = self.plans.index_at(plan_stamp) - self.plans.index_at(stamp)
            return [(offset, self.plans.at(plan_stamp))]   # the plan the controller named
        return self.plans.in_flight_at(stamp, IN_FLIGHT_WINDOW_NS)

    def _law(self, stamp: int, state: np.ndarray, current, recorded) -> tuple:
        """Return the law's command with the plan of its stamp, or the in-flight one matching."""
        controller, baseline = self.controller, self.baseline
        candidates = self.candidates(stamp)
        values = None
        before, kept = baseline.state, None     # the baseline's memory: per candidate
        for offset, plan in candidates:
            baseline.state = before
            command = command_for_plan(state, plan, controller.final_radius, controller.config,
                                       self.limits, current, baseline, stamp * 1e-9)
            attempt = (command.tau_u, command.tau_r)
            if values is None:
                values, kept = attempt, baseline.state   # the plan by stamp (or named)
            if all(abs(float(a) - float(r)) <= self.tolerance for a, r in zip(attempt, recorded)):
                values, kept = attempt, baseline.state
                if offset:
                    self.in_flight[1 if offset > 0 else -1] += 1
                break
        baseline.state = kept
        return values


def _rerun_odometry(path, source, chosen: str, topics: Dict[str, str],
                    controller: ControllerSource, limits: ActuatorLimits,
                    tolerance: float) -> RerunResult:
    """Re-run a controller that answered odometry (no control ticks recorded)."""
    events_topic = _sibling_topic(source.topics, chosen, PLAN_IN_FORCE)
    odom, odom_order, plans, commands, duplicates, events = _read_odometry_run(
        source, topics, events_topic)
    notes = []
    if not commands:
        raise RerunError(f'{path}: {topics[WRENCH]} has no message: nothing to compare with')
    if duplicates:
        notes.append(f'{duplicates} odometry stamp(s) recorded more than once (the last used)')
    if limits.active:
        notes.append(f'actuator limits applied: |tau_u| <= {limits.max_surge_force:g} N, '
                     f'|tau_r| <= {limits.max_yaw_torque:g} N m')
    mode = (source.metadata.get(METADATA_NAME) or {}).get(MODE_KEY)
    asynchronous = mode != 'lockstep'   # real time, or a bag of someone else's stack
    rejected = _rejected_odometry(odom_order)
    if rejected:
        notes.append(f'{len(rejected)} odometry sample(s) the controller rejects (the command '
                     f'held instead of the law): re-run the same way')
    replay = _OdometryReplay(controller, limits, plans, asynchronous, tolerance, events)
    if asynchronous and events:
        notes.append(f'{len(events)} plan change(s) on {events_topic}: each command judged with '
                     f'the plan the controller named')
    differences = _Differences()
    compared = unmatched = 0
    for index in sorted(range(len(commands)), key=lambda i: commands[i][0]):
        stamp, recorded = commands[index]
        state = odom.get(stamp)
        if state is None:
            unmatched += 1
            continue
        compared += 1
        values = replay.answer(stamp, state, stamp in rejected, recorded)
        differences.add(index, stamp, values, recorded)
    if replay.in_flight[-1]:
        notes.append(f'{replay.in_flight[-1]} command(s) answered before the plan of their '
                     f'stamp arrived (real time): reproduced with a plan in force before it')
    if replay.in_flight[1]:
        notes.append(f'{replay.in_flight[1]} command(s) answered after a later plan overtook '
                     f'them (real time): reproduced with that plan')
    if compared == 0:
        raise RerunError(f'{path}: none of the {len(commands)} {WRENCH} stamps equals an '
                         f'{topics[ODOM]} stamp: nothing to compare')
    return differences.result(compared=compared, tolerance=float(tolerance), namespace=chosen,
                              origin=controller.origin, unmatched=unmatched,
                              commands=len(commands), plans=len(plans), notes=notes)


def _tick_topic(topics, namespace: str) -> Optional[str]:
    """Return the ``control_tick`` topic of ``namespace`` (a navigation run), if recorded."""
    return _sibling_topic(topics, namespace, TICK)


def _sibling_topic(topics, namespace: str, last_name: str) -> Optional[str]:
    """Return the recorded topic ``last_name`` of ``namespace`` (a TimeReference), or None."""
    for name in topics:
        ns, last = _split(name)
        if last == last_name and ns == namespace:
            recorded = normalize_type_name(topics[name].type_name or '?')
            if recorded != 'sensor_msgs/msg/TimeReference':
                raise RerunError(f'topic {name} has type {recorded}, expected '
                                 'sensor_msgs/msg/TimeReference')
            return name
    return None


def _rerun_ticks(path, source, chosen: str, topics: Dict[str, str], tick_topic: str,
                 controller: 'ControllerSource', limits: ActuatorLimits,
                 tolerance: float) -> RerunResult:
    """
    Re-run a controller that answered control ticks (the navigation model was active).

    At each recorded tick (stamp t_k, ``time_ref`` = the newest odometry published), as the
    node in tick mode does: the odometry stamped up to ``time_ref`` not yet seen (accepted by
    the gate) is queued; the estimator is predicted to t_k with the command applied since the
    last tick (the recorded one) and corrected by the queued samples in order; the current
    observer takes the latest sample; the law runs with the plan in force at ``time_ref``; the
    command is compared with the recorded one of stamp t_k. Lockstep bags only (in real time the
    plan and odometry a tick saw are not recorded).
    """
    odom: Dict[int, Any] = {}
    order: List[Any] = []
    plans = PlanLog()
    commands: Dict[int, np.ndarray] = {}
    ticks: List[Tuple[int, int]] = []
    for message in source.messages(list(topics.values()) + [tick_topic]):
        kind = _split(message.topic)[1]
        msg = deserialize(message.data, message.type_name)
        stamp = time_to_ns(msg.header.stamp)
        if kind == ODOM:
            odom[stamp] = odometry_to_state(msg)
            order.append(msg)
        elif kind == PLAN:
            plans.add(stamp, path_to_points(msg))
        elif kind == TICK:
            ticks.append((stamp, time_to_ns(msg.time_ref) if msg.source == 'odom' else -1))
        else:
            commands[stamp] = wrench_to_tau(msg)
    if not commands:
        raise RerunError(f'{path}: {topics[WRENCH]} has no message: nothing to compare with')
    rejected = _rejected_odometry(order)
    config = controller.config
    estimator = StateEstimator(config.estimator, config.vehicle)
    tracker = CurrentTracker(config, controller.actuators)
    baseline = IlosTracker(config)
    samples = sorted(s for s in odom if s not in rejected)
    next_sample = 0
    measured, measured_ns = None, None
    applied = np.zeros(2)
    applied_current = None       # the current of the last law (the estimator's model)
    differences = _Differences()
    compared = unmatched = 0
    seen = set()
    for index, (stamp, reference) in enumerate(sorted(ticks)):
        if stamp in seen:
            continue                     # a resent tick (lockstep watchdog)
        seen.add(stamp)
        queued = []
        while next_sample < len(samples) and samples[next_sample] <= reference:
            queued.append(samples[next_sample])
            next_sample += 1
        if queued:
            measured_ns = queued[-1]
            measured = odom[measured_ns]
        current = None
        if measured is not None:
            current = tracker.update(measured, measured_ns * 1e-9, applied)
        estimator.predict(stamp, applied, applied_current)
        for sample_ns in queued:
            estimator.correct(sample_ns, odom[sample_ns])
        values = (0.0, 0.0)
        if estimator.has_sample[0]:
            command = command_for_plan(estimator.state[0], plans.at(reference),
                                       controller.final_radius, config, limits, current,
                                       baseline, measured_ns * 1e-9)
            values = (command.tau_u, command.tau_r)
        applied_current = current
        recorded = commands.get(stamp)
        if recorded is None:
            unmatched += 1
            continue
        compared += 1
        differences.add(index, stamp, values, recorded)
        applied = recorded
    held = 'on' if config.estimator.enabled else 'off: the latest odometry held'
    notes = [f'{len(ticks)} control tick(s) re-run with the estimator ({held})']
    if rejected:
        notes.append(f'{len(rejected)} odometry sample(s) the gate rejects (not given to the '
                     f'estimator, as in the node)')
    if compared == 0:
        raise RerunError(f'{path}: no {WRENCH} stamp equals a {tick_topic} stamp: nothing to '
                         f'compare')
    return differences.result(compared=compared, tolerance=float(tolerance), namespace=chosen,
                              origin=controller.origin, unmatched=unmatched,
                              commands=len(commands), plans=len(plans), notes=notes)


def _rejected_odometry(messages) -> set:
    """
    Return the stamps of the recorded odometry the controller's gate rejects.

    The samples go through :class:`~auv_smc_ros.core.validation.OdometryGate` in the order
    they were recorded (the order the controller received them, up to scheduling), with the
    controller's default ``max_stamp_jump``: a rejected sample was answered with the command
    held, not with the law.
    """
    from auv_smc_ros.core.validation import OdometryGate
    from auv_smc_ros.nodes.conversions import odometry_fields
    gate = OdometryGate(DEFAULT_MAX_STAMP_JUMP)
    rejected = set()
    for msg in messages:
        stamp = time_to_ns(msg.header.stamp)
        fields, quaternion = odometry_fields(msg)
        if gate.check(fields, quaternion, stamp) is not None:
            rejected.add(stamp)
    return rejected


def format_result(result: RerunResult, path) -> str:
    """Format a re-run's report (a few lines)."""
    def stamp(ns: int) -> str:
        return f'{ns // 10 ** 9}.{ns % 10 ** 9:09d} s'

    lines = [f'rerun {path}: {result.compared} command(s) compared '
             f'(namespace {result.namespace}, {result.plans} plan(s), controller from '
             f'{result.origin})']
    for channel, (name, unit) in enumerate((('tau_u', 'N'), ('tau_r', 'N m'))):
        index, ns = result.worst[channel]
        lines.append(f'  max |diff {name}| = {result.max_diff[channel]:.3e} {unit}'
                     f'  (command #{index}, stamp {stamp(ns)})')
    if result.unmatched:
        lines.append(f'  {result.unmatched} of {result.commands} command(s) answer no recorded '
                     'odometry (not compared)')
    lines.extend(f'  note: {note}' for note in result.notes)
    verdict = 'OK' if result.ok else 'DIFFERENT'
    lines.append(f'{verdict}: tolerance {result.tolerance:g}')
    return '\n'.join(lines)
