"""
Allocator node: wrench command and odometry in, propeller and rudder set-points out.

Between the controller and a fin-steered vehicle (``actuators: remus``): every ``wrench_cmd``
(tau_u [N], tau_r [N m]) is turned into a propeller speed and a rudder angle by inverting the
REMUS actuator model at the speed through the water, :func:`~auv_smc_ros.core.model.actuators.
allocate_for_state` (the measured velocity of the odometry the command answers, minus the
declared current), with the set-points clipped to their limits. The result goes out on
``actuator_cmd`` (``sensor_msgs/JointState``, :mod:`~auv_smc_ros.nodes.actuator_io`), stamped
with the command's stamp, so a lockstep simulator pairs it with its control instant; the same
function runs offline, so lockstep still equals the offline run.

Online adaptation (``adaptation: on``, the default): before each inversion the rudder's and
the propeller's effectiveness are updated from the odometry of the command and the set-points
sent before (:mod:`~auv_smc_ros.core.estimation.adaptation`, on the design model ``vehicle.*``)
and the model is inverted with them, the same calls as offline; ``/diagnostics`` reports them
and the turning radius they give at the latest speed (``turning_radius_m``: the envelope
measured in flight, :func:`~auv_smc_ros.core.model.manoeuvres.turning_radius` of the adapted
actuators).

``/diagnostics``: how much of the demanded wrench the set-points deliver (in steady state at
this speed: the last command's fractions and the RMS over the run), how often each set-point
was clipped, the refused commands.

Faults: a wrench with a non-finite value, or with |tau_u| or |tau_r| beyond
:data:`WRENCH_BOUND` (finite: 1e200 N is no command, and its square overflowed the delivered
fractions and killed the node), is refused (counted, an error naming the field and the value)
and answered with the previous set-points held, stamped with its stamp (a lockstep simulator
does not stall); without
odometry (the speed is unknown: none yet, or none accepted for ``odom_timeout``) the set-points
are zero rpm and a neutral rudder, with an ERROR diagnostic once the timeout has passed;
odometry that fails :func:`~auv_smc_ros.core.validation.validate_odometry` is counted and
ignored. Frames as every node's (``frame_convention``, ``frame_id``, ``child_frame_id``,
``frame_prefix``): odometry and wrenches in other frames are refused (a refused wrench is
answered like a non-finite one), ``actuator_cmd`` is stamped with the body frame.

The 6-DOF plant (``plant: 6dof``, ``depth``: its stern planes): ``wrench_cmd``'s torque.y, the
diving law's pitch moment tau_q, goes to the stern planes as well (a third set-point, joint
``stern_joint``), by :func:`~auv_smc_ros.core.model.sixdof_allocation.allocate_sixdof` at the
6-DOF odometry of the command's stamp, the offline loop's allocation; ``/diagnostics`` adds the
delivered fraction of the pitch moment (the last command's and the RMS) and how often the
stern planes were clipped.
"""

import collections
import math
from typing import Any, Dict, List, Optional, Tuple

from auv_smc_ros.core.bounds import check_value
from auv_smc_ros.core.estimation.adaptation import (AdaptationConfig, adapted_actuators,
                                                    EffectivenessEstimator)
from auv_smc_ros.core.model.actuators import allocate_for_state
from auv_smc_ros.core.model.currents import declared_current
from auv_smc_ros.core.model.manoeuvres import turning_radius
from auv_smc_ros.core.model.sixdof_actuators import SixDofActuators
from auv_smc_ros.core.model.sixdof_allocation import allocate_sixdof
from auv_smc_ros.core.model.vehicle import VehicleParams
from auv_smc_ros.core.scenario.sections import flatten, unflatten
from auv_smc_ros.core.validation import OdometryGate
from auv_smc_ros.nodes import diagnostics, qos
from auv_smc_ros.nodes.actuator_io import (actuator_message, actuator_specs,
                                           actuators_from_parameters, PROPELLER_JOINT,
                                           RUDDER_JOINT, STERN_JOINT)
from auv_smc_ros.nodes.boundary import Boundary, frame_specs, frames_from_values
from auv_smc_ros.nodes.common import check_odometry, run_node, ThrottledLog
from auv_smc_ros.nodes.conversions import (ns_to_time, odometry_to_state, time_to_ns,
                                           wrench_to_tau)
from auv_smc_ros.nodes.params import ParameterSet, ParamSpec
from auv_smc_ros.nodes.sixdof_conversions import odometry_to_sixdof, wrench_to_sixdof_tau
from auv_smc_ros.nodes.sixdof_params import depth_settings, sixdof_specs
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState

#: Odometry samples kept to pair a command with the odometry of its stamp.
ODOM_HISTORY = 64
#: Largest |tau_u| [N] and |tau_r| [N m] allocated; a wrench beyond is refused. 300 times the
#: default command bound of the REMUS 100 (3141 N, 833 N m, :func:`~auv_smc_ros.core.bounds.
#: command_bound`), which the controller never exceeds, and far below 1.3e154, where the squares
#: of the delivered-fraction sums overflow.
WRENCH_BOUND = (1e6, 1e6)
#: The fields of ``wrench_cmd`` that are allocated, their units and bounds.
_WRENCH_FIELDS = (('wrench.force.x', 'N', WRENCH_BOUND[0]),
                  ('wrench.torque.z', 'N m', WRENCH_BOUND[1]))
#: The 6-DOF plant's: tau_u, tau_q, tau_r.
_SIXDOF_WRENCH_FIELDS = (_WRENCH_FIELDS[0], ('wrench.torque.y', 'N m', WRENCH_BOUND[1]),
                         _WRENCH_FIELDS[1])


class AllocatorSettings:
    """Validated allocator parameters: the actuator model and the node's own settings."""

    def __init__(self, values: Dict[str, Any]) -> None:
        self.actuators = actuators_from_parameters(values, 'allocator parameters')
        adaptation = str(values['adaptation'])
        if adaptation not in ('on', 'off'):
            raise ValueError(f'adaptation must be "on" or "off", got {adaptation!r}')
        self.adaptation = AdaptationConfig(enabled=adaptation == 'on')
        self.vehicle = VehicleParams.from_mapping(
            unflatten({k: v for k, v in values.items() if k.startswith('vehicle.')})
            .get('vehicle', {}), source='allocator parameters: vehicle')
        self.odom_timeout = _positive(values, 'odom_timeout')
        self.diagnostics_period = _positive(values, 'diagnostics_period')
        self.max_stamp_jump = _positive(values, 'max_stamp_jump')
        self.declared_current = declared_current(values['declared_current'])
        self.names = (str(values['propeller_joint']), str(values['rudder_joint']))
        if not all(self.names) or self.names[0] == self.names[1]:
            raise ValueError(f'propeller_joint and rudder_joint must be two different '
                             f'non-empty names, got {self.names!r}')
        self.frames = frames_from_values(values)
        depth = depth_settings(values)
        self.sixdof = None        # plant 6dof: the actuators' coefficients, stern planes too
        if depth is not None:
            self.sixdof = SixDofActuators(self.actuators, depth.stern_planes).coefficients
            self.names += (str(values['stern_joint']),)
            if not self.names[2] or self.names[2] in self.names[:2]:
                raise ValueError(f'stern_joint must be a third non-empty name, got '
                                 f'{self.names!r}')


def _positive(values: Dict[str, Any], name: str) -> float:
    value = float(values[name])
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(f'{name} must be a finite number > 0, got {values[name]!r}')
    return value


def allocator_specs() -> List[ParamSpec]:
    """Return the allocator's parameters."""
    vehicle = [ParamSpec(name, value, f'design model: {name[len("vehicle."):]} (the '
                         'effectiveness estimates regress on it)')
               for name, value in flatten({'vehicle': VehicleParams().as_dict()}).items()]
    return actuator_specs() + vehicle + [
        ParamSpec('adaptation', 'on', 'on: estimate the rudder and propeller effectiveness in '
                  'flight and invert the model with them (core/estimation/adaptation.py); off: '
                  'the model as it is'),
        ParamSpec('odom_timeout', 0.5, 'no odometry accepted for this long [s, node clock]: '
                  'zero rpm, neutral rudder and ERROR diagnostics', 0.0, 3600.0),
        ParamSpec('declared_current', [], 'the current the inversion assumes: [] or '
                  '[speed, direction_deg] (towards, from north); the speed through the water '
                  'is the odometry velocity minus it'),
        ParamSpec('propeller_joint', PROPELLER_JOINT, 'joint name of the propeller set-point '
                  '(velocity [rad/s])'),
        ParamSpec('rudder_joint', RUDDER_JOINT, 'joint name of the rudder set-point '
                  '(position [rad])'),
        ParamSpec('diagnostics_period', 1.0, 'period of /diagnostics [s, node clock]',
                  0.0, 3600.0),
        ParamSpec('max_stamp_jump', 5.0, 'odometry stamped more than this ahead of the last '
                  'accepted one is rejected [s]', 0.0, 1e9),
        ParamSpec('stern_joint', STERN_JOINT, 'plant 6dof: joint name of the stern-plane '
                  'set-point (position [rad])'),
    ] + frame_specs('expected earth frame of odom', 'expected child_frame_id of odom and frame '
                    'of wrench_cmd and actuator_cmd') + sixdof_specs()


class AllocatorNode(Node):
    """The wrench-to-actuator allocator (``ros2 run auv_smc_ros allocator``)."""

    def __init__(self, **kwargs) -> None:
        super().__init__('allocator', **kwargs)
        self.params = ParameterSet(self, allocator_specs(), AllocatorSettings)
        self.gate = OdometryGate(self.settings.max_stamp_jump)
        self.odometry: 'collections.OrderedDict[int, np.ndarray]' = collections.OrderedDict()
        self.pending: Optional[WrenchStamped] = None
        self.pending_since = None
        self.last_odom_time = None
        self.timed_out = False
        self.zero = (0.0,) * len(self.settings.names)   # stopped, fins neutral
        self.last_setpoint = self.zero
        self.commands = 0
        self.refused_commands = 0
        self.rejected_odometry = 0
        self.rpm_clipped = 0
        self.rudder_clipped = 0
        self.stern_clipped = 0
        self.no_odometry_commands = 0
        self.last_fraction = (1.0, 1.0, 1.0)    # surge, yaw, pitch
        # Demanded tau_u^2, tau_r^2, delivered tau_u^2, tau_r^2; demanded, delivered tau_q^2.
        self._sums = np.zeros(6)
        self._adaptation_key = None
        self.effectiveness: Optional[EffectivenessEstimator] = None
        self._adapter()
        self._log = ThrottledLog(self.get_logger())
        self._next_diagnostics_ns = 0
        self._msg = JointState()
        self.boundary = Boundary(self, self.settings.frames)
        self.actuator_pub = self.create_publisher(JointState, 'actuator_cmd', qos.STREAM)
        self.diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', qos.DIAGNOSTICS)
        self.create_subscription(Odometry, 'odom', self.on_odom, qos.STREAM)
        self.create_subscription(WrenchStamped, 'wrench_cmd', self.on_wrench, qos.STREAM)
        self.create_timer(0.1, self.check_timeout)
        self.get_logger().info('allocator ready: wrench_cmd + odom -> actuator_cmd')

    @property
    def settings(self) -> AllocatorSettings:
        """Return the current validated settings."""
        return self.params.config

    def _adapter(self) -> Optional[EffectivenessEstimator]:
        """Return the effectiveness estimator of the settings in force (new when they change)."""
        settings = self.settings
        key = (settings.adaptation, settings.vehicle, settings.actuators)
        if key != self._adaptation_key:
            self._adaptation_key = key
            self.effectiveness = EffectivenessEstimator(
                settings.adaptation, settings.vehicle, settings.actuators) \
                if settings.adaptation.enabled else None
        return self.effectiveness

    # Inputs -----------------------------------------------------------------------------
    def on_odom(self, msg: Odometry) -> None:
        """Keep the accepted odometry by stamp; answer a command that waited for it."""
        msg, refusal = self.boundary.odometry_in(msg)
        if refusal is not None:
            self.rejected_odometry += 1
            self._log.warning('odom:frame', f'odometry refused: {refusal}')
            return
        six = self.settings.sixdof is not None
        stamp_ns, rejection = check_odometry(self, self.gate, msg, self.settings.max_stamp_jump,
                                             six)
        if rejection is not None:
            self.rejected_odometry += 1
            self._log.warning(f'odom:{rejection.field}', f'odometry rejected: {rejection}')
            return
        self.odometry[stamp_ns] = odometry_to_sixdof(msg) if six else odometry_to_state(msg)
        while len(self.odometry) > ODOM_HISTORY:
            self.odometry.popitem(last=False)
        self.last_odom_time = self.get_clock().now()
        if self.timed_out:
            self.timed_out = False
            self._next_diagnostics_ns = 0
            self.get_logger().info('odometry is back: allocating again')
        if self.pending is not None and stamp_ns >= time_to_ns(self.pending.header.stamp):
            wrench, self.pending = self.pending, None
            self.on_wrench(wrench)

    def _state_for(self, stamp_ns: int) -> Tuple[Optional[np.ndarray], bool]:
        """Return (the odometry at or before ``stamp_ns``, whether to wait for a newer one)."""
        if self.timed_out:
            return None, False
        if not self.odometry:
            # None yet: the first may be in flight (lockstep start); check_timeout answers
            # with zero set-points once odom_timeout has passed without one.
            return None, True
        if stamp_ns in self.odometry:
            return self.odometry[stamp_ns], False
        latest = next(reversed(self.odometry))
        if stamp_ns > latest:
            # The odometry this command answers has not arrived yet (lockstep: it is in
            # flight): wait for it, unless this is a command of no odometry (a timeout).
            return self.odometry[latest], True
        earlier = [s for s in self.odometry if s <= stamp_ns]
        return (self.odometry[earlier[-1]] if earlier else None), False

    def on_wrench(self, msg: WrenchStamped) -> None:
        """Allocate one wrench command and publish its set-points, stamped with its stamp."""
        settings = self.settings
        stamp_ns = time_to_ns(msg.header.stamp)
        converted, refusal = self.boundary.wrench_in(msg)
        if refusal is not None:
            self.refused_commands += 1
            self._log.error('frame', f'wrench_cmd refused: {refusal}; holding the previous '
                            'set-points')
            self.publish(self.last_setpoint, msg.header.stamp)
            self._report(stamp_ns, diagnostics.WARN, 'wrench in another frame refused')
            return
        msg = converted
        six = settings.sixdof is not None
        tau = wrench_to_sixdof_tau(msg) if six else wrench_to_tau(msg)
        problem = _wrench_problem(tau, _SIXDOF_WRENCH_FIELDS if six else _WRENCH_FIELDS)
        if problem is not None:
            self.refused_commands += 1
            self._log.error(f'refused:{problem.field}', f'wrench_cmd refused: {problem}; '
                            'holding the previous set-points')
            self.publish(self.last_setpoint, msg.header.stamp)
            kind = 'non-finite' if not math.isfinite(problem.value) else 'out-of-bound'
            self._report(stamp_ns, diagnostics.WARN, f'{kind} wrench refused: {problem}')
            return
        state, wait = self._state_for(stamp_ns)
        if wait:
            if self.pending is None:
                self.pending_since = self.get_clock().now()
            self.pending = msg
            return
        adapter = self._adapter()
        if state is None:
            # Speed unknown: nothing to invert at. Stopped propeller, neutral rudder.
            self.no_odometry_commands += 1
            self.publish(self.zero, msg.header.stamp)
            self._report(stamp_ns)
            return
        if six:
            self._allocate_sixdof(tau, state, msg.header.stamp)
            self._report(stamp_ns)
            return
        gains = None
        if adapter is not None:
            # As offline (core/simulation/simulate.py): the state this command answers, then
            # the inversion with the estimates.
            adapter.update(stamp_ns, state, settings.declared_current)
            gains = adapter.gains_of(0)
        alloc = allocate_for_state(float(tau[0]), float(tau[1]), state, settings.actuators,
                                   settings.declared_current, gains)
        self.rpm_clipped += bool(alloc.rpm_saturated)
        self.rudder_clipped += bool(alloc.rudder_saturated)
        demand = (float(tau[0]), float(tau[1]))
        delivered = (float(alloc.tau_u), float(alloc.tau_r))
        self._sums[:4] += (demand[0] ** 2, demand[1] ** 2, delivered[0] ** 2, delivered[1] ** 2)
        self.last_fraction = tuple(_fraction(d, w) for d, w in zip(delivered, demand)) + (1.0,)
        self.publish((float(alloc.rpm), float(alloc.rudder)), msg.header.stamp)
        self._report(stamp_ns)

    def _allocate_sixdof(self, tau: np.ndarray, state: np.ndarray, stamp) -> None:
        """Allocate ``[tau_u, tau_q, tau_r]`` to the propeller, rudder and stern planes."""
        current = self.settings.declared_current or (0.0, 0.0)
        tau_u, tau_q, tau_r = (float(v) for v in tau)
        alloc = allocate_sixdof(tuple(state.tolist()), tau_u, tau_q, tau_r, self.settings.sixdof,
                                float(current[0]), float(current[1]))
        self.rpm_clipped += bool(alloc.rpm_saturated)
        self.rudder_clipped += bool(alloc.rudder_saturated)
        self.stern_clipped += bool(alloc.stern_saturated)
        demand = (tau_u, tau_r, tau_q)
        delivered = (float(alloc.tau_u), float(alloc.tau_r), float(alloc.tau_q))
        self._sums += (demand[0] ** 2, demand[1] ** 2, delivered[0] ** 2, delivered[1] ** 2,
                       demand[2] ** 2, delivered[2] ** 2)
        self.last_fraction = tuple(_fraction(d, w) for d, w in zip(delivered, demand))
        self.publish((float(alloc.rpm), float(alloc.rudder), float(alloc.stern)), stamp)

    def publish(self, setpoint: tuple, stamp) -> None:
        """Publish the set-points ``(rpm, rudder[, stern])`` and remember them."""
        self.last_setpoint = tuple(setpoint)
        if self.effectiveness is not None:
            self.effectiveness.applied(self.last_setpoint[0], self.last_setpoint[1])
        self.commands += 1
        self.actuator_pub.publish(actuator_message(
            setpoint[0], setpoint[1], stamp, self.settings.names, self.boundary.frames.body,
            out=self._msg, stern=setpoint[-1]))

    # Faults and diagnostics -------------------------------------------------------------
    def check_timeout(self) -> None:
        """Stop the actuators when no odometry was accepted for longer than ``odom_timeout``."""
        if self.timed_out:
            return
        now = self.get_clock().now()
        since = self.last_odom_time
        if since is None:
            if self.pending is None:
                return
            since = self.pending_since      # a command waits for a first odometry
        age = (now - since).nanoseconds * 1e-9
        if age < 0.0:
            self.last_odom_time = now   # the clock jumped back (restarted /clock)
            return
        if age > self.settings.odom_timeout:
            self.timed_out = True
            self.gate.reset()
            self.odometry.clear()
            stamp = now.to_msg() if self.pending is None else self.pending.header.stamp
            if self.pending is not None:
                self.no_odometry_commands += 1
            self.pending = None
            self.publish(self.zero, stamp)
            self.get_logger().error(f'no odometry for {age:.2f} s (odom_timeout '
                                    f'{self.settings.odom_timeout} s): zero rpm, neutral rudder')
            self._report(now.nanoseconds, diagnostics.ERROR, f'odometry timeout ({age:.2f} s)')

    @property
    def delivered_fraction(self) -> Tuple[float, float]:
        """RMS of the delivered over the demanded tau_u and tau_r since the start (1: all)."""
        sums = self._sums
        return (_fraction(math.sqrt(sums[2]), math.sqrt(sums[0])),
                _fraction(math.sqrt(sums[3]), math.sqrt(sums[1])))

    @property
    def delivered_fraction_pitch(self) -> float:
        """RMS of the delivered over the demanded tau_q since the start (plant 6dof)."""
        return _fraction(math.sqrt(self._sums[5]), math.sqrt(self._sums[4]))

    def _report(self, stamp_ns: int, level=diagnostics.OK, message: Optional[str] = None):
        if level == diagnostics.OK and stamp_ns < self._next_diagnostics_ns:
            return
        self._next_diagnostics_ns = stamp_ns + int(self.settings.diagnostics_period * 1e9)
        if self.timed_out and level == diagnostics.OK:
            level, message = diagnostics.ERROR, 'no odometry: zero rpm, neutral rudder'
        elif level == diagnostics.OK and not self.odometry:
            level, message = diagnostics.WARN, 'no odometry yet: zero rpm, neutral rudder'
        rms = self.delivered_fraction
        values = {'commands': self.commands, 'rpm': self.last_setpoint[0],
                  'rudder_deg': math.degrees(self.last_setpoint[1]),
                  'delivered_fraction_surge': self.last_fraction[0],
                  'delivered_fraction_yaw': self.last_fraction[1],
                  'delivered_rms_fraction_surge': rms[0],
                  'delivered_rms_fraction_yaw': rms[1],
                  'rpm_clipped': self.rpm_clipped, 'rudder_clipped': self.rudder_clipped,
                  'refused_commands': self.refused_commands,
                  'rejected_odometry': self.rejected_odometry,
                  'no_odometry_commands': self.no_odometry_commands}
        if self.effectiveness is not None:
            values.update(self._envelope_figures())
        if self.settings.sixdof is not None:
            values.update(stern_deg=math.degrees(self.last_setpoint[2]),
                          delivered_fraction_pitch=self.last_fraction[2],
                          delivered_rms_fraction_pitch=self.delivered_fraction_pitch,
                          stern_clipped=self.stern_clipped)
        values.update(self.boundary.diagnostic()[2])
        self.diag_pub.publish(diagnostics.status_array(
            ns_to_time(max(stamp_ns, 0)), self.get_fully_qualified_name(), level,
            message or ('clipping' if self.rpm_clipped or self.rudder_clipped
                        or self.stern_clipped else 'OK'),
            values))

    def _envelope_figures(self) -> Dict[str, float]:
        """Return the estimates and the turning radius they give at the latest speed [m]."""
        gains = self.effectiveness.estimates_of(0)
        figures = {'rudder_effectiveness': gains.rudder_gain,
                   'thrust_effectiveness': gains.thrust_gain}
        if self.odometry:
            speed = abs(float(self.odometry[next(reversed(self.odometry))][3]))
            figures['turning_radius_m'] = float(turning_radius(
                speed, self.settings.vehicle,
                adapted_actuators(self.settings.actuators, gains)))
        return figures


def _wrench_problem(tau: np.ndarray, fields=_WRENCH_FIELDS):
    """Return why a ``[tau_u, tau_r]`` cannot be allocated (not finite, beyond the bound)."""
    for (name, unit, bound), value in zip(fields, tau.tolist()):
        problem = check_value(name, value, bound, unit)
        if problem is not None:
            return problem
    return None


def _fraction(delivered: float, demanded: float) -> float:
    """Return delivered / demanded (1.0 for a zero demand)."""
    return 1.0 if demanded == 0.0 else delivered / demanded


def main(args=None) -> int:
    """Run ``ros2 run auv_smc_ros allocator``."""
    return run_node('allocator', __doc__.strip().splitlines()[0], AllocatorNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
