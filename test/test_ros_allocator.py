"""The allocator node, the REMUS simulator mode and the supervisor's feasibility check."""

import math
import time

from auv_smc_ros.analysis.rerun import rerun
from auv_smc_ros.commands import main
from auv_smc_ros.core.estimation.adaptation import (AdaptationConfig, adapted_actuators,
                                                    EffectivenessEstimator)
from auv_smc_ros.core.model.actuators import allocate_for_state, RemusActuators, yaw_authority
from auv_smc_ros.core.model.manoeuvres import turning_radius
from auv_smc_ros.core.model.vehicle import VehicleParams
from auv_smc_ros.core.scenario import load_scenario
from auv_smc_ros.core.simulation.metrics import trajectory_metrics
from auv_smc_ros.harness import Harness
from auv_smc_ros.nodes import diagnostics
from auv_smc_ros.nodes.actuator_io import (actuator_message, actuator_values, PROPELLER_JOINT,
                                           RUDDER_JOINT)
from auv_smc_ros.nodes.allocator import AllocatorNode
from auv_smc_ros.nodes.conversions import (ns_to_time, points_to_path, state_to_odometry,
                                           time_to_ns, wrench_command)
from auv_smc_ros.nodes.simulator import SimulatorNode
from auv_smc_ros.nodes.supervisor import SupervisorNode
import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

S = 1_000_000_000
NAMES = (PROPELLER_JOINT, RUDDER_JOINT)
STATE = [0.0, 0.0, 0.2, 1.2, 0.05, 0.02]


class FakePublisher:
    """Stands in for a publisher: keeps what the node publishes."""

    def __init__(self) -> None:
        self.messages = []

    def publish(self, msg) -> None:
        self.messages.append(msg)


@pytest.fixture
def allocator(ros_context):
    # The plain inversion (the online adaptation's own test: test_the_node_adapts_...).
    params = [Parameter('diagnostics_period', value=1e-3), Parameter('odom_timeout', value=0.3),
              Parameter('adaptation', value='off')]
    node = AllocatorNode(context=ros_context, parameter_overrides=params)
    node.actuator_pub = FakePublisher()
    node.diag_pub = FakePublisher()
    yield node
    node.destroy_node()


def last_setpoint(node):
    msg = node.actuator_pub.messages[-1]
    values, reason = actuator_values(msg, NAMES)
    assert reason is None, reason
    return time_to_ns(msg.header.stamp), values


def last_diagnostics(node):
    status = node.diag_pub.messages[-1].status[0]
    return status.level, status.message, {kv.key: kv.value for kv in status.values}


def test_the_joint_state_interface_round_trips_and_refuses_bad_messages():
    msg = actuator_message(1200.0, -0.1, ns_to_time(3 * S), NAMES)
    assert msg.velocity[0] == pytest.approx(1200.0 * 2 * math.pi / 60)
    assert math.isnan(msg.position[0]) and math.isnan(msg.velocity[1])
    assert actuator_values(msg, NAMES) == ((pytest.approx(1200.0), -0.1), None)
    bad = JointState(name=['propeller'], position=[0.0], velocity=[1.0])
    assert 'no joint' in actuator_values(bad, NAMES)[1]
    bad = JointState(name=list(NAMES), position=[0.0], velocity=[1.0, 0.0])
    assert 'one entry per name' in actuator_values(bad, NAMES)[1]
    bad = JointState(name=list(NAMES), position=[0.0, math.inf], velocity=[1.0, 0.0])
    assert 'position[rudder] is inf' in actuator_values(bad, NAMES)[1]


def test_allocation_is_the_core_inversion_at_the_odometry_of_the_stamp(allocator):
    act = RemusActuators()
    allocator.on_odom(state_to_odometry(STATE, 1 * S))
    allocator.on_odom(state_to_odometry([0, 0, 0, 0.3, 0, 0], 2 * S))
    allocator.on_wrench(wrench_command(12.0, 0.8, ns_to_time(1 * S)))   # answers stamp 1 s
    stamp, (rpm, rudder) = last_setpoint(allocator)
    expected = allocate_for_state(12.0, 0.8, np.array(STATE), act)
    assert stamp == 1 * S
    assert rpm == pytest.approx(float(expected.rpm), rel=1e-12)
    assert rudder == pytest.approx(float(expected.rudder), rel=1e-12)
    level, _, values = last_diagnostics(allocator)
    assert level == diagnostics.OK
    assert float(values['delivered_fraction_yaw']) == pytest.approx(1.0)
    assert float(values['delivered_fraction_surge']) == pytest.approx(1.0)


def test_a_command_waits_for_the_odometry_of_its_stamp(allocator):
    allocator.on_odom(state_to_odometry(STATE, 1 * S))
    allocator.on_wrench(wrench_command(5.0, 0.1, ns_to_time(2 * S)))    # its odometry is late
    assert allocator.actuator_pub.messages == []
    allocator.on_odom(state_to_odometry([0, 0, 0, 0.6, 0, 0], 2 * S))
    stamp, (rpm, _) = last_setpoint(allocator)
    expected = allocate_for_state(5.0, 0.1, np.array([0, 0, 0, 0.6, 0, 0.0]), RemusActuators())
    assert stamp == 2 * S and rpm == pytest.approx(float(expected.rpm))


def test_out_of_limit_set_points_are_clipped_and_counted(allocator):
    allocator.on_odom(state_to_odometry(STATE, 1 * S))
    authority = yaw_authority(1.2, 0.05 - 0.638 * 0.02, 0.0, RemusActuators())
    allocator.on_wrench(wrench_command(1e4, 50.0, ns_to_time(1 * S)))
    _, (rpm, rudder) = last_setpoint(allocator)
    assert rpm == pytest.approx(1525.0) and abs(rudder) == pytest.approx(math.radians(15.0))
    assert allocator.rpm_clipped == 1 and allocator.rudder_clipped == 1
    level, message, values = last_diagnostics(allocator)
    assert message == 'clipping' and values['rpm_clipped'] == '1'
    assert 0.0 < float(values['delivered_fraction_yaw']) < 0.1
    assert float(values['delivered_fraction_yaw']) == pytest.approx(
        authority / 50.0, rel=0.05)


def test_non_finite_commands_are_refused_and_answered_with_the_held_set_points(allocator):
    allocator.on_odom(state_to_odometry(STATE, 1 * S))
    allocator.on_wrench(wrench_command(10.0, 0.2, ns_to_time(1 * S)))
    _, held = last_setpoint(allocator)
    allocator.on_odom(state_to_odometry(STATE, 2 * S))
    allocator.on_wrench(wrench_command(math.nan, 0.2, ns_to_time(2 * S)))
    stamp, values = last_setpoint(allocator)
    assert stamp == 2 * S and values == held      # answered: a lockstep simulator goes on
    assert allocator.refused_commands == 1
    level, message, _ = last_diagnostics(allocator)
    assert level == diagnostics.WARN and 'non-finite' in message


@pytest.mark.parametrize('force, torque, field', [
    (1e200, 0.2, 'wrench.force.x is 1e+200 N'), (10.0, 1e308, 'wrench.torque.z is 1e+308 N m'),
    (-1.7976931348623157e308, -0.0, 'wrench.force.x is -1.7976931348623157e+308 N'),
    (1.4e154, 1.4e154, 'wrench.force.x is 1.4e+154 N'), (1e300, math.inf, 'wrench.force.x'),
    (-0.0, -math.nan, 'wrench.torque.z is nan'), (1000001.0, 0.0, 'beyond the bound +-1e+06 N')])
def test_a_wrench_beyond_the_bound_is_refused_with_its_field_and_the_set_points_held(
        allocator, force, torque, field):
    # Issue 23: |force.x| or |torque.z| above 1.4e154 overflowed the delivered-fraction sums
    # (OverflowError: the node died, exit 70). Two faults in a row, then a good command.
    allocator.on_odom(state_to_odometry(STATE, 1 * S))
    allocator.on_wrench(wrench_command(10.0, 0.2, ns_to_time(1 * S)))
    _, held = last_setpoint(allocator)
    for k in (2, 3):
        allocator.on_odom(state_to_odometry(STATE, k * S))
        allocator.on_wrench(wrench_command(force, torque, ns_to_time(k * S)))
        stamp, values = last_setpoint(allocator)
        assert stamp == k * S and values == held
        level, message, diag = last_diagnostics(allocator)
        assert level == diagnostics.WARN and field in message, message
        assert all(math.isfinite(float(diag[name])) for name in (
            'delivered_rms_fraction_surge', 'delivered_rms_fraction_yaw'))
    assert allocator.refused_commands == 2
    allocator.on_odom(state_to_odometry(STATE, 4 * S))
    allocator.on_wrench(wrench_command(-0.0, -0.0, ns_to_time(4 * S)))
    assert last_setpoint(allocator) == (4 * S, (0.0, 0.0))
    allocator.on_wrench(wrench_command(12.0, 0.8, ns_to_time(4 * S)))
    expected = allocate_for_state(12.0, 0.8, np.array(STATE), RemusActuators())
    assert last_setpoint(allocator)[1] == (pytest.approx(float(expected.rpm)),
                                           pytest.approx(float(expected.rudder)))
    assert last_diagnostics(allocator)[0] == diagnostics.OK
    assert float(last_diagnostics(allocator)[2]['delivered_rms_fraction_yaw']) > 0.5


def test_the_node_adapts_as_the_core_estimator_and_refuses_a_bad_switch(ros_context):
    node = AllocatorNode(context=ros_context, parameter_overrides=[
        Parameter('diagnostics_period', value=1e-3)])
    node.actuator_pub, node.diag_pub = FakePublisher(), FakePublisher()
    try:
        assert node.effectiveness is not None          # on by default
        core = EffectivenessEstimator(AdaptationConfig(enabled=True), VehicleParams(),
                                      RemusActuators())
        for k in range(1, 40):
            state = [0.0, 0.0, 0.0, 1.5, 0.0, 0.1 * min(k, 10) / 10]
            node.on_odom(state_to_odometry(state, k * S // 10))
            node.on_wrench(wrench_command(30.0, 1.0, ns_to_time(k * S // 10)))
            core.update(k * S // 10, np.array(state))
            alloc = allocate_for_state(30.0, 1.0, np.array(state), RemusActuators(), None,
                                       core.gains_of(0))
            core.applied(alloc.rpm, alloc.rudder)
            assert last_setpoint(node)[1] == (pytest.approx(float(alloc.rpm), rel=1e-12),
                                              pytest.approx(float(alloc.rudder), rel=1e-12))
        gains = core.estimates_of(0)
        assert gains.rudder_gain != 1.0
        values = last_diagnostics(node)[2]
        assert float(values['rudder_effectiveness']) == pytest.approx(gains.rudder_gain)
        assert float(values['turning_radius_m']) == pytest.approx(turning_radius(
            1.5, VehicleParams(), adapted_actuators(RemusActuators(), gains)))
        result = node.set_parameters([Parameter('adaptation', value='sometimes')])[0]
        assert not result.successful and 'adaptation' in result.reason
    finally:
        node.destroy_node()


def test_the_core_allocation_is_total_over_every_finite_wrench_and_speed():
    extremes = [0.0, -0.0, 5e-324, 1e-300, 1.0, -1.0, 1.4e154, 1e200, 1e300, 1e308, -1e308,
                1.7976931348623157e308]
    act = RemusActuators()
    for tau_u in extremes:
        for tau_r in extremes:
            for u, v, r in ((0.0, 0.0, 0.0), (1.5, 0.0, 0.1), (-50.0, 50.0, -10.0),
                            (-0.0, 1e-300, 10.0)):
                alloc = allocate_for_state(tau_u, tau_r, np.array([0, 0, 0, u, v, r]), act)
                assert abs(alloc.rpm) <= 1525.0 and abs(alloc.rudder) <= math.radians(15.0)
                assert math.isfinite(alloc.tau_u) and math.isfinite(alloc.tau_r)


def test_without_odometry_zero_rpm_neutral_rudder_and_error_after_the_timeout(allocator,
                                                                              ros_context):
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(allocator)

    def spin(seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.01)
    try:
        allocator.on_wrench(wrench_command(20.0, 1.0, ns_to_time(0)))
        assert allocator.actuator_pub.messages == []      # may be in flight: waits
        spin(0.6)                                         # > odom_timeout 0.3 s
        stamp, values = last_setpoint(allocator)
        assert stamp == 0 and values == (0.0, 0.0)
        level, message, _ = last_diagnostics(allocator)
        assert level == diagnostics.ERROR and 'timeout' in message
        # Without odometry every command gets zero set-points, at once.
        allocator.on_wrench(wrench_command(20.0, 1.0, ns_to_time(1)))
        assert last_setpoint(allocator)[1] == (0.0, 0.0)
        # Odometry back: allocating again.
        allocator.on_odom(state_to_odometry(STATE, 2 * S))
        allocator.on_wrench(wrench_command(20.0, 0.5, ns_to_time(2 * S)))
        assert last_setpoint(allocator)[1][0] > 0.0
        # And a timeout after odometry stopped coming.
        spin(0.6)
        assert last_setpoint(allocator)[1] == (0.0, 0.0)
        assert last_diagnostics(allocator)[0] == diagnostics.ERROR
    finally:
        executor.shutdown()


def test_remus_simulator_refuses_bad_set_points_and_publishes_actuator_states(ros_context):
    params = [Parameter('actuators', value='remus'), Parameter('autostart', value=False),
              Parameter('publish_clock', value=False)]
    sim = SimulatorNode(context=ros_context, parameter_overrides=params)
    try:
        sim.actuator_state_pub = FakePublisher()
        sim.start()
        assert sim.actuator_state_pub.messages[-1].name == list(NAMES)
        bad = actuator_message(math.nan, 0.1, ns_to_time(0), NAMES)
        sim.on_actuator_cmd(bad)
        assert sim.refused_actuator_commands == 1 and sim.step_index == 0
        sim.on_actuator_cmd(actuator_message(1000.0, 0.1, ns_to_time(0), NAMES))
        assert sim.step_index == 1
        values, _ = actuator_values(sim.actuator_state_pub.messages[-1], NAMES)
        # After one 10 ms step: the lag has moved the propeller 1 % towards 1000 rpm and the
        # servo the rudder 0.3 deg (30 deg/s) towards 0.1 rad.
        assert values[0] == pytest.approx(1000.0 * (1 - math.exp(-0.01)), rel=1e-6)
        assert values[1] == pytest.approx(math.radians(0.3), rel=1e-6)
    finally:
        sim.destroy_node()


@pytest.mark.parametrize('changes', [{}, {'uncertainty': 0.2, 'seed': 6},
                                     {'adaptation': 'off'}])
def test_lockstep_through_the_allocator_equals_offline(changes):
    scenario = load_scenario('ros_waypoints').with_overrides(
        actuators='remus', duration=12.0, current=(0.2, 90.0), infeasible='warn', **changes)
    with Harness(scenario) as harness:
        result = harness.run()
        metrics = result.metrics
    offline = scenario.run()
    assert result.t.size == offline.t.size
    np.testing.assert_allclose(result.state, offline.state, rtol=0, atol=1e-9)
    np.testing.assert_allclose(result.tau, offline.tau, rtol=0, atol=1e-7)
    np.testing.assert_array_equal(result.sigma, offline.sigma)
    off = trajectory_metrics(offline)
    assert metrics['rudder_saturated_fraction'] == pytest.approx(
        off['rudder_saturated_fraction'], abs=2.0 / offline.t.size)
    assert metrics['refused_commands'] == 0
    # Online adaptation (on by default with REMUS actuators): the allocator node's estimates
    # are the offline ones (the same commands above); in the rudder family they move.
    adapts = changes.get('adaptation', 'auto') != 'off'
    assert (offline.gains is not None) == adapts
    assert harness.node_params['allocator']['adaptation'] == ('on' if adapts else 'off')
    if 'uncertainty' in changes:      # a plant off the model: the estimates moved
        assert np.max(np.abs(offline.gains[-1] - 1.0)) > 1e-3


def test_lockstep_with_the_observer_on_the_actuators_wrench_equals_offline():
    # remus_survey's observer predicts with the wrench of the controller's copy of the
    # actuators (current.wrench: actuators): the controller node runs the same prediction.
    scenario = load_scenario('remus_survey').with_overrides(duration=8.0, current=(0.3, 90.0))
    with Harness(scenario) as harness:
        result = harness.run()
    offline = scenario.run()
    np.testing.assert_allclose(result.state, offline.state, rtol=0, atol=1e-9)
    np.testing.assert_allclose(result.tau, offline.tau, rtol=0, atol=1e-7)


def test_rerun_of_a_bag_of_it_predicts_with_the_actuators_too(tmp_path):
    # rerun takes the actuator model from the bag's scenario (without it the observer would
    # read the command, and the commands differ from the second one on).
    bag = tmp_path / 'survey.mcap'
    assert main(['mission', '--scenario', 'remus_survey', '--current', '0.3', '90',
                 '--duration', '4', '--bag', str(bag)]) == 1    # not reached in 4 s
    result = rerun(bag)
    assert result.ok and result.compared == 201 and max(result.max_diff) < 1e-9


SUPERVISOR_ENVELOPE = [
    Parameter('envelope.transit_speed', value=0.5),
    Parameter('envelope.turning_radius', value=14.5),
    Parameter('envelope.final_speed', value=0.5),
    Parameter('envelope.final_turning_radius', value=14.5)]


@pytest.mark.parametrize('policy', ['refuse', 'warn', 'adapt'])
def test_supervisor_checks_every_goal_against_the_envelope(ros_context, policy):
    params = SUPERVISOR_ENVELOPE + [Parameter('infeasible', value=policy)]
    node = SupervisorNode(context=ros_context, parameter_overrides=params)
    try:
        node.plan_pub = FakePublisher()
        node.on_odom(state_to_odometry([0, 0, 0, 0, 0, 0], 1 * S))
        feasible = points_to_path([[100.0, 0.0], [100.0, 60.0]])
        node.on_waypoints(feasible)
        assert node.mission is not None and node.mission.n == 2
        mission = node.mission
        tight = points_to_path([[3.0, 0.0], [6.0, 0.0], [9.0, 0.0], [12.0, 4.0], [12.0, 8.0]])
        node.on_waypoints(tight)
        if policy == 'refuse':
            assert node.mission is mission and node.refused_goals == 1   # mission kept
        elif policy == 'warn':
            assert node.mission.n == 5 and node.mission.acceptance_radius == 1.0
        else:
            assert node.mission.n == 5 and node.mission.acceptance_radius > 1.0
        assert node.infeasible_goals == 1
    finally:
        node.destroy_node()


def test_mission_command_refuses_an_infeasible_scenario_with_one_line_per_way_point(capsys):
    code = main(['mission', '--scenario', 'ros_waypoints', '--actuators', 'remus',
                 '--actuator-model', 'remus100_actuators_fossen', '--duration', '5'])
    assert code == 2
    lines = [line for line in capsys.readouterr().err.splitlines() if 'error' in line]
    assert lines[0].startswith('mission: error: scenario ros_waypoints refused: 5 way-point')
    assert [line.split(':')[2].split('(')[0].strip() for line in lines[1:]] == [
        'way-point 4', 'way-point 5', 'way-point 7', 'way-point 8', 'way-point 9']
