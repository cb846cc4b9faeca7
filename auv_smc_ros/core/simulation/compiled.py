"""
Optional numba compilation of the scalar sources (issue 14): one source, two executions.

:func:`compiled_namespace` takes a module that lists functions in ``COMPILED`` and returns
its globals with each of those functions replaced by ``numba.njit`` of *the same code object*
(``types.FunctionType(f.__code__, namespace)``), and with every global that is a function
compiled from another module replaced by its compiled copy: the laws of
:mod:`~auv_smc_ros.core.control.scalar_laws` and the sigma rule of
:mod:`~auv_smc_ros.core.guidance.sigma_rule` that the nodes and the offline loop run in plain
Python are the code the compiled batch runs. Functions named in a module's ``PARALLEL`` are
compiled with ``parallel=True`` and see ``prange`` as ``numba.prange`` (plain Python: ``range``);
those in ``INLINE`` are inlined into their compiled callers (numba's ``inline='always'``: the laws
and the RK4 step into the kernel's loop body, measured about 10 % faster, at no cost in plain
Python).

numba is optional (the ``compiled`` extra). Without it, :func:`numba_module` is None and the
batch runs its numpy formulation. The environment variable :data:`KERNEL_ENV`
(``auto``, ``compiled``, ``numpy``) picks the batch kernel where the caller does not.

The on-disk cache (``cache=True``) goes to ``NUMBA_CACHE_DIR`` when the user sets it, else to a
user cache directory (``$XDG_CACHE_HOME`` or ``~/.cache``, ``auv_smc_ros/numba``), else to the
temporary directory; never next to the sources (which may be site-packages; when numba was
imported before this module chose the directory, the kernel compiles without the cache). The
directory is
keyed by a hash of the compiled sources and the numba version, since numba checks only a
function's own file for staleness, not the files of the functions it calls. No writable
directory: compilation without the cache.
"""

import enum
import hashlib
import importlib
import importlib.util
import inspect
import os
from pathlib import Path
import sys
import tempfile
import threading
import types
from typing import Optional

from auv_smc_ros.core.errors import ConfigError, parse_choice

#: Environment variable choosing the batch kernel: auto (default), compiled or numpy.
KERNEL_ENV = 'AUV_SMC_KERNEL'

#: The modules compiled, lowest first (each may call the ones before it).
SOURCES = ('auv_smc_ros.core.control.scalar_laws', 'auv_smc_ros.core.model.scalar_plant',
           'auv_smc_ros.core.guidance.sigma_rule', 'auv_smc_ros.core.simulation.batch_kernel',
           'auv_smc_ros.core.model.sixdof_scalar', 'auv_smc_ros.core.model.sixdof_allocation',
           'auv_smc_ros.core.guidance.depth_scalar', 'auv_smc_ros.core.control.diving_scalar',
           'auv_smc_ros.core.control.current_observer_scalar',
           'auv_smc_ros.core.simulation.sixdof_kernel')


class Kernel(enum.Enum):
    """Which implementation runs the batch."""

    AUTO = 'auto'           #: compiled when numba imports and the features are compiled
    COMPILED = 'compiled'   #: the numba kernel (an error without numba)
    NUMPY = 'numpy'         #: the numpy formulation (always available)

    @classmethod
    def parse(cls, value) -> 'Kernel':
        """Parse a kernel name (None: :data:`KERNEL_ENV`, default auto), ConfigError if bad."""
        if value is None:
            value = os.environ.get(KERNEL_ENV) or 'auto'
        return parse_choice(cls, value, 'kernel')


_state = {}
_lock = threading.Lock()
_launch_lock = threading.Lock()


def _writable(path: Path) -> bool:
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / f'.probe-{os.getpid()}'
        probe.write_text('')
        probe.unlink()
        return True
    except OSError:
        return False


def _source_key() -> str:
    digest = hashlib.sha256()
    for name in SOURCES:
        spec = importlib.util.find_spec(name)
        if spec is not None and spec.origin and os.path.isfile(spec.origin):
            digest.update(Path(spec.origin).read_bytes())
    return digest.hexdigest()[:12]


def cache_directory() -> Optional[str]:
    """
    Return the directory of the on-disk cache of the compiled kernel, or None (no cache).

    ``NUMBA_CACHE_DIR`` when set (numba uses it as it is), else the first writable of the user
    cache directory and the temporary directory, under ``auv_smc_ros/numba/<sources hash>``.
    """
    if 'cache_dir' in _state:
        return _state['cache_dir']
    chosen = os.environ.get('NUMBA_CACHE_DIR') or None
    if chosen is None:
        home = os.path.join(os.path.expanduser('~'), '.cache')
        base = os.environ.get('XDG_CACHE_HOME') or home
        key = _source_key()
        for root in (Path(base) / 'auv_smc_ros' / 'numba',
                     Path(tempfile.gettempdir()) / f'auv_smc_ros-numba-{os.getuid()}'):
            if _writable(root / key):
                chosen = str(root / key)
                break
    _state['cache_dir'] = chosen
    return chosen


def numba_module():
    """Return the numba module (its cache directory set), or None when it does not import."""
    if 'numba' not in _state:
        imported_before = 'numba' in sys.modules
        directory = cache_directory()
        if directory is not None and not os.environ.get('NUMBA_CACHE_DIR'):
            os.environ['NUMBA_CACHE_DIR'] = directory
        try:
            import numba
        except ImportError:
            numba = None
        if numba is not None and imported_before and \
                os.path.abspath(numba.config.CACHE_DIR or '') != os.path.abspath(directory or ''):
            # numba read its settings before the directory was chosen: its own locators could
            # write next to the sources, so compile without the on-disk cache.
            _state['cache_dir'] = None
        _state['numba'] = numba
    return _state['numba']


def available() -> bool:
    """Tell whether numba imports (the compiled kernel can run)."""
    return numba_module() is not None


def _compile(module: types.ModuleType, registry: dict) -> dict:
    numba = numba_module()
    namespace = dict(vars(module))
    for name, value in vars(module).items():
        if inspect.isfunction(value) and value in registry:
            namespace[name] = registry[value]
    parallel = getattr(module, 'PARALLEL', ())
    if parallel:
        namespace['prange'] = numba.prange
    cache = cache_directory() is not None
    for name in module.COMPILED:
        original = getattr(module, name)
        code = types.FunctionType(original.__code__, namespace, original.__name__,
                                  original.__defaults__, original.__closure__)
        code.__qualname__ = original.__qualname__
        code.__module__ = original.__module__
        inline = 'always' if name in getattr(module, 'INLINE', ()) else 'never'
        jitted = numba.njit(cache=cache, nogil=True, parallel=name in parallel,
                            inline=inline)(code)
        namespace[name] = jitted
        registry[original] = jitted
    return namespace


def compiled_namespace(module_name: str) -> dict:
    """
    Return the compiled globals of one of :data:`SOURCES` (compiled lazily, once a process).

    ``ConfigError`` when numba is not installed.
    """
    if numba_module() is None:
        raise ConfigError('kernel compiled needs numba (pip install numba, or the package '
                          'extra auv_smc_ros[compiled]); kernel auto or numpy runs without it')
    spaces = _state.setdefault('spaces', {})
    with _lock:
        if module_name not in spaces:
            _compile_sources(module_name, spaces)
    return spaces[module_name]


def _compile_sources(module_name: str, spaces: dict) -> None:
    if module_name not in spaces:
        registry = _state.setdefault('registry', {})
        for name in SOURCES[:SOURCES.index(module_name) + 1]:
            if name not in spaces:
                spaces[name] = _compile(sys.modules.get(name) or importlib.import_module(name),
                                        registry)


def launch(kernel, *args) -> None:
    """
    Call a compiled parallel ``kernel``; serialised when numba's threading layer is workqueue.

    numba's workqueue layer (the one left when neither TBB nor OpenMP loads) must not be
    entered by two threads at once (a Dask worker with several threads runs tasks in
    parallel); OpenMP and TBB may. The first call, before the layer is known, is serialised too.
    """
    numba = numba_module()
    layer = _state.get('layer')
    if layer is None or layer == 'workqueue':
        with _launch_lock:
            kernel(*args)
            if layer is None:
                _state['layer'] = numba.threading_layer()
        return
    kernel(*args)


def set_threads(count: Optional[int]) -> None:
    """Set the number of threads of the compiled kernel's ``prange`` (None: numba's default)."""
    numba = numba_module()
    if numba is None:
        return
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS if count is None
                          else max(1, min(int(count), numba.config.NUMBA_NUM_THREADS)))
