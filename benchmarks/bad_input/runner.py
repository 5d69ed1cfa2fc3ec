"""One bad-input case: its row, how it is run in this process, and whether it was refused right.

A command case runs ``main(argv)`` of the command's module through
:func:`skills.cli.run_main` with stdout and stderr captured; argparse's ``SystemExit`` gives the
exit status, and any other exception that escapes is a traceback. An env case calls
``gymnasium.make(env_id, **kwargs)`` and records the error class and message it raises.
"""

from __future__ import annotations

import contextlib
import importlib
import io
import re
import traceback
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import gymnasium

from skills.cli import run_main

ENV_PREFIX = "hybrid_env/"
"""How an env id starts: a case whose target starts so is an env case."""


@dataclass(frozen=True)
class Case:
    """One row of the table.

    Attributes:
        target: the command's module (``scripts.train``) or an env id.
        args: the command's arguments, or the env's keyword arguments; ``{name}`` in a string
            stands for a scratch file (:func:`benchmarks.bad_input.files.scratch_files`).
        expected: the exit status, or for an env the error class name.
        message: a regular expression the error line (``error: ...``), or the env error's
            message, must match (searched).
        kind: what is wrong with the input: ``malformed``, ``missing``, ``corrupt``,
            ``truncated``, ``out of range``, ``unwritable``, ``conflicting``, ``unknown``.
    """

    target: str
    args: tuple[str, ...] | Mapping[str, Any]
    expected: int | str
    message: str
    kind: str

    @property
    def is_env(self) -> bool:
        """Whether this is an env case."""
        return self.target.startswith(ENV_PREFIX)


@dataclass(frozen=True)
class Outcome:
    """What a case did.

    Attributes:
        status: the exit status, or for an env the error class name (``"accepted"`` if none).
        stderr, stdout: what the command printed (an env's error message as ``stderr``).
        traceback: the traceback of an exception that escaped ``main``, else ``""``.
    """

    status: int | str
    stderr: str
    stdout: str
    traceback: str = ""


def fill(value: Any, files: Mapping[str, str]) -> Any:
    """``value`` with every ``{name}`` of its strings replaced by the scratch path ``name``."""
    if isinstance(value, str):
        return value.format_map(files)
    if isinstance(value, list | tuple):
        return type(value)(fill(item, files) for item in value)
    return value


def run_case(case: Case, files: Mapping[str, str]) -> Outcome:
    """Run ``case`` in this process with the scratch files ``files``."""
    if case.is_env:
        kwargs = {name: fill(value, files) for name, value in dict(case.args).items()}
        try:
            env = gymnasium.make(case.target, **kwargs)
        except Exception as exc:  # the case is which error the env raises
            return Outcome(type(exc).__name__, str(exc), "")
        env.close()
        return Outcome("accepted", "", "")
    argv = [fill(arg, files) for arg in case.args]
    main = importlib.import_module(case.target).main
    err, out = io.StringIO(), io.StringIO()
    escaped = ""
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        try:
            status: int | str = run_main(main, argv)
        except SystemExit as stop:
            status = stop.code if isinstance(stop.code, int) else 1
        except Exception:  # a traceback is what the table must never show
            status, escaped = "traceback", traceback.format_exc()
    return Outcome(status, err.getvalue(), out.getvalue(), escaped)


def problems(case: Case, outcome: Outcome) -> list[str]:
    """How ``outcome`` fails ``case`` (empty when it was refused as the row says).

    A command must exit with the expected status and print exactly one line on stderr,
    starting ``error: `` and matching the row's expression, with no traceback; an env must
    raise the expected class with a matching message.
    """
    found: list[str] = []
    if outcome.traceback or "Traceback (most recent call last)" in outcome.stderr:
        found.append(f"traceback:\n{outcome.traceback or outcome.stderr}")
    if outcome.status != case.expected:
        found.append(f"status {outcome.status!r}, expected {case.expected!r}")
    text = outcome.stderr
    if not case.is_env:
        lines = text.splitlines()
        if len(lines) != 1 or not lines[0].startswith("error: "):
            found.append(f"stderr is not one line 'error: ...': {text!r}")
    if not re.search(case.message, text):
        found.append(f"message {text.strip()!r} does not match {case.message!r}")
    return found
