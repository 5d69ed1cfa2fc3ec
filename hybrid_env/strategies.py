"""The three assembly strategies of the published experiments, run on seeded episodes.

- ``planning_only``: plan to the perceived block and slot poses (IK), approach straight, grasp,
  place (``configs/trees/planning_only.yaml``);
- ``dmp_only``: one DMP learnt from a demonstration of the whole assembly motion
  (``configs/trees/dmp_only.yaml``);
- ``hybrid``: reach by planning between stored configurations, grasp and place by DMPs, in the
  behaviour tree of the published system (``configs/trees/hybrid.yaml``).

Every strategy runs in the same low-level env (``hybrid_env/IiwaBlockAssembly-v0``), at the
same seeds, so the episodes differ only by the strategy. Success is measured from the simulated
block pose: within 5 mm and 5° of its slot, released.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np

from hybrid_env.envs.options import (
    Operator,
    OptionLibrary,
    SimulatedRobot,
    TrajectoryLog,
    default_library_path,
)
from hybrid_env.envs.rewards import pose_errors
from hybrid_env.errors import HybridEnvError
from skills.tree import TreeRun, load_tree, run_tree

STRATEGIES: tuple[str, ...] = ("planning_only", "dmp_only", "hybrid")
TREE_DIR = Path(__file__).resolve().parents[1] / "configs" / "trees"


class StrategyError(HybridEnvError, ValueError):
    """An unknown strategy name."""


@dataclass(frozen=True)
class EpisodeResult:
    """One episode of one strategy.

    Attributes:
        strategy, robot, perception, seed: what ran.
        success: the block ended within 5 mm and 5° of its slot, released.
        position_error: final block position error (m).
        orientation_error: final block orientation error (rad).
        duration: simulated time of the episode (s).
        compute_time: wall-clock time of the episode (s).
        peak_contact_force: largest robot contact normal force (N).
        run: the behaviour tree's result and tick log.
        trajectory: the TCP path with the kind of option that drove each point.
    """

    strategy: str
    robot: str
    perception: str
    seed: int
    success: bool
    position_error: float
    orientation_error: float
    duration: float
    compute_time: float
    peak_contact_force: float
    run: TreeRun
    trajectory: TrajectoryLog


def check_strategy(name: str) -> str:
    """``name`` if it is a strategy, else :class:`StrategyError` listing the accepted ones."""
    if name not in STRATEGIES:
        raise StrategyError(f"unknown strategy {name!r}; accepted: {', '.join(STRATEGIES)}")
    return name


def run_episode(
    strategy: str,
    *,
    robot: str = "iiwa14",
    perception: str = "position_only",
    pick_offset: float | tuple[tuple[float, float], tuple[float, float]] = 0.0,
    place_offset: float | tuple[tuple[float, float], tuple[float, float]] = 0.0,
    seed: int = 0,
    library: OptionLibrary | None = None,
    on_step: Callable[[mujoco.MjModel, mujoco.MjData], None] | None = None,
    max_ticks: int = 20_000,
    human_gripper: bool = False,
) -> EpisodeResult:
    """Run one seeded episode of ``strategy``.

    Args:
        strategy: ``"planning_only"``, ``"dmp_only"`` or ``"hybrid"``.
        robot: ``"iiwa14"`` or ``"iiwa7"``.
        perception: ``"exact"`` or ``"position_only"``.
        pick_offset, place_offset: feeder and assembly-site offset ranges (see the env).
        seed: the episode seed (layout offsets, start configuration, perception error).
        library: the option library (default ``configs/options/<robot>.yaml``).
        on_step: called with the model and data every 10 ms of simulated time (video).
        max_ticks: the tree's tick limit (one tick is ``library.tick`` simulated seconds).
        human_gripper: the gripper waits for a simulated operator's signal (reaction times
            drawn from the episode seed), as the hand-actuated gripper of the published setup.
    """
    check_strategy(strategy)
    library = library or OptionLibrary.load(default_library_path(robot))
    env = gym.make(
        "hybrid_env/IiwaBlockAssembly-v0",
        robot=robot,
        perception=perception,
        pick_offset=pick_offset,
        place_offset=place_offset,
    ).unwrapped
    env.reset(seed=seed)
    operator = Operator(np.random.default_rng([seed, 1])) if human_gripper else None
    sim = SimulatedRobot(env, library, on_step=on_step, operator=operator)
    start = time.perf_counter()
    try:
        run = run_tree(load_tree(TREE_DIR / f"{strategy}.yaml", sim), max_ticks=max_ticks)
    finally:
        sim.close()
    compute_time = time.perf_counter() - start
    body = env.scene.block_bodies[0]
    achieved = np.concatenate([env.data.xpos[body], env.data.xquat[body]])
    desired = np.concatenate(env.scene.target_pose(0))
    position_error, orientation_error = pose_errors(achieved, desired)
    result = EpisodeResult(
        strategy=strategy,
        robot=robot,
        perception=perception,
        seed=seed,
        success=sim.block_in_slot(),
        position_error=float(position_error),
        orientation_error=float(orientation_error),
        duration=float(env.data.time),
        compute_time=compute_time,
        peak_contact_force=env.peak_contact_force,
        run=run,
        trajectory=sim.log,
    )
    env.close()
    return result
