"""Stop signals: SIGINT and SIGTERM ask a run to stop instead of killing it mid-write.

:class:`StopSignals` replaces, while it is active, the handlers of SIGINT (Ctrl-C, and
``KeyboardInterrupt``) and SIGTERM by ones that only count the signal; the run loop
(:func:`hybrid_env.execution.run.run_tasks`) looks at the count between results.
:func:`blocked_stop_signals` keeps both signals pending in the calling thread while it starts a
worker process, so that the worker starts with them blocked (a signal mask survives ``fork`` and
``exec``) until it ignores them (:func:`hybrid_env.execution.worker.ignore_stop_signals`): a
Ctrl-C during a worker's start-up reaches the parent only.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any

STOP_SIGNALS: tuple[signal.Signals, ...] = (signal.SIGINT, signal.SIGTERM)
"""The signals that stop a run: Ctrl-C and ``kill``'s default."""


@contextmanager
def blocked_stop_signals() -> Iterator[None]:
    """Block :data:`STOP_SIGNALS` in the calling thread for the ``with`` body; one that arrives
    meanwhile is delivered when the block ends (not lost)."""
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


class StopSignals:
    """A context manager under which SIGINT and SIGTERM are counted, not acted on.

    Outside the main thread (where Python cannot install signal handlers) it changes nothing and
    :attr:`received` stays empty. On exit the previous handlers come back.

    Attributes:
        received: the stop signals that arrived, in order.
    """

    def __init__(self) -> None:
        self.received: list[int] = []
        self._previous: dict[int, Any] = {}

    @property
    def signum(self) -> int | None:
        """The first stop signal that arrived, or None."""
        return self.received[0] if self.received else None

    @property
    def name(self) -> str:
        """The first stop signal's name (``"SIGINT"``), or ``""``."""
        return "" if self.signum is None else signal.Signals(self.signum).name

    def _count(self, signum: int, frame: FrameType | None) -> None:
        self.received.append(signum)

    def __enter__(self) -> StopSignals:
        if threading.current_thread() is threading.main_thread():
            for signum in STOP_SIGNALS:
                self._previous[signum] = signal.signal(signum, self._count)
        return self

    def __exit__(self, *exc: object) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)
        self._previous.clear()
