"""Interrupting a training run without losing it: SIGINT and SIGTERM as a stop request.

While a :class:`StopRequest` is active, SIGINT (Ctrl-C) and SIGTERM do not raise
``KeyboardInterrupt`` or end the process: they are recorded, and the training loop stops at its
next env step, writes a checkpoint and returns (:mod:`~hybrid_env.training.session`).

A Ctrl-C at a terminal goes to every process of the foreground process group, the env worker
processes of a ``SubprocVecEnv`` included; only the main process may act on it. The workers
ignore SIGINT once their env is built (:func:`ignore_interrupts`), and before that they inherit
a blocked SIGINT from the fork server that starts them, which :func:`start_fork_server` launches
with SIGINT blocked (as ``multiprocessing``'s resource tracker does for itself).
"""

from __future__ import annotations

import contextlib
import multiprocessing.forkserver
import os
import signal
import sys
import threading
from collections.abc import Sequence
from types import FrameType, TracebackType
from typing import Any

STOP_SIGNALS: tuple[signal.Signals, ...] = (signal.SIGINT, signal.SIGTERM)
"""The signals that stop a training run at its next env step."""


class StopRequest:
    """Records SIGINT and SIGTERM while active (a context manager) instead of acting on them.

    The first signal writes one line on stderr saying that the run stops at its next env step;
    later ones are recorded too. Outside the main thread (where Python cannot install signal
    handlers) it records nothing and the signals keep their handlers.

    Attributes:
        signal: the first signal received, or None.
    """

    def __init__(self, signals: tuple[signal.Signals, ...] = STOP_SIGNALS) -> None:
        self.signals = signals
        self.signal: signal.Signals | None = None
        self._previous: dict[signal.Signals, Any] = {}

    @property
    def requested(self) -> bool:
        """Whether a stop signal has arrived."""
        return self.signal is not None

    def __enter__(self) -> StopRequest:
        if threading.current_thread() is threading.main_thread():
            self._previous = {sig: signal.signal(sig, self._handle) for sig in self.signals}
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous = {}

    def _handle(self, signum: int, _frame: FrameType | None) -> None:
        """The signal handler: record the signal and say so once (an unbuffered write, which
        cannot collide with a write to ``sys.stderr`` that the signal interrupted)."""
        if self.signal is not None:
            return
        self.signal = signal.Signals(signum)
        notice = f"\n{self.signal.name}: stopping at the next env step to write a checkpoint\n"
        with contextlib.suppress(OSError, ValueError):  # no usable stderr: stop silently
            os.write(sys.stderr.fileno(), notice.encode())


def ignore_interrupts() -> None:
    """Ignore SIGINT in this process (an env worker: its main process handles Ctrl-C)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def start_fork_server(preload: Sequence[str] = ()) -> None:
    """Start ``multiprocessing``'s fork server, if not yet running, with SIGINT blocked.

    Every process it forks inherits the blocked signal, so that a Ctrl-C cannot reach an env
    worker even while it imports its modules, before :func:`ignore_interrupts` runs.

    Args:
        preload: modules the fork server imports once, so that the workers it forks start with
            them (rather than each importing them; used only when the server starts here).
    """
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        multiprocessing.forkserver.set_forkserver_preload(["__main__", *preload])
        multiprocessing.forkserver.ensure_running()
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)
