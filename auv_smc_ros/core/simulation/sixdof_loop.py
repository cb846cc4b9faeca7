"""
Closed loop on the 6-DOF plant: the paper's horizontal laws beside the diving law, offline.

At every control instant t_k = k T_c, in the order of :func:`~auv_smc_ros.core.simulation.
simulate.simulate`: the supervisor updates sigma from the horizontal position (42)-(44); the
command of the instant is :class:`~auv_smc_ros.core.control.sixdof_command.SixDofLaws`' (the
controller node's with ``plant: 6dof``: one source): the paper's laws
(:func:`~auv_smc_ros.core.control.command.control_for_plan`, unchanged) compute (tau_u, tau_r) on
the horizontal state of :func:`~auv_smc_ros.core.model.sixdof.horizontal_state` (limited as the
controller node limits them); the depth reference of the current leg
(:func:`~auv_smc_ros.core.guidance.depth.leg_reference`: the glide path from the previous
way-point's depth, or the start depth, to the current way-point's) goes to the diving law
(:func:`~auv_smc_ros.core.control.diving.diving_law`), which gives tau_q with the same tau_u,
tau_r and the current of the current input when there is one (still water otherwise: the
horizontal observer's estimate, from the 3-DOF model of a 6-DOF vehicle behind lagging
actuators, swung by 2 m/s at a start from rest and 0.5 m/s on the legs, which threw the diving
law's model off; a current is left to its bound D); the 6-DOF plant integrates
``(tau_u, tau_q, tau_r)`` with RK4 over [t_k, t_k + T_c] in sub-steps, the command held. The
measurement is the exact state.

The goal is held as :class:`~auv_smc_ros.core.guidance.station.Station` says: ``stop``, the DP
law as it is (a buoyant vehicle then rises); ``loiter``, the DP law approaching at no less than
the loiter speed (its ``steerage_speed`` raised to it: the fin DP's approach, so the diving law
keeps its authority up to the ball) and, from the instant the vehicle first
enters the final ball (eps_n + the ball tolerance), the way-point law at the loiter speed towards
the aim point of :func:`~auv_smc_ros.core.guidance.station.loiter_aim`, and the final leg's
glide goes on along the arc flown on the circle (:func:`~auv_smc_ros.core.guidance.depth.
glide_reference` of the leg's along-track distance where the loiter began plus the arc length:
a helix at the glide angle, its depth, slope and curvature continuous with the leg's), then
holds the goal's depth. (A glide restarted at the loiter from a level slope ramped the path
angle back to the glide's at 7.7 deg/s as the vehicle turned onto the circle: in a following
current it pitched to 33 deg, docs/usage.md, "Depth".)

A failed goal (the plan empty) holds: the horizontal laws' zero wrench, the diving law on the
failed leg's reference; with ``mission.on_failure: surface`` the command is zero instead (ideal
actuators), or the propeller stopped, the rudder neutral and the stern planes set to rise
(:func:`~auv_smc_ros.core.model.sixdof_allocation.surface_allocation`), the diving mode
SURFACE (:mod:`~auv_smc_ros.core.guidance.failure`).

Actuators: ideal (the plant takes the three demands), or the REMUS propeller, rudder and stern
planes (``plant.actuators``): the demands go through
:func:`~auv_smc_ros.core.model.sixdof_allocation.allocate_sixdof` at the measured velocity and
the declared current, and the plant, augmented with the propeller speed and the fin angles,
takes the commands (:func:`~auv_smc_ros.core.model.sixdof.actuated_step`).
"""

from dataclasses import dataclass, replace
import math
from typing import Callable, Optional, Sequence, Tuple

from auv_smc_ros.core.control.command import ActuatorLimits
from auv_smc_ros.core.control.config import ControllerConfig
from auv_smc_ros.core.control.current_observer import clip_speed, CurrentTracker
from auv_smc_ros.core.control.diving import DivingGains, DivingMode
from auv_smc_ros.core.control.sixdof_command import SixDofLaws
from auv_smc_ros.core.errors import ConfigError, RunError
from auv_smc_ros.core.guidance.depth import GlidePath, leg_points
from auv_smc_ros.core.guidance.los import IlosTracker
from auv_smc_ros.core.guidance.station import Station
from auv_smc_ros.core.guidance.supervisor import trajectory_sigma, WaypointSupervisor
from auv_smc_ros.core.guidance.waypoints import Mission, WaypointEvent
from auv_smc_ros.core.model import sixdof_scalar as scalar
from auv_smc_ros.core.model.sixdof import (actuated_step, horizontal_state,
                                           initial_actuated_state, plant_step, SixDofPlant,
                                           STATE_SIZE)
from auv_smc_ros.core.model.sixdof_allocation import allocate_sixdof, surface_allocation
from auv_smc_ros.core.model.sixdof_vehicle import SixDofVehicle
from auv_smc_ros.core.simulation.simulate import check_trajectory_memory, substeps
import numpy as np

#: Bytes kept per sample: time, state (12), tau (3), nine reference and law terms, four
#: integers, and the actuators' twelve columns.
SAMPLE_BYTES = 8 * (1 + 12 + 3 + 9 + 4 + 12)
#: Columns of :attr:`SixDofTrajectory.actuators` (rpm, rad, N, N m; ``*_saturated`` 0 or 1).
SIXDOF_ACTUATOR_COLUMNS = ('rpm_cmd', 'rudder_cmd', 'stern_cmd', 'rpm', 'rudder', 'stern',
                           'X_actuators', 'M_actuators', 'N_actuators', 'rpm_saturated',
                           'rudder_saturated', 'stern_saturated')


@dataclass(frozen=True)
class DepthMission:
    """
    A way-point mission with a depth per way-point (NED, z positive down).

    Parameters
    ----------
    mission : Mission
        The horizontal way-points, balls and rules of :mod:`~auv_smc_ros.core.guidance.waypoints`.
    depths : sequence of float
        The depth of each way-point [m], >= 0.
    glide : GlidePath
        The glide path of a leg that changes depth.
    station : Station
        How the goal is held (stop, or loiter at its depth).

    """

    mission: Mission
    depths: Tuple[float, ...]
    glide: GlidePath = GlidePath()
    station: Station = Station()

    def __post_init__(self) -> None:
        """Check one finite, non-negative depth per way-point."""
        depths = tuple(float(z) for z in self.depths)
        if len(depths) != self.mission.n:
            raise ConfigError(f'mission.depths: {len(depths)} depths for {self.mission.n} '
                              'way-points')
        for j, z in enumerate(depths):
            if not np.isfinite(z) or z < 0.0:
                raise ConfigError(f'mission.depths[{j}] must be a finite depth >= 0 m, '
                                  f'got {z!r}')
        object.__setattr__(self, 'depths', depths)


@dataclass(frozen=True)
class SixDofTrajectory:
    """Sampled 6-DOF closed-loop run; row k is the control instant t_k."""

    t: np.ndarray                 #: time [s]
    state: np.ndarray             #: (K, 12) the 6-DOF state
    tau: np.ndarray               #: (K, 3) tau_u [N], tau_q [N m], tau_r [N m] demanded
    sigma: np.ndarray             #: current way-point index (n once the goal has failed)
    mode: np.ndarray              #: ControlMode of the horizontal laws
    diving_mode: np.ndarray       #: DivingMode
    depth_reference: np.ndarray   #: z_ref [m]
    depth_target: np.ndarray      #: the current leg's end depth [m]
    depth_slope: np.ndarray       #: dz_ref/ds [-] (0: level)
    pitch_reference: np.ndarray   #: theta_d [rad]
    diving_sigma: np.ndarray      #: sliding variable (D4) [rad/s]
    mission: DepthMission
    start: Tuple[float, float, float]
    control_period: float
    events: Tuple[WaypointEvent, ...] = ()
    #: (K, 4) the horizontal laws' e [m], beta [rad], S1, S2 (of the loiter's aim point there)
    law_terms: Optional[np.ndarray] = None
    #: (K,) 1 while the goal is held by loitering, else 0
    loitering: Optional[np.ndarray] = None
    #: (K, 12) with the REMUS actuators (:data:`SIXDOF_ACTUATOR_COLUMNS`): the allocator's
    #: commands, the actual propeller speed and fin angles at t_k, what they exert there, the
    #: saturation flags; None with ideal actuators
    actuators: Optional[np.ndarray] = None
    #: the diving law's |tau_q| limit [N m] (its max_moment)
    pitch_moment_limit: float = math.inf


class _Loop:
    """The supervisor, the observer and the laws of one run (:func:`simulate_sixdof`'s state)."""

    def __init__(self, mission: DepthMission, controller: ControllerConfig, diving: DivingGains,
                 plant: SixDofPlant, start, limits, nominal, current_input,
                 declared_current) -> None:
        self.mission, self.controller, self.plant = mission, controller, plant
        self.supervisor = WaypointSupervisor(mission.mission)
        self.tracker, self.baseline = CurrentTracker(controller), IlosTracker(controller)
        self.current_input = current_input
        self.declared = (0.0, 0.0) if declared_current is None else \
            (float(declared_current[0]), float(declared_current[1]))
        self.start = start
        self.laws = SixDofLaws(controller, diving, plant.vehicle if nominal is None else nominal,
                               mission.glide, mission.station, mission.mission.final_radius,
                               limits, float(start[2]))
        self.tau2 = np.zeros(2)

    @property
    def loitering(self) -> bool:
        """Tell whether the goal is held by loitering."""
        return self.laws.loitering

    def command(self, t: float, x: np.ndarray):
        """Return ``(tau (3,), sigma, law output, diving output, reference)`` at t."""
        sigma = trajectory_sigma(self.supervisor.update(t, x[:2]), self.supervisor)
        current = self.tracker.update(horizontal_state(x), t, self.tau2)
        given = None           # the diving law's current: the current input's only
        if self.current_input is not None:
            current = given = clip_speed(*self.current_input(t),
                                         self.controller.current.max_speed)
        mission, plan = self.mission, self.supervisor.plan
        leg = leg_points(self.start, mission.mission.waypoints, mission.depths,
                         self.supervisor.sigma)
        step = self.laws.command(t, x, plan, mission.depths[mission.mission.n - plan.shape[0]:],
                                 leg, current, given, self.baseline)
        self.tau2 = np.array((step.tau[0], step.tau[2]), dtype=float)
        return step.tau, sigma, step.output, step.dive, step.reference


def _plant_current(plant: SixDofPlant, t: float) -> Tuple[float, float]:
    if plant.current is None:
        return 0.0, 0.0
    vn, ve = plant.current.velocity(t)[:2]
    return float(vn), float(ve)


def _actuated(loop: _Loop, t: float, xa: np.ndarray, tau: np.ndarray) -> tuple:
    """Return the allocator's command (3,) and the actuators' log row at t."""
    state = tuple(xa[:STATE_SIZE].tolist())
    a = loop.plant.actuators.coefficients
    if loop.supervisor.surfacing:
        alloc = surface_allocation(state, a, *loop.declared)
    else:
        alloc = allocate_sixdof(state, float(tau[0]), float(tau[1]), float(tau[2]), a,
                                *loop.declared)
    vn, ve = _plant_current(loop.plant, t)
    wrench = scalar.actuator_wrench(state, float(xa[12]), float(xa[13]), float(xa[14]),
                                    loop.plant.vehicle.coefficients, a, vn, ve)
    row = (alloc.rpm, alloc.rudder, alloc.stern, xa[12], xa[13], xa[14], wrench[0], wrench[4],
           wrench[5], alloc.rpm_saturated, alloc.rudder_saturated, alloc.stern_saturated)
    return np.array((alloc.rpm, alloc.rudder, alloc.stern)), row


def simulate_sixdof(mission: DepthMission, controller: ControllerConfig, diving: DivingGains,
                    plant: SixDofPlant, initial_state: Sequence[float], duration: float,
                    control_period: float, integration_step: Optional[float] = None,
                    limits: Optional[ActuatorLimits] = None,
                    nominal: Optional[SixDofVehicle] = None,
                    current_input: Optional[Callable[[float], Tuple[float, float]]] = None,
                    declared_current: Optional[Tuple[float, float]] = None
                    ) -> SixDofTrajectory:
    """
    Run the 6-DOF closed loop for ``duration`` seconds (module docstring).

    Parameters
    ----------
    mission : DepthMission
        Way-points with depths, the glide and the station keeping.
    controller : ControllerConfig
        The horizontal laws' gains and nominal 3-DOF model (its current observer, when on,
        runs on the horizontal state).
    diving : DivingGains
        The diving law's gains and limits.
    plant : SixDofPlant
        The true 6-DOF vehicle, current and (optional) REMUS actuators.
    initial_state : array_like, shape (12,)
        The state at t = 0 (with the actuators: propeller stopped, fins neutral).
    duration, control_period : float
        Simulated time and T_c [s].
    integration_step : float, optional
        RK4 step, a divisor of T_c (default T_c).
    limits : ActuatorLimits, optional
        The horizontal commands' limits (as in
        :func:`~auv_smc_ros.core.simulation.simulate.simulate`).
    nominal : SixDofVehicle, optional
        The 6-DOF model the diving law cancels (default: the plant's vehicle).
    current_input : callable, optional
        ``t -> (V_north, V_east)`` [m/s] given to both laws instead of the observer's estimate.
    declared_current : (V_north, V_east), optional
        The current the allocator inverts the actuators in [m/s] (None: still water).

    Raises
    ------
    RunError
        When the state leaves the finite range (the integration diverged).

    """
    n_sub = substeps(control_period, control_period if integration_step is None
                     else integration_step)
    x = np.array(initial_state, dtype=float).reshape(STATE_SIZE)
    if not np.all(np.isfinite(x)):
        raise ConfigError(f'initial_state must be finite, got {x.tolist()}')
    if not (np.isfinite(duration) and duration > 0):
        raise ConfigError(f'duration must be > 0, got {duration!r}')
    check_trajectory_memory(duration, control_period, sample_bytes=SAMPLE_BYTES)
    rows = int(round(duration / control_period)) + 1
    log = _Log(rows, plant.actuators is not None)
    loop = _Loop(mission, controller, diving, plant, (float(x[0]), float(x[1]), float(x[2])),
                 limits, nominal, current_input, declared_current)
    xa = initial_actuated_state(x) if plant.actuators is not None else None
    for k in range(rows):
        t = k * control_period
        tau, sigma, out, dive, reference = loop.command(t, x)
        if loop.supervisor.surfacing:   # the failed goal's on_failure: surface
            tau, dive = np.zeros(3), dive._replace(tau_q=0.0, mode=int(DivingMode.SURFACE))
        log.record(k, t, x, tau, sigma, out, dive, reference, loop.loitering)
        if xa is not None:
            setpoint, row = _actuated(loop, t, xa, tau)
            log.actuators[k] = row
            if k < rows - 1:
                xa = actuated_step(t, xa, setpoint, control_period, n_sub, plant)
                x = xa[:STATE_SIZE].copy()
        elif k < rows - 1:
            x = plant_step(t, x, tau, control_period, n_sub, plant)
        if not np.all(np.isfinite(x)):
            raise RunError(f'the 6-DOF integration diverged at t = {t:g} s')
    return replace(log.trajectory(mission, loop.start, control_period,
                                  tuple(loop.supervisor.events)),
                   pitch_moment_limit=float(diving.max_moment))


class _Log:
    """The arrays of one run."""

    def __init__(self, rows: int, actuated: bool) -> None:
        self.t = np.empty(rows)
        self.state = np.empty((rows, STATE_SIZE))
        self.tau = np.empty((rows, 3))
        self.aux = np.empty((rows, 9))
        self.ints = np.empty((rows, 4), dtype=np.int64)
        self.actuators = np.empty((rows, len(SIXDOF_ACTUATOR_COLUMNS))) if actuated else None

    def record(self, k, t, x, tau, sigma, out, dive, reference, loitering) -> None:
        self.t[k] = t
        self.state[k] = x
        self.tau[k] = tau
        self.aux[k] = (reference.depth, reference.target, reference.slope,
                       dive.pitch_reference, dive.sigma, out.e, out.beta, out.s1, out.s2)
        self.ints[k] = (sigma, int(out.mode), dive.mode, int(loitering))

    def trajectory(self, mission, start, control_period, events) -> SixDofTrajectory:
        aux = self.aux
        return SixDofTrajectory(self.t, self.state, self.tau, self.ints[:, 0].copy(),
                                self.ints[:, 1].copy(), self.ints[:, 2].copy(),
                                aux[:, 0].copy(), aux[:, 1].copy(), aux[:, 2].copy(),
                                aux[:, 3].copy(), aux[:, 4].copy(), mission, start,
                                float(control_period), events, aux[:, 5:9].copy(),
                                self.ints[:, 3].copy(), self.actuators)


__all__ = ['DepthMission', 'SAMPLE_BYTES', 'simulate_sixdof', 'SIXDOF_ACTUATOR_COLUMNS',
           'SixDofTrajectory']
