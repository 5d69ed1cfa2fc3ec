"""What an execution backend is: a place that runs tasks and reports them as they finish.

A task is a module-level function and one picklable argument. A backend queues the tasks it is
given (:meth:`Backend.submit`), starts them as its workers free up, reports each as it finishes
(:meth:`Backend.finished`) and can drop the queued ones and kill the running ones
(:meth:`Backend.cancel`). :class:`hybrid_env.execution.pool.ProcessPoolBackend` is the local
one; :class:`hybrid_env.execution.ray_backend.RayBackend` runs them on a Ray cluster.
Both report where each task ran and what it cost besides its own time (:class:`Outcome`), from
durations measured on one clock each (no clocks of two machines are compared).

Functions travel by name (:func:`function_reference`): a worker imports the function's module
and looks the function up, as ``pickle`` does, except that a function of the ``__main__``
module of a ``python -m package.module`` run is found under ``package.module``.
"""

from __future__ import annotations

import importlib
import math
import pickle
import sys
from collections.abc import Callable
from dataclasses import dataclass
from types import TracebackType
from typing import Any, Protocol, Self

from hybrid_env.execution.errors import TaskArgumentError, TaskFunctionError, TaskResultError

FunctionReference = tuple[str, str]
"""(module name, qualified name) of a module-level function."""
NODE_ID_CHARS = 8
"""Hex digits of a Ray node id that :attr:`Outcome.node` keeps."""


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
        node: where it ran: the host name (local pool) or ``"IP/node id"`` (Ray, the id's
            first :data:`NODE_ID_CHARS` hex digits); ``""`` if unknown (its worker died).
        run_s: the task's own time in its worker (s), its function's import included.
        wait_s: from :meth:`Backend.submit` to the task's start (s): its time in the queue,
            the hand-over to a worker and the worker's start (plus the few ms of the result's
            return, measured together).
        overhead_s: the backend's own cost (s): from the hand-over to a worker (the queue
            wait not counted) to the result's arrival, less ``run_s``.
    """

    task_id: int
    argument: Any
    value: Any = None
    error: BaseException | None = None
    node: str = ""
    run_s: float = math.nan
    wait_s: float = math.nan
    overhead_s: float = math.nan


class Backend(Protocol):
    """Runs tasks somewhere and reports them as they finish (see the module)."""

    workers: int
    """The most tasks that run at a time."""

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


class ClosingBackend:
    """The context-manager half of a backend: ``with`` returns it and closes it at the end."""

    def close(self) -> None:
        """Cancel everything and release the workers (each backend defines it)."""
        raise NotImplementedError

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()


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


def dumps_message(message: Any) -> bytes:
    """``message`` pickled by value, for a worker (plain pickle: nothing shared with it).

    Raises:
        TaskArgumentError: a message that cannot be pickled.
    """
    try:
        return pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
    except Exception as exc:
        raise TaskArgumentError(f"a task argument that cannot be sent to a worker: {exc}") from exc


def resolve(reference: FunctionReference) -> Callable[..., Any]:
    """The function a :func:`function_reference` names (imports its module)."""
    module_name, qualname = reference
    value: Any = importlib.import_module(module_name)
    for part in qualname.split("."):
        value = getattr(value, part)
    return value


def reply_outcome(
    task_id: int,
    payload: bytes,
    argument: Any,
    node: str,
    times: tuple[float, float, float],
) -> Outcome:
    """The outcome of a worker's pickled reply (:func:`hybrid_env.execution.worker.run_message`).

    Args:
        task_id: the task's id.
        payload: the reply ``(task_id, ok, value or exception, run_s)``.
        argument: the task's argument.
        node: where it ran (see :attr:`Outcome.node`).
        times: ``(submitted, dispatched, received)``: this process's monotonic clock (s) at the
            submit, at the hand-over to a worker and at the reply's arrival.

    Returns:
        The outcome with its value or exception, or a
        :class:`~hybrid_env.execution.errors.TaskResultError` if the reply cannot be unpickled
        here (its timings then unknown).
    """
    submitted, dispatched, received = times
    try:
        _, ok, value, run_s = pickle.loads(payload)
    except Exception as exc:
        error = TaskResultError(f"task {task_id}: {exc}")
        return Outcome(task_id, argument, error=error, node=node)
    timing = {
        "node": node,
        "run_s": run_s,
        "wait_s": max(received - submitted - run_s, 0.0),
        "overhead_s": max(received - dispatched - run_s, 0.0),
    }
    if not ok:
        return Outcome(task_id, argument, error=value, **timing)
    return Outcome(task_id, argument, value=value, **timing)
