"""Where episodes run: a backend of worker processes and a run loop that loses nothing.

- :mod:`~hybrid_env.execution.backend`: the :class:`Backend` protocol (submit tasks, collect them
  as they finish, cancel) and :class:`Outcome`;
- :mod:`~hybrid_env.execution.pool`: :class:`ProcessPoolBackend`, the local backend (the
  default): fresh worker processes that ignore SIGINT/SIGTERM and die with their parent
  whatever ends it (SIGKILL included);
- :mod:`~hybrid_env.execution.ray_backend`: :class:`RayBackend`, tasks on a Ray cluster (or a
  local Ray instance), retried when their worker, actor or node dies; its worker slots
  (:mod:`~hybrid_env.execution.ray_actor`: long-lived actors that fork a worker process per
  task) and the connection (:mod:`~hybrid_env.execution.ray_cluster`);
- :mod:`~hybrid_env.execution.factory`: ``--backend pool|ray`` and ``--address`` of every
  command, :class:`BackendSpec` and :func:`make_backend`;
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
    BackendSpecError,
    ClusterUnreachableError,
    ExecutionError,
    JournalError,
    RayMissingError,
    RunInterruptedError,
    TaskArgumentError,
    TaskFunctionError,
    TaskResultError,
    WorkerDiedError,
)
from hybrid_env.execution.factory import (
    BACKENDS,
    DEFAULT_BACKEND,
    BackendSpec,
    add_backend_arguments,
    backend_spec,
    make_backend,
)
from hybrid_env.execution.journal import append_json_line, read_json_lines
from hybrid_env.execution.pool import ProcessPoolBackend
from hybrid_env.execution.ray_backend import RayBackend
from hybrid_env.execution.run import STOP_GRACE_S, RunReport, interrupted, run_tasks
from hybrid_env.execution.signals import StopSignals

__all__ = [
    "BACKENDS",
    "DEFAULT_BACKEND",
    "STOP_GRACE_S",
    "Backend",
    "BackendSpec",
    "BackendSpecError",
    "ClusterUnreachableError",
    "ExecutionError",
    "JournalError",
    "Outcome",
    "ProcessPoolBackend",
    "RayBackend",
    "RayMissingError",
    "RunInterruptedError",
    "RunReport",
    "StopSignals",
    "TaskArgumentError",
    "TaskFunctionError",
    "TaskResultError",
    "WorkerDiedError",
    "add_backend_arguments",
    "append_json_line",
    "backend_spec",
    "interrupted",
    "make_backend",
    "read_json_lines",
    "run_tasks",
]
