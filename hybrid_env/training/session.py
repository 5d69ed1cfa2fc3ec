"""A training run of a config, fresh or resumed from a checkpoint.

The run folder ``<output>/<name>/`` holds ``config.yaml`` (the config as run), ``checkpoints/``
(:mod:`~hybrid_env.training.checkpoints`), ``tensorboard/`` (SB3's TensorBoard logs),
``curve.json`` and ``curve.png`` (:mod:`~hybrid_env.training.curves`, rewritten after every
evaluation). A resumed run continues the step count, the simulated and wall-clock time and the
curve of its checkpoint, and appends to the same TensorBoard run. An off-policy run resumed
without a stored replay buffer (``checkpoint.replay_buffer: false``) fills a fresh one for
``learning_starts`` env steps before it trains again.

Everything is checked before the first file is written: the config (when loaded), one env built
in this process, the Ray cluster with ``vec_env: ray`` (:func:`~.ray_vec_env.connect`), the
checkpoint to resume (:func:`~.checkpoints.check_checkpoint`), then the run folder (created,
and ``config.yaml`` written into it). From then on SIGINT (Ctrl-C) and SIGTERM stop the run at
its next env step (:mod:`~hybrid_env.training.interrupts`), with a checkpoint of that step
written as a periodic one is; the result says which signal stopped it.
"""

from __future__ import annotations

import inspect
import os
import signal
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
import yaml
from gymnasium import spaces
from stable_baselines3.common.callbacks import CallbackList
from stable_baselines3.her import HerReplayBuffer

from hybrid_env.errors import HybridEnvError
from hybrid_env.training.activations import activation_class
from hybrid_env.training.callbacks import (
    CheckpointCallback,
    ClockCallback,
    ProgressBar,
    RunClock,
    StopOnRequest,
    SuccessEvaluation,
    WallClockLimit,
)
from hybrid_env.training.checkpoints import (
    check_checkpoint,
    latest_checkpoint,
    load_model,
    load_replay_buffer,
    read_sidecar,
    save_checkpoint,
)
from hybrid_env.training.config import TrainConfig, algorithm_class
from hybrid_env.training.curves import CurvePoint, LearningCurve, plot_curves
from hybrid_env.training.envs import make_env, make_vec_env
from hybrid_env.training.interrupts import StopRequest
from hybrid_env.training.ray_vec_env import connect
from skills.fileio import atomic_write_text


class RunFolderError(HybridEnvError, OSError):
    """A run folder that cannot be created or written in."""


@dataclass(frozen=True)
class TrainResult:
    """The end of a run: its last checkpoint, env steps and learning curve, and the signal that
    stopped it before its budget (None: it ran to its budget or wall-clock limit)."""

    checkpoint: Path
    num_timesteps: int
    curve: LearningCurve
    interrupted: signal.Signals | None = None


def check_env(config: TrainConfig) -> tuple[spaces.Space[Any], spaces.Space[Any]]:
    """Build (and close) one env of ``config`` in this process, so that a bad env argument
    raises the env's own error here rather than in a worker process; returns the env's
    observation and action spaces."""
    env = make_env(config)
    try:
        return env.observation_space, env.action_space
    finally:
        env.close()


def resolve_resume(
    config: TrainConfig,
    resume: str | os.PathLike[str],
    observation_space: spaces.Space[Any],
    action_space: spaces.Space[Any],
) -> Path:
    """The checkpoint to resume, ``"latest"`` (the run folder's newest) or a ``.zip`` path,
    checked to resume ``config`` on an env of these spaces (:func:`check_checkpoint`).

    Raises:
        CheckpointError: none found, or one that cannot resume this run (the message names the
            file and what is wrong).
    """
    path = latest_checkpoint(config.run_dir) if str(resume) == "latest" else Path(resume)
    check_checkpoint(path, config, observation_space, action_space)
    return path


def prepare_run_dir(config: TrainConfig) -> None:
    """Create the run folder and its ``checkpoints/`` and write ``config.yaml``: the first
    writes of a run, made once every check passed.

    Raises:
        RunFolderError: the folder cannot be created or written in (read-only, or a file in
            the way).
    """
    run_dir = config.run_dir
    try:
        (run_dir / "checkpoints").mkdir(parents=True, exist_ok=True)
        atomic_write_text(run_dir / "config.yaml", yaml.safe_dump(config.raw, sort_keys=False))
    except OSError as exc:
        raise RunFolderError(
            f"{run_dir}: cannot create the run folder or write in it ({exc.strerror or exc}); "
            f"the config's 'output' ({config.output}) must be a writable folder"
        ) from exc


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
        RunFolderError: the run folder cannot be written.
        HybridEnvError: an env argument is invalid (raised by the env, before training).
        RayConnectionError: with ``vec_env: ray``, the cluster cannot be reached.
    """
    torch.set_num_threads(torch_threads)
    observation_space, action_space = check_env(config)
    if config.vec_env == "ray":  # before StopRequest: ray.init sets a SIGTERM handler of its own
        connect(config.ray_address)
    checkpoint = None
    if resume is not None:
        checkpoint = resolve_resume(config, resume, observation_space, action_space)
    with StopRequest() as stop:
        return _train(config, checkpoint, progress, stop)


def _train(
    config: TrainConfig, checkpoint: Path | None, progress: bool, stop: StopRequest
) -> TrainResult:
    """Train ``config`` from ``checkpoint`` (None: afresh), checked, until its budget or
    ``stop``."""
    run_dir = config.run_dir
    prepare_run_dir(config)
    with ExitStack() as opened:
        envs = make_vec_env(config, config.n_envs, config.seed)
        opened.callback(envs.close)
        eval_envs = make_vec_env(config, config.evaluation.n_envs, config.evaluation.seed)
        opened.callback(eval_envs.close)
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
                stop,
            ),
            CheckpointCallback(config.checkpoint.every_steps, save),
            StopOnRequest(stop),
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
    assert saved[0] is not None
    curve = _curve(config, clock.curve)
    return TrainResult(saved[0], int(model.num_timesteps), curve, stop.signal)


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
