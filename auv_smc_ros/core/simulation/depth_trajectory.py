"""
A 6-DOF run as the planar tools take it: a :class:`Trajectory` with the depth columns.

:func:`depth_trajectory` turns a :class:`~auv_smc_ros.core.simulation.sixdof_loop.
SixDofTrajectory` into a :class:`DepthTrajectory`: the horizontal columns of
:data:`~auv_smc_ros.core.simulation.simulate.TRAJECTORY_COLUMNS` as a 3-DOF run has them (x, y,
psi and the body's u, v, r; tau_u, tau_r; e, beta, sigma of the horizontal laws), so the metrics
of :mod:`~auv_smc_ros.core.simulation.metrics`, the figures and the CSV reader work unchanged,
and after them :data:`DEPTH_COLUMNS` (z, roll, pitch, w, p, q, tau_q, the depth and pitch
references, the diving law's mode and the loiter flag) and, with the REMUS actuators, the
3-DOF actuator columns (:data:`~auv_smc_ros.core.simulation.simulate.ACTUATOR_COLUMNS`) and
:data:`STERN_COLUMNS`. :func:`run_metrics` is the metrics JSON of ``simulate``: the planar
figures, and for a 6-DOF run the depth figures of
:func:`~auv_smc_ros.core.simulation.sixdof_metrics.sixdof_metrics`.
"""

from dataclasses import dataclass
from typing import Dict, Optional, Tuple

from auv_smc_ros.core.simulation.metrics import trajectory_metrics
from auv_smc_ros.core.simulation.simulate import Trajectory
from auv_smc_ros.core.simulation.sixdof_loop import SixDofTrajectory
from auv_smc_ros.core.simulation.sixdof_metrics import sixdof_metrics
import numpy as np

#: The depth columns of a 6-DOF run [m, rad, rad, m/s, rad/s, rad/s, N m, m, m, rad, -, -]:
#: the state, tau_q, the depth reference and the current leg's end depth, the pitch
#: reference, the diving law's mode and the loiter flag.
DEPTH_COLUMNS = ('z', 'phi', 'theta', 'w', 'p', 'q', 'tau_q', 'z_ref', 'z_target', 'theta_ref',
                 'diving_mode', 'loitering')
#: The stern planes' columns with the REMUS actuators [rad, rad, N m, 0 or 1].
STERN_COLUMNS = ('stern_cmd', 'stern', 'M_actuators', 'stern_saturated')
#: Columns of the 12-state in the horizontal state ``[x, y, psi, u, v, r]`` ...
HORIZONTAL_COLUMNS = _HORIZONTAL = [0, 1, 5, 6, 7, 11]
#: ... and in the depth columns ``z, phi, theta, w, p, q``.
_VERTICAL = [2, 3, 4, 8, 9, 10]
#: The 3-DOF actuator columns and the stern columns in SIXDOF_ACTUATOR_COLUMNS.
_PLANAR_ACTUATORS = [0, 1, 3, 4, 6, 8, 9, 10]
_STERN = [2, 5, 7, 11]


@dataclass(frozen=True)
class DepthTrajectory(Trajectory):
    """A :class:`Trajectory` of a 6-DOF run (module docstring); ``sixdof`` is the whole run."""

    sixdof: Optional[SixDofTrajectory] = None

    @property
    def columns(self) -> Tuple[str, ...]:
        """Return the column names of :meth:`table` (the planar ones, then the depth ones)."""
        stern = () if self.actuators is None else STERN_COLUMNS
        return super().columns + DEPTH_COLUMNS + stern

    def table(self) -> np.ndarray:
        """Rows of :attr:`columns`."""
        run = self.sixdof
        parts = [super().table(), run.state[:, _VERTICAL], run.tau[:, 1], run.depth_reference,
                 run.depth_target, run.pitch_reference, run.diving_mode, run.loitering]
        if run.actuators is not None:
            parts.append(run.actuators[:, _STERN])
        return np.column_stack(parts)


def depth_trajectory(run: SixDofTrajectory) -> DepthTrajectory:
    """Return the :class:`DepthTrajectory` of a 6-DOF run (module docstring)."""
    terms = run.law_terms
    actuators = None if run.actuators is None else run.actuators[:, _PLANAR_ACTUATORS].copy()
    return DepthTrajectory(run.t, run.state[:, _HORIZONTAL].copy(), run.tau[:, [0, 2]].copy(),
                           terms[:, 0].copy(), terms[:, 1].copy(), run.sigma, run.mode,
                           terms[:, 2].copy(), terms[:, 3].copy(), run.mission.mission,
                           run.control_period, events=run.events, actuators=actuators,
                           sixdof=run)


def run_metrics(trajectory: Trajectory) -> Dict[str, object]:
    """Return the metrics of a run: :func:`trajectory_metrics`, and the depth figures in 6 DOF."""
    metrics = trajectory_metrics(trajectory)
    run = getattr(trajectory, 'sixdof', None)
    if run is not None:
        metrics.update(sixdof_metrics(run))
    return metrics


__all__ = ['DEPTH_COLUMNS', 'depth_trajectory', 'DepthTrajectory', 'HORIZONTAL_COLUMNS',
           'run_metrics',
           'STERN_COLUMNS']
