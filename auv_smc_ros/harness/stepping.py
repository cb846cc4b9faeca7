"""
Stepping the closed loop on one executor: spinning until a condition, the step loop, the end.

In lockstep the simulator steps when the command of the current odometry arrives, so the loop
only spins the executor and watches for progress; in real time the simulator's timer steps.
Either way the harness's hook (:meth:`~auv_smc_ros.nodes.simulator.SimulatorNode.
set_step_callback`) stops the simulator when the mission is complete
(:func:`mission_complete`) or the pause time is reached.
"""

import time
from typing import Callable

from auv_smc_ros.core.model.sixdof import horizontal_state
from auv_smc_ros.harness.options import HarnessError
from auv_smc_ros.nodes.simulator import SimulatorNode
from auv_smc_ros.nodes.supervisor import SupervisorNode
import numpy as np


def spin_until(executor, condition: Callable[[], bool], timeout_s: float, what: str) -> None:
    """Spin ``executor`` until ``condition()``; raise HarnessError after ``timeout_s`` [s]."""
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise HarnessError(f'timed out after {timeout_s:.0f} s waiting for {what}')
        executor.spin_once(timeout_sec=0.02)


def spin_for(executor, seconds: float) -> None:
    """Spin ``executor`` for ``seconds`` of wall time."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)


def step_until_stopped(executor, simulator: SimulatorNode, poll_s: float,
                       stall_timeout_s: float) -> float:
    """
    Start ``simulator`` and spin until it stops; return the wall time taken [s].

    Raises HarnessError when no step was taken for ``stall_timeout_s`` [s] of wall time (no
    command came).
    """
    started = time.perf_counter()
    simulator.start()
    last_progress, last_step = time.monotonic(), -1
    while simulator.running:
        executor.spin_once(timeout_sec=poll_s)
        if simulator.step_index != last_step:
            last_step, last_progress = simulator.step_index, time.monotonic()
        elif time.monotonic() - last_progress > stall_timeout_s:
            raise HarnessError(f'the closed loop stalled at t = {simulator.t:.3f} s (no command '
                               f'for {stall_timeout_s:.0f} s)')
    return time.perf_counter() - started


def mission_complete(sim: SimulatorNode, supervisor: SupervisorNode,
                     inside: bool = False) -> bool:
    """
    Return True once the vehicle has settled on the final ball, or the goal has failed.

    Settled: at rest on the eps circle (the paper's DP law), or anywhere inside the ball with
    ``inside`` (the fin-steered DP, which stops inside it).
    """
    if supervisor.goal_failed:
        return True
    mission = supervisor.mission
    if mission is None or not supervisor.at_final:
        return False
    final = mission.waypoints[-1]
    x = sim.state if sim.state.size == 6 else horizontal_state(sim.state)   # 6-DOF
    distance = float(np.hypot(x[0] - final[0], x[1] - final[1]))
    placed = distance <= mission.final_radius if inside else \
        abs(distance - mission.final_radius) <= 0.01
    return (placed and float(np.hypot(x[3], x[4])) <= 1e-3 and abs(float(x[5])) <= 1e-3)
