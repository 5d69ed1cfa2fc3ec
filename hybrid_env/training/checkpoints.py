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

:func:`check_checkpoint` refuses, before anything is built or written, a checkpoint that cannot
be resumed: a missing, corrupt or truncated zip, sidecar or replay buffer, or files that do not
belong together or to the run's config.
"""

from __future__ import annotations

import argparse
import json
import os
import pickletools
import re
import zipfile
import zlib
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from gymnasium import spaces
from stable_baselines3.common.save_util import load_from_zip_file

from hybrid_env.errors import HybridEnvError, TrainingConfigError
from hybrid_env.training.config import TrainConfig, algorithm_class, parse_config
from hybrid_env.training.curves import CurvePoint
from skills.arguments import Parse
from skills.errors import FileFormatError
from skills.file_arguments import loadable, zip_archive
from skills.fileio import atomic_write, atomic_write_text, read_json

CHECKPOINT_KIND = "training_checkpoint"
CHECKPOINT_VERSION = 1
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
POLICY = "MultiInputPolicy"
"""The SB3 policy alias of every training run (dict observations)."""
MODEL_MEMBERS: tuple[str, ...] = ("data", "policy.pth")
"""Members of every Stable-Baselines3 model zip: its parameters and its policy's weights."""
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
        raise CheckpointError(
            f"{folder} holds no checkpoint to resume (step_<N>.zip with its .json sidecar); "
            "start the run without resuming, or name a checkpoint .zip"
        )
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


def _field(data: Any, name: str, sidecar: Path, expected: str) -> Any:
    """``data[name]`` of a sidecar, else :class:`FileFormatError` naming file, field, expected."""
    if not isinstance(data, dict) or name not in data:
        raise FileFormatError(f"{sidecar}: missing field {name!r} (expected {expected})")
    return data[name]


def read_sidecar(path: str | os.PathLike[str]) -> tuple[TrainConfig, RunState]:
    """The config and run state stored with the checkpoint ``path`` (the ``.zip``).

    Raises:
        CheckpointError: the zip or its sidecar is missing.
        FileFormatError: the sidecar is unreadable, of another kind or version, or lacks a field
            or has one of the wrong type (the message names the sidecar and the field).
    """
    path = Path(path)
    sidecar = path.with_suffix(".json")
    if not path.is_file() or not sidecar.is_file():
        raise CheckpointError(f"{path}: a checkpoint needs the .zip and its .json sidecar")
    data = read_json(sidecar, CHECKPOINT_VERSION, CHECKPOINT_KIND)
    config = parse_config(_field(data, "config", sidecar, "a mapping"), source=sidecar)
    fields = {
        "num_timesteps": (int, int, "an integer >= 0"),
        "sim_seconds": (int | float, float, "a number >= 0"),
        "wall_seconds": (int | float, float, "a number >= 0"),
    }
    values: dict[str, Any] = {}
    for name, (kind, convert, expected) in fields.items():
        value = _field(data, name, sidecar, expected)
        if isinstance(value, bool) or not isinstance(value, kind) or not value >= 0:
            raise FileFormatError(f"{sidecar}: field {name!r} is {value!r}, expected {expected}")
        values[name] = convert(value)
    curve = _field(data, "curve", sidecar, "a list of evaluation points")
    try:
        points = tuple(CurvePoint(**point) for point in curve)
    except TypeError as exc:
        raise FileFormatError(
            f"{sidecar}: field 'curve' is not a list of evaluation points ({exc})"
        ) from exc
    return config, RunState(curve=points, **values)


def check_checkpoint(
    path: str | os.PathLike[str],
    config: TrainConfig,
    observation_space: spaces.Space[Any],
    action_space: spaces.Space[Any],
) -> RunState:
    """Check that the checkpoint ``path`` (the ``.zip``) can resume a run of ``config`` whose
    env has these spaces, without building or writing anything; returns its run state.

    Checked: the sidecar (:func:`read_sidecar`) and its config (the same :data:`RESUME_FIXED`
    entries as ``config``), the zip (every member readable, its CRCs right: a corrupt or
    truncated zip fails here), that the zip is a model of ``config``'s algorithm at the
    sidecar's step count with the env's spaces, and a stored replay buffer (a complete pickle).

    Raises:
        CheckpointError: the message names the file and what is wrong with it (an unreadable
            sidecar or sidecar config too: see :func:`read_sidecar`).
    """
    path = Path(path)
    try:
        stored, state = read_sidecar(path)
    except (FileFormatError, TrainingConfigError) as exc:
        raise CheckpointError(str(exc)) from exc
    differ = [name for name in RESUME_FIXED if getattr(stored, name) != getattr(config, name)]
    if differ:
        raise CheckpointError(
            f"{path.with_suffix('.json')}: its config differs from this one in "
            f"{', '.join(differ)}; a resumed run keeps {', '.join(RESUME_FIXED)}"
        )
    _check_zip(path)
    try:
        data, _, _ = load_from_zip_file(path, device="cpu")
    except Exception as exc:  # json, torch and pickle errors alike
        raise CheckpointError(f"{path}: not a readable Stable-Baselines3 model ({exc})") from exc
    assert data is not None  # its "data" member is there (_check_zip)
    policy = algorithm_class(config.algorithm).policy_aliases[POLICY]
    if not isinstance(data.get("policy_class"), type) or not issubclass(
        data["policy_class"], policy
    ):
        raise CheckpointError(
            f"{path}: its policy is {data.get('policy_class')!r}, not the {policy.__name__} "
            f"of {config.algorithm}"
        )
    if data.get("num_timesteps") != state.num_timesteps:
        raise CheckpointError(
            f"{path}: the model is at {data.get('num_timesteps')} env steps, its sidecar "
            f"{path.with_suffix('.json')} says {state.num_timesteps}: they do not belong together"
        )
    for name, space in (("observation", observation_space), ("action", action_space)):
        if data.get(f"{name}_space") != space:
            raise CheckpointError(
                f"{path}: its {name} space {data.get(f'{name}_space')} is not the env's {space}"
            )
    _check_pickle(path.with_suffix(".replay.pkl"))
    return state


def _check_zip(path: Path) -> None:
    """Read every member of the zip ``path`` and check its CRC.

    Raises:
        CheckpointError: it is truncated, corrupt or no zip.
    """
    try:
        with zipfile.ZipFile(path) as archive:
            bad = archive.testzip()
            missing = [name for name in MODEL_MEMBERS if name not in archive.namelist()]
    except (OSError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
        raise CheckpointError(f"{path}: corrupt or truncated checkpoint zip ({exc})") from exc
    if bad is not None:
        raise CheckpointError(
            f"{path}: corrupt or truncated checkpoint zip (member {bad!r} fails its CRC check)"
        )
    if missing:
        raise CheckpointError(
            f"{path}: corrupt or truncated checkpoint zip (no member {missing[0]!r}: not the "
            "zip of a Stable-Baselines3 model)"
        )


def _check_pickle(path: Path) -> None:
    """Read the pickle ``path`` (if there is one) to its end without building its objects.

    Raises:
        CheckpointError: it is truncated or not a pickle.
    """
    if not path.is_file():
        return
    try:
        with path.open("rb") as handle:
            for _ in pickletools.genops(handle):
                pass
    except (OSError, ValueError) as exc:
        raise CheckpointError(f"{path}: corrupt or truncated replay buffer ({exc})") from exc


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
