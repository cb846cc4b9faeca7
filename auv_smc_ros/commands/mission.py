"""``mission``: a scenario through the ROS 2 nodes in one process (the harness), with a bag."""

import argparse
from pathlib import Path
from typing import Optional

from auv_smc_ros.commands.options import (
    add_scenario_arguments, epoch_ns, format_summary, mission_summary, not_reached,
    scenario_from_args, write_json)
from auv_smc_ros.core.errors import InputError, RunError, warn
from auv_smc_ros.core.scenario import Scenario
from auv_smc_ros.harness import ExecutorKind, Harness, HarnessResult, Mode
from auv_smc_ros.launch_file import load_launch, parse_launch_arguments

NAME = 'mission'
HELP = 'run a scenario through the ROS 2 nodes (simulator, supervisor, controller) in one process'
EPILOG = ('exit status: 0 the run reached its goal; 1 it did not (one line says why; the summary, '
          '--json and --bag are written all the same) or it failed; 2 unusable input.')


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``mission``."""
    add_scenario_arguments(parser, sixdof=True)   # the nodes fly the 6-DOF plant too
    parser.add_argument('--bag', type=Path, metavar='FILE.mcap',
                        help='record the topics into an MCAP file (rosbag2 ros2 profile)')
    parser.add_argument('--overwrite', action='store_true', help='replace an existing bag')
    parser.add_argument('--mode', choices=[m.value for m in Mode], default=Mode.LOCKSTEP.value,
                        help='lockstep: deterministic, as fast as possible (default); '
                             'realtime: the simulator steps on a timer')
    parser.add_argument('--namespace', default='', metavar='NS',
                        help='ROS namespace of the vehicle (e.g. /auv1)')
    parser.add_argument('--executor', choices=[e.value for e in ExecutorKind],
                        default=ExecutorKind.EVENTS.value,
                        help='rclpy executor: events (EventsExecutor, default) or single')
    parser.add_argument('--real-time-factor', type=float, default=1.0, metavar='F',
                        help='realtime mode: simulated seconds per wall second')
    parser.add_argument('--private-clock', action='store_true',
                        help='remap /clock into the namespace (several vehicles, one domain)')
    parser.add_argument('--launch', type=Path, metavar='FILE.launch.xml',
                        help='start the nodes as this ROS 2 launch XML file does (namespaces, '
                             'names, parameter files, remaps; e.g. launch/*.launch.xml)')
    parser.add_argument('--launch-arg', action='append', default=[], metavar='NAME:=VALUE',
                        help="a launch argument (repeatable), as `ros2 launch FILE NAME:=VALUE'")
    parser.add_argument('--managed', action='store_true',
                        help='controller and supervisor as lifecycle nodes, configured and '
                             'activated by the harness')
    parser.add_argument('--full-duration', action='store_true',
                        help='run the whole duration even once the vehicle has settled')
    parser.add_argument('--frame-convention', choices=['ned', 'enu'], default='ned',
                        help="the nodes' frames: ned (NED/FRD, default) or enu (REP-105)")
    parser.add_argument('--epoch', type=epoch_ns, default=0, metavar='now|NS',
                        help='add this to the bag log times [ns since 1970], or now: the wall '
                             'clock at start (Foxglove shows a real date); default 0')


def run_mission(scenario: Scenario, args: argparse.Namespace,
                bag: Optional[Path]) -> HarnessResult:
    """Run ``scenario`` through the ROS nodes with the harness; return its result."""
    if bag is not None:
        try:
            bag.parent.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise InputError(f'cannot create the directory of {bag}: {err.strerror or err}') \
                from None
    launch = args.launch and load_launch(args.launch, parse_launch_arguments(args.launch_arg))
    warn(NAME, launch.warnings if launch else ())   # one per skipped node
    with Harness(scenario, mode=args.mode, namespace=args.namespace, launch=launch,
                 managed=args.managed,
                 bag=None if bag is None else str(bag), executor=args.executor,
                 stop_when_complete=not args.full_duration, overwrite=args.overwrite,
                 private_clock=args.private_clock,
                 real_time_factor=args.real_time_factor,
                 frame_convention=getattr(args, 'frame_convention', 'ned'),
                 epoch_ns=getattr(args, 'epoch', 0)) as harness:
        return harness.run()


def main(args: argparse.Namespace) -> int:
    """Run the scenario through the simulator, supervisor and controller nodes."""
    scenario, lines = scenario_from_args(args).feasibility()
    warn(NAME, lines)
    result = run_mission(scenario, args, args.bag)
    print(format_summary(scenario.name, result.metrics))
    print(mission_summary(result))
    if args.json is not None:
        write_json(args.json, result.metrics)
    if not result.metrics['reached']:     # the outputs are written: then exit status 1
        raise RunError(not_reached(scenario.name, scenario.duration, result.metrics))
    return 0
