"""Which backend a command runs its tasks on, and the backend built from that choice.

Every command that runs episodes takes ``--backend pool|ray`` and ``--address HOST:PORT``
(:func:`add_backend_arguments`, read back by :func:`backend_spec`): ``pool`` (the default) runs
them in worker processes of this machine
(:class:`~hybrid_env.execution.pool.ProcessPoolBackend`), ``ray`` on the Ray cluster at
``--address``, else at ``RAY_ADDRESS``, else on a local Ray instance
(:class:`~hybrid_env.execution.ray_backend.RayBackend`). :class:`BackendSpec` is that choice as
plain data (a config or a constructor takes it); :func:`make_backend` builds the backend.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from hybrid_env.execution.backend import Backend
from hybrid_env.execution.errors import BackendSpecError
from hybrid_env.execution.pool import ProcessPoolBackend
from skills.arguments import host_port, integer
from skills.cli import CommandError

BACKENDS: tuple[str, ...] = ("pool", "ray")
"""The backends by name: the local process pool (the default) and Ray."""


@dataclass(frozen=True)
class BackendSpec:
    """Where tasks run.

    Attributes:
        kind: one of :data:`BACKENDS`.
        address: the Ray cluster's ``HOST:PORT`` (``ray`` only); None: ``RAY_ADDRESS``, else a
            local Ray instance.

    Raises:
        BackendSpecError: an unknown kind, an address for the pool, or an address that is not
            ``HOST:PORT``.
    """

    kind: str = "pool"
    address: str | None = None

    def __post_init__(self) -> None:
        if self.kind not in BACKENDS:
            raise BackendSpecError(
                f"unknown backend {self.kind!r}; accepted: {', '.join(BACKENDS)}"
            )
        if self.address is not None:
            if self.kind != "ray":
                raise BackendSpecError(f"a cluster address ({self.address}) needs the ray backend")
            try:
                host_port()(self.address)
            except argparse.ArgumentTypeError as exc:
                raise BackendSpecError(f"Ray cluster address: {exc}") from exc

    def describe(self) -> str:
        """``"pool"``, ``"ray at HOST:PORT"`` or ``"ray"`` (``RAY_ADDRESS`` or local)."""
        return self.kind if self.address is None else f"{self.kind} at {self.address}"


DEFAULT_BACKEND = BackendSpec()
"""The default: the local process pool."""


def _address(text: str) -> str:
    """``--address``: ``HOST:PORT`` as given (checked), else ``ArgumentTypeError``."""
    host, port = host_port()(text)
    return f"{host}:{port}"


def add_backend_arguments(parser: argparse.ArgumentParser, *, workers: bool = False) -> None:
    """Add ``--backend`` and ``--address`` to a command's parser (see the module), and with
    ``workers`` also ``--workers N`` (episodes at a time; None when not given: the machine's
    CPUs on the pool, the cluster's on Ray)."""
    if workers:
        parser.add_argument(
            "--workers",
            type=integer(1),
            help="episodes at a time (default: this machine's CPUs; Ray: the cluster's)",
        )
    parser.add_argument(
        "--backend", choices=BACKENDS, default="pool", help="where the episodes run"
    )
    parser.add_argument(
        "--address",
        type=_address,
        help="the Ray cluster's head HOST:PORT (--backend ray; default: RAY_ADDRESS, else a "
        "local Ray instance)",
    )


def backend_spec(args: argparse.Namespace) -> BackendSpec:
    """The choice of :func:`add_backend_arguments`'s arguments.

    Raises:
        CommandError: ``--address`` without ``--backend ray`` (exit status 2).
    """
    if args.address is not None and args.backend != "ray":
        raise CommandError(f"argument --address: needs --backend ray, got --backend {args.backend}")
    return BackendSpec(args.backend, args.address)


def make_backend(
    spec: BackendSpec,
    workers: int | None,
    *,
    tasks_per_process: int | None = 1,
    initializer: Callable[..., Any] | None = None,
    initargs: tuple[Any, ...] = (),
) -> Backend:
    """The backend of ``spec``; the caller closes it (a context manager).

    Args:
        spec: which backend.
        workers: tasks at a time; None: this machine's CPUs (pool) or the cluster's (Ray).
        tasks_per_process: tasks a worker process runs before it is replaced (None: no limit).
        initializer: a module-level function each worker process calls once with ``initargs``.
        initargs: its (picklable) arguments.

    Raises:
        ExecutionError: see :class:`~hybrid_env.execution.pool.ProcessPoolBackend` and
            :class:`~hybrid_env.execution.ray_backend.RayBackend` (a cluster that cannot be
            reached, ray not installed).
    """
    if spec.kind == "pool":
        return ProcessPoolBackend(
            workers if workers is not None else os.cpu_count() or 1,
            tasks_per_process=tasks_per_process,
            initializer=initializer,
            initargs=initargs,
        )
    from hybrid_env.execution.ray_backend import RayBackend

    return RayBackend(
        workers,
        address=spec.address,
        tasks_per_process=tasks_per_process,
        initializer=initializer,
        initargs=initargs,
    )
