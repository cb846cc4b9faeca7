"""
What the simulator reports on ``/diagnostics``: its level, message and values.

:func:`simulator_status` composes one report of a
:class:`~auv_smc_ros.nodes.simulator.SimulatorNode`: the stepping (steps, sim time, missed and
skipped control periods, the real-time ratio), the commands' intake and the faults; on the 6-DOF
plant (``plant: 6dof``) the depth, roll and pitch as well. The node publishes it.
"""

import math
from typing import Dict, Tuple

from auv_smc_ros.nodes import diagnostics


def simulator_status(node) -> Tuple[bytes, str, Dict[str, object]]:
    """
    Return ``(level, message, values)`` of a report of the simulator ``node``.

    WARN when periods were missed (no command in time) or skipped (the process could not keep
    real time) since the last report, ERROR when a step was refused or a command timed out; OK
    otherwise. The counts are marked as reported.
    """
    counts = (node.missed_periods, node.skipped_periods, node.plant_faults,
              node.intake.command_timeouts)
    new = [now - before for now, before in zip(counts, node._reported)]
    node._reported = counts
    level, message = diagnostics.OK, f'{node.settings.mode}: stepping'
    if any(new):
        level = diagnostics.ERROR if new[2] or new[3] else diagnostics.WARN
        message = (f'{new[0]} control period(s) missed (no command in time), {new[1]} '
                   f'skipped (real time not kept), {new[2]} step(s) refused, {new[3]} '
                   f'command timeout(s) since the last report')
    values = {'mode': node.settings.mode, 'steps': node.step_index, 't': float(node.t),
              'missed_periods': node.missed_periods,
              'skipped_periods': node.skipped_periods,
              'dropped_time': float(node.dropped_time),
              'real_time_ratio': float(node.real_time_ratio),
              'stale_commands': node.stale_commands, **node.intake.values(),
              'clipped_wrenches': node.clipped_wrenches,
              'refused_wrenches': node.refused_wrenches, 'plant_faults': node.plant_faults}
    if node.sixdof is not None:
        state = node.state
        values.update(plant='6dof', depth=float(state[2]),
                      roll_deg=math.degrees(float(state[3])),
                      pitch_deg=math.degrees(float(state[4])))
    return level, message, values


__all__ = ['simulator_status']
