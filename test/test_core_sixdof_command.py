"""The 6-DOF command of one instant and the leg the controller node finds from its plans."""

from auv_smc_ros.core.control.sixdof_command import LegTracker, replay_references, SixDofLaws
from auv_smc_ros.core.guidance.depth import leg_points
from auv_smc_ros.core.scenario import load_scenario
import numpy as np


def test_the_leg_of_a_tail_is_the_previous_way_point_and_a_new_mission_starts_here():
    legs = LegTracker()
    mission = np.array([[10.0, 0.0, 2.0], [20.0, 0.0, 5.0], [20.0, 10.0, 5.0]])
    assert legs.update(mission, (1.0, 2.0, 0.5))          # a new mission, from the vehicle
    assert legs.leg == ((1.0, 2.0, 0.5), (10.0, 0.0, 2.0))
    assert not legs.update(mission, (3.0, 2.0, 0.7))      # the same plan: the same leg
    assert legs.leg == ((1.0, 2.0, 0.5), (10.0, 0.0, 2.0))
    assert not legs.update(mission[2:], (15.0, 0.0, 4.0))  # way-point 2 missed: a tail
    assert legs.leg == ((20.0, 0.0, 5.0), (20.0, 10.0, 5.0))
    assert not legs.update(np.empty((0, 3)), (0.0, 0.0, 0.0))   # failed goal: the last leg
    assert legs.leg == ((20.0, 0.0, 5.0), (20.0, 10.0, 5.0))
    assert legs.update(mission[2:], (4.0, 4.0, 1.0))      # the same point again: new mission
    assert legs.leg == ((4.0, 4.0, 1.0), (20.0, 10.0, 5.0))
    single = LegTracker()
    single.update(np.array([[5.0, 5.0, 3.0]]), (0.0, 0.0, 0.0))
    assert single.update(np.array([[6.0, 5.0, 3.0]]), (1.0, 1.0, 1.0))   # another DP goal


def test_a_fly_over_aim_point_keeps_the_leg():
    legs = LegTracker()
    mission = np.array([[10.0, 0.0, 2.0], [20.0, 0.0, 5.0]])
    legs.update(mission, (0.0, 0.0, 0.0))
    aim = mission.copy()
    aim[0, :2] = (12.0, 0.0)          # passing: fly_over, in the ball: the aim beyond it
    assert not legs.update(aim, (9.0, 0.0, 1.9))
    assert legs.leg == ((0.0, 0.0, 0.0), (10.0, 0.0, 2.0))
    assert not legs.update(mission[1:], (12.0, 0.0, 2.0))
    assert legs.leg == ((10.0, 0.0, 2.0), (20.0, 0.0, 5.0))


def test_the_tracker_finds_the_offline_loops_legs_and_the_replay_its_references():
    scenario = load_scenario('ros_3d').with_overrides(duration=40.0)
    run = scenario.run().sixdof
    mission, depths = run.mission.mission, run.mission.depths
    legs = LegTracker()
    plans = []
    for k, x in enumerate(run.state):
        sigma = int(run.sigma[k])
        plan = np.column_stack((mission.waypoints[sigma:], depths[sigma:]))
        plans.append(plan)
        legs.update(plan, x[:3])
        assert legs.leg == leg_points(run.start, mission.waypoints, depths, sigma)
    depth = scenario.depth
    laws = SixDofLaws(scenario.controller, depth.diving_gains, depth.vehicle, depth.glide,
                      depth.station, mission.final_radius, scenario.limits, run.start[2])
    refs = replay_references(laws, run.t, run.state, plans)
    assert np.array_equal(refs[:, 0], run.depth_reference)
    assert np.array_equal(refs[:, 2], run.pitch_reference)
    assert np.array_equal(refs[:, 3], run.diving_mode)
