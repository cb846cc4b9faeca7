"""
Measure the 6-DOF missions offline against the depth targets of issue 21.

Usage: python tools/depth_study.py [--seeds N] [--directions K] [--current-seeds M]
       [--scenarios ros_3d,remus_dive_survey] [--current-input none|truth] [--bound D]
       [--phi P] [--compare [--compare-seeds S]]

For each 3-D scenario it flies, offline (``Scenario.run``, exact state):

* the nominal plant and N draws of every 6-DOF coefficient within +-20 % (seeds 1..N) in still
  water;
* a 0.3 m/s current towards K directions (0, 360/K, ... deg), on the nominal plant and on M
  uncertain draws per direction (seeds 1..M);

and prints per group the runs that met every target (reached; depth error RMS on level legs
<= 0.15 m; level-off overshoot <= 0.5 m; |pitch| <= 30 deg; |roll| <= 10 deg; never above
0.5 m after the dive) with the worst value of each figure. ``--compare`` flies the paper's
planar missions (paper_dp, paper_waypoints, ros_dp, ros_waypoints) on the 3-DOF and the 6-DOF
plant (5 m) and prints their switch and ball times; ``--compare-seeds S`` adds S draws of
every coefficient within +-20 % (seeds 1..S) of both plants: how many reached, and how many
had every switch and ball time within 5 % of the 3-DOF draw of the same seed and of the nominal
3-DOF plant.
"""

import argparse
from dataclasses import replace
import time

from auv_smc_ros.core.control.config import CurrentInput
from auv_smc_ros.core.scenario import load_scenario
from auv_smc_ros.core.simulation.depth_trajectory import run_metrics

#: The figures of a run and their targets: name -> (worst is max or min, limit).
TARGETS = {'depth_rms_level': (max, 0.15), 'level_off_overshoot': (max, 0.5),
           'max_abs_pitch_deg': (max, 30.0), 'max_abs_roll_deg': (max, 10.0),
           'shallowest_after_dive': (min, 0.5)}
EXTRA = ('pitch_saturated_fraction', 'station_depth_max', 'station_distance_max')
PLANAR = ('paper_dp', 'paper_waypoints', 'ros_dp', 'ros_waypoints')


def meets(metrics: dict) -> bool:
    """Tell whether a run met every target."""
    if not metrics['reached']:
        return False
    for name, (worst, limit) in TARGETS.items():
        value = metrics[name]
        if value is not None and (value > limit if worst is max else value < limit):
            return False
    return True


def fly(scenario) -> dict:
    """Return the metrics of one feasibility-checked run."""
    checked, _ = scenario.feasibility()
    return run_metrics(checked.run())


def group(label: str, scenarios) -> None:
    """Fly a group of runs and print one table row."""
    started = time.perf_counter()
    runs = [fly(s) for s in scenarios]
    worst = {}
    for name, (pick, _) in TARGETS.items():
        values = [m[name] for m in runs if m[name] is not None]
        worst[name] = pick(values) if values else None
    for name in EXTRA:
        values = [m[name] for m in runs if m.get(name) is not None]
        worst[name] = max(values) if values else None
    cells = ' | '.join('n/a' if worst[n] is None else f'{worst[n]:.3g}'
                       for n in tuple(TARGETS) + EXTRA)
    print(f'| {label} | {sum(m["reached"] for m in runs)}/{len(runs)} | '
          f'{sum(meets(m) for m in runs)}/{len(runs)} | {cells} | '
          f'{time.perf_counter() - started:.0f} s |', flush=True)


def configured(base, current_input=None, bound=None, phi=None):
    """Return the scenario with the controller's current input and the diving law's D, phi."""
    if current_input is not None:
        current = replace(base.controller.current, input=CurrentInput(current_input))
        base = base.with_overrides(controller=replace(base.controller, current=current))
    changes = {k: v for k, v in (('bound', bound), ('phi', phi)) if v is not None}
    if changes:
        depth = base.depth
        base = base.with_overrides(depth=replace(depth, diving=replace(depth.diving, **changes)))
    return base


def study(name: str, seeds: int, directions: int, current_seeds: int, **config) -> None:
    """Print the table of one scenario (``config``: :func:`configured`'s overrides)."""
    base = configured(load_scenario(name), **config)
    print(f'\n{name}\n')
    print('| runs | reached | all targets | ' + ' | '.join(tuple(TARGETS) + EXTRA)
          + ' | wall |')
    print('|' + '---|' * (len(TARGETS) + len(EXTRA) + 4))
    group('nominal, still water', [base])
    group(f'+-20 %, seeds 1-{seeds}, still water',
          [base.with_overrides(uncertainty=0.2, seed=s) for s in range(1, seeds + 1)])
    angles = [360.0 * k / directions for k in range(directions)]
    group(f'nominal, 0.3 m/s towards {directions} directions',
          [base.with_overrides(current=(0.3, a)) for a in angles])
    if current_seeds:
        group(f'+-20 %, seeds 1-{current_seeds} x 0.3 m/s x {directions} directions',
              [base.with_overrides(current=(0.3, a), uncertainty=0.2, seed=s)
               for a in angles for s in range(1, current_seeds + 1)])


def relative_difference(planar: dict, six: dict) -> float:
    """Return the largest relative difference of the switch and ball times (inf: one missing)."""
    if len(planar['switch_times']) != len(six['switch_times']) or \
            (planar['time_to_ball'] is None) != (six['time_to_ball'] is None):
        return float('inf')
    times = list(zip(planar['switch_times'], six['switch_times']))
    times.append((planar['time_to_ball'], six['time_to_ball']))
    return max((abs(b - a) / a for a, b in times if a and b is not None), default=0.0)


def compare(seeds: int = 0) -> None:
    """Print the paper's planar missions on both plants (and ``seeds`` +-20 % draws of each)."""
    print('\n| mission | plant | reached | switch times [s] | final ball [s] | largest '
          'relative difference |\n|---|---|---|---|---|---|')
    for name in PLANAR:
        planar = run_metrics(load_scenario(name).run())
        six = run_metrics(load_scenario(name).with_overrides(plant_kind='6dof').run())
        worst = relative_difference(planar, six)
        for label, m in (('3dof', planar), ('6dof (5 m)', six)):
            print(f'| {name} | {label} | {m["reached"]} | '
                  f'{", ".join(f"{t:.2f}" for t in m["switch_times"]) or "none"} | '
                  f'{m["time_to_ball"]:.2f} | {worst:.2%} |', flush=True)
    if not seeds:
        return
    print(f'\n+-20 %, seeds 1-{seeds}: each 6-DOF draw against the 3-DOF draw of its seed and '
          'against the nominal 3-DOF plant\n\n| mission | reached 3dof | reached 6dof | '
          'within 5 % of its seed | worst vs its seed | within 5 % of nominal | worst vs '
          'nominal |\n|---|---|---|---|---|---|---|')
    for name in PLANAR:
        nominal = run_metrics(load_scenario(name).run())
        base = load_scenario(name).with_overrides(uncertainty=0.2)
        pairs = [(run_metrics(base.with_overrides(seed=s).run()),
                  run_metrics(base.with_overrides(seed=s, plant_kind='6dof').run()))
                 for s in range(1, seeds + 1)]
        own = [relative_difference(a, b) for a, b in pairs]
        nom = [relative_difference(nominal, b) for _, b in pairs]
        print(f'| {name} | {sum(a["reached"] for a, _ in pairs)}/{seeds} | '
              f'{sum(b["reached"] for _, b in pairs)}/{seeds} | '
              f'{sum(d <= 0.05 for d in own)}/{seeds} | {max(own):.2%} | '
              f'{sum(d <= 0.05 for d in nom)}/{seeds} | {max(nom):.2%} |', flush=True)


def main() -> None:
    """Parse the options and print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seeds', type=int, default=10)
    parser.add_argument('--directions', type=int, default=12)
    parser.add_argument('--current-seeds', type=int, default=1)
    parser.add_argument('--scenarios', default='ros_3d,remus_dive_survey')
    parser.add_argument('--current-input', choices=[c.value for c in CurrentInput],
                        help="the controller's current input (default: the scenario's)")
    parser.add_argument('--bound', type=float, help="the diving law's D [rad/s^2]")
    parser.add_argument('--phi', type=float, help="the diving law's boundary layer [rad/s]")
    parser.add_argument('--compare', action='store_true')
    parser.add_argument('--compare-seeds', type=int, default=0,
                        help='with --compare: also N +-20 %% draws of each planar mission')
    args = parser.parse_args()
    for name in (n.strip() for n in args.scenarios.split(',') if n.strip()):
        study(name, args.seeds, args.directions, args.current_seeds,
              current_input=args.current_input, bound=args.bound, phi=args.phi)
    if args.compare:
        compare(args.compare_seeds)


if __name__ == '__main__':
    main()
