"""Reaching a Ray cluster: its address, a quick probe of it, and the connection.

Used by :class:`~hybrid_env.execution.ray_backend.RayBackend`: the address is ``--address``
(``HOST:PORT``, the head that ``ray start --head`` started), else the environment's
``RAY_ADDRESS``, else none (a local Ray instance). An address is first probed with a TCP
connection within :data:`CONNECT_TIMEOUT_S`, so that a cluster that cannot be reached is refused
at once, before any task is queued (:class:`~hybrid_env.execution.errors.ClusterUnreachableError`,
naming the address and the reason): ``ray.init`` itself keeps retrying a dead address for
minutes. ``ray`` is imported only here, when a backend is built
(:class:`~hybrid_env.execution.errors.RayMissingError` where it is not installed).
"""

from __future__ import annotations

import os
import socket
import sys
from types import ModuleType

from hybrid_env.execution.errors import (
    BackendSpecError,
    ClusterUnreachableError,
    RayMissingError,
)

CONNECT_TIMEOUT_S = 3.0
"""How long (s) the TCP probe of a cluster address may take before it is refused."""
ADDRESS_VARIABLE = "RAY_ADDRESS"
"""The environment variable that names the cluster when no address is given."""
INSTALL_HINT = "pip install 'hybrid-assembly[ray]'"
"""What installs the Ray backend's package."""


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


def import_ray() -> ModuleType:
    """The ``ray`` module, or :class:`RayMissingError`."""
    try:
        import ray
    except ImportError as exc:
        raise RayMissingError(
            f"the Ray backend needs the ray package ({exc}); install it with {INSTALL_HINT}"
        ) from exc
    return ray


def connect(ray: ModuleType, address: str | None, cpus: int | None) -> bool:
    """Connect this process to the Ray cluster at ``address`` (None: start a local instance of
    ``cpus`` CPUs, None: this machine's), with this process's ``sys.path`` as the workers'
    ``PYTHONPATH``; whether it did (False: it was already connected, to that cluster).

    Raises:
        ClusterUnreachableError: no Ray head answers at ``address``, or this process is
            already connected to another cluster.
    """
    if ray.is_initialized():
        connected = ray.get_runtime_context().gcs_address
        if address is not None and connected != address:
            raise ClusterUnreachableError(
                f"this process is already connected to the Ray cluster at {connected}, "
                f"not {address}"
            )
        return False
    path = os.pathsep.join(entry for entry in sys.path if os.path.isdir(entry))
    job = {"env_vars": {"PYTHONPATH": path}}
    if address is None:
        ray.init(address="local", num_cpus=cpus, include_dashboard=False, runtime_env=job)
        return True
    try:
        ray.init(address=address, runtime_env=job)
    except (ConnectionError, RuntimeError, ValueError) as exc:  # not a Ray head there
        raise ClusterUnreachableError(
            f"cannot connect to the Ray cluster at {address}: {exc}"
        ) from exc
    return True
