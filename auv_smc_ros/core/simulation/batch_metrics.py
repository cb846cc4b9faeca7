"""
The numpy batch's on-line metrics: what compute_metrics reads from a trajectory, per sample.

:class:`BatchMetrics` accumulates, for N vehicles, the figures of
:func:`~auv_smc_ros.core.simulation.metrics.compute_metrics` (switch times, DP engagement, the
failed goal, time to the final ball, largest command, total variation, energy, cross-track
error per leg, hold samples, the balls the true position entered) as the batch runs, so memory
does not grow with the run length, and returns them as its dictionaries.
"""

from dataclasses import dataclass
from typing import List, Optional

from auv_smc_ros.core.guidance.waypoints import BALL_TOLERANCE, EventKind, Mission
from auv_smc_ros.core.simulation.batch_kernel import entry_switch
from auv_smc_ros.core.simulation.metrics import (actuator_summary, heading_step, HOLD_MARGIN,
                                                 HOLD_WINDOW, leg_distance, leg_starts,
                                                 off_ends)
import numpy as np

#: Relative margin of the squared-distance screens below. The exact tests use np.hypot (the
#: laws' and compute_metrics' distance); hypot is within one ulp and the squared sum within a
#: few, so a vehicle that passes the exact test always passes the screen (false positives only
#: cost a call of the exact test).
_SCREEN_MARGIN = 1e-6


def _may_be_within(x: np.ndarray, cx, cy, radius: float, mask: np.ndarray, near: np.ndarray,
                   a: np.ndarray, b: np.ndarray) -> bool:
    """
    Screen for ``mask & (hypot(x - cx, y - cy) <= radius)``: False means no vehicle passes.

    np.hypot costs several times a multiply, and almost every sample nobody is inside, so a
    squared distance against a slightly larger radius, computed into the scratch arrays
    ``a``, ``b`` and ``near``, decides whether the exact test is needed at all.
    """
    np.subtract(x[:, 0], cx, out=a)
    a *= a
    np.subtract(x[:, 1], cy, out=b)
    b *= b
    a += b
    np.less_equal(a, (radius * (1.0 + _SCREEN_MARGIN)) ** 2, out=near)
    near &= mask
    return bool(near.any())


class CrossTrack:
    """Running cross-track error of N vehicles on their current legs, and per-leg totals."""

    def __init__(self, count: int, legs: int, radius: float) -> None:
        self.radius = radius
        self.worst = np.full((count, legs), np.nan)
        self.sum2 = np.zeros((count, legs))
        self.samples = np.zeros((count, legs), dtype=np.int64)
        self.current_max = np.full(count, -np.inf)
        self.current_sum2 = np.zeros(count)
        self.current_samples = np.zeros(count, dtype=np.int64)
        self.active = np.ones(count, dtype=bool)
        self.a = self.b = None

    def set_legs(self, a: np.ndarray, b: np.ndarray, active: np.ndarray) -> None:
        """Take each vehicle's current segment (N, 2) and whether it is on a leg at all."""
        self.a, self.b, self.active = a, b, active.copy()

    def sample(self, x: np.ndarray) -> None:
        """Add the distance of each active vehicle from its segment at this sample."""
        ends = (self.a[:, 0], self.a[:, 1], self.b[:, 0], self.b[:, 1])
        d = leg_distance(x[:, 0], x[:, 1], *ends)
        counted = self.active & off_ends(x[:, 0], x[:, 1], *ends, self.radius)
        np.maximum(self.current_max, np.where(counted, d, -np.inf), out=self.current_max)
        self.current_sum2 += np.where(counted, d * d, 0.0)
        self.current_samples += counted

    def flush(self, sigma: np.ndarray, which: np.ndarray) -> None:
        """Close the running figures of the vehicles ``which`` onto their leg ``sigma``."""
        for i in np.flatnonzero(which & (self.current_samples > 0)):
            leg = int(sigma[i])
            worst = self.worst[i, leg]
            self.worst[i, leg] = self.current_max[i] if worst != worst \
                else max(worst, self.current_max[i])
            self.sum2[i, leg] += self.current_sum2[i]
            self.samples[i, leg] += self.current_samples[i]
        self.current_max[which] = -np.inf
        self.current_sum2[which] = 0.0
        self.current_samples[which] = 0

    def worst_of(self, i: int) -> list:
        """Return vehicle i's largest error per leg [m] (None: not flown)."""
        return [None if v != v else float(v) for v in self.worst[i]]

    def rms_of(self, i: int) -> list:
        """Return vehicle i's RMS error per leg [m] (None: not flown)."""
        return [float(np.sqrt(s / c)) if c else None
                for s, c in zip(self.sum2[i], self.samples[i])]


class BallEntry:
    """Whether the true position entered each intermediate ball while it was current (N)."""

    def __init__(self, mission: Mission, count: int) -> None:
        self.mission = mission
        self.last = mission.n - 1
        self.entered = np.zeros(count, dtype=bool)    # the current way-point's ball
        self.all_entered = np.ones(count, dtype=bool)  # every one passed so far

    def sample(self, x: np.ndarray, old_sigma: np.ndarray, sigma: np.ndarray,
               targets: np.ndarray) -> None:
        """Take the true states ``x`` of a sample at which sigma went from old to new."""
        radius, points = self.mission.acceptance_radius, self.mission.waypoints
        for i in np.flatnonzero(sigma != old_sigma):
            # The sample at which sigma passed them counts for the way-points passed.
            self.all_entered[i] = entry_switch(
                float(x[i, 0]), float(x[i, 1]), int(old_sigma[i]), int(sigma[i]),
                points[:, 0], points[:, 1], radius, bool(self.entered[i]),
                bool(self.all_entered[i]))
            self.entered[i] = False
        active = sigma < self.last
        if active.any():
            inside = np.hypot(x[:, 0] - targets[:, 0], x[:, 1] - targets[:, 1]) <= radius
            self.entered |= active & inside

    def visited(self, i: int, sigma: int) -> bool:
        """Return the figure of vehicle ``i`` at the end (its sigma then)."""
        if sigma >= self.last:
            return bool(self.all_entered[i])
        return bool(self.all_entered[i] and sigma == self.last - 1 and self.entered[i])


@dataclass(frozen=True)
class BatchResult:
    """Per-vehicle metrics (the keys of :func:`~.metrics.compute_metrics`)."""

    metrics: List[dict]
    t: Optional[np.ndarray] = None        #: (K,) when recorded
    state: Optional[np.ndarray] = None    #: (K, N, 6) when recorded
    tau: Optional[np.ndarray] = None      #: (K, N, 2) when recorded
    sigma: Optional[np.ndarray] = None    #: (K, N) when recorded


class BatchMetrics:
    """
    The per-vehicle figures of ``compute_metrics``, accumulated sample by sample.

    ``x`` is the batch's initial (N, 6) state (the first leg starts there); ``entry``: track
    the true position's entry into the balls (the supervisor does not test the true state
    itself: odometry, or a ball margin or fly-over way-points).
    """

    def __init__(self, mission: Mission, x: np.ndarray, steps: int, control_period: float,
                 entry: bool) -> None:
        count = x.shape[0]
        self.mission, self.count, self.control_period = mission, count, control_period
        self.last = mission.n - 1
        self.final = mission.waypoints[-1]
        self.ball = mission.final_radius + BALL_TOLERANCE
        self.sigma = np.zeros(count, dtype=np.int64)
        self.switches = [[] for _ in range(count)]
        self.engaged = np.full(count, np.nan)
        self.failed_time = np.full(count, np.nan)
        self.in_ball = np.full(count, np.nan)
        self.outside = np.ones(count, dtype=bool)   # time_to_ball still unknown (in_ball NaN)
        self.max_tau = np.zeros((count, 2), order='F')   # laid out like tau: same-layout ufuncs
        self.tv = np.zeros((count, 2), order='F')
        self.energy = np.zeros(count)
        # The hold figures: samples of the last HOLD_WINDOW seconds within eps_n + HOLD_MARGIN.
        self.hold_from = steps * control_period - HOLD_WINDOW
        self.hold_radius = mission.final_radius + HOLD_MARGIN
        self.held_samples = np.zeros(count)
        self.window_samples = 0
        self.scratch2 = np.empty((count, 2), order='F')
        self.scratch, self.scratch_b = np.empty(count), np.empty(count)
        self.near = np.empty(count, dtype=bool)
        # Cross-track error per leg (compute_metrics' cross_track): the segment each vehicle
        # flies, gathered when sigma changes, and running max / sum of squares / count on it.
        self.starts = np.stack([leg_starts(mission.waypoints, x[i, :2]) for i in range(count)])
        self.xte = CrossTrack(count, mission.n, mission.acceptance_radius)
        self.rows_index = np.arange(count)
        # The true position in each intermediate ball while it was current
        # (metrics.balls_entered).
        self.entry = BallEntry(mission, count) if entry else None
        # metrics.waypoint_turns: the heading turned since sigma last changed, its peak.
        self.turn_sigma = self.sigma.copy()
        self.turn_psi = x[:, 2].copy()
        self.turned = np.zeros(count)
        self.most_turned = np.zeros(count)

    def switched(self, t: float, progress) -> None:
        """Record switches, DP engagement and failures of the supervisor ``progress`` at t."""
        new_sigma = progress.sigma.copy()
        self.xte.flush(self.sigma, (new_sigma != self.sigma) | progress.failed)
        for i in np.flatnonzero(new_sigma != self.sigma):
            self.switches[i].extend([t] * int(new_sigma[i] - self.sigma[i]))
        self.sigma = new_sigma
        leg = np.minimum(self.sigma, self.last)
        self.xte.set_legs(self.starts[self.rows_index, leg], self.mission.waypoints[leg],
                          ~progress.failed)
        self.engaged[np.isnan(self.engaged) & progress.final_leg] = t
        self.failed_time[np.isnan(self.failed_time) & progress.failed] = t

    def sample(self, k: int, t: float, x: np.ndarray, tau: np.ndarray,
               prev_tau: np.ndarray) -> None:
        """Take the true state and the applied command of sample ``k`` at ``t`` [s]."""
        final, ball, outside = self.final, self.ball, self.outside
        scratch, scratch_b, scratch2 = self.scratch, self.scratch_b, self.scratch2
        self.xte.sample(x)
        self._turns(x)
        if outside.any() and _may_be_within(x, final[0], final[1], ball, outside, self.near,
                                            scratch, scratch_b):
            # Some vehicle may have entered the final ball: the exact test of compute_metrics.
            distance = np.hypot(x[:, 0] - final[0], x[:, 1] - final[1])
            entered = outside & (distance <= ball)
            self.in_ball[entered] = t
            outside &= ~entered
        # Command metrics with in-place ufuncs into preallocated buffers (same operations as
        # compute_metrics: max |tau|, sum |tau_k - tau_k-1|, sum (tau_u^2 + tau_r^2) T_c).
        np.abs(tau, out=scratch2)
        np.maximum(self.max_tau, scratch2, out=self.max_tau)
        if k > 0:
            np.subtract(tau, prev_tau, out=scratch2)
            np.abs(scratch2, out=scratch2)
            self.tv += scratch2
        np.square(tau[:, 0], out=scratch)
        np.square(tau[:, 1], out=scratch_b)
        scratch += scratch_b
        scratch *= self.control_period
        self.energy += scratch
        if t >= self.hold_from:
            self.window_samples += 1
            self.held_samples += np.hypot(x[:, 0] - final[0],
                                          x[:, 1] - final[1]) <= self.hold_radius

    def _turns(self, x: np.ndarray) -> None:
        """Add the heading step of this sample (restarting where sigma changed)."""
        changed = self.sigma != self.turn_sigma
        self.turned = np.where(changed, 0.0, self.turned + heading_step(self.turn_psi, x[:, 2]))
        np.maximum(self.most_turned, np.abs(self.turned), out=self.most_turned)
        self.turn_sigma = self.sigma.copy()
        self.turn_psi = x[:, 2].copy()

    def results(self, x: np.ndarray, progress, rows: int, steps: int,
                act_sums: Optional[dict] = None) -> List[dict]:
        """Return the metrics of each vehicle at the end (final state ``x``)."""
        final, last, sigma = self.final, self.last, self.sigma
        distance = np.hypot(x[:, 0] - final[0], x[:, 1] - final[1])
        speed = np.hypot(x[:, 3], x[:, 4])
        self.xte.flush(sigma, np.ones(self.count, dtype=bool))
        metrics = []
        for i in range(self.count):
            missed = [e.index for e in progress.events[i] if e.kind is EventKind.MISSED]
            failed = not np.isnan(self.failed_time[i])
            reached = bool(sigma[i] >= last and not missed and not failed
                           and distance[i] <= self.ball)
            # On the exact state, margin 0: a way-point is entered exactly when it is not
            # missed.
            visited = bool(self.entry.visited(i, sigma[i])) if self.entry is not None \
                else bool(sigma[i] >= last and not missed)
            held = bool(distance[i] <= self.hold_radius)
            metrics.append({
                'switch_times': self.switches[i],
                'dp_engaged_time': None if np.isnan(self.engaged[i]) else float(self.engaged[i]),
                'time_to_ball': None if np.isnan(self.in_ball[i]) else float(self.in_ball[i]),
                'final_distance': float(distance[i]),
                'final_speed': float(speed[i]),
                'max_abs_tau_u': float(self.max_tau[i, 0]),
                'max_abs_tau_r': float(self.max_tau[i, 1]),
                'tv_tau_u': float(self.tv[i, 0]),
                'tv_tau_r': float(self.tv[i, 1]),
                'control_energy': float(self.energy[i]),
                'duration': float(steps * self.control_period),
                'samples': rows,
                'missed_waypoints': missed,
                'goal_failed': failed,
                'goal_failed_time': float(self.failed_time[i]) if failed else None,
                'cross_track_max': self.xte.worst_of(i),
                'cross_track_rms': self.xte.rms_of(i),
                'reached': reached,
                'held': held,
                'visited': visited,
                'reached_held': bool(sigma[i] >= last and visited and not missed and not failed
                                     and held),
                'hold_fraction': float(self.held_samples[i] / self.window_samples),
                'waypoint_turns': float(self.most_turned[i]) / (2.0 * np.pi),
            })
            if act_sums is not None:
                metrics[-1].update(actuator_summary(
                    act_sums['rpm_saturated'][i], act_sums['rudder_saturated'][i],
                    act_sums['tau_r2'][i], act_sums['N2'][i], rows))
        return metrics
