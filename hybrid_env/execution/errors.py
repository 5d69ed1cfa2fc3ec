"""The exceptions of the execution layer, under :class:`hybrid_env.errors.HybridEnvError`."""

from __future__ import annotations

from hybrid_env.errors import HybridEnvError
from skills.cli import CommandError


class ExecutionError(HybridEnvError):
    """Base class of the errors of :mod:`hybrid_env.execution`."""


class TaskFunctionError(ExecutionError, ValueError):
    """A task function a worker process cannot import by name (a lambda, a nested function or a
    function of a script run by its path)."""


class TaskArgumentError(ExecutionError, ValueError):
    """A task's argument (or a worker initializer's) that cannot be pickled for a worker."""


class WorkerDiedError(ExecutionError, RuntimeError):
    """A worker process that ended while it ran a task (a crash, or killed from outside)."""


class TaskResultError(ExecutionError, RuntimeError):
    """A task's result (or its exception) that could not be sent from its worker process."""


class JournalError(ExecutionError, ValueError):
    """A journal line that is not a JSON record; the message names the file and the line."""


class RunInterruptedError(ExecutionError, CommandError):
    """A run stopped by SIGINT or SIGTERM after saving what it had finished.

    :func:`skills.cli.run_main` prints the message (what was kept and the command that resumes
    the run) as ``error: ...`` and exits with :attr:`exit_status`: 128 + the signal number
    (130 for SIGINT, 143 for SIGTERM), the status a shell gives a command a signal stopped.

    Args:
        signum: the signal that stopped the run.
        message: what was kept and how to resume.
    """

    def __init__(self, signum: int, message: str) -> None:
        super().__init__(message)
        self.signum = signum
        self.exit_status = 128 + signum


class BackendSpecError(ExecutionError, ValueError):
    """An unknown backend, or a cluster address that is not ``HOST:PORT``."""


class RayMissingError(ExecutionError, ImportError):
    """The Ray backend was asked for where the ``ray`` package is not installed."""


class ClusterUnreachableError(ExecutionError, ConnectionError):
    """A Ray cluster that cannot be reached at its address (checked before any work starts), or
    a process already connected to another cluster; the message names the address and why."""
