"""The cluster backend: tasks on Ray actors, on a Ray cluster or on a local Ray instance.

:class:`RayBackend` implements the :class:`~hybrid_env.execution.backend.Backend` protocol as
:class:`~hybrid_env.execution.pool.ProcessPoolBackend` does (ids from 0, functions by name,
arguments and replies pickled by value, a task's exception its outcome):

- where: ``address``, else ``RAY_ADDRESS``, else a local Ray instance started for the backend;
  an address that cannot be reached is refused before any task is queued (see
  :mod:`~hybrid_env.execution.ray_cluster`). A process already connected to Ray (by its own
  ``ray.init``) is used as it is, runtime environment included, and stays connected at
  :meth:`RayBackend.close`.
- the tasks wait here and at most ``workers`` run at a time, each in a worker slot: a
  long-lived Ray actor (:class:`~hybrid_env.execution.ray_actor.TaskActor`, one CPU each,
  spread over the nodes by Ray) that imports the task function's and the initializer's modules
  once and runs each task in a worker process forked from itself (a fresh one per
  ``tasks_per_process`` tasks; the initializer runs once per forked process). A task is handed
  to an actor once it has started, so the actors' start (a Ray worker process and those
  imports, once per slot) is part of the first tasks' wait, not of any task's overhead; the
  hand-over happens in :meth:`RayBackend.submit` and :meth:`RayBackend.finished`, so a driver
  waits in ``finished`` (as :func:`~hybrid_env.execution.run.run_tasks` does). The
  backend connects with the driver's ``sys.path`` as the workers' ``PYTHONPATH`` (the job's
  runtime environment), so the workers need the project at the driver's paths: the same
  checkout and virtual environment on every node.
- faults: a task whose forked worker dies, or whose actor or node dies, while it runs is
  queued again first, for the next free actor (:data:`MAX_RETRIES` times; its outcome is
  reported once, from the run that finished); only then is it a
  :class:`~hybrid_env.execution.errors.WorkerDiedError`. A task that raises is not run again.
  A dead actor is replaced while the cluster's live nodes have a CPU for it (its node alive,
  or another one); an actor that dies before it has started is not.
- cancel: the waiting tasks are dropped here; the running ones' forked workers are killed
  (SIGKILL) and waited for (up to :data:`EXIT_WAIT_S`); the actors stay for the next tasks.
  :meth:`RayBackend.close` also ends the forked workers and kills the actors.
- stop signals: Ray's processes run in a session of their own, so a Ctrl-C reaches the driver
  only, and :func:`~hybrid_env.execution.run.run_tasks` decides what stops.

``ray`` is imported when a backend is built (:class:`~hybrid_env.execution.errors.RayMissingError`
where it is not installed: ``pip install 'hybrid-assembly[ray]'``).
"""

from __future__ import annotations

import re
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from hybrid_env.execution.backend import (
    ClosingBackend,
    FunctionReference,
    Outcome,
    dumps_message,
    function_reference,
    reply_outcome,
)
from hybrid_env.execution.errors import ExecutionError, WorkerDiedError
from hybrid_env.execution.ray_actor import CONCURRENCY, TaskActor
from hybrid_env.execution.ray_cluster import cluster_address, connect, import_ray, probe

MAX_RETRIES = 3
"""How often a task is run again whose worker process, actor or node died while it ran."""
EXIT_WAIT_S = 10.0
"""How long (s) :meth:`RayBackend.cancel` waits for the killed tasks to end."""
ANSI_ESCAPE = re.compile(r"\x1b\[[0-9;]*m")
"""The colour codes in Ray's error messages."""


@dataclass
class _Task:
    """A task of the backend: its argument, function, pickled message, times (monotonic s) and
    the runs whose worker died."""

    task_id: int
    argument: Any
    function: FunctionReference
    message: bytes
    submitted: float
    dispatched: float = 0.0
    deaths: int = 0


@dataclass
class _Slot:
    """A worker slot: its actor, its node once started (None: starting) and its task."""

    actor: Any
    node: str | None = None
    task: _Task | None = None


class RayBackend(ClosingBackend):
    """Runs tasks on Ray actors (see the module); a context manager.

    Args:
        workers: the most tasks running at a time (actors); None: the cluster's CPUs.
        address: the cluster's ``HOST:PORT``; None: ``RAY_ADDRESS``, else a local instance.
        tasks_per_process: tasks a forked worker process runs before it is replaced; None: no
            limit.
        initializer: a module-level function each worker process calls once with ``initargs``.
        initargs: its (picklable) arguments.
        max_retries: how often a task whose worker, actor or node died is run again.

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
        self._setup = dumps_message((reference, initargs))
        self._ray = import_ray()
        self.address = cluster_address(address)
        if self.address is not None:
            probe(self.address)
        self._owned = connect(self._ray, self.address, workers)
        cpus = int(self._ray.cluster_resources().get("CPU", 1))
        self.workers = workers if workers is not None else max(cpus, 1)
        self.max_retries = max_retries
        self.tasks_per_process = tasks_per_process
        self._capacity = self.workers
        """The most actors: ``workers``, fewer once the live nodes' CPUs are fewer."""
        self._actor_class = self._ray.remote(
            num_cpus=1,
            max_concurrency=CONCURRENCY,
            max_restarts=0,
            max_task_retries=0,
            scheduling_strategy="SPREAD",
        )(TaskActor)
        self._slots: list[_Slot] = []
        self._starting: dict[Any, _Slot] = {}
        """The actors not started yet, by the object reference of their node's name."""
        self._running: dict[Any, _Slot] = {}
        """The slots running a task, by the object reference of its result."""
        self._queue: deque[_Task] = deque()
        self._next_id = 0

    @property
    def busy(self) -> int:
        """Tasks waiting here or running on an actor."""
        return len(self._queue) + self.running

    @property
    def running(self) -> int:
        """Tasks running on an actor (at most ``workers``)."""
        return len(self._running)

    def submit(self, function: Callable[[Any], Any], argument: Any) -> int:
        """Queue ``function(argument)``; returns the task's id.

        Raises:
            TaskFunctionError: a function a worker cannot import by name.
            TaskArgumentError: an argument that cannot be pickled.
        """
        task_id = self._next_id
        reference = function_reference(function)
        message = dumps_message((task_id, reference, argument))
        self._next_id += 1
        self._queue.append(_Task(task_id, argument, reference, message, time.monotonic()))
        self._dispatch()
        return task_id

    def finished(self, timeout: float | None) -> list[Outcome]:
        """The tasks that finished, waiting up to ``timeout`` s (None: until one does)."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            pending = [*self._running, *self._starting]
            if not pending:
                return []
            left = None if deadline is None else max(deadline - time.monotonic(), 0.0)
            ready, _ = self._ray.wait(pending, num_returns=1, timeout=left)
            if not ready:
                return []
            ready, _ = self._ray.wait(pending, num_returns=len(pending), timeout=0)
            finished = [outcome for reference in ready for outcome in self._settle(reference)]
            self._dispatch()
            if finished or (deadline is not None and time.monotonic() >= deadline):
                return finished

    def cancel(self, *, running: bool) -> list[int]:
        """Drop the waiting tasks, and kill the running ones' worker processes if ``running``;
        returns the ids of the tasks that will not finish, once the killed processes have
        ended (or after :data:`EXIT_WAIT_S`)."""
        dropped = [task.task_id for task in self._queue]
        self._queue.clear()
        if running and self._running:
            references = list(self._running)
            kills = [self._running[reference].actor.kill.remote() for reference in references]
            waited = kills + references
            self._ray.wait(waited, num_returns=len(waited), timeout=EXIT_WAIT_S)
            ended, _ = self._ray.wait(references, num_returns=len(references), timeout=0)
            for reference in references:
                slot = self._running.pop(reference)
                assert slot.task is not None
                dropped.append(slot.task.task_id)
                slot.task = None
                if reference not in ended:  # its actor is not free again
                    self._lose(slot)
        return dropped

    def close(self) -> None:
        """Kill the running tasks, end the forked workers and the actors; disconnect from Ray
        (and stop a local instance) if this backend connected."""
        self.cancel(running=True)
        stops = [slot.actor.stop.remote() for slot in self._slots if slot.node is not None]
        if stops:
            self._ray.wait(stops, num_returns=len(stops), timeout=EXIT_WAIT_S)
        for slot in list(self._slots):
            self._lose(slot)
        self._starting.clear()
        if self._owned:
            self._ray.shutdown()
            self._owned = False

    def _dispatch(self) -> None:
        """Hand waiting tasks to the started idle actors, and start actors (up to ``workers``,
        no more than the tasks) for the rest."""
        idle = [slot for slot in self._slots if slot.node is not None and slot.task is None]
        while self._queue and idle:
            slot, task = idle.pop(), self._queue.popleft()
            task.dispatched = time.monotonic()
            slot.task = task
            self._running[slot.actor.run.remote(task.message)] = slot
        while self._queue and len(self._slots) < min(self._capacity, self.busy):
            actor = self._actor_class.remote(
                self._setup, self.tasks_per_process, self._queue[0].function
            )
            slot = _Slot(actor)
            self._slots.append(slot)
            self._starting[actor.node.remote()] = slot

    def _settle(self, reference: Any) -> list[Outcome]:
        """The outcomes the ready reference ``reference`` brings: a task's (none where it is
        queued again), or, where an actor failed to start and none is left, the waiting
        tasks' (:class:`WorkerDiedError`)."""
        if reference in self._starting:
            slot = self._starting.pop(reference)
            try:
                slot.node = self._ray.get(reference)
            except self._ray.exceptions.RayError as exc:  # not replaced: it would fail again
                self._capacity = max(self._capacity - 1, 0)
                self._lose(slot)
                if not self._slots:
                    return self._fail_queue(f"no Ray actor could start: {_describe(exc)}")
            return []
        slot = self._running.pop(reference)
        task = slot.task
        assert task is not None
        slot.task = None
        try:
            ok, reply = self._ray.get(reference)
        except self._ray.exceptions.RayError as exc:
            self._lose(slot)
            self._replace()
            return self._died(task, f"its actor on {slot.node} died: {_describe(exc)}")
        if not ok:
            return self._died(task, f"{reply} on {slot.node}")
        times = (task.submitted, task.dispatched, time.monotonic())
        return [reply_outcome(task.task_id, reply, task.argument, slot.node or "", times)]

    def _died(self, task: _Task, how: str) -> list[Outcome]:
        """A run of ``task`` whose worker died (``how``): queued again first (no outcome), or
        its :class:`WorkerDiedError` outcome once it has died :attr:`max_retries` + 1 times."""
        task.deaths += 1
        if task.deaths <= self.max_retries:
            self._queue.appendleft(task)
            return []
        error = WorkerDiedError(
            f"task {task.task_id} did not finish on Ray (tried {task.deaths} times): {how}"
        )
        return [Outcome(task.task_id, task.argument, error=error)]

    def _lose(self, slot: _Slot) -> None:
        """Forget ``slot`` and kill its actor (a dead one, or one that is not needed)."""
        self._slots.remove(slot)
        self._ray.kill(slot.actor, no_restart=True)

    def _replace(self) -> None:
        """After an actor's death: as many actors as the live nodes have CPUs (at most
        ``workers``); :meth:`_dispatch` starts the missing one."""
        live = [node for node in self._ray.nodes() if node.get("Alive")]
        cpus = sum(int(node.get("Resources", {}).get("CPU", 0)) for node in live)
        self._capacity = max(min(self.workers, cpus), 1)

    def _fail_queue(self, why: str) -> list[Outcome]:
        """The waiting tasks as :class:`WorkerDiedError` outcomes (nothing can run them)."""
        errors = [(task, WorkerDiedError(f"task {task.task_id}: {why}")) for task in self._queue]
        self._queue.clear()
        return [Outcome(task.task_id, task.argument, error=error) for task, error in errors]


def _describe(error: BaseException) -> str:
    """``"Kind: message"`` of a Ray error on one line, without its colour codes."""
    return f"{type(error).__name__}: {' '.join(ANSI_ESCAPE.sub('', str(error)).split())}"
