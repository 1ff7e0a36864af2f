"""Command line: ``feeddrive {run, presets, reproduce, video, modes, program, sweep, design,
view}``.
Parses and dispatches only: :mod:`.parser` builds the arguments, :mod:`.commands` calls the rooms.

Errors are printed as one line (``feeddrive: error: ...``) with no traceback. Exit status
(docs/reliability.md): 0 success, 2 usage or input error (including a run beyond the budget
and an unusable ``--out``), 1 a run that failed (diverged, broke a bound, could not be
written), 130 interrupted (SIGINT or SIGTERM). ``--debug`` adds the traceback and keeps the
status.
"""

from __future__ import annotations

import sys
import traceback
from collections.abc import Sequence

from feeddrive_mj.cli.commands import COMMANDS
from feeddrive_mj.cli.parser import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_INTERRUPTED, build_parser

__all__ = ["COMMANDS", "EXIT_BAD_INPUT", "EXIT_FAILED", "EXIT_INTERRUPTED", "build_parser", "main"]


def exit_status(exc: BaseException) -> int:
    """The exit status for an exception that ended a command (module docstring)."""
    from feeddrive_mj.runs import interrupts

    if isinstance(exc, KeyboardInterrupt) or interrupts.pending() is not None:
        return EXIT_INTERRUPTED
    return EXIT_BAD_INPUT if isinstance(exc, ValueError) else EXIT_FAILED


def error_line(exc: BaseException) -> str:
    """The one line printed for an exception: its message, or plain words for an OSError."""
    from feeddrive_mj.checks import os_error_line

    if isinstance(exc, OSError) and exc.errno is not None:
        return os_error_line(exc)
    return " ".join(str(exc).split()) or type(exc).__name__


def _forget_unhandled_interrupt() -> None:
    """Keep the exit status 130 under ``python -m``: CPython marks a KeyboardInterrupt that
    escaped an ``exec`` of a string (SciPy runs such code while it loads) as unhandled and then
    ends the process by SIGINT, although it was handled here; evaluating a string clears it."""
    exec("None")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``feeddrive`` console script."""
    from feeddrive_mj.runs import interrupts

    debug = False
    with interrupts.handling():  # SIGINT and SIGTERM: KeyboardInterrupt, never lost
        try:
            args = build_parser().parse_args(argv)
            debug = args.debug
            status = COMMANDS[args.command](args)
            interrupts.raise_if_pending()
            return status
        except SystemExit:
            raise
        except BaseException as exc:  # one line, no traceback (unless --debug)
            status = exit_status(exc)
            if debug:
                traceback.print_exception(exc)
            if status == EXIT_INTERRUPTED:
                print("feeddrive: interrupted", file=sys.stderr)
                _forget_unhandled_interrupt()
            else:
                print(f"feeddrive: error: {error_line(exc)}", file=sys.stderr)
            return status
