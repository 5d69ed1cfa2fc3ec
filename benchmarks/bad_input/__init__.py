"""Bad input to every command and env: each refused up front, with one line and no traceback.

The table (:data:`benchmarks.bad_input.cases.CASES`, one row per case) gives every command of
``scripts/`` and ``benchmarks/`` and the constructor arguments of both envs malformed, missing,
corrupt, truncated, out-of-range and unwritable input, and says how each must be refused: the
exit status and a regular expression that the one line on stderr (``error: ...``, naming the
argument, the value and what is accepted) must match; for an env, the error class raised by
``gymnasium.make`` and a regular expression of its message. The garbage files the cases read
(a zip that is not one, a truncated zip, an npz of junk, YAML that is not a config, ...) are
written into a scratch folder first (:mod:`benchmarks.bad_input.files`).

Every case runs in this process (:func:`benchmarks.bad_input.runner.run_case`), through the
command's ``main`` with its output captured: no case may start an episode, a training, a plan
or a recording, since every argument is checked before any work. ``tests/scripts/
test_bad_input.py`` asserts each row; this command runs the table and writes the outcomes as
JSON and as the Markdown table of ``docs/bad_input.md`` (case count, tracebacks: 0)::

    python -m benchmarks.bad_input --json OUT.json [--markdown docs/bad_input.md]

A new command (or a new argument) is covered by adding rows to the table.
"""

from benchmarks.bad_input.cli import main

__all__ = ["main"]
