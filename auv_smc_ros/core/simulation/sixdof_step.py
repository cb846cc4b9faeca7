"""
One step of the 6-DOF plant that never returns a state beyond the bounds (the simulator node's).

:func:`checked_sixdof_step` (ideal actuators, ``[tau_u, tau_q, tau_r]``) and
:func:`checked_sixdof_actuated_step` (the REMUS propeller, rudder and stern planes, the
actuated state ``[x .. r, n, delta_r, delta_s]``) are
:func:`~auv_smc_ros.core.model.sixdof.plant_step` and
:func:`~auv_smc_ros.core.model.sixdof.actuated_step`, bit for bit, when the result is within
:func:`~auv_smc_ros.core.bounds.check_sixdof_state`; otherwise (an overflow, a math domain
error, a non-finite or absurd result) they return the last good state (a copy) and the reason,
as :func:`~auv_smc_ros.core.simulation.simulate.checked_plant_step` does for the 3-DOF plant.
"""

from typing import Optional, Tuple

from auv_smc_ros.core.bounds import check_sixdof_state
from auv_smc_ros.core.model.sixdof import actuated_step, plant_step, SixDofPlant, STATE_SIZE
import numpy as np


def _checked(step, t: float, x: np.ndarray, command: np.ndarray, control_period: float,
             n_substeps: int, plant: SixDofPlant) -> Tuple[np.ndarray, Optional[str]]:
    try:
        with np.errstate(all='ignore'):
            new = step(t, x, command, control_period, n_substeps, plant)
    except (ValueError, OverflowError, ZeroDivisionError) as err:
        return np.array(x, dtype=float), f'the plant integration failed ({err})'
    problem = check_sixdof_state(new[:STATE_SIZE])
    if problem is None and not np.all(np.isfinite(new)):
        problem = f'non-finite actuator state {new[STATE_SIZE:].tolist()}'
    if problem is not None:
        return np.array(x, dtype=float), f'the step would leave the valid state range: {problem}'
    return new, None


def checked_sixdof_step(t: float, x: np.ndarray, tau: np.ndarray, control_period: float,
                        n_substeps: int,
                        plant: SixDofPlant) -> Tuple[np.ndarray, Optional[str]]:
    """Advance the 6-DOF plant with ``tau`` held; ``(new, None)`` or ``(x, reason)``."""
    return _checked(plant_step, t, x, tau, control_period, n_substeps, plant)


def checked_sixdof_actuated_step(t: float, xa: np.ndarray, command: np.ndarray,
                                 control_period: float, n_substeps: int,
                                 plant: SixDofPlant) -> Tuple[np.ndarray, Optional[str]]:
    """Advance the actuated 6-DOF plant with ``[rpm, rudder, stern]`` held (as above)."""
    return _checked(actuated_step, t, xa, command, control_period, n_substeps, plant)


__all__ = ['checked_sixdof_actuated_step', 'checked_sixdof_step']
