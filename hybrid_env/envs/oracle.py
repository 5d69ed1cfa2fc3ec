"""A scripted oracle for the low-level env: Cartesian waypoints from the true block pose.

It proves the task solvable through the env's action space. It reads the true state (block
pose, slot pose, the env's impedance reference), so it is privileged: a baseline and an upper
bound, not a policy a real robot could run without perfect perception.

The script, per block: above the grasp (gripper open), down to the grasp, close, lift, above the
slot with the block's measured in-hand pose, down until the block is 3 mm above its slot, open,
retreat. Each waypoint is a TCP pose in the world frame (m, quaternion w-x-y-z).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from hybrid_env.envs.actions import MAX_POSITION_STEP, MAX_ROTATION_STEP
from hybrid_env.envs.assembly import IiwaBlockAssemblyEnv
from hybrid_env.grasping import APPROACH_HEIGHT, PLACE_CLEARANCE
from hybrid_env.scene import TABLE_TOP
from skills import spatial as quat

_RX_PI = np.array([0.0, 1.0, 0.0, 0.0])


@dataclass
class _Waypoint:
    position: np.ndarray
    quat: np.ndarray
    gripper: float
    hold_steps: int = 0
    tolerance: float = 0.003


class ScriptedOracle:
    """Pick-and-place by waypoints through ``IiwaBlockAssemblyEnv``'s action space.

    Args:
        env: the unwrapped env (``gymnasium.make(...).unwrapped``), fixed impedance mode.
        max_steps_per_waypoint: give up on a waypoint after this many steps and take the next.
    """

    def __init__(self, env: IiwaBlockAssemblyEnv, max_steps_per_waypoint: int = 60) -> None:
        self.env = env
        self.max_steps = max_steps_per_waypoint
        self._plan: list[_Waypoint] = []
        self._index = 0
        self._steps = 0
        self._held = 0
        self._block = -1

    @staticmethod
    def _around_the_base(
        start: np.ndarray, end: np.ndarray, quat: np.ndarray, gripper: float
    ) -> list[_Waypoint]:
        """Via points on an arc around the front of the robot base (radius ≥ 0.55 m, 0.3 m above
        the table) between two TCP positions: a straight line between the robot's two sides
        would pass through the arm's own reach-less zone around the base."""
        a0 = float(np.arctan2(start[1], start[0]))
        a1 = float(np.arctan2(end[1], end[0]))
        sweep = a1 - a0  # through the front (azimuth 0), never behind the base
        count = int(abs(sweep) // 0.35)
        radius = max(0.55, float(np.hypot(*end[:2])))
        height = TABLE_TOP + 0.3
        return [
            _Waypoint(
                np.array([radius * np.cos(a), radius * np.sin(a), height]),
                quat,
                gripper,
                tolerance=0.05,
            )
            for a in a0 + sweep * np.arange(1, count + 1) / (count + 1)
        ]

    def _grasp_waypoints(self) -> list[_Waypoint]:
        env = self.env
        scene = env.scene
        k = env.current_block
        block = scene.patch.blocks[scene.patch.targets[k]]
        body = scene.block_bodies[k]
        block_pos, block_quat = env.data.xpos[body].copy(), env.data.xquat[body].copy()
        grasp_quat = quat.multiply(quat.multiply(block_quat, quat.about_z(block.grasp_yaw)), _RX_PI)
        grasp_pos = block_pos + quat.rotate(block_quat, block.grasp_point)
        up = np.array([0.0, 0.0, APPROACH_HEIGHT])
        tcp = env.data.site_xpos[scene.tcp_site]
        return [
            *self._around_the_base(tcp, grasp_pos + up, grasp_quat, 1.0),
            _Waypoint(grasp_pos + up, grasp_quat, 1.0),
            _Waypoint(grasp_pos, grasp_quat, 1.0, tolerance=0.002),
            _Waypoint(grasp_pos, grasp_quat, 0.0, hold_steps=12),
            _Waypoint(grasp_pos + 1.5 * up, grasp_quat, 0.0),
        ]

    def _place_waypoints(self) -> list[_Waypoint]:
        env = self.env
        scene, data = env.scene, env.data
        k = env.current_block
        body = scene.block_bodies[k]
        tcp_pos = data.site_xpos[scene.tcp_site].copy()
        tcp_quat = np.empty(4)
        mujoco.mju_mat2Quat(tcp_quat, data.site_xmat[scene.tcp_site])
        in_hand_pos = quat.rotate(quat.conjugate(tcp_quat), data.xpos[body] - tcp_pos)
        in_hand_quat = quat.multiply(quat.conjugate(tcp_quat), data.xquat[body])
        target_pos, target_quat = scene.target_pose(k)
        place_quat = quat.multiply(target_quat, quat.conjugate(in_hand_quat))
        place_pos = target_pos - quat.rotate(place_quat, in_hand_pos)
        up = np.array([0.0, 0.0, APPROACH_HEIGHT])
        above_slot = np.array([0.0, 0.0, PLACE_CLEARANCE])
        return [
            *self._around_the_base(tcp_pos, place_pos + 1.5 * up, place_quat, 0.0),
            _Waypoint(place_pos + 1.5 * up, place_quat, 0.0),
            _Waypoint(place_pos + up * 0.3, place_quat, 0.0, tolerance=0.002),
            _Waypoint(place_pos + above_slot, place_quat, 0.0, hold_steps=6, tolerance=0.0015),
            _Waypoint(place_pos + above_slot, place_quat, 1.0, hold_steps=10),
            _Waypoint(place_pos + up, place_quat, 1.0),
        ]

    def act(self) -> np.ndarray:
        """The next action (7,) in [-1, 1] for the env's current state."""
        env = self.env
        if env.current_block != self._block:
            self._block = env.current_block
            self._plan = self._grasp_waypoints()
            self._index = 0
            self._steps = 0
            self._held = 0
        if self._index >= len(self._plan):
            if self._plan and self._plan[-1].gripper == 0.0:
                self._plan += self._place_waypoints()
            else:
                return np.array([0, 0, 0, 0, 0, 0, 1.0], dtype=np.float32)
        waypoint = self._plan[self._index]
        data, scene = env.data, env.scene
        tcp = data.site_xpos[scene.tcp_site]
        ref_pos, ref_quat = env.reference_pose
        # push the reference so that the TCP, not the reference, reaches the waypoint
        goal = waypoint.position + (ref_pos - tcp)
        move = np.clip((goal - ref_pos) / MAX_POSITION_STEP, -1.0, 1.0)
        turn = (
            quat.rotation_vector(quat.multiply(waypoint.quat, quat.conjugate(ref_quat)))
            / MAX_ROTATION_STEP
        )
        norm = float(np.linalg.norm(turn))
        if norm > 1.0:
            turn /= norm
        self._steps += 1
        reached = np.linalg.norm(waypoint.position - tcp) < waypoint.tolerance
        if reached:
            self._held += 1
        if (reached and self._held > waypoint.hold_steps) or self._steps > self.max_steps:
            self._index += 1
            self._steps = 0
            self._held = 0
        return np.concatenate([move, turn, [waypoint.gripper]]).astype(np.float32)
