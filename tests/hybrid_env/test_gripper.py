"""The gripper grasps a block from the feeder by contact and friction and holds it."""

import math

import mujoco
import numpy as np
import pytest
from simtools import grasp_frame, joint_pd_step, min_jerk, solve_ik

from hybrid_env.robot import ROBOT_NAMES
from hybrid_env.scene import HOME_Q, build_scene


def _relative_block_pose(scene, data) -> tuple[np.ndarray, np.ndarray]:
    tcp_rot = data.site_xmat[scene.tcp_site].reshape(3, 3)
    body = scene.block_bodies[0]
    offset = tcp_rot.T @ (data.xpos[body] - data.site_xpos[scene.tcp_site])
    return offset, tcp_rot.T @ data.xmat[body].reshape(3, 3)


def _run(scene, data, q_from, q_to, seconds, gripper):
    data.ctrl[scene.gripper_actuator] = gripper
    steps = int(seconds / scene.model.opt.timestep)
    for i in range(steps):
        joint_pd_step(scene, data, min_jerk(q_from, q_to, (i + 1) / (0.8 * steps)))


@pytest.mark.slow
@pytest.mark.parametrize("robot", ROBOT_NAMES)
def test_closed_gripper_holds_a_block_while_the_wrist_swings(robot):
    scene = build_scene(robot=robot, block_seed=2)
    data = mujoco.MjData(scene.model)
    scene.reset(data)
    above, rot = grasp_frame(scene, lift=0.1)
    at, _ = grasp_frame(scene, lift=0.0)
    q_above = solve_ik(scene, above, rot, HOME_Q)
    q_at = solve_ik(scene, at, rot, q_above)
    _run(scene, data, HOME_Q, q_above, 1.5, gripper=1.0)
    _run(scene, data, q_above, q_at, 1.0, gripper=1.0)
    _run(scene, data, q_at, q_at, 0.6, gripper=0.0)
    _run(scene, data, q_at, q_above, 1.0, gripper=0.0)
    block = scene.block_bodies[0]
    assert data.xpos[block][2] > scene.feeder_pose(0)[0][2] + 0.08, "block was not lifted"
    offset0, rot0 = _relative_block_pose(scene, data)
    dt = scene.model.opt.timestep
    worst_shift, worst_turn = 0.0, 0.0
    # joint 7 through ±90° and joint 6 through ±45°: one sinusoidal cycle each, peaking at
    # 1 rad/s (angle A sin(t / A)), so reversals are smooth as on a real arm
    for joint, amplitude in ((6, math.pi / 2), (5, math.pi / 4)):
        q0 = data.qpos[scene.arm_qpos].copy()
        sweep = amplitude * np.sin(np.arange(0.0, 2.0 * math.pi * amplitude, dt) / amplitude)
        for angle in sweep:
            q_des = q0.copy()
            q_des[joint] += angle
            joint_pd_step(scene, data, q_des)
            offset, rel = _relative_block_pose(scene, data)
            worst_shift = max(worst_shift, float(np.linalg.norm(offset - offset0)))
            cos_turn = (np.trace(rot0.T @ rel) - 1.0) / 2.0
            worst_turn = max(worst_turn, math.degrees(math.acos(min(1.0, cos_turn))))
    assert worst_shift < 5e-3, f"block moved {worst_shift * 1e3:.2f} mm relative to the TCP"
    assert 0.04 < data.qpos[scene.finger_qpos] < 0.13, "the fingers are not closed on the block"
    print(f"{robot}: block shift {worst_shift * 1e3:.2f} mm, turn {worst_turn:.2f} deg in hand")
