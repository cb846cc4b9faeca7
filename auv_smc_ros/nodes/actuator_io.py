"""
The actuator command interface: ``sensor_msgs/JointState`` set-points, and the model parameters.

One ``actuator_cmd`` message carries both set-points, stamped: ``name = [propeller, rudder]``
(the joint names are parameters), the propeller's speed in ``velocity`` [rad/s, as
sensor_msgs/JointState defines it for a revolute joint] and the rudder's angle in ``position``
[rad]; the entries that do not apply are NaN (a JointState's arrays have one entry per name or
none). Why JointState rather than one ``std_msgs/Float64`` per actuator (as Stonefish's and
DAVE's thruster and fin plugins take them): a Float64 has no header, so a command could not say
which odometry it answers, and the lockstep simulator needs that to pair each command with its
control instant; one message also applies both set-points at the same instant, and the names
make the mapping explicit (the same type robot_state_publisher, Foxglove and rqt read).
``actuator_states`` (the simulator's actual propeller speed and rudder angle) uses the same
layout. On the 6-DOF plant (``plant: 6dof``) a third joint, the stern planes
(:data:`STERN_JOINT`), carries their angle in ``position`` [rad] (the sign of
:mod:`~auv_smc_ros.core.model.sixdof_actuators`, whose ``M_uuds`` gives the moment).

The model's parameters are the file's (``config/remus100_actuators.yaml``) flattened:
``actuators.propeller.diameter``, ..., ``actuators.rudder.max_angle_deg``, ...; the simulator
(true actuators), the allocator (the model it inverts) and the harness use them.
"""

import math
from typing import Dict, List, Optional, Sequence, Tuple

from auv_smc_ros.core.model.actuators import RemusActuators, RPM_TO_RPS
from auv_smc_ros.core.scenario.sections import flatten, unflatten
from auv_smc_ros.nodes.params import ParamSpec
from sensor_msgs.msg import JointState

#: Default joint names of the set-points.
PROPELLER_JOINT = 'propeller'
RUDDER_JOINT = 'rudder'
STERN_JOINT = 'stern_planes'

#: rpm -> rad/s.
RPM_TO_RAD_S = 2.0 * math.pi * RPM_TO_RPS

_DESCRIPTIONS = {
    'diameter': 'propeller diameter D [m]',
    'kt_0': 'thrust coefficient K_T at J = 0', 'kq_0': 'torque coefficient K_Q at J = 0',
    'kt_max': 'K_T at J = ja_max', 'kq_max': 'K_Q at J = ja_max',
    'ja_max': 'advance number of the second point of the linear K_T(J), K_Q(J)',
    'wake_fraction': 'wake fraction w: advance speed (1 - w) u_r',
    'thrust_deduction': 'thrust deduction t: the hull feels (1 - t) T',
    'max_rpm': 'propeller speed limit [rpm]', 'time_constant': 'first-order lag [s]',
    'density': 'water density [kg/m^3]',
    'Y_uudr': 'fin lift in sway [kg/(m rad)]', 'N_uudr': 'fin lift in yaw [kg/rad]',
    'Z_uuds': 'stern-plane lift [kg/(m rad)] (drag only)',
    'max_angle_deg': 'rudder angle limit [deg]', 'max_rate_deg_s': 'rudder slew rate [deg/s]',
    'stern_plane_angle_deg': 'angle the stern planes are held at [deg]',
}


def actuator_specs(defaults: RemusActuators = RemusActuators()) -> List[ParamSpec]:
    """Return the ``actuators.*`` parameters of the REMUS actuator model."""
    specs = []
    for name, value in flatten({'actuators': defaults.as_mapping()}).items():
        leaf = name.rsplit('.', 1)[1]
        description = _DESCRIPTIONS.get(leaf, leaf)
        if leaf == 'time_constant':
            part = 'propeller speed' if '.propeller.' in name else 'rudder servo'
            description = f'{part} first-order time constant [s]'
        specs.append(ParamSpec(name, float(value), f'{description} (config/remus100_actuators'
                                                   '.yaml gives the sources)'))
    return specs


def actuators_from_parameters(values: Dict[str, object],
                              source: str = 'parameters') -> RemusActuators:
    """Build the actuator model from the ``actuators.*`` entries of a parameter mapping."""
    flat = {k: v for k, v in values.items() if str(k).startswith('actuators.')}
    return RemusActuators.from_mapping(unflatten(flat).get('actuators', {}), source=source)


def actuator_parameters(actuators: RemusActuators) -> Dict[str, float]:
    """Return the ``actuators.*`` parameters of a model (what the harness sets)."""
    return {k: float(v) for k, v in flatten({'actuators': actuators.as_mapping()}).items()}


def actuator_message(rpm: float, rudder: float, stamp, names: Sequence[str],
                     frame_id: str = '', out: Optional[JointState] = None,
                     stern: Optional[float] = None) -> JointState:
    """
    Build a JointState: the propeller's speed [rpm -> rad/s] and the rudder's angle [rad].

    Three ``names``: the stern planes' angle ``stern`` [rad] as well (the 6-DOF plant).
    """
    msg = JointState() if out is None else out
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.name = list(names)
    msg.position = [math.nan, float(rudder)]
    msg.velocity = [float(rpm) * RPM_TO_RAD_S, math.nan]
    if len(names) == 3:
        msg.position.append(float(stern))
        msg.velocity.append(math.nan)
    msg.effort = []
    return msg


def actuator_values(msg: JointState,
                    names: Sequence[str]) -> Tuple[Optional[Tuple[float, float]], Optional[str]]:
    """
    Return ``((rpm, rudder), None)`` from an actuator JointState, or ``(None, reason)``.

    Three ``names`` (propeller, rudder, stern planes): ``((rpm, rudder, stern), None)``. The
    reason names what is wrong: a missing joint, arrays of the wrong length, a non-finite
    set-point.
    """
    propeller, rudder = names[:2]
    joints = list(msg.name)
    for joint in names:
        if joint not in joints:
            return None, f'no joint {joint!r} in name {joints!r}'
    i, j = joints.index(propeller), joints.index(rudder)
    if len(msg.velocity) != len(joints) or len(msg.position) != len(joints):
        return None, (f'position ({len(msg.position)}) and velocity ({len(msg.velocity)}) '
                      f'must have one entry per name ({len(joints)})')
    speed, angle = float(msg.velocity[i]), float(msg.position[j])
    if not math.isfinite(speed):
        return None, f'velocity[{propeller}] is {speed!r}'
    if not math.isfinite(angle):
        return None, f'position[{rudder}] is {angle!r}'
    if len(names) == 3:
        stern = float(msg.position[joints.index(names[2])])
        if not math.isfinite(stern):
            return None, f'position[{names[2]}] is {stern!r}'
        return (speed / RPM_TO_RAD_S, angle, stern), None
    return (speed / RPM_TO_RAD_S, angle), None


__all__ = ['actuator_message', 'actuator_parameters', 'actuator_specs', 'actuator_values',
           'actuators_from_parameters', 'PROPELLER_JOINT', 'RPM_TO_RAD_S', 'RUDDER_JOINT',
           'STERN_JOINT']
