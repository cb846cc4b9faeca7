"""``make demo``'s command: the way-point mission through the ROS nodes, bag, metrics, plots."""

import json

from auv_smc_ros.commands import main
from auv_smc_ros.core.scenario import load_scenario
from auv_smc_ros.core.simulation.metrics import trajectory_metrics
import pytest


def test_demo_flies_the_mission_and_writes_the_bag_the_metrics_and_the_figures(tmp_path):
    # (No capsys: the EventsExecutor needs the real stderr.) A new option of `mission` once
    # broke the demo, which builds the mission's options: this runs it end to end.
    assert main(['demo', '--out', str(tmp_path)]) == 0
    # The files are named after the scenario flown (ros_waypoints: the paper's way-points).
    for name in ('ros_waypoints.mcap', 'ros_waypoints.json', 'path.png', 'heading_speed.png',
                 'velocities.png', 'controls.png', 'error_coordinates.png'):
        assert (tmp_path / name).stat().st_size > 0, name
    assert not list(tmp_path.glob('paper_waypoints.*'))
    metrics = json.loads((tmp_path / 'ros_waypoints.json').read_text())
    offline = trajectory_metrics(load_scenario('ros_waypoints').run())
    assert metrics['reached'] and offline['reached']
    assert metrics['switch_times'] == pytest.approx(offline['switch_times'], abs=1e-9)


def test_a_demo_run_that_is_not_reached_writes_its_outputs_and_exits_1(tmp_path, capfd):
    # As mission and simulate: the outputs are written, one line says why, exit status 1.
    import yaml
    from auv_smc_ros.core.scenario.loading import scenario_to_mapping
    short = load_scenario('ros_waypoints').with_overrides(duration=3.0)
    path = tmp_path / 'short.yaml'
    path.write_text(yaml.safe_dump(scenario_to_mapping(short)))
    assert main(['demo', '--out', str(tmp_path / 'out'), '--scenario', str(path)]) == 1
    assert (tmp_path / 'out' / f'{short.name}.json').stat().st_size > 0
    assert 'NOT reached: not within its 3 s' in capfd.readouterr().err
