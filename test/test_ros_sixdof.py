"""The 6-DOF plant through the nodes: lockstep equals simulate_sixdof, depths, bad input."""

import math

from auv_smc_ros.analysis.plots import make_figures
from auv_smc_ros.analysis.rundata import load_run
from auv_smc_ros.core.control.sixdof_command import SixDofLaws
from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.model.sixdof import plant_step, SixDofPlant
from auv_smc_ros.core.model.sixdof_actuators import SixDofActuators
from auv_smc_ros.core.model.sixdof_allocation import allocate_sixdof
from auv_smc_ros.core.scenario import load_scenario
from auv_smc_ros.core.scenario.depth import initial_depth
from auv_smc_ros.core.simulation.depth_trajectory import run_metrics
from auv_smc_ros.harness import Harness
from auv_smc_ros.nodes import diagnostics
from auv_smc_ros.nodes.actuator_io import actuator_values, PROPELLER_JOINT, RUDDER_JOINT, \
    STERN_JOINT
from auv_smc_ros.nodes.allocator import AllocatorNode
from auv_smc_ros.nodes.controller import ControllerNode
from auv_smc_ros.nodes.conversions import ns_to_time, time_to_ns
from auv_smc_ros.nodes.frames import convert_odometry, frames_for
from auv_smc_ros.nodes.simulator import SimulatorNode
from auv_smc_ros.nodes.sixdof_conversions import (euler_to_quaternion, odometry_to_sixdof,
                                                  path_to_points3, points3_to_path,
                                                  sixdof_to_odometry, sixdof_wrench)
from auv_smc_ros.nodes.sixdof_params import depth_parameter
from auv_smc_ros.nodes.supervisor import SupervisorNode
from nav_msgs.msg import Path
import numpy as np
import pytest
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message

S = 1_000_000_000
STATE = [1.0, 2.0, 4.0, 0.02, -0.1, 0.3, 1.2, 0.05, 0.1, 0.01, -0.02, 0.03]
NAMES = (PROPELLER_JOINT, RUDDER_JOINT, STERN_JOINT)


class FakePublisher:
    """Stands in for a publisher: keeps what the node publishes."""

    def __init__(self) -> None:
        self.messages = []

    def publish(self, msg) -> None:
        self.messages.append(msg)


def sixdof_params(name='ros_3d', **extra):
    scenario = load_scenario(name)
    values = {'plant': '6dof', 'depth': depth_parameter(scenario.depth, initial_depth(scenario)),
              **extra}
    return scenario, [Parameter(k, value=v) for k, v in values.items()]


def wrapped(diff):
    diff = np.array(diff)
    diff[:, 5] = (diff[:, 5] + math.pi) % (2 * math.pi) - math.pi   # a quaternion wraps psi
    return diff


def test_sixdof_odometry_round_trips_in_ned_and_enu():
    msg = sixdof_to_odometry(STATE, 3 * S)
    assert np.allclose(odometry_to_sixdof(msg), STATE, rtol=0, atol=1e-15)
    enu = convert_odometry(msg, frames_for('enu'))
    assert enu.pose.pose.position.z == -4.0            # ENU z up at the boundary
    back = odometry_to_sixdof(convert_odometry(enu, frames_for('ned')))
    assert np.allclose(back, STATE, rtol=0, atol=1e-14)
    path = points3_to_path([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]])
    assert path_to_points3(path).tolist() == [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]


@pytest.mark.parametrize('name, duration, bag, convention', [
    ('ros_3d', 40.0, True, 'ned'), ('remus_dive_survey', 30.0, False, 'ned'),
    ('ros_3d', 20.0, False, 'enu')])     # ENU: z up, the FLU pitch moment at the boundary
def test_lockstep_through_the_nodes_equals_simulate_sixdof(tmp_path, name, duration, bag,
                                                           convention):
    scenario = load_scenario(name).with_overrides(duration=duration)
    path = str(tmp_path / 'run.mcap') if bag else None
    with Harness(scenario, bag=path, frame_convention=convention) as harness:
        result = harness.run()
    offline = scenario.run()
    run = offline.sixdof
    assert result.t.size == run.t.size and result.state.shape == (run.t.size, 12)
    np.testing.assert_allclose(wrapped(result.state - run.state), 0.0, rtol=0, atol=1e-9)
    np.testing.assert_allclose(result.tau, run.tau, rtol=0, atol=1e-9)   # tau_u, tau_q, tau_r
    np.testing.assert_array_equal(result.sigma, run.sigma)
    expected = run_metrics(offline)
    for key in ('depth_rms_level', 'level_off_overshoot', 'max_abs_pitch_deg',
                'max_abs_roll_deg', 'pitch_saturated_fraction', 'max_depth', 'reached'):
        assert result.metrics[key] == pytest.approx(expected[key], abs=1e-9), key
    assert result.metrics['unanswered_odometry'] == 0
    if run.actuators is not None:       # the allocator: the stern planes' clipping, as offline
        assert result.metrics['stern_saturated_fraction'] == pytest.approx(
            float(np.mean(run.actuators[:, 11])), abs=1e-12)
        assert 0.5 < result.metrics['delivered_rms_fraction_pitch'] <= 1.0
    if bag:
        recorded = load_run(path)
        assert recorded.depth.shape == (run.t.size, 12)
        np.testing.assert_allclose(recorded.depth[:, 0], run.state[:, 2], rtol=0, atol=1e-12)
        np.testing.assert_allclose(recorded.depth[:, 7], run.depth_reference, rtol=0,
                                   atol=1e-9)
        np.testing.assert_allclose(recorded.depth[:, 9], run.pitch_reference, rtol=0,
                                   atol=1e-9)
        assert 'depth' in make_figures(recorded)
        from auv_smc_ros.commands import main
        assert main(['rerun', path]) == 2      # the 3-DOF replay refuses it in one line


def test_the_6dof_simulator_integrates_the_wrench_and_publishes_depth_and_attitude(
        ros_context):
    scenario, params = sixdof_params(autostart=False, publish_clock=False,
                                     initial_state=[0.0, 0.0, 0.0, 1.0, 0.0, 0.0])
    sim = SimulatorNode(context=ros_context, parameter_overrides=params)
    try:
        sim.odom_pub = FakePublisher()
        sim.start()
        assert odometry_to_sixdof(sim.odom_pub.messages[-1])[2] == 2.0   # initial_depth
        start = sim.state.copy()
        sim.on_wrench(sixdof_wrench(10.0, 3.0, 0.5, ns_to_time(0)))
        expected = plant_step(0.0, start, np.array([10.0, 3.0, 0.5]), 0.01, 1,
                              SixDofPlant(scenario.depth.vehicle))
        assert np.array_equal(sim.state, expected)
        published = odometry_to_sixdof(sim.odom_pub.messages[-1])
        np.testing.assert_allclose(published, expected, rtol=0, atol=1e-15)
        assert expected[4] != 0.0 and expected[10] != 0.0    # tau_q pitched it
    finally:
        sim.destroy_node()


@pytest.fixture
def controller(ros_context):
    _, params = sixdof_params(final_radius=2.0)
    node = ControllerNode(context=ros_context, parameter_overrides=params)
    node.wrench_pub = FakePublisher()
    node.diag_pub = FakePublisher()
    yield node
    node.destroy_node()


def test_the_6dof_controller_gives_the_diving_laws_pitch_moment(controller):
    plan = points3_to_path([[20.0, 0.0, 6.0], [40.0, 0.0, 6.0]], 1 * S)
    controller.on_plan(plan)
    state = np.array([0.0, 0.0, 2.0, 0.0, 0.05, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0])
    controller.on_odom(sixdof_to_odometry(state, 1 * S))
    wrench = controller.wrench_pub.messages[-1].wrench
    settings = controller.settings
    depth = settings.depth
    laws = SixDofLaws(settings.config, depth.diving_gains, depth.vehicle, depth.glide,
                      depth.station, settings.final_radius, settings.limits, 2.0)
    step = laws.command(1.0, odometry_to_sixdof(sixdof_to_odometry(state, S)),
                        np.array([[20.0, 0.0], [40.0, 0.0]]), [6.0, 6.0],
                        ((0.0, 0.0, 2.0), (20.0, 0.0, 6.0)))
    assert wrench.torque.y == step.tau[1] != 0.0
    assert (wrench.force.x, wrench.torque.z) == (step.tau[0], step.tau[2])
    controller.publish_diagnostics(ns_to_time(S))
    values = {kv.key: kv.value for kv in controller.diag_pub.messages[-1].status[0].values}
    for key in ('depth_error', 'max_abs_pitch_deg', 'max_abs_roll_deg',
                'pitch_moment_saturated_fraction', 'tau_q'):
        assert key in values, key
    assert float(values['depth_error']) == pytest.approx(step.dive.depth_error)


@pytest.mark.parametrize('index, value, field', [
    (2, math.nan, 'pose.pose.position.z'), (2, 2e4, 'pose.pose.position.z'),
    (8, 80.0, 'twist.twist.linear.z'), (9, 20.0, 'twist.twist.angular.x'),
    (10, -math.inf, 'twist.twist.angular.y'), (4, math.radians(85.0), 'pitch 85 deg'),
    (3, math.radians(120.0), 'roll 120 deg')])
def test_absurd_6dof_odometry_is_refused_naming_the_field(controller, index, value, field):
    controller.on_plan(points3_to_path([[20.0, 0.0, 6.0]], 1 * S))
    state = list(STATE)
    state[index] = value
    controller.on_odom(sixdof_to_odometry(state, 1 * S))
    assert controller.rejected_odometry == 1
    assert field in controller.last_rejection, controller.last_rejection
    answer = controller.wrench_pub.messages[-1]
    assert time_to_ns(answer.header.stamp) == 1 * S     # answered: lockstep goes on


def test_the_supervisor_carries_depths_and_refuses_a_goal_out_of_the_envelope(ros_context):
    _, params = sixdof_params(publish_every_update=True, final_radius=2.0,
                              acceptance_radius=1.0)
    node = SupervisorNode(context=ros_context, parameter_overrides=params)
    try:
        node.plan_pub = FakePublisher()
        node.on_odom(sixdof_to_odometry([0, 0, 2.0] + [0.0] * 9, 1 * S))
        node.on_waypoints(points3_to_path([[10.0, 0.0, 2.5], [20.0, 0.0, 3.0]]))
        assert node.mission.n == 2 and node.depths == (2.5, 3.0)
        node.on_odom(sixdof_to_odometry([0, 0, 2.0] + [0.0] * 9, 2 * S))
        plan = deserialize_message(node.plan_pub.messages[-1], Path)   # sent serialised
        assert path_to_points3(plan)[:, 2].tolist() == [2.5, 3.0]
        mission = node.mission
        for bad in ([[10.0, 0.0, 2.5], [20.0, 0.0, 150.0]], [[10.0, 0.0, -1.0]]):
            node.on_waypoints(points3_to_path(bad))
            assert node.mission is mission         # refused: the mission in progress kept
        assert node.refused_goals == 2
        with pytest.raises(ConfigError, match=r'way-point\[1\] \(20, 0, 150\): depth 150 m is '
                           r'below the vehicle.s maximum depth 100 m'):
            node._goal_depths(np.array([[10.0, 0.0], [20.0, 0.0]]), (), [2.5, 150.0],
                              mission, 'test')
        node.on_goal_pose(_pose(5.0, 5.0, 4.0))     # goal_pose: z is the depth
        assert node.mission.n == 1 and node.depths == (4.0,)
    finally:
        node.destroy_node()


def _pose(x, y, z):
    from geometry_msgs.msg import PoseStamped
    msg = PoseStamped()
    msg.header.frame_id = 'odom_ned'
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = x, y, z
    msg.pose.orientation.w = 1.0
    return msg


def test_the_6dof_allocator_drives_the_stern_planes_and_reports_the_pitch_delivered(
        ros_context):
    scenario, params = sixdof_params('remus_dive_survey', diagnostics_period=1e-3)
    node = AllocatorNode(context=ros_context, parameter_overrides=params)
    try:
        node.actuator_pub = FakePublisher()
        node.diag_pub = FakePublisher()
        node.on_odom(sixdof_to_odometry(STATE, 1 * S))
        node.on_wrench(sixdof_wrench(15.0, 2.0, 0.3, ns_to_time(1 * S)))
        values, reason = actuator_values(node.actuator_pub.messages[-1], NAMES)
        assert reason is None
        a = SixDofActuators(scenario.actuator_model, scenario.depth.stern_planes).coefficients
        state = tuple(odometry_to_sixdof(sixdof_to_odometry(STATE, S)).tolist())
        alloc = allocate_sixdof(state, 15.0, 2.0, 0.3, a)
        assert values[1:] == (alloc.rudder, alloc.stern) and values[2] != 0.0
        assert values[0] == pytest.approx(alloc.rpm, rel=1e-12)
        status = node.diag_pub.messages[-1].status[0]
        report = {kv.key: kv.value for kv in status.values}
        assert status.level == diagnostics.OK
        assert float(report['delivered_fraction_pitch']) == pytest.approx(alloc.tau_q / 2.0)
        node.on_odom(sixdof_to_odometry(STATE, 2 * S))
        node.on_wrench(sixdof_wrench(15.0, math.nan, 0.3, ns_to_time(2 * S)))
        assert node.refused_commands == 1 and 'wrench.torque.y' in \
            node.diag_pub.messages[-1].status[0].message
    finally:
        node.destroy_node()


def test_euler_quaternion_is_the_plants_rotation():
    from auv_smc_ros.core.model import sixdof_scalar as scalar
    phi, theta, psi = 0.2, -0.3, 2.0
    x, y, z, w = euler_to_quaternion(phi, theta, psi)
    rot = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                    [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                    [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])
    np.testing.assert_allclose(rot.ravel(), scalar.rotation(phi, theta, psi), atol=1e-15)


def test_the_6dof_remus_simulator_refuses_a_non_finite_stern_plane_set_point(ros_context):
    from auv_smc_ros.nodes.actuator_io import actuator_message
    _, params = sixdof_params('remus_dive_survey', autostart=False, publish_clock=False,
                              actuators='remus')
    sim = SimulatorNode(context=ros_context, parameter_overrides=params)
    try:
        sim.actuator_state_pub = FakePublisher()
        sim.start()
        assert sim.actuator_state_pub.messages[-1].name == list(NAMES)
        sim.on_actuator_cmd(actuator_message(1000.0, 0.1, ns_to_time(0), NAMES, stern=math.nan))
        assert sim.refused_actuator_commands == 1 and sim.step_index == 0
        sim.on_actuator_cmd(actuator_message(1000.0, 0.1, ns_to_time(0), NAMES, stern=0.2))
        assert sim.step_index == 1
        values, _ = actuator_values(sim.actuator_state_pub.messages[-1], NAMES)
        assert 0.0 < values[2] < 0.2      # the stern planes' servo moved towards 0.2 rad
    finally:
        sim.destroy_node()
