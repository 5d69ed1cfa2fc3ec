"""One physical grasp episode of a DMP in the simulated work cell.

Each episode runs in a fresh ``hybrid_env/IiwaBlockAssembly-v0`` env (robot, block seed, layout
drawn from the episode seed with ``pick_offset``):

1. the arm is put at the stored start configuration (``grasp``: TCP 10 cm above the feeder
   block's grasp), at rest (``scene.reset(data, q)``, then the controller reset from the holding
   torque, as ``IiwaBlockAssemblyEnv.initialize_episode`` does), and the gripper is opened
   (``ctrl = 1``);
2. the DMP with the sample's weights runs in closed loop through the impedance controller
   (:func:`hybrid_env.fine.run_dmp`) toward the grasp of the perceived block: its perceived
   position composed with the feeder's block orientation and the block's grasp
   (:func:`hybrid_env.grasping.grasp_tcp_in_block`), with the demonstrated goal orientation;
3. the gripper closes (``ctrl = 0``) for ``close_time`` seconds;
4. the TCP reference moves ``lift`` metres straight up (minimum-jerk over ``lift_time``, with its
   velocity as feed-forward) and holds for :data:`HOLD_TIME`;
5. success: the block rose by at least :data:`SUCCESS_FRACTION` of the lift.

The TCP path of step 2 is returned at 1 kHz, sampled every ``dt`` from the start, so the finite
differences of :mod:`optimisation.costs` see the same grid as a kinematic rollout. Positions are
in metres (world frame), attitudes unit quaternions w-x-y-z.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
import pinocchio as pin

import hybrid_env  # noqa: F401  (registers the env ids)
from hybrid_env.fine import run_dmp, tcp_pose
from hybrid_env.grasping import grasp_tcp_in_block
from optimisation.physical.task import GraspTask
from skills import spatial
from skills.dmp import CartesianDMP

ENV_ID = "hybrid_env/IiwaBlockAssembly-v0"
SUCCESS_FRACTION = 0.8
"""A grasp succeeds when the block rose by at least this fraction of the lift."""

HOLD_TIME = 0.3
"""Seconds the lifted pose is held before the block's height is read."""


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


def _grasp_goal(scene: Any, observation: np.ndarray) -> np.ndarray:
    """World position of the TCP at the grasp of the perceived block 0 (m)."""
    perceived = observation[35:38]
    _, feeder_quat = scene.feeder_pose(0)
    grasp_position, grasp_quat = grasp_tcp_in_block(scene, 0)
    goal, goal_quat = np.empty(3), np.empty(4)
    mujoco.mju_mulPose(goal, goal_quat, perceived, feeder_quat, grasp_position, grasp_quat)
    return goal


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
            s = (i + 1) / lift_steps
            profile, rate = float(spatial.minimum_jerk(s)), float(spatial.minimum_jerk_rate(s))
            twist[2] = task.lift * rate / task.lift_time if i < lift_steps else 0.0
            reference = held_position + np.array([0.0, 0.0, task.lift * profile])
            sim.set_reference(reference, held_quat, twist)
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
