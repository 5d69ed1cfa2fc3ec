"""Physical evaluation: every sample runs as a grasp in the simulated work cell.

The only module of :mod:`optimisation` that imports :mod:`hybrid_env`. For each weight vector
one grasp episode runs in a fresh ``hybrid_env/IiwaBlockAssembly-v0`` env (robot, block seed,
layout drawn from the episode seed with ``pick_offset``):

1. the arm is put at the stored start configuration (``grasp``: TCP 10 cm above the feeder
   block's grasp), at rest (``scene.reset(data, q)``, then the controller reset from the holding
   torque, as ``IiwaBlockAssemblyEnv.initialize_episode`` does), and the gripper is opened
   (``ctrl = 1``);
2. the DMP with the sample's weights runs in closed loop through the impedance controller
   (:func:`hybrid_env.fine.run_dmp`) toward the grasp of the perceived block: its perceived
   position composed with the feeder's block orientation and the block's grasp
   (:func:`hybrid_env.collision.grasp_tcp_in_block`), with the demonstrated goal orientation;
3. the gripper closes (``ctrl = 0``) for ``close_time`` seconds;
4. the TCP reference moves ``lift`` metres straight up (minimum-jerk over ``lift_time``, with its
   velocity as feed-forward) and holds for :data:`HOLD_TIME`;
5. success: the block rose by at least :data:`SUCCESS_FRACTION` of the lift.

The cost comes from the simulated TCP path of step 2 (1 kHz, sampled every ``dt`` from the
start, so the finite differences of :mod:`optimisation.costs` see the same grid as a kinematic
rollout) and from the task outcome: the ``failure`` component is ``weight × (1 - success)``.
Episodes run in parallel worker processes (``concurrent.futures.ProcessPoolExecutor`` with the
``spawn`` start method); every episode builds its own env, so a result depends only on the
weights and the seed, whichever process runs it.

Measured (iiwa 14, block seed 0, acceleration + 1000 × deviation + failure, PI-BB with
eliteness 10 and σ = 1 in the published forcing-term units (6.4 mm per weight) decaying by 0.9
per update, all six weight rows, 10 samples per update, 10 updates, 2 worker processes on this
2-core machine; acceleration = the mean squared TCP acceleration (m²/s⁴) on the learning
layout, deviation = the largest distance of the TCP path from the demonstration on it, success
over 20 seeded episodes with the feeder moved by up to ±2 cm):

| grasp DMP | acceleration | largest deviation | success | run |
| --- | --- | --- | --- | --- |
| recorded (``configs/dmps/iiwa14/grasp.npz``, 4.55 s), initial | 0.0109 | 1.23 mm | 20/20 | |
| recorded, after 10 updates | 0.0107 (-2 %) | 1.21 mm | 20/20 | 4 min |
| synthetic 10 cm, 1 s min-jerk approach, initial | 0.1455 | 4.75 mm | 20/20 | |
| synthetic, after 10 updates | 0.1235 (-15 %) | 4.46 mm | 20/20 | 2 min |

Reproduced by ``python -m scripts.optimise_dmp configs/optimisation/grasp_physical.yaml`` and
``... configs/optimisation/grasp_physical_synthetic.yaml`` (the before/after table is printed
and written to ``<output>/summary.json``). As in the published experiment, σ = 1 keeps the
optimised DMP close to the demonstration and changes it little.
"""

from __future__ import annotations

import math
import multiprocessing
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
import pinocchio as pin
import torch

import hybrid_env  # noqa: F401  (registers the env ids)
from hybrid_env.fine import run_dmp, tcp_pose
from hybrid_env.grasping import grasp_tcp_in_block
from hybrid_env.robot import ARM_JOINTS, Robot
from hybrid_env.scene import build_scene
from optimisation.costs import Acceleration, CompositeCost, CostBreakdown, Deviation, Trajectory
from optimisation.distributions import DTYPE
from optimisation.errors import EvaluationError, check_count, check_non_negative, check_positive
from optimisation.evaluation import Evaluation, WeightLayout
from skills.configurations import ConfigurationStore
from skills.demonstrations import Demonstration
from skills.dmp import CartesianDMP

ENV_ID = "hybrid_env/IiwaBlockAssembly-v0"
CONFIG_DIR = Path(__file__).resolve().parents[1] / "configs" / "configurations"
SUCCESS_FRACTION = 0.8
"""A grasp succeeds when the block rose by at least this fraction of the lift."""

HOLD_TIME = 0.3
"""Seconds the lifted pose is held before the block's height is read."""


@dataclass(frozen=True)
class GraspTask:
    """The physical grasp episode (see the module docstring).

    Attributes:
        robot: ``"iiwa14"`` or ``"iiwa7"``.
        block_seed: the block patch.
        pick_offset: the feeder moves by up to ± this in x and y (m), drawn from the episode seed.
        configuration: the stored start configuration.
        configurations_file: the robot's configuration store; None:
            ``configs/configurations/<robot>.yaml``.
        close_time: time (s) the gripper closes with the TCP held.
        lift: lift height (m).
        lift_time: duration (s) of the lift.
        dt: sampling step (s) of the TCP path handed to the costs.

    Raises:
        EvaluationError: a value out of range.
    """

    robot: str = "iiwa14"
    block_seed: int = 0
    pick_offset: float = 0.0
    configuration: str = "grasp"
    configurations_file: Path | None = None
    close_time: float = 0.6
    lift: float = 0.1
    lift_time: float = 1.0
    dt: float = 0.01

    def __post_init__(self) -> None:
        check_count("block_seed", self.block_seed, EvaluationError, minimum=0)
        check_non_negative("pick_offset", self.pick_offset, EvaluationError)
        for name in ("close_time", "lift", "lift_time", "dt"):
            check_positive(name, getattr(self, name), EvaluationError)

    @property
    def store_path(self) -> Path:
        """The configuration file."""
        return self.configurations_file or CONFIG_DIR / f"{self.robot}.yaml"


@dataclass(frozen=True)
class EpisodeResult:
    """One grasp episode.

    Attributes:
        seed: the episode seed.
        tcp_positions: (T, 3) TCP positions (m) during the DMP, every ``dt`` from its start.
        tcp_quaternions: (T, 4) TCP attitudes (w, x, y, z) at the same times.
        reached: the DMP run reached its goal within tolerance.
        reason: the DMP run's account.
        rise: how far the block rose during the lift (m).
        success: the block rose with the gripper.
    """

    seed: int
    tcp_positions: np.ndarray = field(repr=False)
    tcp_quaternions: np.ndarray = field(repr=False)
    reached: bool
    reason: str
    rise: float
    success: bool


def work_cell_robot(name: str) -> Robot:
    """The robot ``name`` as mounted in the work cell (its Pinocchio model in world frame)."""
    return build_scene(robot=name).robot


def start_configuration(task: GraspTask, robot: Robot) -> np.ndarray:
    """The stored start configuration (rad) of ``task``."""
    limits = robot.limits
    store = ConfigurationStore(task.store_path, task.robot, ARM_JOINTS, limits.lower, limits.upper)
    return store.get(task.configuration)


def synthetic_grasp_demonstration(
    task: GraspTask, duration: float = 1.0, depth: float = 0.1, rate: float = 100.0
) -> Demonstration:
    """A stand-in grasp demonstration: straight down from the start configuration's TCP.

    The TCP pose at the stored configuration (Pinocchio FK of the work cell's robot), then a
    minimum-jerk descent ``p(t) = p₀ - depth · (10 s³ - 15 s⁴ + 6 s⁵) e_z`` with
    ``s = t / duration`` at a constant attitude; with ``depth = 0.1`` it ends at the feeder
    block's grasp of the default layout.

    Args:
        task: the robot and start configuration.
        duration: seconds (> 0).
        depth: metres (> 0).
        rate: samples per second.
    """
    robot = work_cell_robot(task.robot)
    position, quaternion = robot.tcp_pose(start_configuration(task, robot))
    t = np.linspace(0.0, duration, round(duration * rate) + 1)
    s = t / duration
    profile = 10 * s**3 - 15 * s**4 + 6 * s**5
    positions = position - depth * profile[:, None] * np.array([0.0, 0.0, 1.0])
    return Demonstration(t, positions, np.tile(quaternion, (len(t), 1)))


def _grasp_goal(scene: Any, observation: np.ndarray) -> np.ndarray:
    """World position of the TCP at the grasp of the perceived block 0 (m)."""
    perceived = observation[35:38]
    _, feeder_quat = scene.feeder_pose(0)
    grasp_position, grasp_quat = grasp_tcp_in_block(scene, 0)
    goal, goal_quat = np.empty(3), np.empty(4)
    mujoco.mju_mulPose(goal, goal_quat, perceived, feeder_quat, grasp_position, grasp_quat)
    return goal


def _minimum_jerk(s: float) -> tuple[float, float]:
    """Minimum-jerk profile and its derivative at ``s`` in [0, 1]."""
    s = min(max(s, 0.0), 1.0)
    return 10 * s**3 - 15 * s**4 + 6 * s**5, 30 * s**2 - 60 * s**3 + 30 * s**4


def run_episode(
    dmp: CartesianDMP, weights: np.ndarray, seed: int, task: GraspTask, start: np.ndarray
) -> EpisodeResult:
    """One grasp episode (see the module docstring) in a fresh env.

    Args:
        dmp: the grasp DMP (its weights are replaced by ``weights`` for this episode).
        weights: (6, n_basis) forcing-term weights.
        seed: the episode seed (layout draw).
        task: the episode settings.
        start: the start configuration (rad).
    """
    env = gym.make(
        ENV_ID,
        robot=task.robot,
        block_seed=task.block_seed,
        pick_offset=task.pick_offset,
        disable_env_checker=True,
    )
    try:
        observation, _ = env.reset(seed=int(seed))
        sim = env.unwrapped
        scene, data = sim.scene, sim.data
        scene.reset(data, start)
        q, qd = sim.loop.state(data)
        robot = scene.robot
        sim.controller.reset(q, qd, tau=pin.nonLinearEffects(robot.model, robot.data, q, qd))
        goal = _grasp_goal(scene, observation["observation"])
        start_position, start_quat = tcp_pose(sim)
        data.ctrl[scene.gripper_actuator] = 1.0
        outcome = run_dmp(sim, dmp.with_weights(weights), goal)
        stride = round(task.dt / scene.model.opt.timestep)
        positions = np.vstack((start_position, outcome.tcp_positions))[::stride]
        quaternions = np.vstack((start_quat, outcome.tcp_quaternions))[::stride]
        data.ctrl[scene.gripper_actuator] = 0.0
        dt = scene.model.opt.timestep
        for _ in range(round(task.close_time / dt)):
            sim.physics_step()
        block = scene.block_bodies[0]
        height = float(data.xpos[block][2])
        held_position, held_quat = tcp_pose(sim)
        lift_steps = round(task.lift_time / dt)
        twist = np.zeros(6)
        for i in range(lift_steps + round(HOLD_TIME / dt)):
            profile, rate = _minimum_jerk((i + 1) / lift_steps)
            twist[2] = task.lift * rate / task.lift_time if i < lift_steps else 0.0
            reference = held_position + np.array([0.0, 0.0, task.lift * profile])
            sim.controller.set_reference(reference, held_quat, twist)
            sim.physics_step()
            if sim.sim_unstable:
                break
        rise = float(data.xpos[block][2]) - height
        success = bool(not sim.sim_unstable and rise >= SUCCESS_FRACTION * task.lift)
        return EpisodeResult(
            seed=int(seed),
            tcp_positions=positions,
            tcp_quaternions=quaternions,
            reached=outcome.success,
            reason=outcome.reason,
            rise=rise,
            success=success,
        )
    finally:
        env.close()


_WORKER: dict[str, Any] = {}
"""Per-process state of a worker: the DMP, the task and the start configuration."""


def _initialise_worker(dmp: CartesianDMP, task: GraspTask, start: np.ndarray) -> None:
    torch.set_num_threads(1)
    _WORKER.update(dmp=dmp, task=task, start=start)


def _worker_episode(weights: np.ndarray, seed: int) -> EpisodeResult:
    return run_episode(_WORKER["dmp"], weights, seed, _WORKER["task"], _WORKER["start"])


class PhysicalEvaluator:
    """The physical mode: costs of grasp episodes in the simulated work cell (see the module).

    Args:
        dmp: the grasp DMP; the layout's fixed rows and the DMP's gains come from it.
        layout: the searched weight rows.
        task: the episode settings.
        cost: the weighted cost of the TCP path (acceleration, deviation, ...).
        failure_weight: weight of the ``failure`` component ``1 - success`` (0: not reported).
        deviation: if given, its largest distance per episode is the metric ``max_deviation``.
        workers: worker processes; 0 runs the episodes in this process.

    Metrics per sample: ``success``, ``reached`` (0/1), ``rise`` (m) and ``max_deviation`` (m).
    Use it as a context manager (or call :meth:`close`) to stop the workers.
    """

    def __init__(
        self,
        dmp: CartesianDMP,
        layout: WeightLayout,
        task: GraspTask,
        cost: CompositeCost,
        *,
        failure_weight: float = 0.0,
        deviation: Deviation | None = None,
        workers: int = 2,
    ) -> None:
        self.dmp = dmp
        self.layout = layout
        self.task = task
        self.cost = cost
        self.failure_weight = check_non_negative("failure_weight", failure_weight, EvaluationError)
        self.deviation = deviation
        self.workers = check_count("workers", workers, EvaluationError, minimum=0)
        self.start = start_configuration(task, Robot(task.robot))
        self._pool: ProcessPoolExecutor | None = None

    @property
    def size(self) -> int:
        """``P``."""
        return self.layout.size

    def with_task(self, **changes: Any) -> PhysicalEvaluator:
        """The same evaluator for a changed task (e.g. another ``pick_offset``); its own pool."""
        return PhysicalEvaluator(
            self.dmp,
            self.layout,
            replace(self.task, **changes),
            self.cost,
            failure_weight=self.failure_weight,
            deviation=self.deviation,
            workers=self.workers,
        )

    def episodes(self, samples: torch.Tensor, seeds: Sequence[int]) -> list[EpisodeResult]:
        """Run one episode per sample (B, P) with its seed, in parallel.

        Raises:
            EvaluationError: a seed count that does not match, or an episode that failed.
        """
        theta = self.layout.check(torch.as_tensor(samples, dtype=DTYPE).detach())
        if len(seeds) != theta.shape[0]:
            raise EvaluationError(f"{theta.shape[0]} samples need as many seeds, got {len(seeds)}")
        weights = [self.layout.weights(row) for row in theta]
        try:
            if self.workers == 0:
                return [
                    run_episode(self.dmp, w, int(s), self.task, self.start)
                    for w, s in zip(weights, seeds, strict=True)
                ]
            return list(self._executor().map(_worker_episode, weights, [int(s) for s in seeds]))
        except Exception as exc:
            raise EvaluationError(f"a grasp episode failed (seeds {list(seeds)}): {exc}") from exc

    def _executor(self) -> ProcessPoolExecutor:
        if self._pool is None:
            self._pool = ProcessPoolExecutor(
                max_workers=self.workers,
                mp_context=multiprocessing.get_context("spawn"),
                initializer=_initialise_worker,
                initargs=(self.dmp, self.task, self.start),
            )
        return self._pool

    def evaluate_episodes(self, results: Sequence[EpisodeResult]) -> Evaluation:
        """Cost components and metrics of finished episodes."""
        breakdowns, deviations = [], []
        for result in results:
            trajectory = Trajectory(
                self.task.dt,
                torch.as_tensor(result.tcp_positions, dtype=DTYPE)[None],
                torch.as_tensor(result.tcp_quaternions, dtype=DTYPE)[None],
            )
            breakdowns.append(self.cost(trajectory))
            if self.deviation is not None:
                deviations.append(float(self.deviation.distances(trajectory).max()))
        components = {
            name: torch.cat([b.components[name] for b in breakdowns]) for name in self.cost.names
        }
        success = torch.tensor([float(r.success) for r in results], dtype=DTYPE)
        if self.failure_weight > 0.0:
            components["failure"] = self.failure_weight * (1.0 - success)
        metrics = {
            "success": success,
            "reached": torch.tensor([float(r.reached) for r in results], dtype=DTYPE),
            "rise": torch.tensor([r.rise for r in results], dtype=DTYPE),
        }
        if self.deviation is not None:
            metrics["max_deviation"] = torch.tensor(deviations, dtype=DTYPE)
        return Evaluation(CostBreakdown(components), metrics)

    def __call__(self, samples: torch.Tensor, seeds: Sequence[int]) -> Evaluation:
        """Costs and metrics of one grasp episode per sample (not differentiable).

        Raises:
            EvaluationError: samples that require gradients, or a failed episode.
        """
        if isinstance(samples, torch.Tensor) and samples.requires_grad:
            raise EvaluationError("physical episodes are not differentiable")
        return self.evaluate_episodes(self.episodes(samples, seeds))

    def close(self) -> None:
        """Stop the worker processes."""
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def __enter__(self) -> PhysicalEvaluator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclass(frozen=True)
class GraspMeasurement:
    """Figures of one weight vector over seeded grasp episodes.

    Attributes:
        acceleration: mean over the episodes of the TCP's mean squared acceleration (m²/s⁴).
        max_deviation: largest distance (m) of the TCP path from the demonstration.
        successes: episodes in which the block rose with the gripper.
        episodes: episodes run.
    """

    acceleration: float
    max_deviation: float
    successes: int
    episodes: int


def measure(
    evaluator: PhysicalEvaluator, theta: torch.Tensor, seeds: Sequence[int]
) -> GraspMeasurement:
    """Run ``theta`` (P,) once per seed and summarise (acceleration unweighted)."""
    results = evaluator.episodes(
        torch.as_tensor(theta, dtype=DTYPE)[None].repeat(len(seeds), 1), seeds
    )
    acceleration = Acceleration()
    values = [
        float(acceleration(Trajectory(evaluator.task.dt, torch.as_tensor(r.tcp_positions)[None])))
        for r in results
    ]
    evaluation = evaluator.evaluate_episodes(results)
    deviation = evaluation.metrics.get("max_deviation")
    return GraspMeasurement(
        acceleration=float(np.mean(values)),
        max_deviation=math.nan if deviation is None else float(deviation.max()),
        successes=sum(r.success for r in results),
        episodes=len(results),
    )
