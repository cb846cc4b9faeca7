"""Options and output helpers shared by several commands (no command of its own)."""

import argparse
from dataclasses import replace
import json
from pathlib import Path
import time
from typing import List, Tuple

from auv_smc_ros.analysis.campaign_cells import DEFAULT_CHUNK, Executor
from auv_smc_ros.analysis.current_sweep import sweep_cells
from auv_smc_ros.analysis.executors import SCHEDULER_ENV
from auv_smc_ros.core.control.command import ActuatorLimits, LIMIT_NAMES
from auv_smc_ros.core.control.config import FbarForm
from auv_smc_ros.core.control.tuning import Tuning
from auv_smc_ros.core.errors import ConfigError
from auv_smc_ros.core.estimation.adaptation import Adaptation
from auv_smc_ros.core.estimation.navigation import navigation_preset, NavigationLevel
from auv_smc_ros.core.guidance.feasibility import InfeasiblePolicy
from auv_smc_ros.core.model.actuators import ActuatorKind
from auv_smc_ros.core.model.currents import CurrentModel, GaussMarkov
from auv_smc_ros.core.model.mismatch import PlantMismatch
from auv_smc_ros.core.model.sixdof import PlantKind
from auv_smc_ros.core.resources import write_output
from auv_smc_ros.core.scenario import load_scenario, Scenario
from auv_smc_ros.core.scenario.files import resolve_actuator_model
from auv_smc_ros.core.simulation.compiled import Kernel, KERNEL_ENV


def add_limit_arguments(parser: argparse.ArgumentParser) -> None:
    """Options ``--max-surge-force`` and ``--max-yaw-torque`` (the scenario's actuator limits)."""
    parser.add_argument('--max-surge-force', type=float, metavar='N',
                        help='actuator limit on |tau_u| [N]; 0: none (default: the '
                             'actuator_limits of the scenario)')
    parser.add_argument('--max-yaw-torque', type=float, metavar='NM',
                        help='actuator limit on |tau_r| [N m]; 0: none (default: the '
                             'actuator_limits of the scenario)')


def add_scenario_arguments(parser: argparse.ArgumentParser, sixdof: bool = False) -> None:
    """
    Options shared by ``simulate`` and ``mission``: scenario and plant overrides.

    ``sixdof``: the command flies ``plant: 6dof`` (offline); the others refuse it in
    :func:`scenario_from_args`.
    """
    parser.add_argument('--scenario', required=True, metavar='NAME_OR_PATH',
                        help='scenario name in config/scenarios (paper_dp, paper_waypoints, ...) '
                             'or a path to a scenario YAML file')
    parser.add_argument('--plant', choices=[k.value for k in PlantKind],
                        help="3dof: the paper's horizontal plant; 6dof: the 6-DOF REMUS 100 "
                             'with depth and pitch control (config/remus100_6dof.yaml; [x, y] '
                             'way-points at depth.planar_depth, 5 m); default: as in the '
                             'scenario' + ('' if sixdof else '; 6dof is flown by simulate and '
                                           'mission only, for now'))
    parser.set_defaults(flies_sixdof=sixdof)
    parser.add_argument('--disturbance', choices=['none', 'case1', 'case2', 'case3'],
                        help='disturbance case of section 3.3, eqs. (37)-(39)')
    add_current_arguments(parser)
    parser.add_argument('--uncertainty', type=float, metavar='FRACTION',
                        help='plant parameters drawn uniformly within +-FRACTION (0.2 = 20 %%)')
    parser.add_argument('--seed', type=int, help='seed of the uncertainty draw')
    parser.add_argument('--control-period', type=float, metavar='S',
                        help='control period [s] (the integration step follows when larger)')
    parser.add_argument('--fbar-form', choices=[f.value for f in FbarForm],
                        help='beta-double-dot model: chain (corrected, default) or paper')
    parser.add_argument('--duration', type=float, metavar='S', help='simulated time [s]')
    add_limit_arguments(parser)
    add_navigation_arguments(parser)
    add_actuator_arguments(parser)
    parser.add_argument('--json', type=Path, metavar='FILE', help='write the metrics as JSON')


def add_execution_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of where a campaign runs: workers, chunk, scheduler, executor, resume."""
    default_chunk, scheduler_env = DEFAULT_CHUNK, SCHEDULER_ENV
    parser.add_argument('--workers', type=int, default=1,
                        help='worker processes on this machine (default 1: this process); a '
                             'LocalCluster on 127.0.0.1 when Dask is installed, else a pool')
    parser.add_argument('--chunk', type=int, default=default_chunk,
                        help=f'largest batch of runs per task (default {default_chunk})')
    parser.add_argument('--scheduler', metavar='tcp://HOST:PORT',
                        help='run on the Dask cluster of this scheduler (default: '
                             f'${scheduler_env} when set)')
    parser.add_argument('--executor', choices=[e.value for e in Executor], default='auto',
                        help='auto (default): Dask with --scheduler or when installed and '
                             '--workers > 1; pool: this process or a local process pool; '
                             'dask: a Dask cluster (a LocalCluster without --scheduler)')
    parser.add_argument('--kernel', choices=[k.value for k in Kernel], default=None,
                        help='batch kernel: auto (the compiled kernel when numba is '
                             'installed, numpy for the features it does not compile), '
                             f'compiled or numpy (default: ${KERNEL_ENV}, else auto)')
    parser.add_argument('--resume', action='store_true',
                        help='finish the campaign in --out (same options): skip its done '
                             'chunks')


def add_actuator_arguments(parser: argparse.ArgumentParser) -> None:
    """Options ``--actuators ideal|remus`` and ``--infeasible refuse|warn|adapt``."""
    parser.add_argument('--actuators', choices=[k.value for k in ActuatorKind],
                        help='ideal: the plant takes tau_u, tau_r (the paper); remus: it takes '
                             'propeller rpm and rudder angle through the REMUS 100 actuator '
                             'model of config/remus100_actuators.yaml (default: as in the '
                             'scenario)')
    parser.add_argument('--actuator-model', metavar='NAME_OR_PATH',
                        help='actuator parameter file: a name in config/ (remus100_actuators, '
                             'the default; remus100_actuators_fossen, the weaker rudder of '
                             "Fossen's model) or a path")
    parser.add_argument('--infeasible', choices=[p.value for p in InfeasiblePolicy],
                        help='a mission whose balls this vehicle cannot enter (turning radius, '
                             'stopping distance, declared current): refuse it (exit 2, one line '
                             'per way-point; the default), warn and fly it, or adapt it '
                             '(enlarge the balls); default: as in the scenario')


def _families(text: str) -> Tuple[str, ...]:
    try:
        return tuple(PlantMismatch.parse(v.strip()).value for v in text.split(',') if v.strip())
    except ConfigError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def add_mismatch_arguments(parser: argparse.ArgumentParser, several: bool = False) -> None:
    """Option ``--plant-mismatch``: one family (``simulate``), a comma list (``campaign``)."""
    names = ', '.join(f.value for f in PlantMismatch)
    what = ('the true plant of another structure than the design model (docs/usage.md, '
            '"Structural mismatch"), drawn per run from the seed, with the uncertainty on top')
    if several:
        parser.add_argument('--plant-mismatch', type=_families, default=(), metavar='FAMILIES',
                            help=f'a comma list of {names}: one cell per family, {what}; each '
                                 'run also flown on the nominal plant for the ratios')
    else:
        parser.add_argument('--plant-mismatch', choices=[f.value for f in PlantMismatch],
                            help=f'{what} (default: as in the scenario, none)')


def add_adaptation_argument(parser: argparse.ArgumentParser) -> None:
    """Option ``--adaptation auto|on|off`` (online adaptation, docs/usage.md)."""
    parser.add_argument('--adaptation', choices=[a.value for a in Adaptation],
                        help="online adaptation: the allocator's rudder and propeller "
                             "effectiveness estimated in flight, the estimator's innovation "
                             "gate (default: the scenario's, auto: on with REMUS actuators and "
                             'with tuning: navigation)')


def add_plant_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the plant options of ``campaign``: plant, limits, navigation, actuators, families."""
    parser.add_argument('--plant', choices=[k.value for k in PlantKind],
                        help="override the scenarios' plant: 3dof, or 6dof (the 6-DOF REMUS "
                             'with the diving law, [x, y] way-points at depth.planar_depth; '
                             'with --disturbances none); --mission depth: the 6-DOF missions')
    add_limit_arguments(parser)
    add_navigation_levels_arguments(parser)
    add_actuator_arguments(parser)
    add_mismatch_arguments(parser, several=True)
    add_adaptation_argument(parser)


def add_current_arguments(parser: argparse.ArgumentParser, sweep: bool = False) -> None:
    """Options ``--current``, ``--current-model``, ``--current-variation``, ... (and a sweep)."""
    parser.add_argument('--current', nargs=2, type=float, metavar=('SPEED', 'DIRECTION_DEG'),
                        help='constant earth-fixed current: speed [m/s, 0..3] and the direction '
                             'it flows towards [deg from north, clockwise]')
    parser.add_argument('--current-model', choices=[m.value for m in CurrentModel],
                        help='physical: hydrodynamics on the water-relative velocity; paper: '
                             'the added acceleration of Remark 6 (default: as in the scenario)')
    parser.add_argument('--current-variation', type=int, metavar='SEED',
                        help='vary the current (Gauss-Markov on speed and direction, physical '
                             "model) with this seed; the scenario's current_variation settings "
                             'or the defaults of core/model/currents.py GaussMarkov')
    parser.add_argument('--current-estimator', choices=['observer', 'none'],
                        help="the controller's current estimate: observer (on the odometry) "
                             'or none (the paper laws); default: as in the scenario')
    parser.add_argument('--current-input', choices=['none', 'truth'],
                        help='truth: give the controller the true current (an ideal '
                             'water-track sensor on its current_input)')
    parser.add_argument('--current-bound-speed', type=float, metavar='M_S',
                        help='raise the bounds D1..D3 by the model error of a current of this '
                             'speed [m/s] (controller current.bound_speed)')
    if sweep:
        parser.add_argument('--current-speed', metavar='A:B[:STEP]',
                            help='current sweep: speeds from A to B [m/s] in steps of STEP '
                                 '(default 0.1), each in --current-directions directions')
        parser.add_argument('--current-directions', type=int, default=12, metavar='K',
                            help='sweep directions 0, 360/K, ... deg (default 12)')
        parser.add_argument('--also-constant', action='store_true',
                            help='with --current-variation: every sweep cell constant too')
        parser.add_argument('--controllers', type=lambda text: tuple(
                                c.strip() for c in text.split(',') if c.strip()),
                            default=(), metavar='LIST',
                            help='compare controllers: a comma list of smc, ilos (every cell '
                                 'runs with each; default: as in the scenarios)')


def current_sweep_from_args(args: argparse.Namespace) -> tuple:
    """Return the current cells of ``--current-speed`` and ``--current-directions``."""
    return sweep_cells(getattr(args, 'current_speed', None),
                       getattr(args, 'current_directions', 12),
                       getattr(args, 'current_variation', None) is not None,
                       getattr(args, 'also_constant', False))


def current_overrides(args: argparse.Namespace, scenario: Scenario) -> dict:
    """Return the Scenario fields that ``--current``, ``--current-model``, ... change."""
    changes = {}
    if getattr(args, 'current', None) is not None:
        changes['current'] = tuple(args.current)
    if getattr(args, 'current_model', None) is not None:
        changes['current_model'] = args.current_model
    seed = getattr(args, 'current_variation', None)
    if seed is not None:
        base = scenario.current_variation or GaussMarkov()
        try:
            changes['current_variation'] = replace(base, seed=seed)
        except ConfigError as err:
            raise ConfigError(f'invalid option --current-variation: {err}') from None
    compensation = compensation_overrides(args)
    if compensation:
        try:
            changes['controller'] = replace(scenario.controller, current=replace(
                scenario.controller.current, **compensation))
        except ConfigError as err:
            raise ConfigError(f'invalid option: {err}') from None
    return changes


def compensation_overrides(args: argparse.Namespace) -> dict:
    """Return the ``controller.current`` fields that ``--current-estimator`` etc. set."""
    names = {'current_estimator': 'estimator', 'current_input': 'input',
             'current_bound_speed': 'bound_speed'}
    return {field: getattr(args, option) for option, field in names.items()
            if getattr(args, option, None) is not None}


def add_navigation_arguments(parser: argparse.ArgumentParser) -> None:
    """Options ``--navigation LEVEL`` and ``--navigation-seed`` (the odometry's error model)."""
    parser.add_argument('--navigation', choices=[m.value for m in NavigationLevel],
                        help='odometry of a DVL-aided INS instead of the true state: a preset '
                             'of noise, drift, rate and dropouts (default: the navigation '
                             'section of the scenario, off in the paper scenarios)')
    parser.add_argument('--navigation-seed', type=int, metavar='SEED',
                        help='seed of the odometry noise (with --seed)')
    parser.add_argument('--tuning', choices=[t.value for t in Tuning],
                        help='none: the controller as the scenario writes it; navigation: '
                             'chosen against the navigation accuracy (estimator, boundary '
                             'layers, DP settle margin, near-goal radius, ball window)')


def _levels(text: str) -> Tuple[str, ...]:
    try:
        return tuple(NavigationLevel.parse(v.strip()).value for v in text.split(',')
                     if v.strip())
    except ConfigError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def add_navigation_levels_arguments(parser: argparse.ArgumentParser) -> None:
    """Options ``--navigation LEVELS`` and ``--tuning`` of ``campaign``."""
    parser.add_argument('--navigation', type=_levels, metavar='LEVELS',
                        help="override the scenarios' navigation model with a preset (odometry "
                             'noise, drift, rate, dropouts; run i seeded with SEED + i); a '
                             'comma list (low,medium,high) makes it a campaign dimension, with '
                             'the chattering ratios to the exact state and command plots')
    parser.add_argument('--tuning', choices=[t.value for t in Tuning],
                        help="override the scenarios' tuning: navigation = the design chosen "
                             "against each cell's navigation accuracy")


def navigation_from_args(args: argparse.Namespace, scenario: Scenario):
    """Return the scenario's navigation model with the command-line options applied."""
    navigation = scenario.navigation
    if getattr(args, 'navigation', None) is not None:
        navigation = navigation_preset(args.navigation, navigation.seed)
    if getattr(args, 'navigation_seed', None) is not None:
        try:
            navigation = replace(navigation, seed=args.navigation_seed)
        except ConfigError as err:
            raise ConfigError(f'invalid option: --navigation-seed: {err}') from None
    return navigation


def limits_from_args(args: argparse.Namespace, scenario: Scenario) -> ActuatorLimits:
    """Return the scenario's actuator limits with the command-line ones applied."""
    given = {name: getattr(args, name) for name in LIMIT_NAMES
             if getattr(args, name, None) is not None}
    try:
        return replace(scenario.limits, **given)   # validated again by ActuatorLimits
    except ConfigError as err:
        raise ConfigError(f'invalid option: --{str(err).replace("_", "-")}') from None


def scenario_from_args(args: argparse.Namespace) -> Scenario:
    """Load the scenario of ``--scenario`` and apply the command-line overrides."""
    scenario = load_scenario(args.scenario)
    changes = {}
    for name in ('disturbance', 'uncertainty', 'seed', 'duration'):
        if getattr(args, name) is not None:
            changes[name] = getattr(args, name)
    changes.update(current_overrides(args, scenario))
    if args.control_period is not None:
        if not args.control_period > 0:
            raise ConfigError(f'--control-period must be > 0, got {args.control_period!r}')
        changes['control_period'] = args.control_period
        changes['integration_step'] = min(scenario.integration_step, args.control_period)
        if (args.control_period / changes['integration_step']) % 1 > 1e-9:
            changes['integration_step'] = args.control_period
    if args.fbar_form is not None:
        changes['controller'] = replace(changes.get('controller', scenario.controller),
                                        fbar_form=FbarForm(args.fbar_form))
    changes['limits'] = limits_from_args(args, scenario)
    changes['navigation'] = navigation_from_args(args, scenario)
    if getattr(args, 'tuning', None) is not None:
        changes['tuning'] = args.tuning
    if getattr(args, 'actuators', None) is not None:
        changes['actuators'] = args.actuators
    if getattr(args, 'infeasible', None) is not None:
        changes['infeasible'] = args.infeasible
    if getattr(args, 'plant_mismatch', None) is not None:
        changes['plant_mismatch'] = args.plant_mismatch
    if getattr(args, 'adaptation', None) is not None:
        changes['adaptation'] = args.adaptation
    if getattr(args, 'actuator_model', None) is not None:
        changes['actuator_model'] = resolve_actuator_model(args.actuator_model, '--actuator-model',
                                                           Path('.'))
    if getattr(args, 'plant', None) is not None:
        changes['plant_kind'] = args.plant
    try:
        scenario = scenario.with_overrides(**changes)
    except ConfigError as err:
        raise ConfigError(f'invalid option: {err}') from None
    return scenario if getattr(args, 'flies_sixdof', False) else \
        scenario.planar_only(f'{getattr(args, "command", None) or "this command"} (the nodes)')


def epoch_ns(text: str) -> int:
    """Parse ``--epoch``: ``now`` (the wall clock) or an integer >= 0 [ns since 1970]."""
    if text == 'now':
        return time.time_ns()
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f'must be now or an integer >= 0, got {text!r}')
    return value


def format_summary(name: str, metrics: dict) -> str:
    """Format a few human-readable lines about a run."""
    def fmt(value, unit=''):
        return 'never' if value is None else f'{value:.3f}{unit}'
    switches = ', '.join(f'{t:.2f}' for t in metrics['switch_times']) or 'none'
    return '\n'.join([
        f'{name}: {"REACHED" if metrics["reached"] else "NOT reached"}',
        f'  way-point switches [s]: {switches}',
        f'  DP law engaged: {fmt(metrics["dp_engaged_time"], " s")}   '
        f'final ball reached: {fmt(metrics["time_to_ball"], " s")}',
        f'  final distance {metrics["final_distance"]:.4f} m, '
        f'final speed {metrics["final_speed"]:.2e} m/s',
        f'  max |tau_u| {metrics["max_abs_tau_u"]:.2f} N, max |tau_r| '
        f'{metrics["max_abs_tau_r"]:.2f} N m',
        f'  chattering (total variation): tau_u {metrics["tv_tau_u"]:.1f} N, '
        f'tau_r {metrics["tv_tau_r"]:.1f} N m; control energy '
        f'{metrics["control_energy"]:.1f} N^2 s',
    ] + depth_summary(metrics) + miss_summary(metrics))


def depth_summary(metrics: dict) -> List[str]:
    """Lines on depth and attitude of a 6-DOF run (none for a 3-DOF one)."""
    if 'max_abs_pitch_deg' not in metrics:
        return []

    def fmt(name, unit=' m'):
        value = metrics.get(name)
        return 'n/a' if value is None else f'{value:.3f}{unit}'
    lines = [f'  depth: error on level legs {fmt("depth_rms_level")} RMS, level-off overshoot '
             f'{fmt("level_off_overshoot")}; depth {metrics["min_depth"]:.2f} .. '
             f'{metrics["max_depth"]:.2f} m (shallowest after the dive '
             f'{metrics["shallowest_after_dive"]:.2f} m)',
             f'  attitude: max |pitch| {metrics["max_abs_pitch_deg"]:.1f} deg, max |roll| '
             f'{metrics["max_abs_roll_deg"]:.1f} deg; pitch moment saturated '
             f'{metrics["pitch_saturated_fraction"]:.0%} of the time']
    if metrics.get('station_time') is not None:
        lines.append(f'  station (loiter) from {metrics["station_time"]:.1f} s: depth error '
                     f'{fmt("station_depth_max")}, distance {fmt("station_distance_max")} from '
                     'the goal (largest, after 30 s)')
    return lines


def mission_summary(result) -> str:
    """Format the harness figures of a HarnessResult that the offline summary does not have."""
    metrics = result.metrics
    lines = [f'  {result.steps} control steps in {result.wall_time_s:.2f} s wall '
             f'({result.steps_per_second:.0f} steps/s, {metrics["mode"]}, '
             f'{metrics["executor"]} executor)']
    if 'latency_median_ms' in metrics:
        lines.append(f'  command latency median {metrics["latency_median_ms"]:.3f} ms, p99 '
                     f'{metrics["latency_p99_ms"]:.3f} ms, max {metrics["latency_max_ms"]:.3f} '
                     f'ms; missed periods {metrics["missed_periods"]}')
    if result.bag:
        counts = ', '.join(f'{k} {v}' for k, v in sorted(result.counts.items()))
        lines.append(f'  bag {result.bag}: {counts}')
    return '\n'.join(lines)


def not_reached(name: str, duration: float, metrics: dict) -> str:
    """Return the one line of a run that did not reach its goal (``mission``'s exit status 1)."""
    why = f'the supervisor declared the goal failed at {metrics["goal_failed_time"]:.2f} s' \
        if metrics.get('goal_failed') else f'not within its {duration:g} s'
    return (f'scenario {name} NOT reached: {why} (final distance '
            f'{metrics["final_distance"]:.3f} m from the last way-point)')


def miss_summary(metrics: dict) -> List[str]:
    """Lines on missed way-points, a failed goal and the actuators' saturation."""
    lines = []
    if 'rudder_saturated_fraction' in metrics:
        line = (f'  actuators: rudder saturated {metrics["rudder_saturated_fraction"]:.0%}, '
                f'propeller {metrics["rpm_saturated_fraction"]:.0%} of the time')
        if 'yaw_exerted_rms' in metrics:     # offline: the plant's actual rudder moment
            line += (f'; yaw moment asked {metrics["yaw_demand_rms"]:.2f} N m RMS, exerted '
                     f'{metrics["yaw_exerted_rms"]:.2f} N m RMS')
        if 'delivered_rms_fraction_yaw' in metrics:   # through the allocator node
            line += (f'; the allocator delivered {metrics["delivered_rms_fraction_surge"]:.0%} '
                     f'of the surge force and {metrics["delivered_rms_fraction_yaw"]:.0%} of '
                     'the yaw moment (RMS)')
        lines.append(line)
    missed = metrics.get('missed_waypoints') or []
    if missed:
        lines.append(f'  MISSED way-point(s) (passed outside the ball): '
                     f'{", ".join(str(i + 1) for i in missed)}')
    if metrics.get('goal_failed'):
        lines.append(f'  goal FAILED at {metrics["goal_failed_time"]:.2f} s: a way-point was '
                     'not reached in max_failed_approaches approaches; the vehicle holds')
    return lines


def write_text(path: Path, text: str) -> None:
    """
    Write a text file, creating its directory, atomically (never a partial file).

    An OS error, or a path that is a FIFO, a directory or a device, becomes an
    :class:`~auv_smc_ros.core.resources.OutputError` (exit status 2).
    """
    write_output(path, text, 'file')


def write_json(path: Path, data: dict) -> None:
    """Write ``data`` as indented JSON (see :func:`write_text`)."""
    write_text(path, json.dumps(data, indent=2, sort_keys=True) + '\n')


__all__ = ['add_actuator_arguments', 'add_current_arguments', 'add_limit_arguments',
           'add_adaptation_argument', 'add_mismatch_arguments',
           'add_navigation_levels_arguments', 'add_plant_arguments',
           'add_navigation_arguments', 'add_scenario_arguments', 'current_overrides',
           'depth_summary', 'epoch_ns', 'format_summary', 'miss_summary', 'mission_summary',
           'navigation_from_args', 'not_reached', 'limits_from_args', 'scenario_from_args',
           'write_json', 'write_text']
