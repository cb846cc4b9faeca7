"""``demo``: the main job of ``make demo`` (the way-point mission through the ROS nodes)."""

import argparse
from pathlib import Path
import time

from auv_smc_ros.analysis.plots import plot_run
from auv_smc_ros.analysis.rundata import load_run
from auv_smc_ros.commands import mission
from auv_smc_ros.commands.options import format_summary, not_reached, write_json
from auv_smc_ros.core.errors import RunError
from auv_smc_ros.core.scenario import load_scenario

NAME = 'demo'
HELP = ('the main job of make demo: the way-point mission through the ROS nodes, with a bag, '
        'metrics and plots')


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``demo``."""
    parser.add_argument('--out', type=Path, default=Path('runs'),
                        help='output directory (default runs/)')
    parser.add_argument('--scenario', default='ros_waypoints', help=argparse.SUPPRESS)


def main(args: argparse.Namespace) -> int:
    """Fly the mission in lockstep, then write the bag, the metrics and the figures."""
    started = time.perf_counter()
    out = Path(args.out)
    scenario = load_scenario(args.scenario)
    bag = out / f'{scenario.name}.mcap'
    # The mission command's own options and defaults (lockstep, EventsExecutor, no launch
    # file), so that a new mission option cannot leave the demo behind.
    parser = argparse.ArgumentParser(prog=NAME)
    mission.add_arguments(parser)
    mission_args = parser.parse_args(['--scenario', args.scenario, '--overwrite'])
    result = mission.run_mission(scenario, mission_args, bag)
    print(format_summary(f'{scenario.name} (ROS nodes, lockstep)', result.metrics))
    print(mission.mission_summary(result))
    write_json(out / f'{scenario.name}.json', result.metrics)
    plots = plot_run(load_run(bag, final_radius=scenario.mission.final_radius,
                              acceptance_radius=scenario.mission.acceptance_radius), out)
    print('  plots: ' + ', '.join(str(f) for f in plots.files))
    print(f'demo done in {time.perf_counter() - started:.1f} s; outputs in {out}/')
    if not result.metrics['reached']:     # the outputs are written: then exit status 1
        raise RunError(not_reached(scenario.name, scenario.duration, result.metrics))
    return 0
