"""
The package's domain errors: one root, one exit status each.

Every error that the package raises on purpose derives from :class:`AuvSmcError`, whose
``exit_status`` is what a command or a node executable returns for it (the one place that maps
errors to exit statuses and to the line ``COMMAND: error: ...`` is
:mod:`auv_smc_ros.commands`). Anything else that escapes is a bug: the commands report it as
such (with a traceback under ``--debug``).

======================  ===========================================================  ======
class                   meaning                                                      status
======================  ===========================================================  ======
``AuvSmcError``         root                                                              1
``InputError``          a user's input is unusable: a value, an option, a file            2
``ConfigError``         a parameter, scenario or file value is invalid (``ValueError``)   2
``RunError``            a run could not complete (a stall, a failed recording)            1
======================  ===========================================================  ======

The MCAP layer (:mod:`auv_smc_ros.bag.errors`), the run data and plots, the re-run, the
harness and the campaign subclass these.
"""

import enum
import sys
from typing import TextIO, Type, TypeVar

EnumT = TypeVar('EnumT', bound=enum.Enum)


class AuvSmcError(Exception):
    """Root of every error the package raises on purpose."""

    #: Exit status of a command or executable that stops on this error.
    exit_status = 1


class InputError(AuvSmcError):
    """An input (option, file, message, value) cannot be used; the message names it."""

    exit_status = 2


class ConfigError(InputError, ValueError):
    """
    A parameter, scenario or file value is invalid.

    The message names the field and the offending value (and the file when there is one).
    """


class ScenarioNotFoundError(ConfigError, FileNotFoundError):
    """A scenario name or path does not resolve to a file."""


class RunError(AuvSmcError):
    """A run started but could not complete (a stalled loop, a failed recording)."""

    exit_status = 1


def one_line(error: BaseException) -> str:
    """Return the first non-empty line of an error's message (its class name if it has none)."""
    lines = [line.strip() for line in str(error).splitlines() if line.strip()]
    return lines[0] if lines else type(error).__name__


def report(prog: str, error: AuvSmcError, stream: TextIO = None) -> int:
    """
    Print ``PROG: error: MESSAGE`` (one line) for a domain error; return its exit status.

    An error with ``details`` (a sequence of lines, such as the way-points of a refused
    mission) prints one more ``PROG: error:`` line for each.

    The one formatter of domain errors, used by every command and node executable.
    """
    stream = sys.stderr if stream is None else stream
    print(f'{prog}: error: {one_line(error)}', file=stream)
    for line in getattr(error, 'details', ()):
        print(f'{prog}: error: {line}', file=stream)   # e.g. one per refused way-point
    return int(error.exit_status)


def warn(prog: str, lines, stream: TextIO = None) -> None:
    """Print ``PROG: warning: LINE`` for each line (warnings that do not stop a command)."""
    stream = sys.stderr if stream is None else stream
    for line in lines:
        print(f'{prog}: warning: {line}', file=stream)


def parse_choice(choices: Type[EnumT], value, where: str) -> EnumT:
    """
    Return the member of the Enum ``choices`` whose value is ``value``.

    A member is returned as it is; a name is matched without case or surrounding blanks.
    Anything else raises ConfigError ``WHERE must be one of [...], got VALUE``: the one parser
    of the package's modes (each Enum's ``parse`` names its field).
    """
    if isinstance(value, choices):
        return value
    try:
        return choices(str(value).strip().lower())
    except ValueError:
        raise ConfigError(f'{where} must be one of {[m.value for m in choices]}, '
                          f'got {value!r}') from None


__all__ = ['AuvSmcError', 'ConfigError', 'InputError', 'one_line', 'parse_choice', 'report',
           'RunError', 'ScenarioNotFoundError', 'warn']
