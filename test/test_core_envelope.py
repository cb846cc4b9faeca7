"""The envelope-aware laws (turn_rate, steerage_speed) and the remus_survey scenario."""

import dataclasses
import math

from auv_smc_ros.core.control.config import DPGains
from auv_smc_ros.core.control.smc import bearing_surface, ControlMode, dp_control
from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.scenario import load_scenario
from auv_smc_ros.core.simulation.metrics import trajectory_metrics
import numpy as np
import pytest


def test_the_bearing_surface_asks_for_no_more_than_the_turn_rate():
    beta = np.linspace(-math.pi, math.pi, 101)
    paper, slope = bearing_surface(beta, 0.0, 0.5, 0.0)
    assert slope == 0.5 and np.array_equal(paper, 0.5 * beta)
    aware, dsigma = bearing_surface(beta, 0.0, 0.5, 0.05)
    assert np.max(np.abs(aware)) <= 0.05                  # on S2 = 0: |beta_dot| <= rho
    np.testing.assert_allclose(aware[50], 0.0, atol=1e-15)
    assert dsigma[50] == pytest.approx(0.5)                 # same slope at beta = 0
    small = bearing_surface(1e-4, 0.0, 0.5, 0.05)[0]
    assert small == pytest.approx(0.5e-4, rel=1e-5)


def test_fin_dp_stops_inside_and_holds_the_heading_into_the_current():
    scenario = load_scenario('remus_survey')
    config = scenario.controller
    goal = np.array([0.0, 0.0])
    # Inside the 5 m ball, the goal behind, moving ahead at 0.2 m/s: the surge reference is 0.
    x = np.array([2.0, 0.0, 0.0, 0.2, 0.0, 0.0])
    out = dp_control(x, goal, 5.0, config)
    assert out.mode == int(ControlMode.DP) and out.s1 == pytest.approx(0.2)
    assert out.tau_u < 0.0                                 # braking
    # The goal ahead at the edge: creep at u_s (e / eps) cos(beta) = 0.3 * 0.8.
    x = np.array([-4.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    assert dp_control(x, goal, 5.0, config).s1 == pytest.approx(-0.3 * 0.8)
    # Heading north inside the ball, a current flowing east: turn to head west, into it.
    x = np.array([0.5, 0.0, 0.0, 0.3, 0.0, 0.0])
    out = dp_control(x, goal, 5.0, config, current=(0.0, 0.3))
    assert out.s2 == pytest.approx(0.5 * (0.0 - (-math.pi / 2)))
    assert out.tau_r < 0.0
    # Outside: never slower than the steerage speed.
    x = np.array([-5.5, 0.0, 0.0, 0.0, 0.0, 0.0])
    assert dp_control(x, goal, 5.0, config).s1 == pytest.approx(-0.3)
    with pytest.raises(ConfigError, match='dp.steerage_speed'):
        DPGains(steerage_speed=-0.1)


def test_the_default_laws_are_the_papers():
    scenario = load_scenario('ros_dp').with_overrides(duration=4.0)
    explicit = dataclasses.replace(scenario.controller,
                                   dp=dataclasses.replace(scenario.controller.dp, turn_rate=0.0,
                                                          steerage_speed=0.0))
    a = scenario.run()
    b = scenario.with_overrides(controller=explicit).run()
    np.testing.assert_array_equal(a.state, b.state)


def surface_share(trajectory, phi):
    transit = trajectory.mode == int(ControlMode.WAYPOINT)
    return float(np.mean(np.abs(trajectory.s2[transit]) <= phi))


def test_the_envelope_aware_survey_reaches_its_surfaces_where_the_paper_law_does_not():
    survey = load_scenario('remus_survey').with_overrides(duration=200.0)
    assert survey.feasibility()[1] == []
    trajectory = survey.run()
    metrics = trajectory_metrics(trajectory)
    # (88.38, 153.28 s before the current observer took the actuators' wrench, issue 22)
    assert metrics['switch_times'][:2] == pytest.approx([88.74, 151.66], abs=0.5)
    assert metrics['missed_waypoints'] == []
    assert surface_share(trajectory, survey.controller.waypoint.phi) > 0.99
    paper = load_scenario('ros_waypoints').with_overrides(actuators='remus', duration=40.0,
                                                          infeasible='warn')
    assert surface_share(paper.run(), paper.controller.waypoint.phi) < 0.7


def test_the_paper_law_spins_out_at_survey_speed():
    # Without the envelope-aware surface (turn_rate 0) the first 90 deg turn at 1.5 m/s
    # saturates the rudder and the unstable plant spins out (yaw rate far above the turn's).
    survey = load_scenario('remus_survey')
    paper = dataclasses.replace(survey.controller, waypoint=dataclasses.replace(
        survey.controller.waypoint, turn_rate=0.0))
    trajectory = survey.with_overrides(controller=paper, duration=160.0).run()
    assert np.max(np.abs(trajectory.state[:, 5])) > 1.0
    aware = survey.with_overrides(duration=160.0).run()
    assert np.max(np.abs(aware.state[:, 5])) < 0.2
