"""Test-only motion helpers: a joint-space PD with model-based compensation and a small IK.

They let the foundation tests move the simulated arm before the project's own controllers and
planners are involved; nothing in the package imports them.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
from scipy.optimize import least_squares

from hybrid_env.scene import Scene
from skills import spatial


def rotation_of(quat: np.ndarray) -> np.ndarray:
    """3x3 rotation matrix of a (w, x, y, z) quaternion."""
    mat = np.empty(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, dtype=float))
    return mat.reshape(3, 3)


def solve_ik(
    scene: Scene, position: np.ndarray, rotation: np.ndarray, seed: np.ndarray
) -> np.ndarray:
    """Joint positions (rad) putting the TCP at a world pose, by least squares on Pinocchio FK."""
    robot = scene.robot
    target = pin.SE3(rotation, np.asarray(position, dtype=float))

    def residual(q: np.ndarray) -> np.ndarray:
        pin.framesForwardKinematics(robot.model, robot.data, q)
        err = pin.log6(target.actInv(robot.data.oMf[robot.tcp_frame])).vector
        return np.concatenate([err, 1e-3 * (q - seed)])

    sol = least_squares(residual, seed, bounds=(robot.limits.lower, robot.limits.upper), xtol=1e-12)
    return sol.x


def grasp_frame(scene: Scene, lift: float) -> tuple[np.ndarray, np.ndarray]:
    """World TCP position (m) and rotation grasping block 0 in the feeder, ``lift`` m higher."""
    block = scene.patch.blocks[scene.patch.targets[0]]
    position, quat = scene.feeder_pose(0)
    block_rot = rotation_of(quat)
    yaw = block.grasp_yaw
    rz = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
    tcp = position + block_rot @ block.grasp_point + [0, 0, lift]
    return tcp, block_rot @ rz @ np.diag([1.0, -1.0, -1.0])


def min_jerk(q0: np.ndarray, q1: np.ndarray, s: float) -> np.ndarray:
    """Minimum-jerk interpolation between ``q0`` and ``q1`` at normalised time ``s`` in [0, 1]."""
    return q0 + (q1 - q0) * spatial.minimum_jerk(s)


def joint_pd_step(
    scene: Scene, data: mujoco.MjData, q_des: np.ndarray, kp: float = 1500.0, kd: float = 60.0
) -> None:
    """One physics step under τ = Kp(q_des − q) − Kd q̇ + C q̇ + g (Pinocchio), clipped."""
    q = data.qpos[scene.arm_qpos]
    qd = data.qvel[scene.arm_dof]
    robot = scene.robot
    tau = kp * (q_des - q) - kd * qd + pin.nonLinearEffects(robot.model, robot.data, q, qd)
    data.ctrl[scene.arm_actuators] = np.clip(tau, -robot.limits.torque, robot.limits.torque)
    mujoco.mj_step(scene.model, data)


def robot_contacts(scene: Scene, data: mujoco.MjData) -> list[tuple[str, str, float]]:
    """Contacts in which a robot geom takes part: (geom name, geom name, distance m)."""
    found = []
    robot = set(scene.robot_geoms.tolist())
    for contact in data.contact[: data.ncon]:
        if contact.geom1 in robot or contact.geom2 in robot:
            found.append(
                (
                    scene.model.geom(contact.geom1).name,
                    scene.model.geom(contact.geom2).name,
                    float(contact.dist),
                )
            )
    return found
