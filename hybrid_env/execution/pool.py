"""The local backend: tasks in worker processes of this machine (the default backend).

:class:`ProcessPoolBackend` starts up to ``workers`` worker processes, each a fresh Python
(:data:`BOOTSTRAP`, running :func:`hybrid_env.execution.worker.serve`) with this process's
``sys.path``, started with SIGINT and SIGTERM blocked
(:func:`~hybrid_env.execution.signals.blocked_stop_signals`), talking over two pipes of its own.
A worker runs ``tasks_per_process`` tasks and is replaced (1: a fresh process per task, for
process-wide state such as OMPL's random number generator), or lives until the pool closes
(None). Workers die with this process whatever ends it (see :mod:`hybrid_env.execution.worker`);
no ``multiprocessing`` machinery (queues, semaphores, its resource tracker) is involved.

Drive a pool from one thread that outlives it: on Linux a worker is killed when the thread
that started it ends.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from typing import Any

from hybrid_env.execution.backend import (
    ClosingBackend,
    Outcome,
    dumps_message,
    function_reference,
    reply_outcome,
)
from hybrid_env.execution.errors import (
    ExecutionError,
    WorkerDiedError,
)
from hybrid_env.execution.signals import blocked_stop_signals

BOOTSTRAP = (
    "import json, sys; sys.path[:] = json.loads(sys.argv[1]); "
    "from hybrid_env.execution.worker import serve; "
    "serve(int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]))"
)
"""The ``python -c`` program of a worker; its arguments: ``sys.path`` (JSON), the task and the
result pipe's file descriptors and the parent's process id."""
EXIT_WAIT_S = 5.0
"""How long (s) a worker that was told to stop, or was killed, is waited for before SIGKILL
(or, after SIGKILL, before it is left to the kernel)."""


@dataclass
class _Worker:
    """A worker process, its pipes, its task (None: idle) and the tasks it has finished."""

    process: subprocess.Popen[bytes]
    tasks: Connection
    results: Connection
    task: int | None = None
    dispatched: float = 0.0
    """When (monotonic s) its task was handed over (before the worker's start, if new)."""
    done: int = 0


class ProcessPoolBackend(ClosingBackend):
    """Runs tasks in local worker processes (see the module); a context manager.

    Args:
        workers: the most worker processes at a time (at least 1).
        tasks_per_process: tasks a worker runs before it is replaced; None: no limit.
        initializer: a module-level function each worker calls once with ``initargs``.
        initargs: its (picklable) arguments.

    Raises:
        ExecutionError: fewer than one worker or task per process.
        TaskFunctionError: an initializer a worker cannot import by name.
        TaskArgumentError: initializer arguments that cannot be pickled.
    """

    def __init__(
        self,
        workers: int,
        *,
        tasks_per_process: int | None = 1,
        initializer: Callable[..., Any] | None = None,
        initargs: tuple[Any, ...] = (),
    ) -> None:
        if workers < 1 or (tasks_per_process is not None and tasks_per_process < 1):
            raise ExecutionError(
                f"a process pool needs at least one worker and one task per process, got "
                f"workers={workers}, tasks_per_process={tasks_per_process}"
            )
        self.workers = workers
        self.tasks_per_process = tasks_per_process
        self._setup = dumps_message(
            (None if initializer is None else function_reference(initializer), initargs)
        )
        self._queue: deque[tuple[int, bytes]] = deque()
        """Queued tasks: id and pickled message."""
        self._arguments: dict[int, Any] = {}
        self._submitted: dict[int, float] = {}
        """When (monotonic s) each queued or running task was submitted."""
        self._host = socket.gethostname()
        self._pool: list[_Worker] = []
        self._retired: list[subprocess.Popen[bytes]] = []
        self._next_id = 0

    @property
    def busy(self) -> int:
        """Tasks queued or running."""
        return len(self._queue) + self.running

    @property
    def running(self) -> int:
        """Tasks running."""
        return sum(worker.task is not None for worker in self._pool)

    @property
    def pids(self) -> list[int]:
        """The process ids of the live workers."""
        return [worker.process.pid for worker in self._pool]

    def submit(self, function: Callable[[Any], Any], argument: Any) -> int:
        """Queue ``function(argument)``; returns the task's id.

        Raises:
            TaskFunctionError: a function a worker cannot import by name.
            TaskArgumentError: an argument that cannot be pickled.
        """
        task_id = self._next_id
        payload = dumps_message((task_id, function_reference(function), argument))
        self._next_id += 1
        self._queue.append((task_id, payload))
        self._arguments[task_id] = argument
        self._submitted[task_id] = time.monotonic()
        self._dispatch()
        return task_id

    def finished(self, timeout: float | None) -> list[Outcome]:
        """The tasks that finished, waiting up to ``timeout`` s (None: until one does)."""
        self._reap()
        busy = [worker for worker in self._pool if worker.task is not None]
        if not busy:
            return []
        ready = wait([worker.results for worker in busy], timeout)
        outcomes = [self._collect(worker) for worker in busy if worker.results in ready]
        self._dispatch()
        return outcomes

    def cancel(self, *, running: bool) -> list[int]:
        """Drop the queued tasks, and kill the running ones (SIGKILL) if ``running``; returns
        the ids of the tasks that will not finish, once the killed workers have ended."""
        dropped: list[int] = [task_id for task_id, _ in self._queue]
        self._queue.clear()
        if running:
            for worker in [w for w in self._pool if w.task is not None]:
                dropped.append(worker.task)
                worker.process.kill()
                self._retire(worker)
            self._wait_retired()
        for task_id in dropped:
            self._arguments.pop(task_id, None)
            self._submitted.pop(task_id, None)
        return dropped

    def close(self) -> None:
        """Kill the running tasks, stop the idle workers and wait for every process to end."""
        self.cancel(running=True)
        for worker in list(self._pool):
            self._retire(worker)
        self._wait_retired()

    def _wait_retired(self) -> None:
        """Wait for the retired workers to end, killing those that take over
        :data:`EXIT_WAIT_S`."""
        for process in self._retired:
            try:
                process.wait(EXIT_WAIT_S)
            except subprocess.TimeoutExpired:
                process.kill()
                with contextlib.suppress(subprocess.TimeoutExpired):  # SIGKILL pending
                    process.wait(EXIT_WAIT_S)
        self._retired.clear()

    def _start(self) -> _Worker:
        """A new idle worker process."""
        task_read, task_write = os.pipe()
        result_read, result_write = os.pipe()
        command = [sys.executable, "-c", BOOTSTRAP, json.dumps(sys.path)]
        command += [str(task_read), str(result_write), str(os.getpid())]
        try:
            with blocked_stop_signals():
                process = subprocess.Popen(
                    command, stdin=subprocess.DEVNULL, pass_fds=(task_read, result_write)
                )
        except BaseException:
            for fd in (task_write, result_read):
                os.close(fd)
            raise
        finally:
            os.close(task_read)
            os.close(result_write)
        worker = _Worker(
            process, Connection(task_write, readable=False), Connection(result_read, writable=False)
        )
        self._send(worker, self._setup)
        self._pool.append(worker)
        return worker

    def _dispatch(self) -> None:
        """Hand queued tasks to idle workers, starting workers up to the limit."""
        while self._queue:
            idle = next((worker for worker in self._pool if worker.task is None), None)
            dispatched = time.monotonic()
            if idle is None:
                if len(self._pool) >= self.workers:
                    return
                idle = self._start()
            task_id, payload = self._queue.popleft()
            idle.task = task_id
            idle.dispatched = dispatched
            self._send(idle, payload)

    def _send(self, worker: _Worker, payload: bytes) -> None:
        """Send the pickled message ``payload`` to ``worker``; a worker that died is reported by
        :meth:`_collect`."""
        with contextlib.suppress(BrokenPipeError, ConnectionResetError):
            worker.tasks.send_bytes(payload)

    def _collect(self, worker: _Worker) -> Outcome:
        """The outcome of the task of ``worker``, whose result pipe is readable."""
        task_id = worker.task
        assert task_id is not None
        argument = self._arguments.pop(task_id)
        submitted = self._submitted.pop(task_id)
        try:
            payload = worker.results.recv_bytes()
        except (EOFError, OSError):
            self._retire(worker)
            error = WorkerDiedError(self._death(worker, task_id))
            return Outcome(task_id, argument, error=error, node=self._host)
        received = time.monotonic()
        worker.task = None
        worker.done += 1
        if self.tasks_per_process is not None and worker.done >= self.tasks_per_process:
            self._retire(worker)
        times = (submitted, worker.dispatched, received)
        return reply_outcome(task_id, payload, argument, self._host, times)

    def _death(self, worker: _Worker, task_id: int) -> str:
        """How the process of ``worker`` ended while it ran ``task_id``."""
        try:
            status = worker.process.wait(EXIT_WAIT_S)
        except subprocess.TimeoutExpired:
            status = None
        if status is None:
            how = "closed its pipe"
        elif status < 0:
            how = f"was killed by {_signal_name(-status)}"
        else:
            how = f"exited with status {status}"
        return f"worker process {worker.process.pid} {how} while it ran task {task_id}"

    def _retire(self, worker: _Worker) -> None:
        """Take ``worker`` out of the pool: tell it to stop and close its pipes."""
        self._pool.remove(worker)
        self._send(worker, dumps_message(None))
        worker.tasks.close()
        worker.results.close()
        self._retired.append(worker.process)

    def _reap(self) -> None:
        """Forget the retired workers that have ended."""
        self._retired = [process for process in self._retired if process.poll() is None]


def _signal_name(signum: int) -> str:
    """``"SIGKILL"`` for 9; ``"signal 40"`` for a number without a name."""
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"
