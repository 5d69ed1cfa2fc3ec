"""What an execution backend is: a place that runs tasks and reports them as they finish.

A task is a module-level function and one picklable argument. A backend queues the tasks it is
given (:meth:`Backend.submit`), starts them as its workers free up, reports each as it finishes
(:meth:`Backend.finished`) and can drop the queued ones and kill the running ones
(:meth:`Backend.cancel`). :class:`hybrid_env.execution.pool.ProcessPoolBackend` is the local
one; a cluster backend (Ray) implements the same protocol.

Functions travel by name (:func:`function_reference`): a worker imports the function's module
and looks the function up, as ``pickle`` does, except that a function of the ``__main__``
module of a ``python -m package.module`` run is found under ``package.module``.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable
from dataclasses import dataclass
from types import TracebackType
from typing import Any, Protocol

from hybrid_env.execution.errors import TaskFunctionError

FunctionReference = tuple[str, str]
"""(module name, qualified name) of a module-level function."""


@dataclass(frozen=True)
class Outcome:
    """A finished task: its value, or the exception it raised (or its worker's death).

    Attributes:
        task_id: the id :meth:`Backend.submit` returned.
        argument: the task's argument.
        value: what the function returned (None if it raised).
        error: the exception it raised (the worker's traceback in its notes), a
            :class:`~hybrid_env.execution.errors.WorkerDiedError` or a
            :class:`~hybrid_env.execution.errors.TaskResultError`; None if it returned.
    """

    task_id: int
    argument: Any
    value: Any = None
    error: BaseException | None = None


class Backend(Protocol):
    """Runs tasks somewhere and reports them as they finish (see the module)."""

    @property
    def busy(self) -> int:
        """Tasks queued or running."""
        ...

    @property
    def running(self) -> int:
        """Tasks running."""
        ...

    def submit(self, function: Callable[[Any], Any], argument: Any) -> int:
        """Queue ``function(argument)``; returns the task's id (ids count up from 0)."""
        ...

    def finished(self, timeout: float | None) -> list[Outcome]:
        """The tasks that finished, waiting up to ``timeout`` s (None: until one does) for one;
        ``[]`` at the timeout or when nothing is queued or running."""
        ...

    def cancel(self, *, running: bool) -> list[int]:
        """Drop the queued tasks, and kill the running ones too if ``running``; returns the ids
        of the tasks that will not finish. Returns when the killed tasks' workers are gone."""
        ...

    def close(self) -> None:
        """Cancel everything and release the workers (no process is left behind)."""
        ...

    def __enter__(self) -> Backend: ...

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        traceback: TracebackType | None,
    ) -> None: ...


def function_reference(function: Callable[..., Any]) -> FunctionReference:
    """How a worker process finds ``function``: (module name, qualified name).

    Raises:
        TaskFunctionError: a lambda, a nested function, or a function of a ``__main__`` module
            that was run by its path (no importable name).
    """
    module = getattr(function, "__module__", None)
    qualname = getattr(function, "__qualname__", "")
    if module is None or "<" in qualname:
        raise TaskFunctionError(
            f"{function!r} is not a module-level function; a worker process imports its task "
            f"function by name"
        )
    if module == "__main__":
        spec = getattr(sys.modules["__main__"], "__spec__", None)
        if spec is None:
            raise TaskFunctionError(
                f"{qualname} is defined in a script run by its path; run it as python -m "
                f"package.module so that worker processes can import it"
            )
        module = spec.name
    return module, qualname


def resolve(reference: FunctionReference) -> Callable[..., Any]:
    """The function a :func:`function_reference` names (imports its module)."""
    module_name, qualname = reference
    value: Any = importlib.import_module(module_name)
    for part in qualname.split("."):
        value = getattr(value, part)
    return value
