"""The Ray backend's worker slot: a long-lived Ray actor that runs each task in a forked process.

A :class:`TaskActor` lives in a Ray worker process of some node for as long as its
:class:`~hybrid_env.execution.ray_backend.RayBackend`. It imports the modules of the backend's
task function and initializer once, at its start, and runs the tasks in a worker process
forked from itself (:func:`os.fork`: a fresh process per ``tasks_per_process`` tasks that
inherits those imports, so that nothing is imported or started per task but the fork). The
forked process is the pool's worker (:func:`hybrid_env.execution.worker.serve`): it ignores
SIGINT/SIGTERM, dies with the actor (SIGKILL included), calls the initializer once and replies
with :func:`~hybrid_env.execution.worker.run_message`. Process-wide state set up by a task (such
as OMPL's random number generator, seeded once per process) is therefore fresh per forked
process, as in the pool's fresh processes: the records are the pool's.

The fork is made by a thread of the actor's own that lives as long as the actor (on Linux a
process's death signal follows the thread that forked it). The actor runs two calls at a time
(:data:`CONCURRENCY`), so that :meth:`TaskActor.kill` reaches it while :meth:`TaskActor.run`
waits for a task.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import pickle
import signal
import sys
import threading
import traceback
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from multiprocessing.connection import Connection

from hybrid_env.execution.backend import NODE_ID_CHARS, FunctionReference
from hybrid_env.execution.signals import blocked_stop_signals
from hybrid_env.execution.worker import serve

EXIT_WAIT_S = 10.0
"""How long (s) :meth:`TaskActor.kill` waits for a killed worker to be reaped."""
CONCURRENCY = 2
"""Calls an actor runs at a time: a task's :meth:`TaskActor.run` and a :meth:`TaskActor.kill`."""
CRASH_EXIT_STATUS = 70
"""Exit status of a forked worker whose serving loop raised (its traceback on stderr)."""


@dataclass
class _Child:
    """A forked worker: its process id, its pipes and the tasks it has finished."""

    pid: int
    tasks: Connection
    results: Connection
    busy: bool = False
    done: int = 0


def _exit_description(status: int) -> str:
    """How a process ended, from its :func:`os.waitpid` status."""
    code = os.waitstatus_to_exitcode(status)
    if code >= 0:
        return f"exited with status {code}"
    try:
        return f"was killed by {signal.Signals(-code).name}"
    except ValueError:
        return f"was killed by signal {-code}"


def _serve_forked(task_fd: int, result_fd: int, parent: int) -> None:
    """The forked worker's life: :func:`~hybrid_env.execution.worker.serve`, then its exit
    (0, or :data:`CRASH_EXIT_STATUS` with the traceback on stderr); never returns."""
    status = 0
    try:
        serve(task_fd, result_fd, parent)
    except BaseException:
        traceback.print_exc()
        status = CRASH_EXIT_STATUS
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(status)


class TaskActor:
    """One worker slot of a Ray backend (see the module); made a Ray actor by the backend.

    Args:
        setup: the pickled ``(initializer reference or None, initargs)`` of
            :func:`~hybrid_env.execution.worker.serve`.
        tasks_per_process: tasks a forked worker runs before it is replaced; None: no limit.
        preload: the task function whose module is imported now (None: none); a module that
            fails to import here fails in the task, which reports it.
    """

    def __init__(
        self, setup: bytes, tasks_per_process: int | None, preload: FunctionReference | None
    ) -> None:
        initializer, _ = pickle.loads(setup)
        for reference in (preload, initializer):
            if reference is not None:
                with contextlib.suppress(Exception):  # the task reports it
                    importlib.import_module(reference[0])
        self._setup = setup
        self._tasks_per_process = tasks_per_process
        self._forker = ThreadPoolExecutor(1, thread_name_prefix="task-actor-fork")
        self._lock = threading.Condition()
        self._child: _Child | None = None

    def node(self) -> str:
        """Where this actor runs: ``"IP/node id"`` (the id's first :data:`NODE_ID_CHARS`
        hex digits)."""
        import ray

        node_id = ray.get_runtime_context().get_node_id()[:NODE_ID_CHARS]
        return f"{ray.util.get_node_ip_address()}/{node_id}"

    def run(self, message: bytes) -> tuple[bool, bytes | str]:
        """Run one task in the forked worker (forked first if there is none).

        Args:
            message: the pickled ``(task_id, function reference, argument)``.

        Returns:
            ``(True, reply)``: the pickled reply of
            :func:`~hybrid_env.execution.worker.run_message`; ``(False, how)``: the worker
            died first, ``how`` saying how (``"worker process 123 was killed by SIGKILL"``).
        """
        with self._lock:
            child = self._child or self._fork()
            child.busy = True
        with contextlib.suppress(BrokenPipeError, ConnectionResetError):
            child.tasks.send_bytes(message)
        try:
            reply = child.results.recv_bytes()
        except (EOFError, OSError):
            with self._lock:
                status = self._reap(child)
            return False, f"worker process {child.pid} {_exit_description(status)}"
        with self._lock:
            child.busy = False
            child.done += 1
            if self._tasks_per_process is not None and child.done >= self._tasks_per_process:
                self._retire(child)
            self._lock.notify_all()
        return True, reply

    def kill(self) -> None:
        """Kill the forked worker (SIGKILL), its task included; returns once it is reaped (or
        after :data:`EXIT_WAIT_S`)."""
        with self._lock:
            child = self._child
            if child is None:
                return
            os.kill(child.pid, signal.SIGKILL)
            self._lock.wait_for(lambda: self._child is not child or not child.busy, EXIT_WAIT_S)
            if self._child is child and not child.busy:
                self._reap(child)

    def stop(self) -> None:
        """End the forked worker: an idle one is told to stop, a busy one killed; returns once
        it is reaped."""
        with self._lock:
            child = self._child
            if child is not None and not child.busy:
                self._retire(child)
                return
        self.kill()

    def _fork(self) -> _Child:
        """A new forked worker, sent its setup (the caller holds the lock)."""
        child = self._forker.submit(self._fork_here).result()
        child.tasks.send_bytes(self._setup)
        self._child = child
        return child

    def _fork_here(self) -> _Child:
        """Fork the worker (in the fork thread): the child serves tasks and never returns."""
        task_read, task_write = os.pipe()
        result_read, result_write = os.pipe()
        parent = os.getpid()
        with blocked_stop_signals():  # the child unblocks them once it ignores them
            pid = os.fork()
            if pid == 0:
                os.close(task_write)
                os.close(result_read)
                _serve_forked(task_read, result_write, parent)
        os.close(task_read)
        os.close(result_write)
        tasks = Connection(task_write, readable=False)
        return _Child(pid, tasks, Connection(result_read, writable=False))

    def _retire(self, child: _Child) -> None:
        """Tell ``child`` to stop and reap it (the caller holds the lock)."""
        with contextlib.suppress(BrokenPipeError, ConnectionResetError):
            child.tasks.send_bytes(pickle.dumps(None))
        self._reap(child)

    def _reap(self, child: _Child) -> int:
        """Close the pipes of ``child``, wait for its end and forget it; its wait status (the
        caller holds the lock)."""
        child.tasks.close()
        child.results.close()
        _, status = os.waitpid(child.pid, 0)
        if self._child is child:
            self._child = None
        self._lock.notify_all()
        return status
