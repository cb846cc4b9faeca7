"""``interfaces build``: build tf2_msgs, nav2_msgs, bond and geographic_msgs (PyPI has none)."""

import argparse
import importlib.util
from pathlib import Path

from auv_smc_ros.interfaces.build import default_cache_root, ensure_built, PACKAGES

NAME = 'interfaces'
HELP = ('build the ROS interface packages PyPI lacks (tf2_msgs, nav2_msgs, bond, '
        'geographic_msgs)')
DESCRIPTION = ("Build tf2_msgs (/tf), the part of nav2_msgs the supervisor's Nav2 actions need "
               "bond (the lifecycle nodes' bond with Nav2's lifecycle manager) and the part of "
               "geographic_msgs the supervisor's geodetic goals take (goal_geo, waypoints_geo) "
               'from their '
               'Jazzy definitions with colcon and the rosidl wheels of the venv (make setup), '
               'once: later runs take the cached install tree. The packages a ROS installation '
               'already provides are not built (--force builds them anyway). Then: '
               'eval "$(python -m auv_smc_ros interfaces build --env)".')


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``interfaces``."""
    parser.add_argument('action', choices=['build'], help='build (or find in the cache)')
    parser.add_argument('--cache', type=Path, metavar='DIR',
                        help=f'cache of install trees (default {default_cache_root()})')
    parser.add_argument('--env', action='store_true',
                        help='print only the shell exports that prepend the install tree to '
                             'PYTHONPATH, LD_LIBRARY_PATH and AMENT_PREFIX_PATH')
    parser.add_argument('--force', action='store_true',
                        help='build every package, also those already importable')


def main(args: argparse.Namespace) -> int:
    """Build the missing packages (or take them from the cache); print where they are."""
    installed = [] if args.force else [p for p in PACKAGES
                                       if importlib.util.find_spec(p) is not None]
    missing = [p for p in PACKAGES if p not in installed]
    if not missing:
        if not args.env:
            print(f'{", ".join(PACKAGES)} are installed already: nothing to build')
        return 0
    prefix = ensure_built(args.cache, missing)
    if args.env:
        print(prefix.shell_exports())
        return 0
    how = f'built in {prefix.build_seconds:.0f} s' if prefix.build_seconds else 'cached'
    print(f'{", ".join(missing)}: {prefix.root} ({how})')
    if installed:
        print(f'not built (installed already): {", ".join(installed)}')
    print('use them: eval "$(python -m auv_smc_ros interfaces build --env)"')
    return 0
