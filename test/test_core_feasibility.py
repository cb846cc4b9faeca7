"""The feasibility check of a mission (core/guidance/feasibility.py) and its policies."""

import math

from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.guidance.feasibility import (adapt_mission, apply_policy, check_mission,
                                                   Envelope, InfeasibleMissionError,
                                                   InfeasiblePolicy, turn_geometry, TurnGeometry,
                                                   vehicle_envelope)
from auv_smc_ros.core.guidance.waypoints import Mission
from auv_smc_ros.core.model.actuators import (actuated_dynamics, ActuatedPlant,
                                              initial_actuator_state, RemusActuators, steady_rpm)
from auv_smc_ros.core.model.integrate import rk4_step
from auv_smc_ros.core.model.manoeuvres import (steady_turn_rate, stopping_distance, top_speed,
                                               turning_radius, turning_trial)
from auv_smc_ros.core.model.vehicle import PlantParams, VehicleParams
from auv_smc_ros.core.scenario import load_scenario
from auv_smc_ros.core.scenario.files import config_dir, load_actuator_file
from auv_smc_ros.core.simulation.metrics import trajectory_metrics
import numpy as np
import pytest

VEHICLE = VehicleParams()
PRESTERO = RemusActuators()
FOSSEN = load_actuator_file(config_dir() / 'remus100_actuators_fossen.yaml')


def test_the_steady_turn_of_the_model_is_the_turn_the_plant_flies():
    # Full rudder at 0.4 m/s (the plant is directionally stable below about 0.64 m/s): the
    # open-loop turn settles at the predicted rate.
    plant = ActuatedPlant(PlantParams(VEHICLE), PRESTERO)
    xa = initial_actuator_state(np.array([0, 0, 0, 0.4, 0, 0.0]))
    xa[6] = 337.0                  # rpm that holds about 0.4 m/s
    cmd = np.array([337.0, math.radians(15.0)])
    for k in range(12000):
        xa = rk4_step(actuated_dynamics, k * 0.01, xa, cmd, 0.01, plant)
    rate = steady_turn_rate(xa[3], VEHICLE, PRESTERO)
    # Within 3 %: the check takes the fin's water speed as u (the plant adds the cross-flow
    # v + x_fin r of the turn, 2 % here).
    assert abs(xa[5]) == pytest.approx(rate, rel=0.03)
    radius = turning_radius(xa[3], VEHICLE, PRESTERO)
    assert radius == pytest.approx(xa[3] / abs(xa[5]), rel=0.03)


def test_radii_stopping_and_top_speed():
    assert turning_radius(0.5, VEHICLE) == 0.0                  # ideal: on the spot
    assert turning_radius(0.5, VEHICLE, PRESTERO) == pytest.approx(2.28, abs=0.01)
    assert turning_radius(0.5, VEHICLE, FOSSEN) == pytest.approx(14.53, abs=0.01)
    # A turn rate of the laws limits it further: R = u / rate.
    assert turning_radius(1.5, VEHICLE, PRESTERO, turn_rate=0.05) == pytest.approx(30.0)
    assert turning_radius(0.0, VEHICLE, PRESTERO) == math.inf    # no flow: no turn
    # Full reverse thrust stops the REMUS within centimetres from 0.5 m/s.
    assert 0.0 < stopping_distance(0.5, VEHICLE, PRESTERO) < 0.1
    assert stopping_distance(0.5, VEHICLE) == 0.0
    assert stopping_distance(1.0, VEHICLE, max_surge_force=10.0) == pytest.approx(
        # u_dot = M1 (X_u u - F): exact distance of the linear ODE
        (31.41 / 8.81) * (1.0 - (10.0 / 8.81) * math.log1p(8.81 / 10.0)), rel=1e-4)
    speed = top_speed(VEHICLE, PRESTERO)
    assert 2.5 < speed < 4.0


def test_a_ball_inside_the_turning_circle_needs_the_missing_radius():
    envelope = Envelope(1.0, turning_radius=10.0, final_speed=1.0, final_turning_radius=10.0)
    # Start at the origin heading north; a point 5 m to the east is inside the right-hand
    # turning circle (centre (0, 10)): the ball needs 10 - |p - c| = 5 m; a point 3 m ahead
    # and 4 m east needs 10 - |(3, -6)|.
    mission = Mission(np.array([[0.0, 5.0], [40.0, 40.0]]), 1.0, 5.0)
    problems = check_mission(mission, envelope, (0.0, 0.0, 0.0))
    assert [p.index for p in problems] == [0]
    assert problems[0].needed == pytest.approx(5.0)
    assert 'turns in 10.00 m' in problems[0].line()
    [other] = check_mission(Mission(np.array([[3.0, 4.0], [40.0, 40.0]]), 1.0, 5.0),
                            envelope, (0.0, 0.0, 0.0))
    assert other.needed == pytest.approx(10.0 - math.hypot(3.0, 6.0))
    # Straight ahead: nothing needed; far to the side: nothing needed.
    assert check_mission(Mission(np.array([[50.0, 0.0]]), 1.0, 0.5), envelope,
                         (0.0, 0.0, 0.0)) == []
    assert check_mission(Mission(np.array([[0.0, 30.0]]), 1.0, 0.5), envelope,
                         (0.0, 0.0, 0.0)) == []
    # A declared current adds its drift over the turn.
    drifting = check_mission(mission, envelope, (0.0, 0.0, 0.0), current_ne=(0.3, 0.0))
    assert drifting[0].needed > problems[0].needed
    # A fly-over point is passed over: the next turn starts on it, not on the ball's edge 1 m
    # before it, and p_2, 6 m to the side of p_1 = (20, 0), needs a larger ball.
    side = np.array([[20.0, 0.0], [20.0, 6.0], [60.0, 60.0]])
    by = check_mission(Mission(side, 1.0, 5.0), envelope, (0.0, 0.0, 0.0))
    over = check_mission(Mission(side, 1.0, 5.0, passing='fly_over'), envelope,
                         (0.0, 0.0, 0.0))
    # From (19, 0) heading north the circle's centre is (19, 10): p_2 is hypot(1, 4) from it;
    # from (20, 0) the centre is (20, 10): p_2 is 4 m from it.
    assert [p.index for p in by] == [1] and by[0].needed == pytest.approx(10 - math.hypot(1, 4))
    assert [p.index for p in over] == [1] and over[0].needed == pytest.approx(6.0)


def test_stopping_distance_and_a_current_faster_than_the_vehicle():
    envelope = Envelope(1.0, final_speed=1.0, stopping_distance=3.0, max_speed=2.0)
    mission = Mission(np.array([[20.0, 0.0]]), 1.0, 1.0)
    [problem] = check_mission(mission, envelope, (0.0, 0.0, 0.0))
    assert problem.needed == 1.5 and 'stops in 3.00 m' in problem.reason
    [problem] = check_mission(mission, envelope, (0.0, 0.0, 0.0), current_ne=(0.0, 2.5))
    assert problem.needed == math.inf and 'faster than its top speed' in problem.reason
    assert 'cannot be entered at any size' in problem.line()


def test_policies():
    envelope = Envelope(0.5, turning_radius=14.5, final_speed=0.5, final_turning_radius=14.5)
    scenario = load_scenario('paper_waypoints')
    problems = check_mission(scenario.mission, envelope, (0.0, 0.0, 0.0))
    assert [p.index + 1 for p in problems] == [4, 5, 7, 8]
    with pytest.raises(InfeasibleMissionError) as err:
        apply_policy(scenario.mission, problems, 'refuse')
    assert len(err.value.details) == 4 and err.value.details[0].startswith('way-point 4 (12, 4)')
    assert isinstance(err.value, ConfigError)           # exit status 2
    warned, lines = apply_policy(scenario.mission, problems, InfeasiblePolicy.WARN)
    assert warned is scenario.mission and len(lines) == 4
    adapted, lines = apply_policy(scenario.mission, problems, 'adapt')
    assert adapted.acceptance_radius == pytest.approx(1.1 * max(p.needed for p in problems))
    assert adapted.final_radius == scenario.mission.final_radius
    assert 'adapted' in lines[-1]
    # The adapted mission passes the check.
    assert check_mission(adapted, envelope, (0.0, 0.0, 0.0)) == []
    with pytest.raises(ConfigError, match='infeasible must be one of'):
        InfeasiblePolicy.parse('ignore')
    never = check_mission(Mission(np.array([[20.0, 0.0]]), 1.0, 1.0),
                          Envelope(1.0, final_speed=1.0, max_speed=0.1), (0, 0, 0), (0.2, 0))
    with pytest.raises(InfeasibleMissionError, match='cannot be adapted'):
        adapt_mission(Mission(np.array([[20.0, 0.0]]), 1.0, 1.0), never)


def test_ideal_actuators_pass_every_mission_and_the_paper_runs_are_unchanged():
    for name in ('paper_waypoints', 'paper_dp', 'ros_waypoints', 'ros_dp'):
        scenario = load_scenario(name)
        assert scenario.envelope().trivial
        assert scenario.feasibility() == (scenario, [])


def test_the_paper_missions_through_the_remus_actuators():
    # Prestero's rudder turns this plant in 3.1 m at 0.5 m/s once its manoeuvre is counted:
    # way-point 8 (a 90 deg turn 3 m after p_7) needs a 2.2 m ball, the mission is refused by
    # default; the DP mission passes. Fossen's model's rudder (15 m) fails five balls.
    scenario = load_scenario('paper_waypoints').with_overrides(actuators='remus')
    with pytest.raises(InfeasibleMissionError) as err:
        scenario.run()
    assert len(err.value.details) == 1 and err.value.details[0].startswith(
        'way-point 8 (18, 16): ball 1 m needs 2.17 m: the vehicle turns in 3.13 m at 0.5 m/s')
    assert load_scenario('paper_dp').with_overrides(actuators='remus').feasibility()[1] == []
    weak = scenario.with_overrides(actuator_model=FOSSEN)
    with pytest.raises(InfeasibleMissionError) as err:
        weak.run()
    assert [line.split(' (')[0] for line in err.value.details] == [
        'way-point 4', 'way-point 5', 'way-point 7', 'way-point 8', 'way-point 9']
    assert weak.with_overrides(infeasible='warn').feasibility()[0] == weak.with_overrides(
        infeasible='warn')
    with pytest.raises(InfeasibleMissionError):
        load_scenario('paper_dp').with_overrides(actuators='remus', actuator_model=FOSSEN).run()


def test_the_ball_the_check_refuses_is_one_the_vehicle_misses():
    # Flown anyway (warn) through Prestero's rudder: p_8, the refused ball, is passed outside
    # it (closest approach about 2 m, the check's need 2.17 m); p_5 is missed too (the check's
    # need 0.94 m: it enters p_4 late, off the leg, which a per-point check does not see).
    scenario = load_scenario('paper_waypoints').with_overrides(
        actuators='remus', infeasible='warn', control_period=0.05, duration=90.0)
    flown, lines = scenario.feasibility()
    assert len(lines) == 1 and 'way-point 8' in lines[0]
    trajectory = flown.run()
    closest = np.hypot(trajectory.state[:, 0] - 18.0, trajectory.state[:, 1] - 16.0).min()
    assert 1.5 < closest < 2.5
    metrics = trajectory_metrics(trajectory)
    assert 7 in metrics['missed_waypoints']
    assert metrics['time_to_ball'] is not None        # and the run ends: the final ball


def test_the_turning_trial_is_the_plants_own_turn():
    # The manoeuvre the check turns on, integrated again here with a finer step: advance,
    # transfer and tactical diameter of the rudder hard over from a straight run at 0.5 m/s.
    trial = turning_trial(0.5, VEHICLE, PRESTERO)
    plant = ActuatedPlant(PlantParams(VEHICLE), PRESTERO)
    rpm = steady_rpm(0.5, -VEHICLE.X_u * 0.5, PRESTERO)
    xa = np.array([0.0, 0.0, 0.0, 0.5, 0.0, 0.0, rpm, 0.0])
    cmd = np.array([rpm, PRESTERO.rudder.max_angle])
    at = {}
    for k in range(6000):
        xa = rk4_step(actuated_dynamics, k * 0.01, xa, cmd, 0.01, plant)
        for angle in (0.5 * math.pi, math.pi):
            if angle not in at and abs(xa[2]) >= angle:
                at[angle] = (abs(xa[0]), abs(xa[1]))
        if len(at) == 2:
            break
    assert trial.advance == pytest.approx(at[0.5 * math.pi][0], abs=0.01)
    assert trial.transfer == pytest.approx(at[0.5 * math.pi][1], abs=0.01)
    assert trial.tactical_diameter == pytest.approx(at[math.pi][1], abs=0.01)
    # The transient widens the steady circle (2.28 m): advance 4.8 m, the circle 3.1 m.
    assert trial.advance > 2.0 * turning_radius(0.5, VEHICLE, PRESTERO)
    geometry = turn_geometry(0.5, VEHICLE, PRESTERO)
    assert geometry.radius == pytest.approx(trial.tactical_diameter - trial.transfer)
    assert (geometry.advance, geometry.transfer) == (trial.advance, trial.transfer)
    # No turn at rest, none needed with ideal actuators; a torque limit gives a trial.
    assert turning_trial(0.0, VEHICLE, PRESTERO) is None
    assert turning_trial(0.5, VEHICLE) is None
    assert turning_trial(0.5, VEHICLE, max_yaw_torque=0.5).tactical_diameter > 0.0


def test_turn_geometry_falls_back_to_the_circle_where_the_trial_tells_nothing():
    # Above about 0.64 m/s the open-loop plant spins out (the trial turns tighter than the
    # steady circle): the steady circle is used; the laws' turn rate wins when it is wider.
    assert turn_geometry(1.5, VEHICLE, PRESTERO) == TurnGeometry(
        turning_radius(1.5, VEHICLE, PRESTERO))
    assert turn_geometry(1.5, VEHICLE, PRESTERO, turn_rate=0.05) == TurnGeometry(30.0)
    assert turn_geometry(0.5, VEHICLE) == TurnGeometry(0.0)
    assert turn_geometry(0.0, VEHICLE, PRESTERO) == TurnGeometry(math.inf)


def test_an_instantaneous_turn_is_the_manoeuvre_with_advance_and_transfer_equal_to_r():
    # A = T = R is the circle centred at (0, R): the same needs as the plain circle.
    plain = Envelope(1.0, turning_radius=10.0, final_speed=1.0, final_turning_radius=10.0)
    explicit = Envelope(1.0, turning_radius=10.0, final_speed=1.0, final_turning_radius=10.0,
                        advance=10.0, transfer=10.0, final_advance=10.0, final_transfer=10.0)
    mission = Mission(np.array([[3.0, 4.0], [9.0, 1.0], [-4.0, -6.0]]), 1.0, 0.5)
    needs = [[(p.index, p.needed)
              for p in check_mission(mission, envelope, (0, 0, 0.3), (0.1, 0.2))]
             for envelope in (plain, explicit)]
    assert needs[0] == needs[1] and len(needs[0]) >= 1
    # A later turn (advance 15 m) needs more for a point abeam, nothing for a point ahead.
    late = Envelope(1.0, turning_radius=10.0, final_speed=1.0, final_turning_radius=10.0,
                    advance=15.0, transfer=10.0, final_advance=15.0, final_transfer=10.0)
    abeam = Mission(np.array([[8.0, 6.0]]), 1.0, 1.0)
    assert check_mission(abeam, late, (0, 0, 0), None)[0].needed > (
        check_mission(abeam, plain, (0, 0, 0), None)[0].needed)
    assert check_mission(Mission(np.array([[40.0, 0.5]]), 1.0, 1.0), late, (0, 0, 0),
                         None) == []
    with pytest.raises(ConfigError, match='feasibility.advance'):
        Envelope(1.0, turning_radius=1.0, advance=math.inf)


def test_laws_that_turn_faster_than_the_rudder_can_are_refused():
    # remus_survey's laws turn at up to 0.05 rad/s on the legs and 0.1 rad/s on the last one;
    # Prestero's rudder gives 0.27 / 0.22 rad/s there, Fossen's only 0.039 / 0.034 rad/s: flown
    # anyway, its rudder saturates and the plant (directionally unstable at 1.5 m/s) spins out.
    survey = load_scenario('remus_survey')
    assert survey.feasibility()[1] == []
    envelope = survey.envelope()
    assert envelope.law_turn_rate == 0.05 and envelope.fin_turn_rate > 0.25
    weak = survey.with_overrides(actuator_model=FOSSEN)
    with pytest.raises(InfeasibleMissionError) as err:
        weak.feasibility()
    lines = err.value.details
    assert [line.split(' (')[0] for line in lines] == [
        f'way-point {j}' for j in range(2, 8)]         # p_1 is straight ahead of the start
    assert 'waypoint.turn_rate' in lines[0] and '0.039 rad/s' in lines[0]
    assert 'dp.turn_rate' in lines[-1] and 'cannot be entered at any size' in lines[-1]
    with pytest.raises(InfeasibleMissionError, match='cannot be adapted'):
        weak.with_overrides(infeasible='adapt').feasibility()
    with pytest.raises(ConfigError, match='feasibility.law_turn_rate'):
        Envelope(1.0, law_turn_rate=math.inf)


def test_envelope_of_a_scenario():
    scenario = load_scenario('ros_waypoints').with_overrides(actuators='remus')
    envelope = vehicle_envelope(scenario.vehicle, scenario.controller, scenario.remus)
    assert envelope.turning_radius == pytest.approx(3.13, abs=0.01)
    assert (envelope.advance, envelope.transfer) == pytest.approx((4.76, 2.85), abs=0.01)
    assert envelope.source == 'REMUS propeller and rudder'
    with pytest.raises(ConfigError, match='feasibility.turning_radius'):
        Envelope(1.0, turning_radius=-1.0)


def test_simulate_refuses_with_one_line_per_way_point_and_exit_2(capsys):
    from auv_smc_ros.commands import main
    code = main(['simulate', '--scenario', 'paper_waypoints', '--actuators', 'remus',
                 '--actuator-model', 'remus100_actuators_fossen', '--duration', '1'])
    assert code == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 6 and err[0].startswith('simulate: error: scenario paper_waypoints '
                                               'refused: 5 way-point')
    assert all(line.startswith('simulate: error: way-point') for line in err[1:])
    code = main(['simulate', '--scenario', 'paper_waypoints', '--actuators', 'remus',
                 '--actuator-model', 'remus100_actuators_fossen', '--duration', '1',
                 '--control-period', '0.01', '--infeasible', 'adapt'])
    assert code == 1   # flown (adapted), 1 s: NOT reached
    err = capsys.readouterr().err
    assert 'adapted: acceptance_radius 1 -> 4.40 m, final_radius 0.5 -> 0.78 m' in err


def test_campaign_applies_the_check(tmp_path):
    from auv_smc_ros.analysis.campaign_cells import CampaignConfig
    base = load_scenario('paper_waypoints').with_overrides(actuator_model=FOSSEN)
    config = CampaignConfig(scenarios=(base,), cases=('none',), runs=2, actuators='remus')
    with pytest.raises(InfeasibleMissionError):
        config.scenario_for(base, config.cases[0])
    adapted = CampaignConfig(scenarios=(base,), cases=('none',), runs=2, actuators='remus',
                             infeasible='adapt').scenario_for(base, config.cases[0])
    assert adapted.mission.acceptance_radius > 3.0
