"""A trained policy as an assembly strategy on seeded episodes: ``learned_options``.

:func:`run_learned_episode` runs a checkpoint's policy (deterministic actions) for one seeded
episode of its env, built from the checkpoint's config with the episode's robot, perception and
layout offsets, and reports it as a :class:`hybrid_env.strategies.EpisodeResult`, so that it
compares with ``planning_only``, ``dmp_only`` and ``hybrid`` on the same seeds. Each decision
(an option of the options env, an action of the low-level env) is one entry of ``run.log``.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from typing import Any

from hybrid_env.options import TrajectoryLog
from hybrid_env.scene.contacts import PEAK_FORCE_KEYS
from hybrid_env.strategies import LEARNED_OPTIONS, EpisodeResult
from hybrid_env.training.checkpoints import read_sidecar
from hybrid_env.training.config import (
    LOW_LEVEL_ENV,
    OPTIONS_ENV,
    TrainConfig,
    algorithm_class,
)
from hybrid_env.training.envs import make_env
from skills.tree import TickRecord, TreeRun

LEARNED_LOW_LEVEL = "learned_low_level"
"""The strategy name of a policy over the low-level env."""
Offset = float | tuple[tuple[float, float], tuple[float, float]]


@dataclass(frozen=True)
class LoadedPolicy:
    """A checkpoint's model, ready to act, and its training config."""

    model: Any
    config: TrainConfig

    @classmethod
    def load(cls, checkpoint: str | os.PathLike[str]) -> LoadedPolicy:
        """Load ``checkpoint`` (a ``.zip`` with its sidecar) on the CPU, for acting only (an
        off-policy model gets a one-transition replay buffer instead of its training one)."""
        config, _ = read_sidecar(checkpoint)
        custom: dict[str, Any] = {}
        if config.algorithm == "sac":
            custom = {"replay_buffer_class": None, "replay_buffer_kwargs": {}, "buffer_size": 1}
        model = algorithm_class(config.algorithm).load(
            str(checkpoint), device="cpu", custom_objects=custom
        )
        return cls(model, config)

    @property
    def strategy(self) -> str:
        """``learned_options`` or ``learned_low_level``."""
        return LEARNED_OPTIONS if self.config.env == OPTIONS_ENV else LEARNED_LOW_LEVEL


def episode_arguments(
    config: TrainConfig,
    *,
    robot: str,
    perception: str,
    pick_offset: Offset,
    place_offset: Offset,
    perception_bias: tuple[float, float, float] | None,
    perception_noise: float | None = None,
) -> dict[str, Any]:
    """The env arguments of an episode: ``config``'s, with these replacing its own.

    ``perception_bias`` (m) and ``perception_noise`` (m, std) None keep the config's under
    position-only perception; exact and camera perceptions have neither bias nor noise (the
    perception model refuses them).
    """
    arguments: dict[str, Any] = {
        "robot": robot,
        "perception": perception,
        "pick_offset": pick_offset,
        "place_offset": place_offset,
    }
    if perception != "position_only":
        arguments.update(perception_bias=None, perception_noise=None)
        return arguments
    if perception_bias is not None:
        arguments["perception_bias"] = tuple(perception_bias)
    if perception_noise is not None:
        arguments["perception_noise"] = float(perception_noise)
    return arguments


def run_learned_episode(
    checkpoint: str | os.PathLike[str] | LoadedPolicy,
    *,
    robot: str = "iiwa14",
    perception: str = "position_only",
    pick_offset: Offset = 0.0,
    place_offset: Offset = 0.0,
    seed: int = 0,
    perception_bias: tuple[float, float, float] | None = None,
    perception_noise: float | None = None,
    robot_model: str = "ideal",
) -> EpisodeResult:
    """Run one seeded episode of a trained policy (see the module documentation).

    Args:
        checkpoint: a checkpoint ``.zip`` (with its sidecar) or a :class:`LoadedPolicy`.
        robot: ``"iiwa14"`` or ``"iiwa7"``.
        perception: one of :data:`hybrid_env.perception.PERCEPTION_MODES`.
        pick_offset, place_offset: feeder and assembly-site offset ranges (see the env).
        seed: the episode seed (layout offsets, start configuration, perception error).
        perception_bias: (3,) m; None: the training config's (see :func:`episode_arguments`).
            A policy that learnt to correct its training bias expects that bias.
        perception_noise: standard deviation (m) of position-only perception's error; None: the
            training config's.
        robot_model: ``"ideal"`` or ``"realistic"`` (see :mod:`hybrid_env.robot_model`).
    """
    policy = checkpoint if isinstance(checkpoint, LoadedPolicy) else LoadedPolicy.load(checkpoint)
    arguments = episode_arguments(
        policy.config,
        robot=robot,
        perception=perception,
        pick_offset=pick_offset,
        place_offset=place_offset,
        perception_bias=perception_bias,
        perception_noise=perception_noise,
    )
    env = make_env(policy.config, **arguments, robot_model=robot_model)
    base = env.unwrapped
    obs, info = env.reset(seed=seed)
    log: list[TickRecord] = []
    low_level = TrajectoryLog()
    peaks = dict.fromkeys(PEAK_FORCE_KEYS, 0.0)
    done = False
    start = time.perf_counter()
    while not done:
        action, _ = policy.model.predict(obs, deterministic=True)
        obs, _, terminated, truncated, info = env.step(action)
        done = terminated or truncated
        peaks = {key: max(peaks[key], float(info[key])) for key in PEAK_FORCE_KEYS}
        name = info.get("option", "action")
        log.append(
            TickRecord(len(log) + 1, name, info.get("outcome", "success"), info.get("reason", ""))
        )
        if policy.config.env == LOW_LEVEL_ENV:
            low_level.positions.append(base.data.site_xpos[base.scene.tcp_site].copy())
            low_level.kinds.append("policy")
    compute_time = time.perf_counter() - start
    success = bool(info["is_success"])
    status = "success" if success else "failure"
    reason = "the block is placed" if success else f"not placed after {len(log)} decisions"
    trajectory = base.trajectory if policy.config.env == OPTIONS_ENV else low_level
    robot_env = base.low if policy.config.env == OPTIONS_ENV else base
    result = EpisodeResult(
        strategy=policy.strategy,
        robot=robot,
        robot_model=robot_model,
        perception=perception,
        seed=seed,
        success=success,
        position_error=float(info["position_error"]),
        orientation_error=float(info["orientation_error"]),
        duration=float(base.data.time),
        compute_time=compute_time,
        peak_forces=peaks,
        limit_audit=robot_env.limit_audit,
        run=TreeRun(status, len(log), reason, tuple(log)),
        trajectory=trajectory,
        n_blocks=1,
        blocks_placed=int(success),
    )
    env.close()
    return result
