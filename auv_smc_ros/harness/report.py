"""
What a harness run measured: the monitor's messages as arrays, sigma per sample, the metrics.

The state of every metric is the true one (``odom/truth`` when the navigation model is active,
``odom`` otherwise), in the core's NED/FRD whatever the nodes' frame convention; sigma at a
sample is that of the plan in force when the controller answered it
(:class:`~auv_smc_ros.core.runlog.PlanLog`), and the metrics
(:func:`~auv_smc_ros.core.simulation.metrics.compute_metrics`) cover the samples since the
mission in force at the end started.
"""

import bisect
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Dict, List, Optional, Tuple

from auv_smc_ros.core.control.sixdof_command import replay_references, SixDofLaws
from auv_smc_ros.core.guidance.los import IlosTracker
from auv_smc_ros.core.runlog import PlanLog, sigma_of_plan
from auv_smc_ros.core.simulation.depth_trajectory import HORIZONTAL_COLUMNS
from auv_smc_ros.core.simulation.metrics import compute_metrics
from auv_smc_ros.core.simulation.sixdof_loop import DepthMission
from auv_smc_ros.core.simulation.sixdof_metrics import sixdof_metrics
from auv_smc_ros.harness.monitor import Monitor
from auv_smc_ros.nodes.conversions import (odometry_to_state, path_to_points, time_to_ns,
                                           wrench_to_tau)
from auv_smc_ros.nodes.frames import (convert_odometry, convert_path, convert_wrench, Frames,
                                      frames_for)
from auv_smc_ros.nodes.sixdof_conversions import (odometry_to_sixdof, path_to_points3,
                                                  wrench_to_sixdof_tau)
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry, Path
import numpy as np
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import TimeReference


@dataclass
class HarnessResult:
    """What went over the topics during a run, and the metrics computed from it."""

    t: np.ndarray
    state: np.ndarray
    tau: np.ndarray
    sigma: np.ndarray
    metrics: Dict[str, object]
    wall_time_s: float
    steps: int
    latencies_s: List[float] = field(default_factory=list)
    missed_periods: int = 0
    bag: Optional[str] = None
    counts: Dict[str, int] = field(default_factory=dict)
    received: Dict[str, int] = field(default_factory=dict)

    @property
    def steps_per_second(self) -> float:
        """Return closed-loop control steps per wall-clock second."""
        return self.steps / self.wall_time_s if self.wall_time_s > 0 else float('nan')


@dataclass
class MonitoredRun:
    """The monitor's messages deserialised into the core's frames, one row per control instant."""

    stamps: List[int]          #: the control instants [ns], increasing
    state: np.ndarray          #: (N, 6) true state at each
    tau: np.ndarray            #: (N, 2) the command that answered it (NaN: none)
    plans: PlanLog             #: every plan received, by stamp
    in_force: Dict[int, int]   #: instant -> the odometry stamp whose plan was in force (-1: none)
    #: the 6-DOF plant's plans with their depths, (stamp, (m, 3)) in stamp order
    plans3: Optional[List[Tuple[int, np.ndarray]]] = None


def to_core(msg, convert, frames: Frames):
    """Return a message of the nodes' convention in the core's NED/FRD (a no-op in NED)."""
    if not frames.enu:
        return msg
    if convert is convert_odometry:
        return convert(msg, frames_for('ned'))
    return convert(msg, '')


def monitored_run(monitor: Monitor, frames: Frames, navigation: bool,
                  sixdof: bool = False) -> MonitoredRun:
    """
    Deserialise what ``monitor`` kept (``navigation``: the truth and the control ticks).

    ``sixdof``: the 6-DOF plant's, the state ``[x, y, z, phi, theta, psi, u, v, w, p, q, r]``
    and the command ``[tau_u, tau_q, tau_r]``.
    """
    odom = [to_core(deserialize_message(b, Odometry), convert_odometry, frames)
            for b in (monitor.truth if navigation else monitor.odom)]
    to_tau, to_state = (wrench_to_sixdof_tau, odometry_to_sixdof) if sixdof else \
        (wrench_to_tau, odometry_to_state)
    wrench = {time_to_ns(m.header.stamp): to_tau(to_core(m, convert_wrench, frames))
              for m in (deserialize_message(b, WrenchStamped) for b in monitor.wrench)}
    plan_messages = [to_core(deserialize_message(b, Path), convert_path, frames)
                     for b in monitor.plan]
    plans = PlanLog((time_to_ns(m.header.stamp), path_to_points(m)) for m in plan_messages)
    plans3 = sorted(((time_to_ns(m.header.stamp), path_to_points3(m)) for m in plan_messages),
                    key=lambda item: item[0]) if sixdof else None
    stamps, rows = [], []
    for msg in odom:
        stamp = time_to_ns(msg.header.stamp)
        if stamps and stamp <= stamps[-1]:
            continue   # a resent odometry (lockstep watchdog) or a duplicate
        stamps.append(stamp)
        rows.append(to_state(msg))
    # The plan in force at a control instant: the newest one stamped at or before the
    # odometry the controller had seen, which is the instant itself without navigation,
    # the tick's time_ref with it (-1: no odometry yet, no plan).
    in_force = dict(zip(stamps, stamps))
    if navigation:
        in_force = {}
        for data in monitor.ticks:
            tick = deserialize_message(data, TimeReference)
            in_force[time_to_ns(tick.header.stamp)] = \
                time_to_ns(tick.time_ref) if tick.source == 'odom' else -1
    size, commands = (12, 3) if sixdof else (6, 2)
    state = np.array(rows).reshape(-1, size)
    tau = np.array([wrench.get(s, np.full(commands, np.nan)) for s in stamps]).reshape(
        -1, commands)
    return MonitoredRun(stamps, state, tau, plans, in_force, plans3)


def sigma_in_force(run: MonitoredRun, mission,
                   failed_ns: Optional[int]) -> Tuple[np.ndarray, int]:
    """
    Return sigma at every sample and the index of the first sample of the current mission.

    sigma from the plan in force at each sample: n - len(plan); -1 while idle. Goals may replace
    missions: the current one starts after the last idle sample, or where sigma drops (the same
    mission started again). A goal the supervisor declared failed (at ``failed_ns``) empties
    the plan: sigma n from then on.
    """
    sigma = np.full(len(run.stamps), -1, dtype=np.int64)
    segment_start = 0
    for i, stamp in enumerate(run.stamps):
        sigma[i] = sigma_of_plan(run.plans.at(run.in_force.get(stamp, stamp)), mission.waypoints)
        if sigma[i] >= 0:
            if i and 0 <= sigma[i] < sigma[i - 1]:
                segment_start = i   # the same mission started again (~/start, respawn)
        elif failed_ns is not None and stamp >= failed_ns and i and sigma[i - 1] >= 0:
            sigma[i] = mission.n
        else:
            segment_start = i + 1
    return sigma, segment_start


def sample_metrics(run: MonitoredRun, mission, control_period: float,
                   failed_ns: Optional[int], events, run_figures: Dict[str, object],
                   sixdof=None) -> Tuple[np.ndarray, np.ndarray, dict]:
    """
    Return the sample times [s], sigma and the metrics of the mission in force at the end.

    The metrics cover the answered samples of the current mission (all answered samples when
    it has none), then ``run_figures`` (the run's name, mode, wall time: in that order), the
    count of unanswered odometry and the time the mission started. ``sixdof``: ``(scenario,
    the mission's depths)`` of a 6-DOF run, whose depth figures follow
    (:func:`sixdof_run_metrics`).
    """
    sigma, segment_start = sigma_in_force(run, mission, failed_ns)
    t = np.array(run.stamps, dtype=np.int64) * 1e-9
    answered = ~np.isnan(run.tau[:, 0])
    keep = answered.copy()
    keep[:segment_start] = False
    if not keep.any():
        keep = answered
    state, tau = run.state, run.tau
    if state.shape[1] == 12:   # the 6-DOF plant: the horizontal columns, as offline
        state, tau = state[:, HORIZONTAL_COLUMNS], tau[:, [0, 2]]
    metrics = compute_metrics(t[keep], state[keep], tau[keep], sigma[keep],
                              mission.waypoints, mission.final_radius, control_period,
                              mission.acceptance_radius, events)
    metrics.update(run_figures, unanswered_odometry=int((~answered).sum()),
                   mission_start_time=float(t[keep][0]) if keep.any() else None)
    if sixdof is not None and keep.any():
        metrics.update(sixdof_run_metrics(run, t, sigma, keep, mission, *sixdof))
    return t, sigma, metrics


def sixdof_run_metrics(run: MonitoredRun, t: np.ndarray, sigma: np.ndarray, keep: np.ndarray,
                       mission, scenario, depths) -> Dict[str, object]:
    """
    Return the depth figures of a 6-DOF run, as ``simulate`` computes them offline.

    :func:`~auv_smc_ros.core.simulation.sixdof_metrics.sixdof_metrics` of the samples ``keep``,
    with the depth references the controller's laws give on the recorded states and plans
    (:func:`~auv_smc_ros.core.control.sixdof_command.replay_references`). The pitch moment's
    saturation is the diving law's ``max_moment`` with ideal actuators; the harness replaces it
    with the allocator's stern-plane clipping with the REMUS ones, as offline.
    """
    depth = scenario.depth
    laws = SixDofLaws(scenario.controller, depth.diving_gains, depth.vehicle, depth.glide,
                      depth.station, mission.final_radius, scenario.limits,
                      float(run.state[keep][0, 2]))
    stamps = [stamp for stamp, _ in run.plans3]

    def plan_at(stamp: int) -> np.ndarray:
        i = bisect.bisect_right(stamps, stamp) - 1
        return run.plans3[i][1] if i >= 0 else np.empty((0, 3))
    plans = [plan_at(run.in_force.get(stamp, stamp)) for stamp, k in zip(run.stamps, keep) if k]
    state = run.state[keep]
    refs = replay_references(laws, t[keep], state, plans, IlosTracker(scenario.controller))
    trajectory = SimpleNamespace(
        t=t[keep], state=state, tau=run.tau[keep], sigma=sigma[keep],
        mission=DepthMission(mission, depths, depth.glide, depth.station),
        start=tuple(float(v) for v in state[0, :3]), depth_reference=refs[:, 0],
        depth_target=refs[:, 1], loitering=np.nan_to_num(refs[:, 4]).astype(np.int64),
        pitch_moment_limit=float(depth.diving_gains.max_moment))
    return sixdof_metrics(trajectory)


def latency_metrics(latencies_s: List[float], missed_periods: int) -> Dict[str, object]:
    """Return the command latency [ms] (median, 99th percentile, largest) and missed periods."""
    lat = np.array(latencies_s)
    return {'latency_median_ms': float(np.median(lat) * 1e3),
            'latency_p99_ms': float(np.percentile(lat, 99) * 1e3),
            'latency_max_ms': float(lat.max() * 1e3), 'missed_periods': int(missed_periods)}


def allocator_metrics(allocator) -> Dict[str, object]:
    """Return the allocator's figures: how often it clipped, how much it delivered."""
    commands = max(allocator.commands, 1)
    surge, yaw = allocator.delivered_fraction
    figures = {}
    if allocator.settings.sixdof is not None:
        figures = {'pitch_saturated_fraction': allocator.stern_clipped / commands,
                   'stern_saturated_fraction': allocator.stern_clipped / commands,
                   'delivered_rms_fraction_pitch': allocator.delivered_fraction_pitch}
    return {**figures, 'rpm_saturated_fraction': allocator.rpm_clipped / commands,
            'rudder_saturated_fraction': allocator.rudder_clipped / commands,
            'delivered_rms_fraction_surge': surge, 'delivered_rms_fraction_yaw': yaw,
            'allocator_commands': allocator.commands,
            'refused_commands': allocator.refused_commands}


def final_metrics(state, t: float, mission) -> Dict[str, object]:
    """Return the final time [s], distance to the final way-point [m] and speed [m/s]."""
    x = np.array(state, dtype=float)
    final = mission.waypoints[-1]
    return {'final_time': float(t),
            'final_distance': float(np.hypot(x[0] - final[0], x[1] - final[1])),
            'final_speed': float(np.hypot(x[3], x[4]))}
