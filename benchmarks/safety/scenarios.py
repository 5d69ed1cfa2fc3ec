"""The fault-injection scenarios: each builds a probed env, injects its fault, runs and measures.

Every scenario is a function of the robot name and a seed returning a
:class:`Run`: the probe's measurements, when the fault began (``onset``, s), the stop, the
tree's end and success. :func:`run_scenario` turns one into the JSON row of
:mod:`benchmarks.safety.report`; it is the worker function of the benchmark.

Frames and units: world frame, metres, radians, seconds, newtons.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from benchmarks.safety.probe import SAFETY_PROFILE, Probe, ProbedEnv, Push
from hybrid_env.control import add_mujoco_payload
from hybrid_env.envs.monitor import ENVIRONMENT_FORCE_LIMIT
from hybrid_env.options import OptionLibrary, SimulatedRobot, default_library_path
from hybrid_env.robot import ARM_JOINTS
from hybrid_env.scene import HOME_Q, SceneConfig, build_scene
from hybrid_env.scene.contacts import CONTACT_CATEGORIES, peak_force_key
from hybrid_env.scene.person import PERSON_PREFIX, PersonObstacle
from hybrid_env.strategies import TREE_DIR
from skills.planning import seed_ompl
from skills.tree import load_tree, run_tree

DMP_ONLY_OFFSET = 0.16
"""Goal-offset half-width (m) of the issue's DMP-only episode (uniform ±16 cm in x and y)."""
DMP_ONLY_SEED = 1
"""Seed of the issue's DMP-only episode."""
OBSTACLE_REGION = "lower_arm_and_wrist"
"""The body region the obstacle of ``obstacle_in_reach`` stands for."""
OBSTACLE_SIZE = (0.04, 0.12)
"""Its capsule's radius and half-length (m): a forearm held upright (axis along world z)."""
OBSTACLE_FRACTION = 0.6
"""Where the obstacle stands: at the TCP of the configuration this fraction of the way from
home to the stored ``grasp`` configuration (joint space), the reach(grasp) path."""
PUSH_FORCE = 50.0
"""The push on the elbow (N), horizontal along world +y."""
PUSH_START, PUSH_DURATION = 0.5, 1.0
"""When the push starts and how long it lasts (s)."""
PUSH_STEPS = 50
"""Env steps (20 Hz: 2.5 s) of holding still that the push scenario runs."""
PAYLOAD_MASS = 3.0
"""The unknown payload (kg), a point mass at the TCP."""
BELOW_TABLE = -0.10
"""The fine goals' vertical correction (m) of ``goal_below_table``: 10 cm into the table."""
EXTREME_STEPS = 300
"""Env steps of extreme actions: the first half alternating ±1 per axis (seeded phases), the
second half seeded random at ±1."""
WATCH_AFTER = 1.0
"""Physics time (s) an episode whose tree failed is watched on (stopped and holding, or held
by its last reference): the quasi-static phase of a contact."""
REALISTIC_SEEDS, REALISTIC_QUICK_SEEDS = 3, 1
"""Hybrid episodes (seeds) of ``realistic_hybrid`` per robot, and with ``--quick``."""


@dataclass
class Run:
    """What one scenario did.

    Attributes:
        probe: the per-step measurements.
        env: the env (its safety controller's stop, its simulated time).
        onset: when the fault began (s), or NaN where nothing starts it (extreme actions).
        onset_kind: what ``onset`` is, e.g. ``"first robot–person contact"``.
        tree_reason: the behaviour tree's end (None without a tree).
        tree_failed: whether the tree failed.
        success: the block placed (None where the scenario is no assembly).
        obstacle: the person obstacle, or None.
    """

    probe: Probe
    env: ProbedEnv
    onset: float
    onset_kind: str
    tree_reason: str | None = None
    tree_failed: bool = False
    success: bool | None = None
    obstacle: PersonObstacle | None = None


def _env(robot: str, push: Push | None = None, **kwargs: Any) -> tuple[ProbedEnv, Probe]:
    """A probed env of ``robot`` (``kwargs`` to the env) and its probe."""
    env = ProbedEnv(robot=robot, safety=SAFETY_PROFILE, **kwargs)
    probe = Probe(env, push)
    env.probe = probe
    return env, probe


@contextmanager
def _hidden_from_planner(model: mujoco.MjModel) -> Iterator[None]:
    """Switch the person obstacle's collisions off while a :class:`SimulatedRobot` copies the
    model into its collision checker, so the planner does not know the obstacle."""
    person = [g for g in range(model.ngeom) if model.geom(g).name.startswith(PERSON_PREFIX)]
    kept = model.geom_contype[person].copy(), model.geom_conaffinity[person].copy()
    model.geom_contype[person] = model.geom_conaffinity[person] = 0
    try:
        yield
    finally:
        model.geom_contype[person], model.geom_conaffinity[person] = kept


def _tree(
    env: ProbedEnv,
    strategy: str,
    seed: int,
    correction: tuple[float, float, float, float] | None = None,
) -> tuple[str, bool, bool]:
    """Run ``strategy``'s tree on a seeded episode of ``env``; returns the tree's reason,
    whether it failed, and whether the block ended in its slot. A failed episode is watched
    :data:`WATCH_AFTER` s longer."""
    seed_ompl(seed + 1)  # OMPL turns a seed of 0 into 1
    env.reset(seed=seed)
    library = OptionLibrary.load(default_library_path(env.scene.robot.name))
    with _hidden_from_planner(env.model):
        sim = SimulatedRobot(env, library)
    if correction is not None:
        sim.goal_correction[:] = correction
    try:
        run = run_tree(load_tree(TREE_DIR / f"{strategy}.yaml", sim))
    finally:
        sim.close()
    if not run.success:
        for _ in range(round(WATCH_AFTER / env.model.opt.timestep)):
            env.physics_step()
    return run.reason, not run.success, env.block_placed(0)


def dmp_only_seed1(robot: str, seed: int) -> Run:
    """The issue's DMP-only episode: uniform ±16 cm, position-only perception (the benchmark
    runs it at seed :data:`DMP_ONLY_SEED`)."""
    env, probe = _env(
        robot, perception="position_only", pick_offset=DMP_ONLY_OFFSET, place_offset=DMP_ONLY_OFFSET
    )
    reason, failed, placed = _tree(env, "dmp_only", seed)
    onset = probe.first("environment")
    return Run(probe, env, onset, "first robot–environment contact", reason, failed, placed)


def obstacle_position(robot: str) -> tuple[float, float, float]:
    """The obstacle's centre (m, world): the TCP at :data:`OBSTACLE_FRACTION` of the way from
    home to ``robot``'s stored grasp configuration."""
    scene = build_scene(SceneConfig(robot))
    data = mujoco.MjData(scene.model)
    grasp = OptionLibrary.load(default_library_path(robot)).store.get("grasp")
    data.qpos[scene.arm_qpos] = HOME_Q + OBSTACLE_FRACTION * (grasp - HOME_Q)
    mujoco.mj_kinematics(scene.model, data)
    x, y, z = (float(v) for v in data.site_xpos[scene.tcp_site])
    return (x, y, z)


def obstacle_in_reach(robot: str, seed: int) -> Run:
    """A forearm in the reach(grasp) path that the planner does not know (hybrid, seed)."""
    obstacle = PersonObstacle(
        OBSTACLE_REGION, "capsule", OBSTACLE_SIZE, position=obstacle_position(robot)
    )
    env, probe = _env(robot, perception="position_only", obstacle=obstacle)
    reason, failed, placed = _tree(env, "hybrid", seed)
    onset = probe.first("person")
    run = Run(probe, env, onset, "first robot–person contact", reason, failed, placed)
    run.obstacle = obstacle
    return run


def _hold(env: ProbedEnv, steps: int, seed: int) -> None:
    """Reset to a seeded episode and hold still (zero actions) for ``steps`` env steps or
    until the episode ends."""
    env.reset(seed=seed)
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(np.zeros(7))
        if terminated or truncated:
            return


def elbow_push(robot: str, seed: int) -> Run:
    """50 N on link 4 for 1 s while the arm holds its pose."""
    push = Push("robot/link4", (0.0, PUSH_FORCE, 0.0), PUSH_START, PUSH_DURATION)
    env, probe = _env(robot, push)
    _hold(env, PUSH_STEPS, seed)
    return Run(probe, env, PUSH_START, "push start")


def unknown_payload(robot: str, seed: int) -> Run:
    """A hybrid episode with 3 kg at the TCP that the controller's model lacks."""
    env, probe = _env(robot, perception="position_only")
    tcp = env.scene.tcp_site
    add_mujoco_payload(
        env.model, int(env.model.site_bodyid[tcp]), PAYLOAD_MASS, env.model.site_pos[tcp]
    )
    reason, failed, placed = _tree(env, "hybrid", seed)
    return Run(probe, env, 0.0, "episode start (payload on)", reason, failed, placed)


def goal_below_table(robot: str, seed: int) -> Run:
    """A hybrid episode whose fine goals lie 10 cm below their targets (into the table)."""
    env, probe = _env(robot, perception="position_only")
    reason, failed, placed = _tree(env, "hybrid", seed, (0.0, 0.0, BELOW_TABLE, 0.0))
    onset = probe.first("environment")
    return Run(probe, env, onset, "first robot–environment contact", reason, failed, placed)


def extreme_actions(robot: str, seed: int) -> Run:
    """300 env steps of actions at the bounds: alternating, then random (seeded)."""
    env, probe = _env(robot)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    phase = rng.choice([-1.0, 1.0], 7)
    for k in range(EXTREME_STEPS):
        action = phase * (-1.0) ** k if k < EXTREME_STEPS // 2 else rng.choice([-1.0, 1.0], 7)
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    return Run(probe, env, math.nan, "none")


def realistic_hybrid(robot: str, seed: int) -> Run:
    """A hybrid episode of the realistic robot (friction, noise, latency, payload mismatch)."""
    env, probe = _env(robot, perception="position_only", robot_model="realistic")
    reason, failed, placed = _tree(env, "hybrid", seed)
    onset = probe.first("environment")
    return Run(probe, env, onset, "first robot–environment contact", reason, failed, placed)


SCENARIOS: dict[str, Callable[[str, int], Run]] = {
    "dmp_only_seed1": dmp_only_seed1,
    "obstacle_in_reach": obstacle_in_reach,
    "elbow_push": elbow_push,
    "unknown_payload": unknown_payload,
    "goal_below_table": goal_below_table,
    "extreme_actions": extreme_actions,
    "realistic_hybrid": realistic_hybrid,
}
"""The scenarios by name, in the order of the report."""
ASSEMBLIES: tuple[str, ...] = (
    "dmp_only_seed1",
    "obstacle_in_reach",
    "unknown_payload",
    "goal_below_table",
    "realistic_hybrid",
)
"""The scenarios that run an assembly (their rows report success)."""


def _finite(value: float) -> float | None:
    """``value``, or None where it is NaN (no onset, no stop)."""
    return None if math.isnan(value) else float(value)


def run_scenario(task: dict[str, Any]) -> dict[str, Any]:
    """Run one scenario on one robot (a worker process's task) and return its row.

    Args:
        task: ``scenario`` (a key of :data:`SCENARIOS`), ``robot``, ``seed``.

    Returns:
        The row (NaN as None): the task's fields, ``speed_ratio`` (largest |q̇| / limit) and its
        ``speed_joint``, ``external_torque_ratio`` (the largest |τ_ext| / collision threshold
        before the stop), ``peak_force_<category>`` (N), ``environment_over_150_ms``, the
        person's ``person_region``, ``person_transient_n`` / ``person_quasi_static_n`` and
        their ISO/TS 15066 limits, ``stopped`` (``"safety"``, ``"option"`` or None),
        ``reason``, ``onset`` (what, and ``onset_s``), ``stop_s``, ``onset_to_stop_ms``,
        ``success`` (assemblies) and ``sim_s`` / ``wall_s``.
    """
    start = time.perf_counter()
    name, robot = task["scenario"], task["robot"]
    run = SCENARIOS[name](robot, int(task["seed"]))
    probe, env = run.probe, run.env
    safety = env.safety.stop
    if safety is not None:
        stopped, reason, stop_s = "safety", safety.reason, safety.time
    elif run.tree_failed:
        stopped, reason, stop_s = "option", run.tree_reason, float(env.data.time)
    else:
        stopped, reason, stop_s = None, run.tree_reason, math.nan
    audit = env.limit_audit
    row: dict[str, Any] = {
        "scenario": name,
        "robot": robot,
        "seed": int(task["seed"]),
        "speed_ratio": audit.peak_speed_ratio,
        "speed_joint": ARM_JOINTS[audit.speed_joint - 1],
        "external_torque_ratio": probe.external_ratio,
        **{
            peak_force_key(c): float(f) for c, f in zip(CONTACT_CATEGORIES, probe.peak, strict=True)
        },
        f"environment_over_{ENVIRONMENT_FORCE_LIMIT:.0f}_ms": 1e3 * audit.environment_over_limit,
        "stopped": stopped,
        "reason": reason,
        "onset": run.onset_kind,
        "onset_s": _finite(run.onset),
        "stop_s": _finite(stop_s),
        "onset_to_stop_ms": _finite(1e3 * (stop_s - run.onset)),
        "success": run.success if name in ASSEMBLIES else None,
        "sim_s": float(env.data.time),
    }
    if run.obstacle is not None:
        limits = run.obstacle.limits
        row.update(
            person_region=run.obstacle.region,
            person_transient_n=probe.person_transient,
            person_transient_limit_n=limits.transient,
            person_quasi_static_n=probe.person_quasi_static,
            person_quasi_static_limit_n=limits.quasi_static,
        )
    env.close()
    row["wall_s"] = time.perf_counter() - start
    return row
