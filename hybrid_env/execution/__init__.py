"""Where episodes run: a backend of worker processes and a run loop that loses nothing.

- :mod:`~hybrid_env.execution.backend`: the :class:`Backend` protocol (submit tasks, collect them
  as they finish, cancel) and :class:`Outcome`;
- :mod:`~hybrid_env.execution.pool`: :class:`ProcessPoolBackend`, the local backend (the
  default): fresh worker processes that ignore SIGINT/SIGTERM and die with their parent
  whatever ends it (SIGKILL included);
- :mod:`~hybrid_env.execution.worker`: the worker side;
- :mod:`~hybrid_env.execution.run`: :func:`run_tasks`, which hands each outcome over as it
  finishes and stops cleanly on SIGINT/SIGTERM (:class:`StopSignals`): nothing new starts, the
  running tasks get :data:`STOP_GRACE_S` to finish, then they are killed;
- :mod:`~hybrid_env.execution.journal`: JSON-lines journals, one record appended and synced per
  finished episode; a garbage line is an error naming the file and line, a torn last line is
  dropped with a warning;
- :mod:`~hybrid_env.execution.signals` and :mod:`~hybrid_env.execution.errors`.
"""

from hybrid_env.execution.backend import Backend, Outcome
from hybrid_env.execution.errors import (
    ExecutionError,
    JournalError,
    RunInterruptedError,
    TaskArgumentError,
    TaskFunctionError,
    TaskResultError,
    WorkerDiedError,
)
from hybrid_env.execution.journal import append_json_line, read_json_lines
from hybrid_env.execution.pool import ProcessPoolBackend
from hybrid_env.execution.run import STOP_GRACE_S, RunReport, interrupted, run_tasks
from hybrid_env.execution.signals import StopSignals

__all__ = [
    "STOP_GRACE_S",
    "Backend",
    "ExecutionError",
    "JournalError",
    "Outcome",
    "ProcessPoolBackend",
    "RunInterruptedError",
    "RunReport",
    "StopSignals",
    "TaskArgumentError",
    "TaskFunctionError",
    "TaskResultError",
    "WorkerDiedError",
    "append_json_line",
    "interrupted",
    "read_json_lines",
    "run_tasks",
]
