"""The navigation model (issue 15): validation, presets, noise statistics, seeds, batch."""

from dataclasses import replace
import math

from auv_smc_ros.commands import main
from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.estimation.navigation import (NAVIGATION_LEVELS, navigation_preset,
                                                    NavigationConfig, NavigationLevel,
                                                    NavigationModel, parse_navigation)
from auv_smc_ros.core.scenario import load_scenario, parse_scenario, scenario_to_mapping
from auv_smc_ros.core.simulation.batch import simulate_scenario_seeds
from auv_smc_ros.core.simulation.metrics import trajectory_metrics
import numpy as np
import pytest


@pytest.mark.parametrize('values, words', [
    ({'position_noise': -0.1}, ['navigation.position_noise', '-0.1']),
    ({'heading_noise_deg': float('nan')}, ['navigation.heading_noise_deg', 'nan']),
    ({'velocity_noise': 'big'}, ['navigation.velocity_noise', "'big'"]),
    ({'dropout': 1.0}, ['navigation.dropout', '[0, 1)', '1.0']),
    ({'dropout': -0.01}, ['navigation.dropout', '-0.01']),
    ({'drift_time': 0.0}, ['navigation.drift_time', '0.0']),
    ({'latency': -1.0}, ['navigation.latency', '-1.0']),
    ({'seed': -3}, ['navigation.seed', '-3']),
    ({'level': 'extreme'}, ['navigation level', "'extreme'"]),
    ({'rate': 200.0}, ['navigation.rate', 'control rate', '200.0']),
    ({'rate': 30.0}, ['navigation.rate', 'whole number', '30.0']),
    ({'noise': 1.0}, ['unknown field', 'noise']),
])
def test_bad_navigation_section_is_refused_in_one_line_naming_field_and_value(values, words):
    data = scenario_to_mapping(load_scenario('ros_dp'))
    data['navigation'] = values
    with pytest.raises(ConfigError) as info:
        parse_scenario(data, source='bad.yaml')
    message = str(info.value)
    assert '\n' not in message and message.startswith('bad.yaml: ')
    for word in words:
        assert word in message, message


def test_presets_are_the_issues_levels_and_the_paper_scenarios_fly_without_noise():
    low, medium, high = (NAVIGATION_LEVELS[level] for level in (
        NavigationLevel.LOW, NavigationLevel.MEDIUM, NavigationLevel.HIGH))
    assert (low.position_noise, low.position_drift, low.velocity_noise, low.heading_noise_deg,
            low.yaw_rate_noise_deg, low.rate, low.dropout) == (0.05, 0.05, 0.01, 0.2, 0.1,
                                                               100.0, 0.0)
    assert (medium.position_noise, medium.velocity_noise, medium.heading_noise_deg,
            medium.yaw_rate_noise_deg, medium.rate) == (0.2, 0.02, 0.5, 0.3, 20.0)
    assert (high.position_noise, high.velocity_noise, high.heading_noise_deg,
            high.yaw_rate_noise_deg, high.rate, high.dropout) == (0.5, 0.03, 1.0, 0.5, 10.0,
                                                                  0.01)
    assert not NAVIGATION_LEVELS[NavigationLevel.OFF].active and low.active
    for name in ('paper_dp', 'paper_waypoints', 'ros_dp', 'ros_waypoints'):
        assert not load_scenario(name).navigation.active
    # A preset in a file, one value edited: reported as custom; the seed is not an edit.
    edited = parse_navigation({'level': 'medium', 'latency': 0.05, 'seed': 4})
    assert (edited.level, edited.latency, edited.position_noise, edited.seed) == \
        ('custom', 0.05, 0.2, 4)
    assert parse_navigation({'level': 'high', 'seed': 9}).level == 'high'
    # The scenario file round trip keeps the section.
    scenario = load_scenario('ros_dp').with_overrides(navigation=edited)
    assert parse_scenario(scenario_to_mapping(scenario)).navigation == edited


def draw(config, steps, x=None, seeds=(0,), control_period=0.01):
    model = NavigationModel(config, control_period, list(seeds))
    x = np.zeros((len(seeds), 6)) if x is None else x
    out = []
    for k in range(steps):
        out.append((k, model.step(k, x)))
    return model, out


def test_noise_statistics_match_the_declared_model():
    config = NavigationConfig(position_noise=0.2, position_drift=0.3, drift_time=2.0,
                              velocity_noise=0.02, heading_noise_deg=0.5,
                              yaw_rate_noise_deg=0.3, rate=50.0, dropout=0.1)
    truth = np.array([[10.0, -4.0, 3.1, 0.5, 0.1, 0.0]])
    model, out = draw(config, 40000, truth)
    samples = [m for _, due in out for m in due]
    assert model.stride == 2 and len(samples) == 20000         # 50 Hz of a 100 Hz loop
    z = np.array([m.state[0] for m in samples])
    valid = np.array([m.valid[0] for m in samples])
    assert valid.mean() == pytest.approx(0.9, abs=0.01)
    err = z - truth
    err[:, 2] = np.angle(np.exp(1j * err[:, 2]))                 # heading wraps near pi
    assert np.all(np.abs(z[:, 2]) <= math.pi)
    std = err.std(axis=0)
    assert std[3:5] == pytest.approx([0.02, 0.02], rel=0.05)
    assert std[2] == pytest.approx(math.radians(0.5), rel=0.05)
    assert std[5] == pytest.approx(math.radians(0.3), rel=0.05)
    assert std[0:2] == pytest.approx([math.hypot(0.2, 0.3)] * 2, rel=0.1)
    # The drift is the slow part: differences of consecutive samples see 2 var(white) plus
    # 2 (1 - a) var(drift), a = exp(-T_o / drift_time).
    a = math.exp(-0.02 / 2.0)
    diff_var = np.diff(err[:, 0]).var()
    assert diff_var == pytest.approx(2 * 0.2 ** 2 + 2 * (1 - a) * 0.3 ** 2, rel=0.05)
    assert np.abs(err.mean(axis=0)[2:]).max() < 3e-3


def test_rate_latency_and_dropouts_shape_the_deliveries():
    config = NavigationConfig(rate=20.0, latency=0.023, dropout=0.0)
    model, out = draw(config, 100)
    assert (model.stride, model.delay) == (5, 3)       # 0.023 s: the next control instant
    delivered = [(k, m.stamp_step) for k, due in out for m in due]
    assert delivered == [(s + 3, s) for s in range(0, 97, 5)]
    # Without noise the samples are the truth, taken at their own instant.
    truth = np.array([[1.0, 2.0, 0.3, 0.4, 0.0, 0.01]])
    _, out = draw(NavigationConfig(rate=10.0), 11, truth)
    assert np.array_equal(out[10][1][0].state, truth)
    with pytest.raises(ValueError, match='stepped at 1, expected 0'):
        NavigationModel(config, 0.01, [0]).step(1, np.zeros((1, 6)))


def test_the_noise_is_seeded_per_run_and_the_same_at_every_level():
    x = np.zeros((1, 6))
    low, high = navigation_preset('low'), replace(navigation_preset('high'), dropout=0.0,
                                                  rate=100.0)

    def first(config, run_seed):
        return NavigationModel(config, 0.01, [run_seed]).step(0, x)[0].state[0]
    assert np.array_equal(first(low, 3), first(low, 3))
    assert not np.array_equal(first(low, 3), first(low, 4))
    assert not np.array_equal(first(low, 3), first(replace(low, seed=1), 3))
    # Velocity noise is the same normal scaled by the level's sigma.
    np.testing.assert_allclose(first(high, 5)[3] / 0.03, first(low, 5)[3] / 0.01, rtol=1e-12)
    # One model of N vehicles draws for each what a model of that vehicle alone draws.
    many = NavigationModel(low, 0.01, [7, 8, 9])
    single = NavigationModel(low, 0.01, [8])
    for k in range(600):                 # across a block refill (BLOCK = 256)
        a, b = many.step(k, np.zeros((3, 6))), single.step(k, x)
        np.testing.assert_array_equal(a[0].state[1], b[0].state[0])


@pytest.mark.parametrize('name, navigation', [
    ('ros_waypoints', replace(navigation_preset('medium'), latency=0.05, dropout=0.05)),
    ('ros_dp', navigation_preset('high')),
])
def test_batch_equals_single_runs_with_navigation(name, navigation):
    scenario = load_scenario(name).with_overrides(duration=25.0, uncertainty=0.2,
                                                  navigation=navigation)
    seeds = [4, 5, 6]
    batch = simulate_scenario_seeds(scenario, seeds, record=True)
    for i, seed in enumerate(seeds):
        single = scenario.with_overrides(seed=seed).run()
        np.testing.assert_array_equal(batch.state[:, i], single.state)
        np.testing.assert_array_equal(batch.tau[:, i], single.tau)
        np.testing.assert_array_equal(batch.sigma[:, i], single.sigma)
        expected = trajectory_metrics(single)
        for key, value in batch.metrics[i].items():
            if isinstance(value, float):
                assert value == pytest.approx(expected[key], rel=1e-9), key
            else:
                assert value == expected[key], key
    # The noise is what drives the commands apart: the seeds differ.
    assert batch.metrics[0]['tv_tau_r'] != batch.metrics[1]['tv_tau_r']


def test_the_loop_reads_the_odometry_and_the_metrics_the_truth():
    scenario = load_scenario('ros_dp').with_overrides(
        duration=10.0, navigation=replace(navigation_preset('medium'), latency=0.1))
    trajectory = scenario.run()
    assert np.all(np.isnan(trajectory.measured[:10]))          # nothing delivered yet
    assert np.all(trajectory.tau[:10] == 0.0)                  # so a zero wrench
    assert np.isfinite(trajectory.measured[10]).all()
    held = trajectory.measured[10:]
    # 20 Hz held at 100 Hz: the held odometry changes every fifth control instant.
    changes = np.flatnonzero(np.any(np.diff(held, axis=0) != 0, axis=1)) + 1
    assert set(np.diff(changes)) == {5}
    error = np.hypot(*(trajectory.measured[10:, :2] - trajectory.state[:-10, :2]).T)
    assert 0.05 < np.median(error) < 1.0                       # noisy, and not the truth
    again = scenario.run()
    np.testing.assert_array_equal(again.tau, trajectory.tau)   # seeded
    other = scenario.with_overrides(navigation=replace(scenario.navigation, seed=1)).run()
    assert not np.array_equal(other.tau, trajectory.tau)


def test_simulate_command_takes_the_navigation_options(tmp_path, capsys):
    out = tmp_path / 'dp.json'
    assert main(['simulate', '--scenario', 'ros_dp', '--duration', '5', '--navigation', 'low',
                 '--navigation-seed', '3', '--json', str(out)]) == 1   # 5 s: NOT reached
    assert 'chattering' in capsys.readouterr().out
    assert main(['simulate', '--scenario', 'ros_dp', '--navigation', 'low',
                 '--navigation-seed', '-1']) == 2
    err = capsys.readouterr().err.strip()
    assert err.count('\n') == 0 and 'navigation.seed' in err and '-1' in err
    assert main(['simulate', '--scenario', 'paper_dp', '--duration', '1', '--navigation',
                 'medium']) == 1          # 20 Hz divides a 1 kHz loop (1 s: NOT reached)


def test_campaign_runs_are_the_single_runs_of_their_seed_with_navigation():
    from auv_smc_ros.analysis.campaign import run_campaign
    from auv_smc_ros.analysis.campaign_cells import CampaignConfig
    config = CampaignConfig(scenarios=(load_scenario('ros_dp'),), cases=('none',), runs=2,
                            seed=11, duration=8.0, navigation='high')
    case = run_campaign(config).cases[0]
    for seed, metrics in zip(case.seeds, case.metrics):
        single = load_scenario('ros_dp').with_overrides(
            duration=8.0, uncertainty=0.2, seed=seed, navigation='high').run()
        assert metrics['tv_tau_r'] == pytest.approx(trajectory_metrics(single)['tv_tau_r'],
                                                    rel=1e-9)
