"""What a failed goal does (``on_failure: hold | surface``), offline on both plants."""

from dataclasses import replace
import math

from auv_smc_ros.core.control.command import ActuatorLimits
from auv_smc_ros.core.control.diving import DivingMode
from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.guidance.failure import FailureAction, surfacing
from auv_smc_ros.core.guidance.supervisor import WaypointSupervisor
from auv_smc_ros.core.guidance.waypoints import Mission, MissRule
from auv_smc_ros.core.model import sixdof_scalar as scalar
from auv_smc_ros.core.model.sixdof_actuators import SixDofActuators
from auv_smc_ros.core.model.sixdof_allocation import allocate_sixdof, surface_allocation
from auv_smc_ros.core.scenario import load_scenario, parse_scenario, scenario_to_mapping
from auv_smc_ros.core.simulation.metrics import trajectory_metrics
import numpy as np
import pytest


def _failing(plant: str, duration: float, **changes):
    """ros_waypoints with 0.1 N m of yaw: its balls are passed beside and the goal fails."""
    return load_scenario('ros_waypoints').with_overrides(
        plant_kind=plant, limits=ActuatorLimits(0.0, 0.1), duration=duration,
        control_period=0.05, integration_step=0.05, **changes)


def _with(scenario, action: str):
    return scenario.with_overrides(mission=replace(scenario.mission, on_failure=action))


def test_the_action_is_parsed_and_a_bad_one_refused_naming_the_field():
    assert FailureAction.parse(' Surface ') is FailureAction.SURFACE
    assert Mission(np.zeros((1, 2))).on_failure is FailureAction.HOLD
    assert Mission(np.zeros((1, 2)), on_failure='surface').on_failure is FailureAction.SURFACE
    with pytest.raises(ConfigError, match=r"mission.on_failure must be one of \['hold', "
                                          r"'surface'\], got 'sink'"):
        Mission(np.zeros((1, 2)), on_failure='sink')
    assert Mission(np.zeros((1, 2))) != Mission(np.zeros((1, 2)), on_failure='surface')
    assert surfacing(FailureAction.SURFACE, True) and not surfacing(FailureAction.SURFACE, False)
    assert not surfacing(FailureAction.HOLD, True)


def test_a_scenario_takes_mission_on_failure_and_writes_it_back_only_when_set():
    base = scenario_to_mapping(load_scenario('ros_dp'))
    assert 'on_failure' not in base['mission']
    base['mission']['on_failure'] = 'surface'
    scenario = parse_scenario(base, 'test.yaml')
    assert scenario.mission.on_failure is FailureAction.SURFACE
    assert scenario_to_mapping(scenario)['mission']['on_failure'] == 'surface'
    base['mission']['on_failure'] = 'dive'
    with pytest.raises(ConfigError, match='mission.on_failure must be one of'):
        parse_scenario(base, 'test.yaml')


def test_the_supervisor_surfaces_only_once_the_goal_has_failed():
    mission = Mission(np.array([[0.0, 0.0]]), 1.0, 0.5, MissRule(max_failed_approaches=1),
                      on_failure='surface')
    sup = WaypointSupervisor(mission)
    sup.update(0.0, (5.0, 0.0))
    assert not sup.surfacing
    sup.update(0.1, (4.0, 0.0))
    sup.update(0.2, (6.0, 0.0))      # receded by the margin from its closest: failed
    assert sup.failed and sup.surfacing and sup.plan.shape == (0, 2)


def test_on_the_3dof_plant_surface_is_the_same_zero_wrench_as_hold():
    hold = _with(_failing('3dof', 800.0), 'hold').run()
    surface = _with(_failing('3dof', 800.0), 'surface').run()
    failed = trajectory_metrics(hold)['goal_failed_time']
    assert failed is not None and trajectory_metrics(surface)['goal_failed_time'] == failed
    np.testing.assert_array_equal(hold.state, surface.state)
    np.testing.assert_array_equal(hold.tau, surface.tau)
    assert not np.any(surface.tau[surface.t >= failed])


def test_on_the_6dof_plant_surface_turns_the_diving_law_off_and_the_vehicle_rises():
    hold = _with(_failing('6dof', 340.0), 'hold').run()
    surface = _with(_failing('6dof', 340.0), 'surface').run()
    failed = trajectory_metrics(surface)['goal_failed_time']
    assert failed is not None and trajectory_metrics(hold)['goal_failed_time'] == failed
    before, after = hold.t < failed - 1e-9, surface.t >= failed - 1e-9
    np.testing.assert_array_equal(hold.sixdof.state[before], surface.sixdof.state[before])
    six = surface.sixdof
    assert not np.any(six.tau[after])
    assert np.all(six.diving_mode[after] == int(DivingMode.SURFACE))
    assert not np.any(hold.sixdof.diving_mode == int(DivingMode.SURFACE))
    assert np.any(hold.sixdof.tau[after, 1] != 0.0)          # hold: the diving law goes on
    k = int(np.argmax(after))
    assert six.state[-1, 2] < six.state[k, 2] - 0.3          # buoyant: it rises (19 s)


def test_with_the_remus_actuators_surface_stops_the_propeller_and_sets_the_planes_to_rise():
    planes = SixDofActuators().coefficients
    rise = math.copysign(planes[scalar.A_SMAX], planes[scalar.A_MUUDS])
    base = _failing('6dof', 430.0, actuators='remus', infeasible='warn')
    hold, surface = _with(base, 'hold').run(), _with(base, 'surface').run()
    failed = trajectory_metrics(surface)['goal_failed_time']
    assert failed is not None
    after = surface.t >= failed - 1e-9
    columns = list(surface.columns)
    commands = surface.table()[after]
    assert np.all(commands[:, columns.index('rpm_cmd')] == 0.0)
    assert np.all(commands[:, columns.index('rudder_cmd')] == 0.0)
    assert np.all(commands[:, columns.index('stern_cmd')] == rise)
    assert commands[-1, columns.index('rpm')] < 1.0       # the propeller has run down
    held = hold.table()[after]
    assert np.any(held[:, columns.index('rpm_cmd')] > 0.0)   # hold: thrust for the fins' drag


def test_the_surface_allocation_is_a_nose_up_moment_at_speed_and_no_thrust():
    a = SixDofActuators().coefficients
    state = (0.0, 0.0, 5.0, 0.0, 0.0, 0.0, 1.5, 0.0, 0.0, 0.0, 0.0, 0.0)
    alloc = surface_allocation(state, a)
    assert alloc.rpm == 0.0 and alloc.rudder == 0.0 and abs(alloc.stern) == a[scalar.A_SMAX]
    assert alloc.tau_q > 0.0 and alloc.tau_u < 0.0 and alloc.tau_r == 0.0
    assert alloc.stern_saturated and not alloc.rpm_saturated
    # The same planes as the allocator's for a large nose-up demand.
    assert allocate_sixdof(state, 0.0, 1e3, 0.0, a).stern == alloc.stern
    still = surface_allocation(state[:6] + (0.0,) * 6, a)
    assert still.tau_q == 0.0 and still.stern == alloc.stern
