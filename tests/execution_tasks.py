"""Tiny task functions for the tests of :mod:`hybrid_env.execution` (importable by worker
processes by name, from the tests' ``sys.path``)."""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any


def square(x: int) -> int:
    """``x²``."""
    return x * x


def pid_and_parent(_: Any) -> tuple[int, int]:
    """This worker's process id and its parent's."""
    return os.getpid(), os.getppid()


def sleep_then_echo(task: dict[str, Any]) -> Any:
    """Write this worker's pid to ``task["pid_dir"]``, sleep ``task["sleep"]`` s, return
    ``task["value"]``."""
    if task.get("pid_dir"):
        Path(task["pid_dir"], f"{os.getpid()}.pid").write_text(str(os.getpid()))
    time.sleep(task["sleep"])
    return task["value"]


def fail(message: str) -> None:
    """Raise ``ValueError(message)``."""
    raise ValueError(message)


def die(status: int) -> None:
    """End this worker process at once with ``status``."""
    os._exit(status)


def unpicklable(_: Any) -> Any:
    """A result that cannot be pickled (a lambda)."""
    return lambda: None


COUNTER: dict[str, int] = {"calls": 0}
"""Per-process state for :func:`count`; :func:`set_counter` initialises it."""


def set_counter(start: int) -> None:
    """Worker initializer: start :data:`COUNTER` at ``start``."""
    COUNTER["calls"] = start


def count(_: Any) -> tuple[int, int]:
    """This worker's pid and how many tasks it has run (from the initializer's start)."""
    COUNTER["calls"] += 1
    return os.getpid(), COUNTER["calls"]


def wait_for_pids(folder: Path, count: int, timeout: float = 60.0) -> list[int]:
    """The pids of the workers that wrote their pid file (:func:`sleep_then_echo`) into
    ``folder``, once there are ``count``."""
    deadline = time.monotonic() + timeout
    while len(list(Path(folder).glob("*.pid"))) < count:
        if time.monotonic() > deadline:
            raise TimeoutError(f"fewer than {count} workers started in {timeout} s")
        time.sleep(0.05)
    return sorted(int(path.stem) for path in Path(folder).glob("*.pid"))


def note_ray_node_then_sleep(task: dict[str, Any]) -> Any:
    """In a Ray worker: write ``<node id>.<pid>.node`` into ``task["dir"]``, sleep
    ``task["sleep"]`` s, return ``task["value"]``."""
    import ray

    node = ray.get_runtime_context().get_node_id()
    Path(task["dir"], f"{node}.{os.getpid()}.node").write_text(node)
    time.sleep(task["sleep"])
    return task["value"]
