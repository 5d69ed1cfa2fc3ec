"""RL Baselines3 Zoo on the shipped hyperparameter files (configs/rl_zoo/*.yml).

The fast tests read the files: every entry agrees with our own training config where one exists
(so ``rl_zoo3.train`` and ``scripts.train`` train the same thing), and every HER entry starts
learning only after one whole episode in every env. The slow ones run ``python -m
rl_zoo3.train`` on both envs in a subprocess, with the episodes, the options' time limit and the
rollouts shortened: 16 option decisions (PPO) and 300 low-level steps (SAC + HER) in seconds.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import pytest
import yaml
from stable_baselines3.common.save_util import load_from_zip_file

import hybrid_env  # noqa: F401  (registers the env ids)
from hybrid_env.training.config import (
    LOW_LEVEL_ENV,
    OPTIONS_ENV,
    algorithm_arguments,
    env_arguments,
    load_config,
)

ROOT = Path(__file__).resolve().parents[1]
ZOO = ROOT / "configs" / "rl_zoo"
TRAIN = ROOT / "configs" / "train"
FILTER = "gymnasium.wrappers.FilterObservation"
ZOO_ONLY_KEYS = {
    "n_envs",
    "n_timesteps",
    "policy",
    "env_kwargs",
    "env_wrapper",
    "policy_kwargs",
    "replay_buffer_class",
    "replay_buffer_kwargs",
}
"""Entry keys that are not the algorithm's constructor arguments (the zoo's own)."""
COUNTERPARTS = [
    ("ppo.yml", OPTIONS_ENV, "ppo_options.yaml"),
    ("sac.yml", LOW_LEVEL_ENV, "sac_her_lowlevel.yaml"),
]
"""(zoo file, env id, the training config it must agree with)."""


def zoo_entry(name: str, env: str) -> dict[str, Any]:
    """The hyperparameters of ``env`` in ``configs/rl_zoo/<name>``."""
    return yaml.safe_load((ZOO / name).read_text(encoding="utf-8"))[env]


def test_every_entry_is_for_our_envs_and_takes_their_arguments() -> None:
    entries = {
        (algo, env): entry
        for algo in ("ppo", "sac")
        for env, entry in yaml.safe_load((ZOO / f"{algo}.yml").read_text("utf-8")).items()
    }
    assert set(entries) == {("ppo", OPTIONS_ENV), ("ppo", LOW_LEVEL_ENV), ("sac", LOW_LEVEL_ENV)}
    for (algo, env), entry in entries.items():
        assert entry["policy"] == "MultiInputPolicy"
        assert set(entry["env_kwargs"]) <= env_arguments(env) | {"max_episode_steps"}
        hyperparameters = set(entry) - ZOO_ONLY_KEYS
        assert hyperparameters <= algorithm_arguments(algo)


@pytest.mark.parametrize(("name", "env", "config_name"), COUNTERPARTS)
def test_the_zoo_agrees_with_our_training_config(name: str, env: str, config_name: str) -> None:
    entry = zoo_entry(name, env)
    config = load_config(TRAIN / config_name)
    assert config.env == env
    assert entry["n_envs"] == config.n_envs
    assert entry["n_timesteps"] == config.budget.timesteps
    env_kwargs = dict(entry["env_kwargs"])
    assert env_kwargs.pop("max_episode_steps", None) == config.max_episode_steps
    assert env_kwargs == config.env_kwargs
    wrappers = entry.get("env_wrapper", [])
    if config.observation_keys is None:
        assert wrappers == []
    else:
        assert wrappers == [{FILTER: {"filter_keys": list(config.observation_keys)}}]
    assert entry["policy_kwargs"] == dict(config.policy)
    hyperparameters = {k: v for k, v in entry.items() if k not in ZOO_ONLY_KEYS}
    assert hyperparameters == config.hyperparameters
    if config.her is None:
        assert "replay_buffer_class" not in entry
    else:
        assert entry["replay_buffer_class"] == "HerReplayBuffer"
        assert entry["replay_buffer_kwargs"] == config.her


def test_her_starts_learning_after_a_whole_episode_in_every_env() -> None:
    """HER samples finished episodes only: SB3's default ``learning_starts`` (100 env steps)
    fails on the low-level env's 800-step episodes."""
    entry = zoo_entry("sac.yml", LOW_LEVEL_ENV)
    assert entry["replay_buffer_class"] == "HerReplayBuffer"
    registered = gym.spec(LOW_LEVEL_ENV).max_episode_steps
    episode = entry["env_kwargs"].get("max_episode_steps", registered)
    assert episode == 800
    assert entry["learning_starts"] >= entry["n_envs"] * episode


def zoo_train(
    tmp_path: Path,
    algo: str,
    env: str,
    timesteps: int,
    env_overrides: dict[str, Any],
    hyperparams: dict[str, Any],
) -> Path:
    """Run ``python -m rl_zoo3.train`` on the shipped file of ``algo`` with the env arguments
    of ``env``'s entry updated by ``env_overrides`` and the hyperparameters by ``hyperparams``;
    returns the log folder after asserting exit status 0."""
    env_kwargs = {**zoo_entry(f"{algo}.yml", env)["env_kwargs"], **env_overrides}
    logs = tmp_path / "logs"
    command = [
        sys.executable,
        "-m",
        "rl_zoo3.train",
        "--algo",
        algo,
        "--env",
        env,
        "--gym-packages",
        "hybrid_env",
        "--conf-file",
        str(ZOO / f"{algo}.yml"),
        "-n",
        str(timesteps),
        "--log-folder",
        str(logs),
        "--seed",
        "0",
        "--eval-freq",
        "-1",
        "--num-threads",
        "1",
        "--device",
        "cpu",
        "--env-kwargs",
        *(f"{key}:{value!r}" for key, value in env_kwargs.items()),
        "--hyperparams",
        *(f"{key}:{value!r}" for key, value in hyperparams.items()),
    ]
    # rl_zoo3 configures SB3's logger without a folder: SB3_LOGDIR keeps it in tmp_path
    sb3_logs = {**os.environ, "SB3_LOGDIR": str(tmp_path / "sb3")}
    done = subprocess.run(
        command, cwd=ROOT, capture_output=True, text=True, timeout=300, env=sb3_logs
    )
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-4000:]
    return logs


@pytest.mark.slow
def test_ppo_trains_on_the_options_env(tmp_path: Path) -> None:
    logs = zoo_train(
        tmp_path,
        "ppo",
        OPTIONS_ENV,
        16,
        {"max_episode_steps": 8, "max_option_time": 1.0},
        {"n_envs": 1, "n_steps": 8, "batch_size": 8, "n_epochs": 2},
    )
    name = OPTIONS_ENV.replace("/", "-")
    data, _, _ = load_from_zip_file(logs / "ppo" / f"{name}_1" / f"{name}.zip")
    assert data["num_timesteps"] == 16


@pytest.mark.slow
def test_sac_her_trains_on_the_low_level_env(tmp_path: Path) -> None:
    """Short episodes (100 steps) and learning_starts past the first: 150 gradient steps on
    HER-relabelled samples."""
    logs = zoo_train(
        tmp_path,
        "sac",
        LOW_LEVEL_ENV,
        300,
        {"max_episode_steps": 100},
        {"n_envs": 1, "learning_starts": 150, "batch_size": 64},
    )
    name = LOW_LEVEL_ENV.replace("/", "-")
    data, _, _ = load_from_zip_file(logs / "sac" / f"{name}_1" / f"{name}.zip")
    assert data["num_timesteps"] == 300
    assert data["_n_updates"] == 300 - 150
