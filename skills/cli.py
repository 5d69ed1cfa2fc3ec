"""The command-line conventions shared by every script and benchmark.

- :func:`make_parser`: an ``argparse`` parser whose ``prog`` is ``python -m <module>``, whose
  description is the module docstring in full, whose help shows each option's default, and
  which reports a rejected argument as one line ``error: argument --NAME: ...`` (exit status
  2; the validators of :mod:`skills.arguments` say what was given and what is accepted);
- :func:`run_main`: runs a ``main(argv)`` and turns a :class:`CommandError` or an input error of
  the libraries into one line ``error: ...`` on stderr and an exit status, without a traceback;
- :func:`write_output`: writes a command's result atomically, and where that fails after the
  work, into a fallback file in the temporary folder, so that the result is never lost;
- the exit statuses :data:`EXIT_OK`, :data:`EXIT_FAILED` and :data:`EXIT_USAGE`.

Generic: nothing here knows a robot or a simulator. The libraries' base error classes are named,
not imported (:data:`LIBRARY_ERRORS`), so that this lowest layer imports nothing above it.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NoReturn

from skills.errors import SkillsError
from skills.fileio import atomic_write_text

EXIT_OK = 0
"""Exit status of a command that did what it was asked."""
EXIT_FAILED = 1
"""Exit status of a command that ran and failed (a failed plan, recording, fit or episode)."""
EXIT_USAGE = 2
"""Exit status of a usage or input error: a bad flag, name, value or file (argparse's too)."""
LIBRARY_ERRORS: tuple[tuple[str, str], ...] = (
    ("skills.errors", "SkillsError"),
    ("hybrid_env.errors", "HybridEnvError"),
    ("optimisation.errors", "OptimisationError"),
)
"""(module, class) of the base error of each library: an input error, reported with
:data:`EXIT_USAGE`. Looked up among the imported modules only (an error of a library that was
never imported cannot be raised)."""

Main = Callable[[list[str] | None], Any]
"""A command's entry point: takes the arguments (None: ``sys.argv[1:]``), returns an exit
status (an int) or anything else (a report: :data:`EXIT_OK`)."""


class CommandError(SkillsError):
    """A command that cannot run as given: a rejected argument, name, value or file.

    The message says what was wrong and what is accepted; :func:`run_main` prints it and exits
    with :attr:`exit_status`.
    """

    exit_status: int = EXIT_USAGE
    """The exit status :func:`run_main` returns for this error."""


class CommandFailedError(CommandError):
    """A command that failed while it ran: a rejected file or name met on the way, a failed plan,
    recording, fit or execution. Exit status :data:`EXIT_FAILED`."""

    exit_status: int = EXIT_FAILED


class HelpFormatter(argparse.RawDescriptionHelpFormatter, argparse.ArgumentDefaultsHelpFormatter):
    """Keeps the description's line breaks and appends ``(default: ...)`` to each option's help,
    except where the default is None (the help then says what the option falls back to) and for
    flags off by default."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        if action.default is None or (action.nargs == 0 and action.default is False):
            return action.help
        return super()._get_help_string(action)


class CommandParser(argparse.ArgumentParser):
    """An argument parser that reports a usage error as one line on stderr:
    ``error: <message> (see python -m <module> --help)``, exit status :data:`EXIT_USAGE`."""

    def error(self, message: str) -> NoReturn:
        """Print ``message`` as one line and exit with :data:`EXIT_USAGE`."""
        self.exit(EXIT_USAGE, f"error: {message} (see {self.prog} --help)\n")


def make_parser(prog_module: str, doc: str | None) -> argparse.ArgumentParser:
    """The argument parser of the command run as ``python -m prog_module``.

    Args:
        prog_module: the command's module, e.g. ``"scripts.move_to"``.
        doc: the module docstring, shown in full as the description of ``--help``.

    Returns:
        A :class:`CommandParser` with ``prog="python -m <prog_module>"`` and the
        :class:`HelpFormatter`.
    """
    return CommandParser(
        prog=f"python -m {prog_module}", description=doc, formatter_class=HelpFormatter
    )


def library_errors() -> tuple[type[Exception], ...]:
    """The base error classes of :data:`LIBRARY_ERRORS` whose modules are imported."""
    found: list[type[Exception]] = []
    for module_name, class_name in LIBRARY_ERRORS:
        module = sys.modules.get(module_name)
        if module is not None:
            found.append(getattr(module, class_name))
    return tuple(found)


def run_main(
    main: Main,
    argv: list[str] | None = None,
    *,
    failures: Sequence[type[Exception]] = (),
) -> int:
    """Run ``main(argv)`` and return the command's exit status.

    A :class:`CommandError` prints ``error: <message>`` on stderr and returns its
    :attr:`~CommandError.exit_status`; one of ``failures`` does the same with
    :data:`EXIT_FAILED`, and then any other error of a library (:func:`library_errors`) with
    :data:`EXIT_USAGE`. Any other exception propagates with its traceback, and so does
    argparse's ``SystemExit``.

    Args:
        main: the command's entry point.
        argv: its arguments (None: ``sys.argv[1:]``).
        failures: exception classes that mean the run failed (e.g. ``OSError``), checked
            before the library errors (so a library error class given here exits with 1).

    Returns:
        ``main``'s own status if it returned an int, else :data:`EXIT_OK`; or the error's.
    """
    try:
        status = main(argv)
    except CommandError as exc:
        _report(exc)
        return exc.exit_status
    except tuple(failures) as exc:
        _report(exc)
        return EXIT_FAILED
    except library_errors() as exc:
        _report(exc)
        return EXIT_USAGE
    return status if isinstance(status, int) else EXIT_OK


def _report(error: BaseException) -> None:
    """Print ``error`` as one line ``error: <message>`` on stderr (a message of several lines,
    such as a YAML parser's, joined into one)."""
    message = " ".join(line.strip() for line in str(error).splitlines() if line.strip())
    print(f"error: {message}", file=sys.stderr)


def write_output(path: str | os.PathLike[str], text: str) -> Path:
    """Write a command's result ``text`` (UTF-8) to ``path`` atomically, never losing it.

    Should ``path`` have become unwritable while the command ran (its folder removed, made
    read-only or full), the text goes to a new file in the temporary folder instead, and the
    error says where.

    Returns:
        ``path``.

    Raises:
        CommandFailedError: ``path`` could not be written; the message names the fallback file
            that holds the result.
    """
    try:
        return atomic_write_text(path, text)
    except OSError as exc:
        target = Path(path)
        fd, name = tempfile.mkstemp(prefix=f"{target.stem}.", suffix=target.suffix)
        os.close(fd)
        fallback = atomic_write_text(name, text)
        raise CommandFailedError(
            f"cannot write {target} ({exc.strerror or exc}); the result was saved to {fallback}"
        ) from exc
