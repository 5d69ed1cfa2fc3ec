"""Seeded, wrapped envs of a training config, single or vectorised.

Every env is ``gymnasium.make(config.env, max_episode_steps=..., **env_kwargs)``, then
:class:`SimulatedTime` (the step's simulated seconds in ``info["sim_time_s"]``), then
``FilterObservation`` to ``observation_keys`` (if set), then SB3's ``Monitor``. In a worker
process of its own (``SubprocVecEnv``) each env also seeds OMPL's process-wide random number
generator, so that its plans repeat (see :func:`skills.planning.seed_ompl`), and ignores SIGINT:
a Ctrl-C is the main process's to handle (:mod:`~hybrid_env.training.interrupts`). So does each
env in a Ray actor of its own (:class:`~hybrid_env.training.ray_vec_env.RayVecEnv`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
from gymnasium.wrappers import FilterObservation
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv

import hybrid_env  # noqa: F401  (registers the env ids)
from hybrid_env.training.config import TrainConfig
from hybrid_env.training.interrupts import ignore_interrupts, start_fork_server
from hybrid_env.training.ray_vec_env import RayVecEnv

START_METHOD = "forkserver"
"""How ``SubprocVecEnv`` starts its workers (SB3's default on Linux), named so that the fork
server it uses is the one :func:`start_fork_server` started with SIGINT blocked."""
WORKER_MODULES: tuple[str, ...] = ("hybrid_env.training.session",)
"""Modules that the fork server imports for every worker (torch, SB3, the envs): a worker
imports its main process's main module, and this one holds most of what that imports."""


class SimulatedTime(gym.Wrapper[Any, Any, Any, Any]):
    """Adds ``info["sim_time_s"]``: the simulated time (s) the step took (``data.time``)."""

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
        """Step the env and time it in simulated seconds."""
        data = self.env.unwrapped.data  # type: ignore[attr-defined]
        before = float(data.time)
        obs, reward, terminated, truncated, info = self.env.step(action)
        info["sim_time_s"] = float(data.time) - before
        return obs, reward, terminated, truncated, info


def make_env(config: TrainConfig, **overrides: Any) -> gym.Env[Any, Any]:
    """One env of ``config`` with its wrappers; ``overrides`` replace env arguments (a value of
    None removes the argument)."""
    kwargs = {**config.env_kwargs, **overrides}
    kwargs = {key: value for key, value in kwargs.items() if value is not None}
    if config.max_episode_steps is not None:
        kwargs["max_episode_steps"] = config.max_episode_steps
    env: gym.Env[Any, Any] = SimulatedTime(gym.make(config.env, **kwargs))
    if config.observation_keys is not None:
        env = FilterObservation(env, list(config.observation_keys))
    return Monitor(env)


def env_factory(config: TrainConfig, planner_seed: int | None) -> Callable[[], gym.Env[Any, Any]]:
    """A picklable constructor of one env of ``config``; with a ``planner_seed`` (not None) it
    is one for a worker process, which ignores SIGINT and seeds OMPL with ``planner_seed``."""

    def build() -> gym.Env[Any, Any]:
        if planner_seed is not None:
            ignore_interrupts()
            from skills.planning import seed_ompl

            seed_ompl(planner_seed)
        return make_env(config)

    return build


def make_vec_env(config: TrainConfig, n_envs: int, seed: int) -> VecEnv:
    """``n_envs`` envs of ``config`` (``SubprocVecEnv``, ``RayVecEnv`` or ``DummyVecEnv`` as
    configured), seeded ``seed``, ``seed + 1``, ... at their first reset."""
    if config.vec_env == "dummy":
        envs: VecEnv = DummyVecEnv([env_factory(config, None) for _ in range(n_envs)])
    else:
        # OMPL turns a seed of 0 into 1: planner seeds start at 1
        factories = [env_factory(config, seed + i + 1) for i in range(n_envs)]
        if config.vec_env == "ray":
            envs = RayVecEnv(factories, config.ray_num_cpus, config.ray_address)
        else:
            start_fork_server(WORKER_MODULES)
            envs = SubprocVecEnv(factories, start_method=START_METHOD)
    envs.seed(seed)
    return envs
