"""
The interface packages the tests need but PyPI has no wheel of (build.PACKAGES).

The build itself is the package's (:mod:`auv_smc_ros.interfaces.build`, the command
``python -m auv_smc_ros interfaces build``); the tests keep their own cache of it under the
repository's ``build/test_interfaces/<key>/install`` (git-ignored, excluded from the linters),
so that a test run never depends on the user's cache.

As a script (prints the install prefix; ``--env`` prints shell exports that prepend it)::

    .venv/bin/python test/interfaces/build.py [--env]
"""

import argparse
from pathlib import Path
import sys
from typing import List, Optional

from auv_smc_ros.interfaces import build as _package_build
from auv_smc_ros.interfaces.build import (BuildError, COMPLETE_MARKER, InterfacePrefix,  # noqa
                                          PACKAGES)

HERE = Path(__file__).resolve().parent
REPO_ROOT = HERE.parents[1]
#: Where the tests' cached builds live (git-ignored, excluded from the linters).
CACHE_ROOT = REPO_ROOT / 'build' / 'test_interfaces'
#: The Python modules they provide (purged from sys.modules on deactivation).
MODULES = PACKAGES


def cache_key() -> str:
    """Return the hash of what the tests' build depends on (every package)."""
    return _package_build.cache_key(PACKAGES)


def _build(workspace: Path) -> None:
    """Run colcon in ``workspace`` (fresh); raise BuildError with its output on failure."""
    _package_build.build_workspace(workspace, PACKAGES)


def ensure_built(cache_root: Path = CACHE_ROOT) -> InterfacePrefix:
    """Return the tests' cached install tree of every package, building it first if needed."""
    return _package_build.ensure_built(cache_root, PACKAGES)


def main(argv: Optional[List[str]] = None) -> int:
    """Build (or find in the cache) and print the install prefix."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--env', action='store_true',
                        help='print shell exports that prepend the tree to PYTHONPATH, '
                             'LD_LIBRARY_PATH and AMENT_PREFIX_PATH instead of the prefix')
    args = parser.parse_args(argv)
    try:
        prefix = ensure_built()
    except BuildError as err:
        print(f'build.py: error: {err}', file=sys.stderr)
        return 1
    print(prefix.shell_exports() if args.env else prefix.root)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
