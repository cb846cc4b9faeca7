"""What every executable of the package shares: argument handling and the spin loop."""

import argparse
import os
import signal
import sys
import textwrap
import threading
import time
import traceback
from typing import Callable, Dict, List, Optional, Sequence

from auv_smc_ros.core.errors import ConfigError, InputError, one_line
from auv_smc_ros.core.resources import load_yaml
from auv_smc_ros.nodes import entry_points
from auv_smc_ros.nodes.conversions import odometry_fields, time_to_ns
from auv_smc_ros.nodes.environment import dds_defaults
from auv_smc_ros.nodes.sixdof_conversions import sixdof_odometry_fields
import rclpy
from rclpy.exceptions import (InvalidParameterTypeException,
                              InvalidParameterValueException)
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args


class ThrottledLog:
    """
    Log at most one message per key every ``period_s`` seconds (steady clock).

    The next message of a key after a quiet period says how many were suppressed. Each
    severity is logged from a call site of its own: rclpy ties a severity to the calling line
    and raises ``ValueError('Logger severity cannot be changed between calls.')`` when one line
    logs two severities (a warning and, later, an error would kill the node).
    """

    def __init__(self, logger, period_s: float = 1.0) -> None:
        self._logger = logger
        self._period_s = float(period_s)
        self._last: Dict[str, float] = {}
        self._suppressed: Dict[str, int] = {}

    def _due(self, key: str, text: str) -> Optional[str]:
        """Return the text to log now (with the suppressed count), or None to suppress it."""
        now = time.monotonic()
        last = self._last.get(key)
        if last is not None and now - last < self._period_s:
            self._suppressed[key] = self._suppressed.get(key, 0) + 1
            return None
        self._last[key] = now
        count = self._suppressed.pop(key, 0)
        return text if not count else f'{text} ({count} more like it suppressed)'

    def info(self, key: str, text: str) -> bool:
        """Log an info message unless one of the same key went out less than a period ago."""
        text = self._due(key, text)
        if text is not None:
            self._logger.info(text)
        return text is not None

    def warning(self, key: str, text: str) -> bool:
        """Log a warning unless one of the same key went out less than a period ago."""
        text = self._due(key, text)
        if text is not None:
            self._logger.warning(text)
        return text is not None

    def error(self, key: str, text: str) -> bool:
        """Log an error unless one of the same key went out less than a period ago."""
        text = self._due(key, text)
        if text is not None:
            self._logger.error(text)
        return text is not None


#: Exit status of a node whose callback raised (a bug), as sysexits.h's EX_SOFTWARE.
EXIT_BUG = 70
#: Environment variable that makes a node executable print the traceback of a bug.
DEBUG_VARIABLE = 'AUV_SMC_ROS_DEBUG'


class StartupError(InputError):
    """A user mistake on the command line or in a parameter file (reported as one line)."""


def params_files(argv: List[str]) -> List[str]:
    """Return the files of every ``--params-file FILE`` in ``argv``."""
    return [argv[i + 1] for i, arg in enumerate(argv[:-1]) if arg == '--params-file']


def _parameter_blocks(data, path: str, where: str = '') -> int:
    """
    Count the ``ros__parameters`` blocks of a parameter file's mapping; refuse a node without.

    rcl's layout is ``NODE: {ros__parameters: {...}}``, with namespaces as outer mappings
    (``/ns: {NODE: {ros__parameters: ...}}``) and ``/**`` for every node.
    """
    if not isinstance(data, dict) or not data:
        what = where or 'the file'
        raise StartupError(f'--params-file {path}: {what} must be a mapping of node names to '
                           f'{{ros__parameters: {{...}}}}, got {data!r}'[:300])
    if 'ros__parameters' in data:
        if not isinstance(data['ros__parameters'], (dict, type(None))):
            raise StartupError(f'--params-file {path}: {where}.ros__parameters must be a '
                               f'mapping of parameter names to values, got '
                               f'{data["ros__parameters"]!r}'[:300])
        return 1
    count = 0
    for key, value in data.items():
        name = f'{where}.{key}' if where else str(key)
        if not isinstance(value, dict):
            owner = where or str(key)
            raise StartupError(f'--params-file {path}: no ros__parameters for {owner!r} (the '
                               f'layout is NODE_NAME: {{ros__parameters: {{NAME: VALUE}}}}; '
                               f'found {key}: {value!r})'[:300])
        count += _parameter_blocks(value, path, name)
    return count


def check_params_files(argv: List[str]) -> None:
    """
    Raise :class:`StartupError` naming the file when a ``--params-file`` cannot be used.

    rcl parses the files itself (at ``rclpy.init``); this check gives a readable reason
    first: a missing or unreadable file (or a FIFO, a directory), one larger than
    :data:`~auv_smc_ros.core.resources.MAX_CONFIG_BYTES` or expanding beyond the alias limit,
    YAML that does not parse (with line and column), and a file without ``ros__parameters``
    (rcl would take it as empty and the node would run on its defaults).
    """
    for path in params_files(argv):
        try:
            data = load_yaml(path, what='parameter file')
        except ConfigError as err:
            text = str(err)
            text = text[len(path) + 2:] if text.startswith(f'{path}: ') else text
            raise StartupError(f'--params-file {path}: {text}') from None
        _parameter_blocks(data, path)


def _one_line_rcl_error(err: Exception) -> str:
    """Return the first sentence of an rcl error, without its source locations."""
    text = str(err).replace('\n', ' ')
    return text.split(', at /')[0]


def parameters_help(specs: Sequence) -> str:
    """
    Format declared parameters for ``--help``: name, default, range, description (with unit).

    Parameters
    ----------
    specs : sequence of auv_smc_ros.nodes.params.ParamSpec
        The node's declared parameters.

    """
    lines = ['parameters (default, [range], description; set with --ros-args -p NAME:=VALUE or '
             '--params-file FILE):']
    for spec in specs:
        bounds = f' [{spec.low:g}, {spec.high:g}]' if spec.low is not None \
            and spec.high is not None else ''
        read_only = ' (read-only: set at start-up)' if spec.read_only else ''
        note = f' ({spec.default_note})' if spec.default_note else ''
        lines.append(f'  {spec.name} = {spec.default!r}{note}{bounds}{read_only}')
        lines.extend(textwrap.wrap(spec.description, width=95, initial_indent='      ',
                                   subsequent_indent='      '))
    lines.append('  qos_overrides.<topic>.<publisher|subscription>.<policy> = ... (read-only: '
                 'set at start-up)')
    lines.append('      QoS of each endpoint (history, depth, reliability, durability)')
    return '\n'.join(lines)


def parse_help(name: str, description: str, args: Optional[List[str]],
               specs: Sequence = ()) -> List[str]:
    """
    Handle ``--help`` before rclpy starts; return the arguments for rclpy.

    Only ROS arguments (``--ros-args ...``) are accepted besides ``--help``, which lists the
    node's parameters (``specs``) with their defaults, ranges and units.
    """
    argv = list(sys.argv if args is None else args)
    epilog = ('ROS arguments: --ros-args -p NAME:=VALUE --params-file FILE -r OLD:=NEW '
              '(parameters: ros2 param list / describe on the running node).')
    if specs:
        epilog = parameters_help(specs) + '\n\n' + epilog
    parser = argparse.ArgumentParser(
        prog=f'ros2 run auv_smc_ros {name}', description=description, epilog=epilog,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    # First: rcl reads the parameter files while it parses the arguments (a FIFO would block).
    check_params_files(argv)
    try:
        remaining = remove_ros_args(args=argv)
    except rclpy_implementation.RCLError as err:
        raise StartupError(f'invalid ROS arguments: {_one_line_rcl_error(err)}') from None
    parser.parse_args(remaining[1:])
    return argv


#: Longest wait of the spin loop [s]: how soon a stop signal is seen when nothing happens.
SPIN_PERIOD_S = 0.1


class StopSignals:
    """
    SIGINT and SIGTERM as a request to stop, seen by the spin loop between two callbacks.

    rclpy's own handlers (``rclpy.init``'s default) shut the context down from another thread
    as the signal comes, so a callback running at that moment finds its publisher's context
    invalid (``RCLError: Failed to publish: publisher's context is invalid``) and the node
    ends with an error. Here the handler only sets :attr:`requested`; the loop of
    :func:`run_node` finishes the callback in progress, leaves, destroys the node and shuts
    rclpy down. A second signal raises KeyboardInterrupt (a callback that hangs can still be
    interrupted). Installed only in the main thread (Python's rule); elsewhere inert. A signal
    that came while an entry point imported the node's modules
    (:func:`~auv_smc_ros.nodes.entry_points.pending`) is a request already made.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.requested: Optional[int] = entry_points.pending()
        self._previous: Dict[int, object] = {}
        if threading.current_thread() is threading.main_thread():
            for number in self.SIGNALS:
                self._previous[number] = signal.signal(number, self._handle)

    def _handle(self, number: int, frame) -> None:
        if self.requested is not None:
            raise KeyboardInterrupt
        self.requested = number

    def restore(self) -> None:
        """Put the previous handlers back."""
        for number, handler in self._previous.items():
            signal.signal(number, signal.SIG_DFL if handler is None else handler)
        self._previous = {}


def _spin(node: Node, stop: StopSignals) -> None:
    """Spin ``node`` until a stop signal or an external shutdown of the context."""
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    try:
        while stop.requested is None and node.context.ok():
            executor.spin_once(timeout_sec=SPIN_PERIOD_S)
    finally:
        executor.shutdown(timeout_sec=0.0)


def run_node(name: str, description: str, make_node: Callable[[], Node],
             args: Optional[List[str]] = None, specs: Sequence = ()) -> int:
    """
    Spin one node in the demo_nodes_py style; return the exit status.

    User mistakes (an invalid parameter value or type, a malformed parameter file, bad ROS
    arguments) print one line ``NAME: error: ...`` naming the parameter or file and return 2.
    SIGINT and SIGTERM at any moment stop the node cleanly (exit 0, :class:`StopSignals`).
    """
    argv = list(sys.argv if args is None else args)
    files = params_files(argv)
    sources = f' (parameters from --params-file {", ".join(files)} and -p)' if files else ''
    stop = StopSignals()
    try:
        if stop.requested is not None:
            return 0    # stopped before the node started (entry_points.py)
        return _run(name, description, make_node, argv, specs, sources, stop)
    except KeyboardInterrupt:
        return 0   # a second signal, or one before the handlers were installed
    finally:
        stop.restore()


def _run(name: str, description: str, make_node: Callable[[], Node], argv: List[str],
         specs: Sequence, sources: str, stop: StopSignals) -> int:
    """Start rclpy and the node, spin it until a stop; return the exit status."""
    try:
        argv = parse_help(name, description, argv, specs)
        dds_defaults()
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    except StartupError as err:
        print(f'{name}: error: {err}', file=sys.stderr)
        return 2
    except rclpy_implementation.RCLError as err:
        print(f'{name}: error: {_one_line_rcl_error(err)}', file=sys.stderr)
        return 2
    node = None
    try:
        try:
            node = make_node()
        except (ValueError, InvalidParameterTypeException,
                InvalidParameterValueException) as err:
            # Invalid parameters at start-up: one clear line, no traceback.
            print(f'{name}: error: {err}{sources}', file=sys.stderr)
            return 2
        except (KeyboardInterrupt, ExternalShutdownException):
            return 0   # Ctrl-C (or a shutdown) while the node was still starting up
        try:
            _spin(node, stop)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        except Exception as err:  # noqa: B902 - an exception out of a callback is a bug
            if not node.context.ok():
                return 0   # the context went down under a callback: a shutdown, not a bug
            if os.environ.get(DEBUG_VARIABLE):
                traceback.print_exc()
            print(f'{name}: error: internal error (a bug) in a callback: '
                  f'{type(err).__name__}: {one_line(err)}'
                  + ('' if os.environ.get(DEBUG_VARIABLE) else
                     f'; set {DEBUG_VARIABLE}=1 for the traceback'), file=sys.stderr)
            return EXIT_BUG
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


def check_odometry(node, gate, msg, max_stamp_jump: float, sixdof: bool = False):
    """
    Pass an ``odom`` message through an :class:`~auv_smc_ros.core.validation.OdometryGate`.

    Returns ``(stamp_ns, rejection)``; a re-synchronisation of the stamps is logged on ``node``.
    ``sixdof``: the 6-DOF plant's fields too (z, w, p, q).
    """
    stamp_ns = time_to_ns(msg.header.stamp)
    fields, quaternion = (sixdof_odometry_fields if sixdof else odometry_fields)(msg)
    gate.max_stamp_jump_s = max_stamp_jump
    rejection = gate.check(fields, quaternion, stamp_ns)
    if gate.resynchronised:
        node.get_logger().warning(f'odometry stamps re-synchronised at {stamp_ns * 1e-9!r} s')
    return stamp_ns, rejection


def on_clock_jump_back(node, callback: Callable[[float], None]):
    """
    Call ``callback(delta_s)`` when the node clock jumps backwards (rclpy time-jump callback).

    A backwards jump is a ``/clock`` source that restarted (a simulator restarted, a bag
    looped) or ROS time switched on or off; ``delta_s`` is the jump [s] (negative, or 0.0
    for a switch of time source). Returns the handle, which must be kept alive.
    """
    from rclpy.clock import ClockChange, JumpThreshold
    from rclpy.duration import Duration

    def post_jump(jump) -> None:
        delta_ns = jump.delta.nanoseconds
        if jump.clock_change in (ClockChange.ROS_TIME_ACTIVATED,
                                 ClockChange.ROS_TIME_DEACTIVATED):
            callback(0.0)
        elif delta_ns < 0:
            callback(delta_ns * 1e-9)

    threshold = JumpThreshold(min_forward=None, min_backward=Duration(nanoseconds=-1),
                              on_clock_change=True)
    return node.get_clock().create_jump_callback(threshold, post_callback=post_jump)
