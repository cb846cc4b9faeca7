"""
The depth columns of a 6-DOF run recorded in a bag (``mission`` on a ``plant: 6dof`` scenario).

What ``depth.png`` (:mod:`~auv_smc_ros.analysis.depth_plots`) draws from a ``simulate``
trajectory, from the bag's messages and the scenario in its metadata:

* z, roll, pitch, w, p, q: the odometry (:func:`~auv_smc_ros.nodes.sixdof_conversions.
  odometry_to_sixdof`); tau_q: ``wrench_cmd``'s torque.y at each stamp (NaN: none);
* the depth reference, the current leg's end depth, the pitch reference, the diving law's mode
  and the loiter flag: the controller's own laws
  (:class:`~auv_smc_ros.core.control.sixdof_command.SixDofLaws`, with the scenario's depth
  section) replayed on the recorded odometry and the plan in force at each sample (its poses'
  z the depths), the leg found as the node finds it
  (:class:`~auv_smc_ros.core.control.sixdof_command.LegTracker`): the references do not depend
  on the current, so they are the run's to rounding;
* with the REMUS actuators, the stern planes: ``actuator_cmd``'s third joint (the command), the
  angle its servo model reaches (RK4 of :func:`~auv_smc_ros.core.model.sixdof_scalar.
  actuator_rates` in the scenario's integration steps, each command held to the next sample,
  from rest: what the simulator integrates), the pitch moment the actuators exert there on
  the nominal vehicle in the declared current, and whether the command is at the planes'
  limit (offline the allocator also flags an instant without flow over the planes).
"""

import bisect
from typing import List, Optional, Tuple

from auv_smc_ros.core.control.sixdof_command import replay_references, SixDofLaws
from auv_smc_ros.core.guidance.los import IlosTracker
from auv_smc_ros.core.model import sixdof_scalar as scalar
from auv_smc_ros.core.model.sixdof_actuators import SixDofActuators
from auv_smc_ros.nodes.actuator_io import (actuator_values, PROPELLER_JOINT, RUDDER_JOINT,
                                           STERN_JOINT)
from auv_smc_ros.nodes.conversions import time_to_ns
from auv_smc_ros.nodes.frames import convert_odometry, convert_path, convert_wrench, frames_for
from auv_smc_ros.nodes.sixdof_conversions import odometry_to_sixdof, path_to_points3
import numpy as np


def _plan_at(stamps: List[int], plans: List[np.ndarray], stamp: int) -> np.ndarray:
    """Return the newest plan stamped at or before ``stamp`` (empty before the first)."""
    i = bisect.bisect_right(stamps, stamp) - 1
    return plans[i] if i >= 0 else np.empty((0, 3))


def references(scenario, t: np.ndarray, states: np.ndarray, odom_ns: np.ndarray,
               plan_messages) -> np.ndarray:
    """Return ``(K, 5)``: z_ref, z_target, theta_ref, diving mode, loitering (NaN: no leg)."""
    depth = scenario.depth
    laws = SixDofLaws(scenario.controller, depth.diving_gains, depth.vehicle, depth.glide,
                      depth.station, scenario.mission.final_radius, scenario.limits,
                      float(states[0, 2]))
    ordered = sorted(((time_to_ns(m.header.stamp), path_to_points3(m)) for m in plan_messages),
                     key=lambda item: item[0])
    stamps, plans = [s for s, _ in ordered], [p for _, p in ordered]
    in_force = [_plan_at(stamps, plans, int(stamp)) for stamp in odom_ns]
    return replay_references(laws, t, states, in_force, IlosTracker(scenario.controller))


def stern_columns(scenario, t: np.ndarray, states: np.ndarray, odom_ns: np.ndarray,
                  messages) -> Optional[np.ndarray]:
    """Return ``(K, 4)``: stern_cmd, stern, M_actuators, stern_saturated (None: no commands)."""
    names = (PROPELLER_JOINT, RUDDER_JOINT, STERN_JOINT)
    by_stamp = {}
    for msg in messages:
        values, _ = actuator_values(msg, names)
        if values is not None:
            by_stamp[time_to_ns(msg.header.stamp)] = values
    if not by_stamp:
        return None
    a = SixDofActuators(scenario.actuator_model, scenario.depth.stern_planes).coefficients
    c = scenario.depth.vehicle.coefficients
    v_north, v_east = scenario.declared_current() or (0.0, 0.0)
    held, fins = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)   # at rest before the first command
    out = np.empty((len(t), 4))
    for k in range(len(t)):
        if k:   # the command of the sample before, held to this one
            fins = _advance(fins, held, float(t[k] - t[k - 1]), a, scenario.integration_step)
        held = by_stamp.get(int(odom_ns[k]), held)
        wrench = scalar.actuator_wrench(tuple(states[k].tolist()), fins[0], fins[1], fins[2],
                                        c, a, float(v_north), float(v_east))
        out[k] = (held[2], fins[2], wrench[4],
                  abs(held[2]) >= a[scalar.A_SMAX] * (1.0 - 1e-12))
    return out


def _advance(fins: tuple, command: tuple, span: float, a, step: float) -> tuple:
    """Integrate the actuators' states over ``span`` [s] with ``command`` held (RK4)."""
    steps = max(1, int(np.ceil(span / step - 1e-9)))
    h = span / steps

    def rates(x):
        return scalar.actuator_rates(x[0], x[1], x[2], command[0], command[1], command[2], a)
    x = fins
    for _ in range(steps):
        k1 = rates(x)
        k2 = rates(tuple(v + 0.5 * h * d for v, d in zip(x, k1)))
        k3 = rates(tuple(v + 0.5 * h * d for v, d in zip(x, k2)))
        k4 = rates(tuple(v + h * d for v, d in zip(x, k3)))
        x = tuple(v + h / 6.0 * (d1 + 2 * d2 + 2 * d3 + d4)
                  for v, d1, d2, d3, d4 in zip(x, k1, k2, k3, k4))
    return x


def bag_depth_columns(scenario, t: np.ndarray, samples, odom_ns: np.ndarray, wrenches,
                      plan_messages, actuator_messages
                      ) -> Tuple[np.ndarray, Optional[np.ndarray]]:
    """Return the DEPTH_COLUMNS and STERN_COLUMNS rows of a 6-DOF bag (module docstring)."""
    if samples and not samples[0].header.frame_id.endswith('ned'):   # ENU: to NED, z down
        ned = frames_for('ned')
        samples = [convert_odometry(m, ned) for m in samples]
        plan_messages = [convert_path(m, ned.world) for m in plan_messages]
        wrenches = [convert_wrench(m, ned.body) for m in wrenches]
    states = np.array([odometry_to_sixdof(m) for m in samples]).reshape(-1, 12)
    tau_q = {time_to_ns(m.header.stamp): float(m.wrench.torque.y) for m in wrenches}
    moment = np.array([tau_q.get(int(s), np.nan) for s in odom_ns])
    refs = references(scenario, t, states, odom_ns, plan_messages)
    depth = np.column_stack((states[:, [2, 3, 4, 8, 9, 10]], moment, refs))
    stern = stern_columns(scenario, t, states, odom_ns, actuator_messages) \
        if actuator_messages else None
    return depth, stern


__all__ = ['bag_depth_columns', 'references', 'stern_columns']
