"""The assembly strategies of the published experiments, run on seeded episodes.

- ``planning_only``: plan to the perceived block and slot poses (IK), approach straight, grasp,
  place (``configs/trees/planning_only.yaml``);
- ``dmp_only``: one DMP learnt from a demonstration of the whole assembly motion
  (``configs/trees/dmp_only.yaml``);
- ``hybrid``: reach by planning between stored configurations, grasp and place by DMPs, in the
  behaviour tree of the published system, made robust: the fine skills feel their contacts
  (spiral search, re-centred grasp), a failed grasp or place is retreated from and tried again
  (``configs/trees/hybrid.yaml``);
- ``hybrid_published``: the same reaches and DMPs as published, before that: the fine skills run
  as plain DMPs (the option library's contact sensing off) and a failed grasp or place fails
  the episode (``configs/trees/hybrid_published.yaml``).

Every strategy runs in the same low-level env (``hybrid_env/IiwaBlockAssembly-v0``), at the
same seeds, so the episodes differ only by the strategy. Success is measured from the simulated
block poses: every block within 5 mm and 5° of its slot, released, at rest. A patch of several
blocks is built by running the strategy's tree once per block, in the patch's order, each next
slot bounded by the blocks already placed.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import gymnasium as gym
import mujoco
import numpy as np

from hybrid_env.envs.monitor import LimitAudit
from hybrid_env.envs.rewards import pose_errors
from hybrid_env.errors import HybridEnvError
from hybrid_env.options import (
    Operator,
    OptionLibrary,
    SimulatedRobot,
    TrajectoryLog,
    default_library_path,
)
from hybrid_env.resources import config_path
from skills.tree import TickRecord, TreeRun, load_tree, run_tree

STRATEGIES: tuple[str, ...] = ("planning_only", "dmp_only", "hybrid", "hybrid_published")
"""The hand-written strategies, each a behaviour tree of ``configs/trees/``."""
PLAIN_DMPS: frozenset[str] = frozenset({"hybrid_published"})
"""The strategies whose fine skills feel nothing (the option library's ``contact.sensing`` off)."""
LEARNED_OPTIONS = "learned_options"
"""The strategy of a policy trained over the options env: it runs the hybrid's options, in the
order and with the grasp-goal corrections it learnt (:mod:`hybrid_env.training.strategy`)."""
TREE_DIR = config_path("trees")


class StrategyError(HybridEnvError, ValueError):
    """An unknown strategy name."""


@dataclass(frozen=True)
class EpisodeResult:
    """One episode of one strategy.

    Attributes:
        strategy, robot, perception, seed: what ran.
        robot_model: the simulated robot's model (``"ideal"`` or ``"realistic"``, see
            :mod:`hybrid_env.robot_model`).
        success: every block ended within 5 mm and 5° of its slot, released, at rest.
        position_error: final block position error (m), the largest over the blocks.
        orientation_error: final block orientation error (rad), the largest over the blocks.
        duration: simulated time of the episode (s).
        compute_time: wall-clock time of the episode (s).
        peak_forces: largest robot contact normal force (N) of the episode per category, keyed
            ``peak_force_<category>`` (environment, block, person, self;
            :mod:`hybrid_env.scene.contacts`).
        limit_audit: the episode against the safety limits (joint speeds, robot–environment
            force stretches; :class:`~hybrid_env.envs.monitor.LimitAudit`).
        run: the behaviour tree's result and tick log (the runs of all blocks, in order).
        trajectory: the TCP path with the kind of option that drove each point.
        n_blocks: blocks in the patch.
        blocks_placed: blocks in their slots at the end.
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
    peak_forces: dict[str, float]
    limit_audit: LimitAudit
    run: TreeRun
    trajectory: TrajectoryLog
    n_blocks: int = 1
    blocks_placed: int = 0
    robot_model: str = "ideal"


def check_strategy(name: str) -> str:
    """``name`` if it is a strategy, else :class:`StrategyError` listing the accepted ones."""
    if name not in STRATEGIES:
        raise StrategyError(f"unknown strategy {name!r}; accepted: {', '.join(STRATEGIES)}")
    return name


def strategy_library(strategy: str, library: OptionLibrary) -> OptionLibrary:
    """``library`` as ``strategy`` runs it: with its contact sensing off for :data:`PLAIN_DMPS`,
    else unchanged."""
    if strategy not in PLAIN_DMPS:
        return library
    return replace(library, contact=library.contact.model_copy(update={"sensing": False}))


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
    n_blocks: int = 1,
    block_seed: int = 0,
    perception_bias: tuple[float, float, float] = (0.0, 0.0, 0.0),
    robot_model: str = "ideal",
    pick_yaw: float | tuple[float, float] = 0.0,
    place_yaw: float | tuple[float, float] = 0.0,
    perception_noise: float = 0.0,
) -> EpisodeResult:
    """Run one seeded episode of ``strategy``.

    Args:
        strategy: ``"planning_only"``, ``"dmp_only"``, ``"hybrid"`` or ``"hybrid_published"``.
        robot: ``"iiwa14"`` or ``"iiwa7"``.
        perception: ``"exact"``, ``"position_only"``, or the overhead depth camera's
            ``"camera"`` (positions) or ``"camera_pose"`` (with yaws).
        pick_offset, place_offset: feeder and assembly-site offset ranges (see the env).
        seed: the episode seed (layout offsets, start configuration, perception error).
        library: the option library (default ``configs/options/<robot>.yaml``); the strategies
            of :data:`PLAIN_DMPS` run it with its contact sensing off.
        on_step: called with the model and data every 10 ms of simulated time (video).
        max_ticks: the tree's tick limit (one tick is ``library.tick`` simulated seconds).
        human_gripper: the gripper waits for a simulated operator's signal (reaction times
            drawn from the episode seed), as the hand-actuated gripper of the published setup.
        n_blocks: blocks of the patch to place, one tree run each (``dmp_only`` places one:
            its demonstration is of one whole assembly motion).
        block_seed: seed of the Voronoi patch.
        perception_bias: a systematic error (m, world) of every perceived position, as a
            camera calibration error; position-only perception only.
        robot_model: ``"ideal"`` (the simulated robot is the controller's model) or
            ``"realistic"`` (friction, sensor noise, latency, payload it does not know).
        pick_yaw, place_yaw: feeder and assembly-site yaw ranges (rad; see the env).
        perception_noise: standard deviation (m) of the Gaussian error of every perceived
            position coordinate, one draw per object and episode; position-only perception only.

    Raises:
        StrategyError: an unknown strategy, or ``dmp_only`` with more than one block.
        EnvSpecError: an unknown robot model.
    """
    check_strategy(strategy)
    if strategy == "dmp_only" and n_blocks != 1:
        raise StrategyError(
            f"dmp_only places one block (its demonstration is one whole assembly motion), "
            f"got n_blocks={n_blocks}"
        )
    library = strategy_library(strategy, library or OptionLibrary.load(default_library_path(robot)))
    env = gym.make(
        "hybrid_env/IiwaBlockAssembly-v0",
        robot=robot,
        perception=perception,
        pick_offset=pick_offset,
        place_offset=place_offset,
        n_blocks=n_blocks,
        block_seed=block_seed,
        perception_bias=tuple(perception_bias),
        perception_noise=perception_noise,
        robot_model=robot_model,
        pick_yaw=pick_yaw,
        place_yaw=place_yaw,
    ).unwrapped
    env.reset(seed=seed)
    operator = Operator(np.random.default_rng([seed, 1])) if human_gripper else None
    sim = SimulatedRobot(env, library, on_step=on_step, operator=operator)
    start = time.perf_counter()
    runs = []
    try:
        for k in range(n_blocks):
            runs.append(
                run_tree(load_tree(TREE_DIR / f"{strategy}.yaml", sim), max_ticks=max_ticks)
            )
            if not runs[-1].success or (k < n_blocks - 1 and not env.advance_block()):
                break
    finally:
        sim.close()
    compute_time = time.perf_counter() - start
    errors = np.array([_block_errors(env, k) for k in range(n_blocks)])
    position_error, orientation_error = errors.max(axis=0)
    placed = sum(env.block_placed(k) for k in range(n_blocks))
    result = EpisodeResult(
        strategy=strategy,
        robot=robot,
        perception=perception,
        seed=seed,
        success=placed == n_blocks,
        position_error=float(position_error),
        orientation_error=float(orientation_error),
        duration=float(env.data.time),
        compute_time=compute_time,
        peak_forces=env.peak_forces,
        limit_audit=env.limit_audit,
        run=_combine(runs),
        trajectory=sim.log,
        n_blocks=n_blocks,
        blocks_placed=placed,
        robot_model=robot_model,
    )
    env.close()
    return result


def _block_errors(env: gym.Env, k: int) -> tuple[float, float]:
    """Position (m) and orientation (rad) error of block ``k`` from its slot."""
    body = env.scene.block_bodies[k]
    achieved = np.concatenate([env.data.xpos[body], env.data.xquat[body]])
    desired = np.concatenate(env.scene.target_pose(k))
    position, orientation = pose_errors(achieved, desired)
    return float(position), float(orientation)


def _combine(runs: list[TreeRun]) -> TreeRun:
    """One tree run of the runs for successive blocks: ticks add up, the log runs on, the
    reason is the last run's, prefixed by its block when there are several."""
    if len(runs) == 1:
        return runs[0]
    log: list[TickRecord] = []
    ticks = 0
    for run in runs:
        log += [TickRecord(r.tick + ticks, r.leaf, r.status, r.reason) for r in run.log]
        ticks += run.ticks
    last = runs[-1]
    return TreeRun(last.status, ticks, f"block {len(runs) - 1}: {last.reason}", tuple(log))
