"""A training run of a config, fresh or resumed from a checkpoint.

The run folder ``<output>/<name>/`` holds ``config.yaml`` (the config as run), ``checkpoints/``
(:mod:`~hybrid_env.training.checkpoints`), ``tensorboard/`` (SB3's TensorBoard logs),
``curve.json`` and ``curve.png`` (:mod:`~hybrid_env.training.curves`, rewritten after every
evaluation). A resumed run continues the step count, the simulated and wall-clock time and the
curve of its checkpoint, and appends to the same TensorBoard run. An off-policy run resumed
without a stored replay buffer (``checkpoint.replay_buffer: false``) fills a fresh one for
``learning_starts`` env steps before it trains again.
"""

from __future__ import annotations

import inspect
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
import yaml
from stable_baselines3.common.callbacks import CallbackList
from stable_baselines3.her import HerReplayBuffer

from hybrid_env.training.activations import activation_class
from hybrid_env.training.callbacks import (
    CheckpointCallback,
    ClockCallback,
    ProgressBar,
    RunClock,
    SuccessEvaluation,
    WallClockLimit,
)
from hybrid_env.training.checkpoints import (
    CheckpointError,
    latest_checkpoint,
    load_model,
    load_replay_buffer,
    read_sidecar,
    save_checkpoint,
)
from hybrid_env.training.config import TrainConfig, algorithm_class
from hybrid_env.training.curves import CurvePoint, LearningCurve, plot_curves
from hybrid_env.training.envs import make_env, make_vec_env
from skills.fileio import atomic_write_text

RESUME_FIXED: tuple[str, ...] = (
    "algorithm",
    "env",
    "env_kwargs",
    "max_episode_steps",
    "observation_keys",
    "policy",
    "her",
)
"""Config entries that a resumed run must share with its checkpoint."""


@dataclass(frozen=True)
class TrainResult:
    """The end of a run: its last checkpoint, env steps and learning curve."""

    checkpoint: Path
    num_timesteps: int
    curve: LearningCurve


def check_env(config: TrainConfig) -> None:
    """Build (and close) one env of ``config`` in this process, so that a bad env argument
    raises the env's own error here rather than in a worker process."""
    make_env(config).close()


def resolve_resume(config: TrainConfig, resume: str | os.PathLike[str]) -> Path:
    """The checkpoint to resume: ``"latest"`` (the run folder's newest) or a ``.zip`` path.

    Raises:
        CheckpointError: none found, or one whose config differs in :data:`RESUME_FIXED`.
    """
    path = latest_checkpoint(config.run_dir) if str(resume) == "latest" else Path(resume)
    stored, _ = read_sidecar(path)
    differ = [name for name in RESUME_FIXED if getattr(stored, name) != getattr(config, name)]
    if differ:
        raise CheckpointError(
            f"{path}: its config differs from this one in {', '.join(differ)}; a resumed run "
            f"keeps {', '.join(RESUME_FIXED)}"
        )
    return path


def train(
    config: TrainConfig,
    *,
    resume: str | os.PathLike[str] | None = None,
    progress: bool = True,
    torch_threads: int = 1,
) -> TrainResult:
    """Train ``config`` to its budget (see the module documentation).

    Args:
        config: the validated config.
        resume: ``"latest"`` or a checkpoint ``.zip`` to continue from (None: a fresh run).
        progress: show a progress bar.
        torch_threads: torch threads of this process (the envs run in other processes).

    Raises:
        CheckpointError: ``resume`` names no usable checkpoint.
        HybridEnvError: an env argument is invalid (raised by the env, before training).
    """
    torch.set_num_threads(torch_threads)
    checkpoint = resolve_resume(config, resume) if resume is not None else None
    check_env(config)
    run_dir = config.run_dir
    atomic_write_text(run_dir / "config.yaml", yaml.safe_dump(config.raw, sort_keys=False))
    envs = make_vec_env(config, config.n_envs, config.seed)
    eval_envs = make_vec_env(config, config.evaluation.n_envs, config.evaluation.seed)
    try:
        if checkpoint is None:
            model = _new_model(config, envs)
            clock = RunClock()
        else:
            model = load_model(checkpoint, envs, config)
            if not load_replay_buffer(model, checkpoint) and hasattr(model, "learning_starts"):
                # a fresh replay buffer fills for learning_starts steps before training again
                model.learning_starts = model.num_timesteps + _learning_starts(config)
            clock = RunClock.resume(read_sidecar(checkpoint)[1])
        saved = [checkpoint]

        def save(steps: int) -> None:
            saved[0] = save_checkpoint(model, config, clock.state(steps))

        def write_curve(points: list[CurvePoint]) -> None:
            curve = _curve(config, points)
            curve.save(run_dir / "curve.json")
            plot_curves([curve], run_dir / "curve.png")

        callbacks: list[Any] = [
            ClockCallback(clock),
            SuccessEvaluation(
                eval_envs,
                config.evaluation.episodes,
                config.evaluation.every_steps,
                config.evaluation.seed,
                clock,
                write_curve,
            ),
            CheckpointCallback(config.checkpoint.every_steps, save),
        ]
        if config.budget.wall_clock_s is not None:
            callbacks.append(WallClockLimit(clock, config.budget.wall_clock_s))
        if progress:
            callbacks.append(ProgressBar(config.budget.timesteps, clock))
        remaining = config.budget.timesteps - model.num_timesteps
        if remaining > 0:
            model.learn(
                total_timesteps=remaining,
                callback=CallbackList(callbacks),
                reset_num_timesteps=checkpoint is None,
                tb_log_name=config.algorithm.upper(),
            )
    finally:
        envs.close()
        eval_envs.close()
    assert saved[0] is not None
    return TrainResult(saved[0], int(model.num_timesteps), _curve(config, clock.curve))


def _learning_starts(config: TrainConfig) -> int:
    """The config's ``learning_starts`` (env steps), or the algorithm's default."""
    default = inspect.signature(algorithm_class(config.algorithm).__init__).parameters
    return int(config.hyperparameters.get("learning_starts", default["learning_starts"].default))


def _curve(config: TrainConfig, points: list[CurvePoint]) -> LearningCurve:
    return LearningCurve(config.name, config.algorithm, config.env, tuple(points))


def _new_model(config: TrainConfig, envs: Any) -> Any:
    """A fresh SB3 model of ``config`` on ``envs``, logging to the run's TensorBoard folder."""
    policy_kwargs = dict(config.policy)
    if "activation_fn" in policy_kwargs:
        policy_kwargs["activation_fn"] = activation_class(policy_kwargs["activation_fn"])
    extra: dict[str, Any] = {}
    if config.her is not None:
        extra = {"replay_buffer_class": HerReplayBuffer, "replay_buffer_kwargs": config.her}
    cls = algorithm_class(config.algorithm)
    return cls(
        "MultiInputPolicy",
        envs,
        seed=config.seed,
        tensorboard_log=str(config.run_dir / "tensorboard"),
        policy_kwargs=policy_kwargs,
        device="cpu",
        verbose=0,
        **extra,
        **config.hyperparameters,
    )
