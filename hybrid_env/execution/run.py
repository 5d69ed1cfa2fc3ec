"""The run loop: tasks through a backend, each outcome handled as it finishes, stopped cleanly.

:func:`run_tasks` submits every task, hands each outcome to ``on_outcome`` as soon as its task
finishes (the caller journals it there, flushed), and watches a :class:`StopSignals`. On the
first stop signal (SIGINT or SIGTERM) no queued task starts any more; the running ones have
``grace_s`` (:data:`STOP_GRACE_S`) to finish, and are handed over as they do; then, or at a
second signal, the rest are killed (SIGKILL, with the results they had already sent handed
over first). The bound, from the first signal to the return: ``grace_s`` (10 s) +
:data:`POLL_PERIOD_S` (0.2 s) + the kill (SIGKILL ends a process at once; the local pool waits
:data:`~hybrid_env.execution.pool.EXIT_WAIT_S` at most per process); after a second signal,
only the last two. The caller then writes what it has and raises
:class:`~hybrid_env.execution.errors.RunInterruptedError` (:func:`interrupted`).
"""

from __future__ import annotations

import shlex
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

from hybrid_env.execution.backend import Backend, Outcome
from hybrid_env.execution.errors import RunInterruptedError
from hybrid_env.execution.signals import StopSignals

STOP_GRACE_S = 10.0
"""How long (s) the running tasks may take to finish after the first stop signal before they
are killed."""
POLL_PERIOD_S = 0.2
"""How often (s) the run loop looks at the stop signals while it waits for results."""


def _stderr(text: str) -> None:
    """Print ``text`` on stderr."""
    print(text, file=sys.stderr, flush=True)


@dataclass
class RunReport:
    """What :func:`run_tasks` did.

    Attributes:
        submitted: tasks submitted.
        finished: tasks whose outcome was handed to ``on_outcome``.
        dropped: ids of the tasks that never started (a stop signal came first).
        cancelled: ids of the tasks killed while they ran.
        signum: the stop signal that ended the run early, or None.
    """

    submitted: int
    finished: int = 0
    dropped: list[int] = field(default_factory=list)
    cancelled: list[int] = field(default_factory=list)
    signum: int | None = None


def run_tasks(
    backend: Backend,
    function: Callable[[Any], Any],
    arguments: Iterable[Any],
    on_outcome: Callable[[Outcome], None],
    stop: StopSignals,
    *,
    grace_s: float = STOP_GRACE_S,
    notify: Callable[[str], None] = _stderr,
) -> RunReport:
    """Run ``function`` on every argument through ``backend`` until done or stopped.

    Args:
        backend: where the tasks run (the caller opens and closes it).
        function: a module-level function of one argument.
        arguments: one task per argument.
        on_outcome: called in this thread with each outcome as its task finishes.
        stop: the stop signals watched (entered by the caller).
        grace_s: how long (s) running tasks may still finish after the first stop signal.
        notify: prints what a stop does (default: stderr).

    Returns:
        What ran, what was dropped or cancelled, and the stop signal if one ended the run.
    """
    report = RunReport(submitted=0)
    for argument in arguments:
        backend.submit(function, argument)
        report.submitted += 1
    deadline: float | None = None
    while backend.busy:
        if stop.received and deadline is None:
            report.signum = stop.signum
            report.dropped = backend.cancel(running=False)
            deadline = time.monotonic() + grace_s
            if backend.running:
                notify(
                    f"{stop.name}: stopping: no new episode starts ({len(report.dropped)} left "
                    f"out); waiting up to {grace_s:.0f} s for the {backend.running} running to "
                    f"finish ({stop.name} again cancels them now)"
                )
        if deadline is not None and (len(stop.received) > 1 or time.monotonic() >= deadline):
            _hand_over(backend.finished(0.0), on_outcome, report)  # results already sent
            if backend.running:
                notify(f"{stop.name}: cancelling the {backend.running} running episodes")
            report.cancelled = backend.cancel(running=True)
            break
        _hand_over(backend.finished(POLL_PERIOD_S), on_outcome, report)
    return report


def _hand_over(
    outcomes: list[Outcome], on_outcome: Callable[[Outcome], None], report: RunReport
) -> None:
    """Hand ``outcomes`` to ``on_outcome`` one by one, counting them in ``report``."""
    for outcome in outcomes:
        on_outcome(outcome)
        report.finished += 1


def interrupted(stop: StopSignals, kept: str, command: Sequence[str]) -> RunInterruptedError:
    """The error that ends a run stopped by ``stop``'s first signal.

    Args:
        stop: the stop signals (one has arrived).
        kept: what was saved, e.g. ``"3 of 8 episodes journaled in OUT.episodes.jsonl"``.
        command: the command line that resumes the run (empty: unknown).

    Returns:
        A :class:`RunInterruptedError` whose message is ``interrupted by SIGINT: <kept>;
        resume with: <command>``, exit status 128 + the signal number.
    """
    resume = shlex.join(command) if command else "the same call"
    signum = stop.signum
    assert signum is not None
    return RunInterruptedError(signum, f"interrupted by {stop.name}: {kept}; resume with: {resume}")
