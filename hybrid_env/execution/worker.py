"""The worker side of the process pool: a process that dies with its parent and runs tasks.

:class:`~hybrid_env.execution.pool.ProcessPoolBackend` starts each worker as a fresh Python
(``python -c`` :data:`~hybrid_env.execution.pool.BOOTSTRAP`), which calls :func:`serve`. A
worker

- ignores SIGINT and SIGTERM (:func:`ignore_stop_signals`): a Ctrl-C reaches the whole process
  group, and only the parent decides what stops; the parent cancels a task with SIGKILL;
- dies with its parent whatever ends the parent, SIGKILL included (:func:`die_with_parent`):
  on Linux the kernel sends it SIGKILL when the parent ends (``prctl(PR_SET_PDEATHSIG)``);
  everywhere, a watchdog thread ends it within :data:`PARENT_POLL_S` of its parent's end; and it
  ends when its task pipe closes;
- reads one setup message (an initializer and its arguments), then tasks
  ``(task_id, function reference, argument)`` until ``None`` or the end of the pipe, and sends
  back per task the reply of :func:`run_message`.

:func:`run_message` is also what a Ray worker runs (:mod:`hybrid_env.execution.ray_backend`).
"""

from __future__ import annotations

import ctypes
import os
import pickle
import signal
import sys
import threading
import time
import traceback
from multiprocessing.connection import Connection
from typing import Any

from hybrid_env.execution.backend import FunctionReference, resolve
from hybrid_env.execution.errors import TaskResultError
from hybrid_env.execution.signals import STOP_SIGNALS

PARENT_POLL_S = 0.5
"""Period (s) at which the watchdog thread checks that the parent process still lives."""
ORPHAN_EXIT_STATUS = 75
"""Exit status of a worker that found its parent gone."""
PR_SET_PDEATHSIG = 1
"""The ``prctl`` option (Linux, ``<sys/prctl.h>``) that sets the signal sent at the parent's
end."""


def ignore_stop_signals() -> None:
    """Ignore SIGINT and SIGTERM in this process, then unblock them (a worker starts with them
    blocked, see :func:`hybrid_env.execution.signals.blocked_stop_signals`)."""
    for signum in STOP_SIGNALS:
        signal.signal(signum, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)


def die_with_parent(parent_pid: int) -> None:
    """End this process when the process ``parent_pid`` ends (see the module).

    Args:
        parent_pid: the parent's process id; if it is already gone, this process exits now.
    """
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, ctypes.c_ulong(signal.SIGKILL), 0, 0, 0)
    if os.getppid() != parent_pid:  # the parent ended before the prctl
        os._exit(ORPHAN_EXIT_STATUS)
    threading.Thread(
        target=_watch_parent, args=(parent_pid,), name="parent-watchdog", daemon=True
    ).start()


def _watch_parent(parent_pid: int) -> None:
    """Exit the process as soon as its parent is no longer ``parent_pid``."""
    while os.getppid() == parent_pid:
        time.sleep(PARENT_POLL_S)
    os._exit(ORPHAN_EXIT_STATUS)


def serve(task_fd: int, result_fd: int, parent_pid: int) -> None:
    """Run tasks read from ``task_fd`` and send their results to ``result_fd`` (see the module).

    Args:
        task_fd: the read end of the pipe from the parent.
        result_fd: the write end of the pipe to the parent.
        parent_pid: the parent's process id.
    """
    ignore_stop_signals()
    die_with_parent(parent_pid)
    tasks = Connection(task_fd, writable=False)
    results = Connection(result_fd, readable=False)
    try:
        initializer, initargs = pickle.loads(tasks.recv_bytes())
        if initializer is not None:
            resolve(initializer)(*initargs)
        while True:
            message = pickle.loads(tasks.recv_bytes())
            if message is None:
                return
            results.send_bytes(run_message(*message))
    except EOFError:  # the parent closed the pipe: nothing more to do
        return


def run_message(task_id: int, reference: FunctionReference, argument: Any) -> bytes:
    """Run one task in this process and return its pickled reply.

    Args:
        task_id: the task's id.
        reference: its function (see :func:`~hybrid_env.execution.backend.function_reference`).
        argument: its argument.

    Returns:
        ``(task_id, True, value, run_s)`` or ``(task_id, False, exception, run_s)`` pickled
        (the exception with this process's traceback in a note; a value or exception that
        cannot be pickled becomes a :class:`TaskResultError` saying so); ``run_s`` is the
        task's own time (s), its function's import included.
    """
    start = time.perf_counter()
    try:
        ok, value = True, resolve(reference)(argument)
    except Exception as exc:  # the task's error is its result
        exc.add_note(f"in worker process {os.getpid()}:\n{traceback.format_exc()}")
        ok, value = False, exc
    run_s = time.perf_counter() - start
    try:
        return pickle.dumps((task_id, ok, value, run_s), protocol=pickle.HIGHEST_PROTOCOL)
    except Exception as exc:
        what = "result" if ok else f"exception {type(value).__name__}: {value}"
        error = TaskResultError(f"task {task_id}: its {what} cannot be pickled ({exc})")
        return pickle.dumps((task_id, False, error, run_s), protocol=pickle.HIGHEST_PROTOCOL)
