"""
Build the ROS 2 interface packages that PyPI has no wheel of, once, and cache the install tree.

``tf2_msgs`` (TFMessage, for ``/tf``), the part of ``nav2_msgs`` that the FollowWaypoints and
NavigateToPose actions need, ``bond`` (the lifecycle nodes' bond with Nav2's lifecycle
manager) and the part of ``geographic_msgs`` that the supervisor's geodetic goals take are built
here from their Jazzy definitions (``definitions/`` beside this module) with colcon, CMake and
the ``ros-jazzy-rosidl-*`` and ``ros-jazzy-ament-cmake-*`` wheels of the venv
(requirements-dev.txt), as a ROS machine builds them, but without a ROS installation. Two things
differ from a ROS machine (``definitions/wheel_paths.cmake``): the wheels' exported CMake targets
name the wheel build machine's Python include directories, which this build replaces by this
interpreter's, and the libraries carry a relative RPATH.

The install tree is cached under ``<cache_root>/<key>/install`` (``--merge-install``), where
``key`` hashes the definitions, the packages asked for, the interpreter and the versions of the
``ros-*`` distributions installed: a second run costs a hash, a change of a definition or of a
pin rebuilds. Concurrent processes wait on a file lock; a half-built tree (an interrupted
build) is never used. ``python -m auv_smc_ros interfaces build`` is the user's command (cache in
``$XDG_CACHE_HOME/auv_smc_ros/interfaces``); the tests keep theirs under the repository's
``build/test_interfaces``.
"""

import ctypes
import fcntl
import hashlib
import importlib.metadata
import inspect
import os
from pathlib import Path
import shutil
import subprocess
import sys
import time
from typing import Dict, Optional, Sequence

from auv_smc_ros.core.errors import AuvSmcError, InputError

#: The definitions (one directory per package, and wheel_paths.cmake).
DEFINITIONS = Path(__file__).resolve().parent / 'definitions'
#: The packages, in build order.
PACKAGES = ('tf2_msgs', 'nav2_msgs', 'bond', 'geographic_msgs')
#: Written into an install tree once it is complete.
COMPLETE_MARKER = 'AUV_SMC_ROS_COMPLETE'
#: Largest time a build may take [s] (about 40 s on 2 cores here).
BUILD_TIMEOUT_S = 600
PYTHON_DIR = f'python{sys.version_info.major}.{sys.version_info.minor}'
#: The environment variables an install tree adds to (as sourcing its setup script would).
ENV_NAMES = ('PYTHONPATH', 'LD_LIBRARY_PATH', 'AMENT_PREFIX_PATH')


class BuildError(AuvSmcError):
    """The interface packages could not be built; the message says why, with colcon's output."""


class InterfaceCacheError(BuildError, InputError):
    """The cache directory given cannot hold a build (not a directory, not writable): exit 2."""

    exit_status = 2


def default_cache_root() -> Path:
    """Return the user's cache of built interfaces (``$XDG_CACHE_HOME/auv_smc_ros/interfaces``)."""
    base = os.environ.get('XDG_CACHE_HOME') or os.path.join(os.path.expanduser('~'), '.cache')
    return Path(base) / 'auv_smc_ros' / 'interfaces'


def _definition_files(packages: Sequence[str]):
    files = [DEFINITIONS / 'wheel_paths.cmake']
    for package in packages:
        files += sorted(p for p in (DEFINITIONS / package).rglob('*') if p.is_file())
    return files


def cache_key(packages: Sequence[str] = PACKAGES) -> str:
    """
    Return the hash of what the build depends on.

    The package files, the source of the functions that run colcon, the interpreter and the
    versions of the ``ros-*`` distributions (the rest of this module can change freely).
    """
    digest = hashlib.sha256()
    digest.update(' '.join(packages).encode())
    for path in _definition_files(packages):
        digest.update(str(path.relative_to(DEFINITIONS)).encode())
        digest.update(path.read_bytes())
    for function in (_colcon_env, build_workspace):
        digest.update(inspect.getsource(function).encode())
    digest.update(sys.version.encode())
    digest.update(sys.prefix.encode())
    ros = sorted(f'{d.metadata["Name"]}=={d.version}' for d in importlib.metadata.distributions()
                 if (d.metadata['Name'] or '').lower().startswith('ros-'))
    digest.update('\n'.join(ros).encode())
    return digest.hexdigest()[:16]


class InterfacePrefix:
    """
    A complete install tree of the interface packages (colcon ``--merge-install``).

    Parameters
    ----------
    root : Path
        The install prefix (``.../install``).
    build_seconds : float
        Wall time the build took in this process (0.0: taken from the cache).
    packages : sequence of str
        The packages it holds.

    """

    def __init__(self, root: Path, build_seconds: float = 0.0,
                 packages: Sequence[str] = PACKAGES) -> None:
        self.root = Path(root)
        self.build_seconds = float(build_seconds)
        self.packages = tuple(packages)
        self._saved: Optional[tuple] = None

    @property
    def python_path(self) -> Path:
        """Return the install tree's site-packages (for sys.path / PYTHONPATH)."""
        return self.root / 'lib' / PYTHON_DIR / 'site-packages'

    @property
    def library_path(self) -> Path:
        """Return the install tree's lib (for LD_LIBRARY_PATH: typesupport is found there)."""
        return self.root / 'lib'

    def paths(self) -> Dict[str, Path]:
        """Return what the tree adds to each of :data:`ENV_NAMES`."""
        return {'PYTHONPATH': self.python_path, 'LD_LIBRARY_PATH': self.library_path,
                'AMENT_PREFIX_PATH': self.root}

    def environment(self, base: Optional[Dict[str, str]] = None) -> Dict[str, str]:
        """
        Return ``base`` (default ``os.environ``) with the install tree prepended.

        PYTHONPATH, LD_LIBRARY_PATH and AMENT_PREFIX_PATH, as sourcing its setup script would:
        for a subprocess that should import the packages.
        """
        env = dict(os.environ if base is None else base)
        for name, value in self.paths().items():
            parts = [p for p in env.get(name, '').split(os.pathsep) if p and p != str(value)]
            env[name] = os.pathsep.join([str(value)] + parts)
        return env

    def shell_exports(self) -> str:
        """Return POSIX shell lines that prepend the tree to the variables (they keep theirs)."""
        return '\n'.join(f'export {name}="{value}${{{name}:+:${name}}}"'
                         for name, value in self.paths().items())

    def activate(self) -> None:
        """
        Make the packages importable and usable in this process.

        sys.path and the environment (for subprocesses) are set, and the libraries loaded;
        :meth:`deactivate` undoes the first two (a loaded library stays, unused).
        """
        if self._saved is not None:
            return
        self._saved = (list(sys.path), {n: os.environ.get(n) for n in ENV_NAMES})
        os.environ.update({n: self.environment()[n] for n in ENV_NAMES})
        sys.path.insert(0, str(self.python_path))
        # rosidl's type support dispatch dlopen()s lib<pkg>__rosidl_typesupport_*.so by name
        # when a type is first used, and the loader searches the LD_LIBRARY_PATH this process
        # started with: load them now by path (a loaded library is found by name; their own
        # dependencies resolve through the RPATH).
        for library in sorted(self.library_path.glob('lib*.so')):
            ctypes.CDLL(str(library), mode=ctypes.RTLD_GLOBAL)

    def deactivate(self) -> None:
        """Undo :meth:`activate`: the packages are no longer importable in this process."""
        if self._saved is None:
            return
        path, env = self._saved
        self._saved = None
        sys.path[:] = path
        for name, value in env.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value
        for module in list(sys.modules):
            if module.split('.')[0] in self.packages:
                del sys.modules[module]


def _colcon_env(workspace: Path) -> Dict[str, str]:
    venv_bin = Path(sys.prefix) / 'bin'
    env = dict(os.environ)
    env['PATH'] = os.pathsep.join([str(venv_bin), env.get('PATH', '')])
    env['AMENT_PREFIX_PATH'] = sys.prefix   # the wheels' share/ and lib/ live in the venv
    env['CMAKE_PREFIX_PATH'] = sys.prefix
    env['COLCON_HOME'] = str(workspace / 'colcon_home')   # no user defaults or mixins
    env['COLCON_LOG_PATH'] = str(workspace / 'log')
    env.pop('COLCON_PREFIX_PATH', None)
    env.setdefault('ROS_DOMAIN_ID', '0')   # colcon starts no node; only for tidiness
    return env


def build_workspace(workspace: Path, packages: Sequence[str] = PACKAGES) -> None:
    """Run colcon in ``workspace`` (fresh); raise BuildError with its output on failure."""
    source = workspace / 'src'
    source.mkdir(parents=True)
    for package in packages:
        shutil.copytree(DEFINITIONS / package, source / package)
    colcon = Path(sys.prefix) / 'bin' / 'colcon'
    if not colcon.is_file():
        raise BuildError(f'colcon is not in {colcon.parent}: install the build tools '
                         '(pip install -r requirements-dev.txt, or make setup)')
    if shutil.which('cmake') is None:
        raise BuildError('cmake is not on PATH (Debian: apt-get install cmake build-essential)')
    cmd = [str(colcon), 'build', '--merge-install',
           '--base-paths', str(source),
           '--build-base', str(workspace / 'build'),
           '--install-base', str(workspace / 'install'),
           '--event-handlers', 'console_cohesion+',
           '--cmake-args', f'-DPython3_EXECUTABLE={sys.executable}',
           f'-DAUV_INTERFACES_DIR={DEFINITIONS}', '-DBUILD_TESTING=OFF']
    try:
        run = subprocess.run(cmd, cwd=str(workspace), env=_colcon_env(workspace),
                             capture_output=True, text=True, timeout=BUILD_TIMEOUT_S,
                             stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        raise BuildError(f'colcon build of {", ".join(packages)} took more than '
                         f'{BUILD_TIMEOUT_S} s') from None
    if run.returncode != 0:
        tail = '\n'.join((run.stdout + run.stderr).splitlines()[-60:])
        raise BuildError(f'colcon build of {", ".join(packages)} failed (exit {run.returncode}) '
                         f'in {workspace}:\n{tail}')


def ensure_built(cache_root: Optional[Path] = None,
                 packages: Sequence[str] = PACKAGES) -> InterfacePrefix:
    """
    Return the cached install tree of ``packages``, building it first if needed.

    Raises
    ------
    BuildError
        The build failed (the message has colcon's output) or a tool is missing.

    """
    unknown = [p for p in packages if p not in PACKAGES]
    if unknown or not packages:
        raise BuildError(f'no definitions of {unknown or "any package"}: the packages are '
                         f'{", ".join(PACKAGES)}')
    packages = tuple(p for p in PACKAGES if p in packages)
    cache_root = default_cache_root() if cache_root is None else Path(cache_root)
    key = cache_key(packages)
    target = cache_root / key
    install = target / 'install'
    if (install / COMPLETE_MARKER).is_file():
        return InterfacePrefix(install, packages=packages)
    try:
        cache_root.mkdir(parents=True, exist_ok=True)
        # A colcon run on a tree that holds the cache (the repository's) must not find these.
        (cache_root / 'COLCON_IGNORE').touch()
        lock = open(cache_root / '.lock', 'w')
    except OSError as err:
        raise InterfaceCacheError(f'cannot use {cache_root} as the cache of built interfaces: '
                                  f'{err.strerror or err}') from None
    with lock:
        fcntl.flock(lock, fcntl.LOCK_EX)   # another process may be building the same key
        if (install / COMPLETE_MARKER).is_file():
            return InterfacePrefix(install, packages=packages)
        shutil.rmtree(target, ignore_errors=True)   # an interrupted build
        started = time.monotonic()
        build_workspace(target, packages)
        for stale in cache_root.iterdir():   # older keys: definitions or pins changed
            if stale.is_dir() and stale.name != key:
                shutil.rmtree(stale, ignore_errors=True)
        (install / COMPLETE_MARKER).write_text(key + '\n')
        return InterfacePrefix(install, time.monotonic() - started, packages)


__all__ = ['build_workspace', 'BuildError', 'BUILD_TIMEOUT_S', 'cache_key', 'COMPLETE_MARKER',
           'default_cache_root', 'DEFINITIONS', 'ensure_built', 'ENV_NAMES', 'InterfacePrefix',
           'PACKAGES']
