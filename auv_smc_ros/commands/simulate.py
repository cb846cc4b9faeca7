"""``simulate``: a closed-loop offline run of a scenario (the pure core, no ROS)."""

import argparse
from pathlib import Path

from auv_smc_ros.commands.options import (
    add_adaptation_argument, add_mismatch_arguments, add_scenario_arguments, format_summary,
    not_reached, scenario_from_args, write_json)
from auv_smc_ros.core.errors import RunError, warn
from auv_smc_ros.core.resources import atomic_output
from auv_smc_ros.core.simulation.depth_trajectory import run_metrics

NAME = 'simulate'
HELP = 'closed-loop offline run of a scenario'
EPILOG = ('exit status: 0 the run reached its goal; 1 it did not (one line says why; the summary, '
          '--json and --trajectory are written all the same) or it failed; 2 unusable input.')


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``simulate``."""
    add_scenario_arguments(parser, sixdof=True)
    add_mismatch_arguments(parser)
    add_adaptation_argument(parser)
    parser.add_argument('--trajectory', type=Path, metavar='FILE.csv',
                        help='write time, x, y, psi, u, v, r, tau_u, tau_r, e, beta, sigma as CSV '
                             '(6dof: and z, phi, theta, w, p, q, tau_q, z_ref, theta_ref, ...)')


def main(args: argparse.Namespace) -> int:
    """Run the scenario offline; print its summary and write the metrics and trajectory."""
    scenario, lines = scenario_from_args(args).feasibility()
    warn(NAME, lines)
    trajectory = scenario.run()
    metrics = run_metrics(trajectory)
    metrics['scenario'] = scenario.name
    print(format_summary(scenario.name, metrics))
    if scenario.plant_mismatch.value != 'none':
        changes = scenario.mismatch_changes()
        metrics['plant_mismatch'] = {'family': scenario.plant_mismatch.value, 'true': changes}
        print(f'  plant mismatch {scenario.plant_mismatch.value} (seed {scenario.seed}): '
              + (', '.join(f'{k} {v:.4g}' for k, v in changes.items()) or 'no change'))
    if args.json is not None:
        write_json(args.json, metrics)
    if args.trajectory is not None:
        with atomic_output(args.trajectory, 'trajectory') as temporary:
            trajectory.to_csv(temporary)
    if not metrics['reached']:     # the outputs are written: then exit status 1
        raise RunError(not_reached(scenario.name, scenario.duration, metrics))
    return 0
