"""Checkpoint files of a training run.

A checkpoint is the Stable-Baselines3 zip ``<run>/checkpoints/step_<N>.zip`` with a JSON
sidecar of the same stem (``step_<N>.json``) that makes it self-contained::

    {"version": 1, "kind": "training_checkpoint", "num_timesteps": N,
     "sim_seconds": ..., "wall_seconds": ..., "config": {...}, "curve": [...]}

``sim_seconds`` is the simulated time (s) of every training env together, ``wall_seconds`` the
wall-clock time (s) of the run so far (resumed runs add theirs), ``config`` the training config
as plain data and ``curve`` the evaluation points so far (:class:`~.curves.CurvePoint` fields).
An off-policy run may store its replay buffer beside them (``step_<N>.replay.pkl``). Every file
is written atomically.
"""

from __future__ import annotations

import argparse
import json
import os
import re
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from hybrid_env.errors import HybridEnvError
from hybrid_env.training.config import TrainConfig, algorithm_class, parse_config
from hybrid_env.training.curves import CurvePoint
from skills.arguments import Parse
from skills.file_arguments import loadable, zip_archive
from skills.fileio import atomic_write, atomic_write_text, read_json

CHECKPOINT_KIND = "training_checkpoint"
CHECKPOINT_VERSION = 1
_STEP = re.compile(r"^step_(\d+)\.zip$")


class CheckpointError(HybridEnvError, ValueError):
    """A missing or unreadable checkpoint, or one of another config than the run's."""


@dataclass(frozen=True)
class RunState:
    """Where a run stands: env steps, simulated and wall-clock seconds, the curve so far."""

    num_timesteps: int = 0
    sim_seconds: float = 0.0
    wall_seconds: float = 0.0
    curve: tuple[CurvePoint, ...] = ()


def checkpoint_path(run_dir: Path, num_timesteps: int) -> Path:
    """``<run_dir>/checkpoints/step_<num_timesteps>.zip`` (zero-padded to 9 digits)."""
    return run_dir / "checkpoints" / f"step_{num_timesteps:09d}.zip"


def latest_checkpoint(run_dir: Path) -> Path:
    """The checkpoint of ``run_dir`` with the most env steps.

    Raises:
        CheckpointError: there is none.
    """
    folder = run_dir / "checkpoints"
    found = sorted(
        (int(match.group(1)), path)
        for path in (folder.iterdir() if folder.is_dir() else ())
        if (match := _STEP.match(path.name)) and path.with_suffix(".json").exists()
    )
    if not found:
        raise CheckpointError(f"{folder}: no checkpoint (step_<N>.zip with its .json) to resume")
    return found[-1][1]


def save_checkpoint(model: Any, config: TrainConfig, state: RunState) -> Path:
    """Write ``model`` (an SB3 algorithm) and its sidecar for ``state``; returns the zip path."""
    path = checkpoint_path(config.run_dir, state.num_timesteps)
    atomic_write(path, model.save)
    if config.checkpoint.replay_buffer and getattr(model, "replay_buffer", None) is not None:
        atomic_write(path.with_suffix(".replay.pkl"), model.save_replay_buffer)
    sidecar = {
        "version": CHECKPOINT_VERSION,
        "kind": CHECKPOINT_KIND,
        "num_timesteps": state.num_timesteps,
        "sim_seconds": state.sim_seconds,
        "wall_seconds": state.wall_seconds,
        "config": config.raw,
        "curve": [asdict(point) for point in state.curve],
    }
    atomic_write_text(path.with_suffix(".json"), json.dumps(sidecar, indent=1) + "\n")
    return path


def read_sidecar(path: str | os.PathLike[str]) -> tuple[TrainConfig, RunState]:
    """The config and run state stored with the checkpoint ``path`` (the ``.zip``).

    Raises:
        CheckpointError: the zip or its sidecar is missing.
        FileFormatError: the sidecar is unreadable or of another kind or version.
    """
    path = Path(path)
    sidecar = path.with_suffix(".json")
    if not path.is_file() or not sidecar.is_file():
        raise CheckpointError(f"{path}: a checkpoint needs the .zip and its .json sidecar")
    data = read_json(sidecar, CHECKPOINT_VERSION, CHECKPOINT_KIND)
    config = parse_config(data["config"], source=sidecar)
    state = RunState(
        num_timesteps=int(data["num_timesteps"]),
        sim_seconds=float(data["sim_seconds"]),
        wall_seconds=float(data["wall_seconds"]),
        curve=tuple(CurvePoint(**point) for point in data["curve"]),
    )
    return config, state


def load_model(path: str | os.PathLike[str], env: Any, config: TrainConfig) -> Any:
    """The SB3 model of checkpoint ``path``, attached to ``env`` (a VecEnv), on the CPU."""
    cls = algorithm_class(config.algorithm)
    return cls.load(str(path), env=env, device="cpu")


def load_replay_buffer(model: Any, path: str | os.PathLike[str]) -> bool:
    """Load the replay buffer stored beside checkpoint ``path`` into ``model``, if there is one."""
    buffer = Path(path).with_suffix(".replay.pkl")
    if not buffer.is_file():
        return False
    model.load_replay_buffer(str(buffer))
    return True


SB3_MEMBERS: tuple[str, ...] = ("data", "policy.pth")
"""Members every Stable-Baselines3 model zip holds: its parameters (JSON) and policy weights."""


def policy_checkpoint(env: str | None = None) -> Parse[str]:
    """The ``type=`` of a policy checkpoint argument: a complete SB3 zip with its sidecar that
    loads as :class:`hybrid_env.training.strategy.LoadedPolicy` does, of the env ``env`` (any
    if None), returned as the text given. Checked before any episode: a corrupt, truncated or
    foreign file is refused."""

    def load(path: Path) -> None:
        config, _ = read_sidecar(path)
        if env is not None and config.env != env:
            raise argparse.ArgumentTypeError(
                f"checkpoint {path} is a policy of {config.env}; expected one of {env}"
            )
        from hybrid_env.training.strategy import LoadedPolicy

        LoadedPolicy.load(path)

    check = loadable(zip_archive(*SB3_MEMBERS, what="checkpoint"), load, "checkpoint")

    def parse(text: str) -> str:
        check(text)
        return text

    return parse
