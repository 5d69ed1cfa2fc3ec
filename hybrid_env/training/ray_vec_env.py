"""A Stable-Baselines3 ``VecEnv`` whose envs live in Ray actors, on one machine or a cluster.

:class:`RayVecEnv` behaves as SB3's ``SubprocVecEnv`` does (auto-reset with
``info["terminal_observation"]`` and ``info["TimeLimit.truncated"]``, seeds and options used at
the next reset only, ``env_method``, ``get_attr``, ``set_attr``, ``env_is_wrapped``), with each
env in an actor of its own (:class:`EnvActor`, ``num_cpus`` each) that Ray places on any node
of the cluster. The same factories and seeds give the same observations as ``SubprocVecEnv``.

An actor that dies (its process killed, its node lost) raises :class:`EnvActorDiedError`
naming the env, where it ran and Ray's reason: training cannot go on without one of its envs.
An exception raised by an env itself propagates as Ray raises it (an instance of the env's
exception class), with a note naming the env.

:func:`connect` joins the Ray cluster at an address (a training config's ``ray_address``, else
``RAY_ADDRESS``), checked to be reachable first; with neither it starts a local instance.
``ray`` is imported only here, when a ``RayVecEnv`` is made: it is an optional dependency. The
cluster's workers need this package and its dependencies installed (the envs are built there).
"""

from __future__ import annotations

import os
import re
import socket
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.env_util import is_wrapped
from stable_baselines3.common.vec_env.base_vec_env import (
    VecEnv,
    VecEnvIndices,
    VecEnvObs,
    VecEnvStepReturn,
)
from stable_baselines3.common.vec_env.patch_gym import _patch_env
from stable_baselines3.common.vec_env.subproc_vec_env import _stack_obs

from hybrid_env.errors import HybridEnvError
from hybrid_env.training.config import ADDRESS_PATTERN

ADDRESS_VARIABLE = "RAY_ADDRESS"
"""The environment variable naming the cluster when the config names none."""
CONNECT_TIMEOUT_S = 5.0
"""Seconds (s) a head node's port has to accept a TCP connection before it counts as
unreachable."""


class RayVecEnvError(HybridEnvError):
    """Base class of the errors of training envs on Ray."""


class RayUnavailableError(RayVecEnvError, ImportError):
    """``vec_env: ray`` without the ``ray`` package installed."""


class RayConnectionError(RayVecEnvError, ConnectionError):
    """A Ray address that is malformed, cannot be reached, or is not a Ray cluster."""


class EnvActorDiedError(RayVecEnvError, RuntimeError):
    """An env's actor died (process or node lost); the message names the env and the reason."""


def _ray() -> Any:
    """The ``ray`` module, imported on first use."""
    try:
        import ray
    except ImportError as exc:
        raise RayUnavailableError(
            f"vec_env: ray needs the 'ray' package ({exc}); install it with: pip install 'ray>=2.9'"
        ) from exc
    return ray


def resolve_address(address: str | None) -> str | None:
    """The address to connect to: ``address``, else ``$RAY_ADDRESS``, else None (a local
    instance).

    Raises:
        RayConnectionError: the address does not match :data:`ADDRESS_PATTERN`.
    """
    source = "the config's ray_address"
    if address is None:
        address, source = os.environ.get(ADDRESS_VARIABLE) or None, ADDRESS_VARIABLE
    if address is not None and re.fullmatch(ADDRESS_PATTERN, address) is None:
        raise RayConnectionError(
            f"Ray address {address!r} (from {source}) is malformed; accepted: auto, local, "
            "HOST:PORT or ray://HOST:PORT"
        )
    return address


def probe(address: str) -> None:
    """Check that a ``HOST:PORT`` or ``ray://HOST:PORT`` address accepts TCP connections within
    :data:`CONNECT_TIMEOUT_S` (``auto`` and ``local`` need no network).

    Raises:
        RayConnectionError: the host is unknown, or its port refuses or does not answer.
    """
    if address in ("auto", "local"):
        return
    host, port = address.removeprefix("ray://").rsplit(":", 1)
    try:
        with socket.create_connection((host, int(port)), timeout=CONNECT_TIMEOUT_S):
            pass
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise RayConnectionError(
            f"cannot reach the Ray cluster at {address}: {reason} "
            f"(within {CONNECT_TIMEOUT_S:g} s); start one with 'ray start --head' or fix "
            f"ray_address / {ADDRESS_VARIABLE}"
        ) from exc


def connect(address: str | None = None) -> None:
    """Connect this process to Ray, once: to ``address`` (see :func:`resolve_address`), probed
    first, or to a new local instance. A process already connected keeps its connection when
    ``address`` is None, ``auto`` or the connected cluster's own.

    Raises:
        RayUnavailableError: ``ray`` is not installed.
        RayConnectionError: the address is malformed, unreachable, not a Ray cluster, or another
            than the one this process is connected to.
    """
    ray = _ray()
    address = resolve_address(address)
    if address is not None:
        probe(address)
    if ray.is_initialized():
        current = ray.get_runtime_context().gcs_address
        if address not in (None, "auto", current):
            raise RayConnectionError(
                f"cannot connect to the Ray cluster at {address}: this process is connected "
                f"to {current}"
            )
        return
    try:
        ray.init(address=address or "local", include_dashboard=False, logging_level="WARNING")
    except (ConnectionError, RuntimeError, ValueError) as exc:
        raise RayConnectionError(
            f"cannot connect to the Ray cluster at {address or 'local'}: {exc}"
        ) from exc


class EnvActor:
    """One env inside a Ray actor: the commands of SB3's ``SubprocVecEnv`` worker as methods.

    Args:
        env_fn: builds the env (called once, in the actor's process).
    """

    def __init__(self, env_fn: Callable[[], gym.Env[Any, Any]]) -> None:
        self.env = _patch_env(env_fn())

    def describe(self) -> tuple[gym.Space[Any], gym.Space[Any], str]:
        """The env's observation and action spaces, and where it runs (node address, pid)."""
        import ray

        place = f"node {ray.util.get_node_ip_address()}, pid {os.getpid()}"
        return self.env.observation_space, self.env.action_space, place

    def step(self, action: Any) -> tuple[Any, Any, bool, dict[str, Any], dict[str, Any]]:
        """Step the env, resetting it at an episode's end: (observation, reward, done, info,
        reset info); a final observation is in ``info["terminal_observation"]``."""
        observation, reward, terminated, truncated, info = self.env.step(action)
        done = terminated or truncated
        info["TimeLimit.truncated"] = truncated and not terminated
        reset_info: dict[str, Any] = {}
        if done:
            info["terminal_observation"] = observation
            observation, reset_info = self.env.reset()
        return observation, reward, done, info, reset_info

    def reset(self, seed: int | None, options: dict[str, Any]) -> tuple[Any, dict[str, Any]]:
        """Reset the env with ``seed`` (None: unseeded) and ``options`` (empty: none)."""
        return self.env.reset(seed=seed, **({"options": options} if options else {}))

    def render(self) -> Any:
        """The env's rendering."""
        return self.env.render()

    def close(self) -> None:
        """Close the env."""
        self.env.close()

    def env_method(self, name: str, args: tuple[Any, ...], kwargs: dict[str, Any]) -> Any:
        """Call the env's method ``name`` (found through its wrappers)."""
        return self.env.get_wrapper_attr(name)(*args, **kwargs)

    def get_attr(self, name: str) -> Any:
        """The env's attribute ``name`` (found through its wrappers)."""
        return self.env.get_wrapper_attr(name)

    def has_attr(self, name: str) -> bool:
        """Whether the env or one of its wrappers has the attribute ``name``."""
        try:
            self.env.get_wrapper_attr(name)
        except AttributeError:
            return False
        return True

    def set_attr(self, name: str, value: Any) -> None:
        """Set the attribute ``name`` of the outermost wrapper."""
        setattr(self.env, name, value)

    def is_wrapped(self, wrapper_class: type[gym.Wrapper[Any, Any, Any, Any]]) -> bool:
        """Whether the env is wrapped in ``wrapper_class``."""
        return is_wrapped(self.env, wrapper_class)


class RayVecEnv(VecEnv):
    """Envs in Ray actors, one each, with the semantics of SB3's ``SubprocVecEnv``.

    Args:
        env_fns: picklable env constructors, one per env.
        num_cpus: the CPUs Ray reserves for each actor (fractions allowed).
        address: the cluster (see :func:`connect`; None: ``RAY_ADDRESS`` or a local instance).

    Raises:
        RayUnavailableError, RayConnectionError: see :func:`connect`.
        EnvActorDiedError: an actor died while its env was being built.
    """

    def __init__(
        self,
        env_fns: Sequence[Callable[[], gym.Env[Any, Any]]],
        num_cpus: float = 1.0,
        address: str | None = None,
    ) -> None:
        connect(address)
        ray = _ray()
        self.waiting = False
        self.closed = False
        actor_class = ray.remote(num_cpus=num_cpus, max_restarts=0)(EnvActor)
        self.actors = [actor_class.remote(env_fn) for env_fn in env_fns]
        self.places = ["its actor being built"] * len(self.actors)
        described = self._gather([actor.describe.remote() for actor in self.actors])
        self.places = [place for _, _, place in described]
        observation_space, action_space, _ = described[0]
        super().__init__(len(env_fns), observation_space, action_space)

    def _gather(self, refs: Sequence[Any], indices: Sequence[int] | None = None) -> list[Any]:
        """The results of the actor calls ``refs`` (of envs ``indices``, default all).

        Raises:
            EnvActorDiedError: an env's actor died (the first one found, by env index).
        """
        ray = _ray()
        results = []
        for index, ref in zip(indices or range(len(refs)), refs, strict=True):
            try:
                results.append(ray.get(ref))
            except ray.exceptions.RayActorError as exc:
                self.waiting = False
                raise EnvActorDiedError(
                    f"env {index} of {len(self.actors)} ({self.places[index]}) died: "
                    f"{_reason(exc)}; training cannot continue without it"
                ) from exc
            except ray.exceptions.RayTaskError as exc:
                self.waiting = False
                exc.add_note(f"raised by env {index} of {len(self.actors)} ({self.places[index]})")
                raise
        return results

    def _call(self, method: str, indices: VecEnvIndices, *args: Any) -> list[Any]:
        """Call the actor method ``method`` with ``args`` on the envs ``indices``; results."""
        targets = list(self._get_indices(indices))
        refs = [getattr(self.actors[i], method).remote(*args) for i in targets]
        return self._gather(refs, targets)

    def step_async(self, actions: np.ndarray) -> None:
        """Start a step of every env with its action."""
        self._step_refs = [
            actor.step.remote(action) for actor, action in zip(self.actors, actions, strict=True)
        ]
        self.waiting = True

    def step_wait(self) -> VecEnvStepReturn:
        """Wait for the step started by :meth:`step_async`: stacked observations, rewards,
        dones, and the infos."""
        results = self._gather(self._step_refs)
        self.waiting = False
        obs, rewards, dones, infos, self.reset_infos = zip(*results, strict=True)  # type: ignore[assignment]
        return _stack_obs(obs, self.observation_space), np.stack(rewards), np.stack(dones), infos  # type: ignore[return-value]

    def reset(self) -> VecEnvObs:
        """Reset every env with its pending seed and options (then forgotten)."""
        refs = [
            actor.reset.remote(self._seeds[i], self._options[i])
            for i, actor in enumerate(self.actors)
        ]
        obs, self.reset_infos = zip(*self._gather(refs), strict=True)  # type: ignore[assignment]
        self._reset_seeds()
        self._reset_options()
        return _stack_obs(obs, self.observation_space)

    def close(self) -> None:
        """Close every env that is alive and kill every actor (again: nothing)."""
        if self.closed:
            return
        ray = _ray()
        if self.waiting:
            ray.wait(self._step_refs, num_returns=len(self._step_refs))
        closing = [actor.close.remote() for actor in self.actors]
        ray.wait(closing, num_returns=len(closing))
        for actor in self.actors:
            ray.kill(actor)
        self.waiting = False
        self.closed = True

    def get_images(self) -> Sequence[np.ndarray | None]:
        """Every env's ``rgb_array`` rendering."""
        if self.render_mode != "rgb_array":
            return [None] * self.num_envs
        return self._call("render", None)

    def has_attr(self, attr_name: str) -> bool:
        """Whether every env has the attribute ``attr_name``."""
        return all(self._call("has_attr", None, attr_name))

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """The attribute ``attr_name`` of the envs ``indices``."""
        return self._call("get_attr", indices, attr_name)

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Set the attribute ``attr_name`` of the envs ``indices`` to ``value``."""
        self._call("set_attr", indices, attr_name, value)

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        """Call the method ``method_name`` of the envs ``indices``; their results."""
        return self._call("env_method", indices, method_name, method_args, method_kwargs)

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper[Any, Any, Any, Any]], indices: VecEnvIndices = None
    ) -> list[bool]:
        """Whether the envs ``indices`` are wrapped in ``wrapper_class``."""
        return self._call("is_wrapped", indices, wrapper_class)


def _reason(exc: Exception) -> str:
    """Ray's reason for an actor's death, on one line."""
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    return " ".join(lines) or type(exc).__name__
