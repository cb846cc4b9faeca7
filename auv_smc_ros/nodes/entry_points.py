"""
The node executables' entry points: stop signals handled before the node's modules import.

``ros2 run auv_smc_ros NAME`` (setup.py's console scripts) and ``python -m
auv_smc_ros.nodes.entry_points NAME [ARGS]`` call :func:`run` here, which imports nothing
heavy: it installs handlers for SIGINT and SIGTERM first, then imports the node's module
(numpy, rclpy, the core: about 1 s, several on a loaded machine), then runs its ``main``. A
signal that comes while the modules import is noted, and the process exits with status 0 once
they are imported, before rclpy starts (as a node stopped later exits 0, see
:class:`~auv_smc_ros.nodes.common.StopSignals`); a second one exits at once (status 0).
Without this, SIGINT raised KeyboardInterrupt inside an import (a traceback) and SIGTERM
killed the process by its default action (status -15).

Only the interpreter's own start-up comes before the handlers (a few tens of milliseconds):
a signal then ends the process as Python does (killed by the signal, or for SIGINT once the
interpreter handles it, a KeyboardInterrupt traceback without any line of this package).
"""

import importlib
import signal
import sys
import threading
from typing import Dict, List, Optional, Tuple

#: The executables: module, and whether its ``main`` spins through ``common.run_node`` (which
#: takes over the handlers and a signal noted here; the others get the previous handlers back).
NODES: Dict[str, Tuple[str, bool]] = {
    'simulator': ('auv_smc_ros.nodes.simulator', True),
    'controller': ('auv_smc_ros.nodes.controller', True),
    'supervisor': ('auv_smc_ros.nodes.supervisor', True),
    'allocator': ('auv_smc_ros.nodes.allocator', True),
    'trial': ('auv_smc_ros.nodes.trial', True),
    'recorder': ('auv_smc_ros.nodes.recorder', False),
    'player': ('auv_smc_ros.nodes.player', False),
}
#: The lifecycle executables: function of nodes/lifecycle.py.
MANAGED = {'managed_controller': 'main_controller', 'managed_supervisor': 'main_supervisor'}
SIGNALS = (signal.SIGINT, signal.SIGTERM)

_pending: Optional[int] = None
_previous: Dict[int, object] = {}


def _note(number: int, frame) -> None:
    """Note the first stop signal; exit at once at the second."""
    global _pending
    if _pending is not None:
        raise SystemExit(0)
    _pending = number


def install() -> None:
    """Install the early handlers (main thread only; elsewhere nothing happens)."""
    if threading.current_thread() is threading.main_thread() and not _previous:
        for number in SIGNALS:
            _previous[number] = signal.signal(number, _note)


def restore() -> None:
    """Put back the handlers that were there before :func:`install`."""
    for number, handler in _previous.items():
        signal.signal(number, signal.SIG_DFL if handler is None else handler)
    _previous.clear()


def pending() -> Optional[int]:
    """Return the stop signal that came before the node started (None: none came)."""
    return _pending


def run(name: str, argv: Optional[List[str]] = None) -> int:
    """
    Import executable ``name``'s module with the handlers installed; run its ``main``.

    ``argv``: the command line, program name first (default ``sys.argv``).
    """
    install()
    if name in MANAGED:
        main = getattr(importlib.import_module('auv_smc_ros.nodes.lifecycle'), MANAGED[name])
        takes_over = True
    else:
        module, takes_over = NODES[name]
        main = importlib.import_module(module).main
    if _pending is not None:
        return 0        # stopped while the modules imported: nothing started yet
    if not takes_over:
        restore()       # (recorder, player: their main takes the arguments without argv[0])
        return main(None if argv is None else list(argv[1:]))
    return main(None if argv is None else list(argv))


def simulator() -> int:
    """Run ``ros2 run auv_smc_ros simulator``."""
    return run('simulator')


def controller() -> int:
    """Run ``ros2 run auv_smc_ros controller``."""
    return run('controller')


def supervisor() -> int:
    """Run ``ros2 run auv_smc_ros supervisor``."""
    return run('supervisor')


def managed_controller() -> int:
    """Run ``ros2 run auv_smc_ros managed_controller``."""
    return run('managed_controller')


def managed_supervisor() -> int:
    """Run ``ros2 run auv_smc_ros managed_supervisor``."""
    return run('managed_supervisor')


def allocator() -> int:
    """Run ``ros2 run auv_smc_ros allocator``."""
    return run('allocator')


def trial() -> int:
    """Run ``ros2 run auv_smc_ros trial``."""
    return run('trial')


def recorder() -> int:
    """Run ``ros2 run auv_smc_ros recorder``."""
    return run('recorder')


def player() -> int:
    """Run ``ros2 run auv_smc_ros player``."""
    return run('player')


def _main(argv) -> int:
    """``python -m auv_smc_ros.nodes.entry_points NAME [ARGS]``: as ``ros2 run`` runs NAME."""
    names = sorted(list(NODES) + list(MANAGED))
    if len(argv) < 2 or argv[1] not in names:
        print(f'usage: python -m auv_smc_ros.nodes.entry_points {{{",".join(names)}}} '
              '[ARGS]', file=sys.stderr)
        return 2
    return run(argv[1], [argv[1]] + list(argv[2:]))


if __name__ == '__main__':
    # Through the package's module (not this __main__ copy): common.StopSignals reads its note.
    from auv_smc_ros.nodes import entry_points
    sys.exit(entry_points._main(sys.argv))
