"""``campaign``: a Monte Carlo robustness study on the vectorised batch."""

import argparse
import os
from pathlib import Path
from typing import Tuple

from auv_smc_ros.analysis.campaign import make_runner, run_campaign
from auv_smc_ros.analysis.campaign_cells import CampaignConfig, MISSIONS
from auv_smc_ros.analysis.campaign_report import ProgressBar, report_markdown, write_report
from auv_smc_ros.analysis.executors import SCHEDULER_ENV
from auv_smc_ros.commands.options import (add_current_arguments, add_execution_arguments,
                                          add_plant_arguments, compensation_overrides,
                                          current_sweep_from_args)
from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.model.disturbances import DisturbanceCase
from auv_smc_ros.core.scenario import load_scenario

NAME = 'campaign'
HELP = 'Monte Carlo robustness study (uncertainty x disturbance cases)'
DESCRIPTION = ('Run N uncertainty draws per mission and disturbance case with the vectorised '
               'batch, here or on a Dask cluster, and write campaign.json, campaign.md, '
               'runs.parquet, runs.csv and histograms (chunks kept in OUT/chunks: --resume).')


def _cases(text: str) -> Tuple[DisturbanceCase, ...]:
    try:
        return tuple(DisturbanceCase.parse(c.strip()) for c in text.split(',') if c.strip())
    except ConfigError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``campaign``."""
    parser.add_argument('--mission', choices=sorted(MISSIONS), default='both',
                        help='paper_dp, paper_waypoints, both, ros (the ros_* pair) or depth '
                             '(ros_3d and remus_dive_survey, 6-DOF)')
    parser.add_argument('--scenario', metavar='NAME_OR_PATH',
                        help='one scenario instead of --mission')
    parser.add_argument('--runs', type=int, default=500, help='runs per mission and case')
    parser.add_argument('--uncertainty', type=float, default=0.2, metavar='FRACTION',
                        help='plant parameters uniform within +-FRACTION (default 0.2)')
    parser.add_argument('--disturbances', type=_cases, default=tuple(DisturbanceCase),
                        metavar='LIST',
                        help='comma list of none,case1,case2,case3 (default all four)')
    add_current_arguments(parser, sweep=True)
    parser.add_argument('--seed', type=int, default=0,
                        help='seed of run 0; run i uses SEED + i (default 0)')
    add_execution_arguments(parser)
    parser.add_argument('--control-period', type=float, metavar='S',
                        help="override the scenarios' control period [s]")
    parser.add_argument('--duration', type=float, metavar='S',
                        help="override the scenarios' simulated time [s]")
    add_plant_arguments(parser)
    parser.add_argument('--out', type=Path, default=Path('runs/campaign'),
                        help='report directory (default runs/campaign)')
    parser.add_argument('--quiet', action='store_true', help='no progress bar')


def config_from_args(args: argparse.Namespace) -> CampaignConfig:
    """Build the campaign of the command-line options."""
    names = (args.scenario,) if args.scenario is not None else MISSIONS[args.mission]
    return CampaignConfig(scenarios=tuple(load_scenario(name) for name in names),
                          cases=args.disturbances, runs=args.runs,
                          uncertainty=args.uncertainty, seed=args.seed,
                          current=None if args.current is None else tuple(args.current),
                          current_model=args.current_model,
                          current_variation_seed=args.current_variation,
                          current_compensation=tuple(compensation_overrides(args).items()),
                          current_cells=current_sweep_from_args(args),
                          controllers=args.controllers,
                          control_period=args.control_period, duration=args.duration,
                          max_surge_force=args.max_surge_force,
                          max_yaw_torque=args.max_yaw_torque,
                          navigation_levels=args.navigation or (), tuning=args.tuning,
                          actuators=args.actuators, infeasible=args.infeasible,
                          plant_mismatch=args.plant_mismatch, adaptation=args.adaptation,
                          workers=args.workers, chunk=args.chunk,
                          scheduler=args.scheduler or os.environ.get(SCHEDULER_ENV) or None,
                          executor=args.executor, kernel=args.kernel, plant=args.plant)


def main(args: argparse.Namespace) -> int:
    """Run the campaign and write its report."""
    config = config_from_args(args)
    cells = config.cells()                    # every option error before any run
    runner = make_runner(config)
    bar = None if args.quiet else ProgressBar()
    try:
        if bar is not None:
            bar.announce(config.runs * len(cells), f'{runner.description}, kernel '
                         f'{config.kernel}', runner.dashboard_link, config.kernel)
        result = run_campaign(config, bar, out_dir=args.out, resume=args.resume, runner=runner)
    finally:
        runner.close()
    files = write_report(result, args.out)
    print(report_markdown(result))
    print(f'wrote {", ".join(p.name for p in files)} to {args.out}/')
    return 0
