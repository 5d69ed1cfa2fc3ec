"""The cluster backend: tasks as Ray tasks, on a Ray cluster or on a local Ray instance.

:class:`RayBackend` implements the :class:`~hybrid_env.execution.backend.Backend` protocol as
:class:`~hybrid_env.execution.pool.ProcessPoolBackend` does (ids from 0, functions by name,
arguments and replies pickled by value, a task's exception its outcome):

- where: ``address`` (``HOST:PORT``, the head that ``ray start --head`` started), else the
  environment's ``RAY_ADDRESS``, else a local Ray instance started for the backend. An address
  is first probed with a TCP connection within :data:`CONNECT_TIMEOUT_S`, so that a cluster
  that cannot be reached is refused at once, before any task is queued
  (:class:`~hybrid_env.execution.errors.ClusterUnreachableError`, naming the address and the
  reason): ``ray.init`` itself keeps retrying a dead address for minutes. A process already
  connected to Ray (by its own ``ray.init``) is used as it is, runtime environment included,
  and stays connected at :meth:`RayBackend.close`.
- the tasks wait here and at most ``workers`` are handed to Ray at a time, one CPU each
  (None: the cluster's CPUs); each runs in a fresh Ray worker process by default
  (``tasks_per_process``, Ray's ``max_calls``), which runs :func:`run_task`: it calls the
  initializer once per process, then :func:`~hybrid_env.execution.worker.run_message`. The
  backend connects with the driver's ``sys.path`` as the workers' ``PYTHONPATH`` (the job's
  runtime environment), so the workers need the project at the driver's paths: the same
  checkout and virtual environment on every node.
- faults: a task whose worker process or node dies while it runs is run again by Ray
  (:data:`MAX_RETRIES` times; its outcome is reported once, from the run that finished); only
  then is it a :class:`~hybrid_env.execution.errors.WorkerDiedError`. A task that raises is not
  run again.
- cancel: the waiting tasks are dropped here; the running ones are killed
  (``ray.cancel(force=True)``) and waited for (up to :data:`EXIT_WAIT_S`).
- stop signals: Ray's processes run in a session of their own, so a Ctrl-C reaches the driver
  only, and :func:`~hybrid_env.execution.run.run_tasks` decides what stops.

``ray`` is imported when a backend is built (:class:`~hybrid_env.execution.errors.RayMissingError`
where it is not installed: ``pip install 'hybrid-assembly[ray]'``).
"""

from __future__ import annotations

import os
import pickle
import re
import socket
import sys
import time
import uuid
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from types import ModuleType
from typing import Any

from hybrid_env.execution.backend import (
    NODE_ID_CHARS,
    ClosingBackend,
    Outcome,
    dumps_message,
    function_reference,
    reply_outcome,
    resolve,
)
from hybrid_env.execution.errors import (
    BackendSpecError,
    ClusterUnreachableError,
    ExecutionError,
    RayMissingError,
    WorkerDiedError,
)
from hybrid_env.execution.worker import run_message

CONNECT_TIMEOUT_S = 3.0
"""How long (s) the TCP probe of a cluster address may take before it is refused."""
MAX_RETRIES = 3
"""How often Ray runs a task again whose worker process or node died while it ran."""
EXIT_WAIT_S = 10.0
"""How long (s) :meth:`RayBackend.cancel` waits for the killed tasks to end."""
ADDRESS_VARIABLE = "RAY_ADDRESS"
"""The environment variable that names the cluster when no address is given."""
INSTALL_HINT = "pip install 'hybrid-assembly[ray]'"
"""What installs the Ray backend's package."""

ANSI_ESCAPE = re.compile(r"\x1b\[[0-9;]*m")
"""The colour codes in Ray's error messages."""

_SETUP: dict[str, Any] = {}
"""Per Ray worker process: the key of the setup its initializer ran for."""


def run_task(setup: bytes, message: bytes) -> tuple[str, bytes]:
    """Run one task in a Ray worker process (see the module).

    Args:
        setup: pickled ``(key, initializer reference or None, initargs)``; the initializer runs
            once per process and key.
        message: pickled ``(task_id, function reference, argument)``.

    Returns:
        ``"IP/node id"`` of this node and the pickled reply of
        :func:`~hybrid_env.execution.worker.run_message`.
    """
    import ray

    key, initializer, initargs = pickle.loads(setup)
    if initializer is not None and _SETUP.get("key") != key:
        resolve(initializer)(*initargs)
    _SETUP["key"] = key
    node_id = ray.get_runtime_context().get_node_id()[:NODE_ID_CHARS]
    return f"{ray.util.get_node_ip_address()}/{node_id}", run_message(*pickle.loads(message))


def cluster_address(address: str | None) -> str | None:
    """The cluster to connect to: ``address``, else ``RAY_ADDRESS``, else None (a local Ray).

    Raises:
        BackendSpecError: an address that is not ``HOST:PORT`` (naming where it came from).
    """
    from skills.arguments import host_port

    source = "address"
    if address is None:
        address, source = os.environ.get(ADDRESS_VARIABLE) or None, ADDRESS_VARIABLE
    if address is None:
        return None
    try:
        host, port = host_port()(address)
    except ValueError as exc:  # argparse.ArgumentTypeError
        raise BackendSpecError(f"Ray cluster {source}: {exc}") from exc
    return f"{host}:{port}"


def probe(address: str, timeout: float = CONNECT_TIMEOUT_S) -> None:
    """Check that something listens at ``address`` (``HOST:PORT``) within ``timeout`` s.

    Raises:
        ClusterUnreachableError: no connection (refused, no route, unknown host, timed out).
    """
    host, _, port = address.rpartition(":")
    try:
        with socket.create_connection((host, int(port)), timeout=timeout):
            return
    except OSError as exc:
        reason = f"timed out after {timeout:g} s" if isinstance(exc, TimeoutError) else exc
        raise ClusterUnreachableError(
            f"cannot reach the Ray cluster at {address}: {reason}; start its head with "
            f"`ray start --head` there, or give another --address (or {ADDRESS_VARIABLE})"
        ) from exc


def _import_ray() -> ModuleType:
    """The ``ray`` module, or :class:`RayMissingError`."""
    try:
        import ray
    except ImportError as exc:
        raise RayMissingError(
            f"the Ray backend needs the ray package ({exc}); install it with {INSTALL_HINT}"
        ) from exc
    return ray


@dataclass
class _Task:
    """A task of the backend: its argument, pickled message and times (monotonic s)."""

    task_id: int
    argument: Any
    message: bytes
    submitted: float
    dispatched: float = 0.0


class RayBackend(ClosingBackend):
    """Runs tasks as Ray tasks (see the module); a context manager.

    Args:
        workers: the most tasks handed to Ray at a time; None: the cluster's CPUs.
        address: the cluster's ``HOST:PORT``; None: ``RAY_ADDRESS``, else a local instance.
        tasks_per_process: tasks a Ray worker process runs before it is replaced; None: no
            limit.
        initializer: a module-level function each worker process calls once with ``initargs``.
        initargs: its (picklable) arguments.
        max_retries: how often a task whose worker or node died is run again.

    Raises:
        ExecutionError: fewer than one worker or task per process, or negative retries.
        BackendSpecError: an address that is not ``HOST:PORT``.
        ClusterUnreachableError: a cluster that cannot be reached, or this process is already
            connected to another one.
        RayMissingError: ``ray`` is not installed.
        TaskFunctionError, TaskArgumentError: an initializer or arguments that cannot travel.
    """

    def __init__(
        self,
        workers: int | None = None,
        *,
        address: str | None = None,
        tasks_per_process: int | None = 1,
        initializer: Callable[..., Any] | None = None,
        initargs: tuple[Any, ...] = (),
        max_retries: int = MAX_RETRIES,
    ) -> None:
        if (workers is not None and workers < 1) or (
            tasks_per_process is not None and tasks_per_process < 1
        ):
            raise ExecutionError(
                f"a Ray backend needs at least one worker and one task per process, got "
                f"workers={workers}, tasks_per_process={tasks_per_process}"
            )
        if max_retries < 0:
            raise ExecutionError(f"max_retries must be >= 0, got {max_retries}")
        reference = None if initializer is None else function_reference(initializer)
        setup = dumps_message((uuid.uuid4().hex, reference, initargs))
        self._ray = _import_ray()
        self.address = cluster_address(address)
        if self.address is not None:
            probe(self.address)
        self._owned = self._connect(workers)
        cpus = int(self._ray.cluster_resources().get("CPU", 1))
        self.workers = workers if workers is not None else max(cpus, 1)
        self.max_retries = max_retries
        self._remote = self._ray.remote(
            num_cpus=1,
            max_calls=tasks_per_process or 0,
            max_retries=max_retries,
            retry_exceptions=False,
        )(run_task)
        self._setup = self._ray.put(setup)
        self._queue: deque[_Task] = deque()
        self._running: dict[Any, _Task] = {}
        """The tasks handed to Ray, by their result's object reference."""
        self._next_id = 0

    def _connect(self, workers: int | None) -> bool:
        """Connect to the cluster (or start a local instance); whether this backend did (and
        shuts Ray down at :meth:`close`)."""
        ray = self._ray
        if ray.is_initialized():
            connected = ray.get_runtime_context().gcs_address
            if self.address is not None and connected != self.address:
                raise ClusterUnreachableError(
                    f"this process is already connected to the Ray cluster at {connected}, "
                    f"not {self.address}"
                )
            return False
        path = os.pathsep.join(entry for entry in sys.path if os.path.isdir(entry))
        job = {"env_vars": {"PYTHONPATH": path}}
        if self.address is None:
            ray.init(address="local", num_cpus=workers, include_dashboard=False, runtime_env=job)
            return True
        try:
            ray.init(address=self.address, runtime_env=job)
        except (ConnectionError, RuntimeError, ValueError) as exc:  # not a Ray head there
            raise ClusterUnreachableError(
                f"cannot connect to the Ray cluster at {self.address}: {exc}"
            ) from exc
        return True

    @property
    def busy(self) -> int:
        """Tasks waiting here or handed to Ray."""
        return len(self._queue) + self.running

    @property
    def running(self) -> int:
        """Tasks handed to Ray (started, or starting: at most ``workers``)."""
        return len(self._running)

    def submit(self, function: Callable[[Any], Any], argument: Any) -> int:
        """Queue ``function(argument)``; returns the task's id.

        Raises:
            TaskFunctionError: a function a worker cannot import by name.
            TaskArgumentError: an argument that cannot be pickled.
        """
        task_id = self._next_id
        message = dumps_message((task_id, function_reference(function), argument))
        self._next_id += 1
        self._queue.append(_Task(task_id, argument, message, time.monotonic()))
        self._dispatch()
        return task_id

    def finished(self, timeout: float | None) -> list[Outcome]:
        """The tasks that finished, waiting up to ``timeout`` s (None: until one does)."""
        if not self._running:
            return []
        pending = list(self._running)
        ready, _ = self._ray.wait(pending, num_returns=1, timeout=timeout)
        if ready:
            ready, _ = self._ray.wait(pending, num_returns=len(pending), timeout=0)
        outcomes = [self._collect(reference) for reference in ready]
        self._dispatch()
        return outcomes

    def cancel(self, *, running: bool) -> list[int]:
        """Drop the waiting tasks, and kill the running ones if ``running``; returns the ids of
        the tasks that will not finish, once the killed ones have ended (or after
        :data:`EXIT_WAIT_S`)."""
        dropped = [task.task_id for task in self._queue]
        self._queue.clear()
        if running and self._running:
            references = list(self._running)
            for reference in references:
                self._ray.cancel(reference, force=True)
            self._ray.wait(references, num_returns=len(references), timeout=EXIT_WAIT_S)
            dropped += [self._running.pop(reference).task_id for reference in references]
        return dropped

    def close(self) -> None:
        """Kill the running tasks; disconnect from Ray (and stop a local instance) if this
        backend connected."""
        self.cancel(running=True)
        if self._owned:
            self._ray.shutdown()
            self._owned = False

    def _dispatch(self) -> None:
        """Hand waiting tasks to Ray up to ``workers`` at a time."""
        while self._queue and len(self._running) < self.workers:
            task = self._queue.popleft()
            task.dispatched = time.monotonic()
            reference = self._remote.remote(self._setup, task.message)
            self._running[reference] = task

    def _collect(self, reference: Any) -> Outcome:
        """The outcome of the finished Ray task ``reference``."""
        task = self._running.pop(reference)
        try:
            node, payload = self._ray.get(reference)
        except self._ray.exceptions.RayError as exc:
            message = " ".join(ANSI_ESCAPE.sub("", str(exc)).split())
            error = WorkerDiedError(
                f"task {task.task_id} did not finish on Ray (tried {self.max_retries + 1} "
                f"times): {type(exc).__name__}: {message}"
            )
            return Outcome(task.task_id, task.argument, error=error)
        times = (task.submitted, task.dispatched, time.monotonic())
        return reply_outcome(task.task_id, payload, task.argument, node, times)
