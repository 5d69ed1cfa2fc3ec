"""The compiled work cell: its model, the indices into it, and moving and resetting its layout.

Frames and units: world frame, z up, metres, radians; quaternions (w, x, y, z).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import mujoco
import numpy as np

from hybrid_env.blocks import BlockPatch
from hybrid_env.robot import (
    ARM_JOINTS,
    FINGER_JOINT,
    GRIPPER_ACTUATOR,
    GRIPPER_PREFIX,
    TCP_SITE,
    Robot,
)
from hybrid_env.scene.config import SceneConfig
from hybrid_env.scene.layout import (
    QUEUE_SPACING,
    TABLE_TOP,
    check_on_table,
    check_yaw,
    slot_pose,
    yaw_quat,
)

ROBOT_PREFIX = "robot/"
"""Prefix of the robot's element names in the work cell's model."""
HOME_Q = np.array([0.0, 0.6, 0.0, -1.4, 0.0, 1.14, 0.0])
"""Home configuration (rad): TCP about 0.5 m in front of the base, gripper pointing down."""


@dataclass
class Scene:
    """A compiled work cell and the indices into it.

    Attributes:
        config: the parameters it was built from.
        patch: the Voronoi block patch, each placed block with the grasp it is taken with
            (:meth:`take_grasp`; :meth:`reset` restores the designed grasps).
        designed_patch: the patch as generated, every block with its designed grasp.
        robot: the robot (its Pinocchio model is expressed in this scene's world frame).
        model: the compiled MuJoCo model.
        arm_qpos, arm_dof: qpos and dof addresses of the seven arm joints.
        arm_actuators: actuator ids of the seven arm motors.
        finger_qpos, finger_dof: qpos and dof address of the gripper's finger joint.
        gripper_actuator: id of the gripper's opening actuator (ctrl 1 opens, 0 closes).
        tcp_site: site id of the TCP.
        block_bodies: body ids of the blocks the robot places, in placement order.
        block_qpos: qpos address of each such block's free joint.
        robot_geoms: geom ids of the arm and the gripper.
        pad_geoms: geom ids of the gripper's foam pads.
        block_geoms: geom id of each placed block (one convex mesh each).
        feeder_xy: current (x, y) of the feeder (m, world); see :meth:`move_layout`.
        assembly_xy: current (x, y) of the patch centre (m, world).
        feeder_yaw: current yaw (rad, about world z) of the blocks lying in the feeder.
        assembly_yaw: current yaw (rad, about world z) of the patch; every target pose has it.
    """

    config: SceneConfig
    patch: BlockPatch
    robot: Robot
    model: mujoco.MjModel
    arm_qpos: np.ndarray = field(init=False)
    arm_dof: np.ndarray = field(init=False)
    arm_actuators: np.ndarray = field(init=False)
    finger_qpos: int = field(init=False)
    finger_dof: int = field(init=False)
    gripper_actuator: int = field(init=False)
    tcp_site: int = field(init=False)
    block_bodies: np.ndarray = field(init=False)
    block_qpos: np.ndarray = field(init=False)
    robot_geoms: np.ndarray = field(init=False)
    pad_geoms: np.ndarray = field(init=False)
    block_geoms: np.ndarray = field(init=False)
    feeder_xy: np.ndarray = field(init=False)
    assembly_xy: np.ndarray = field(init=False)
    feeder_yaw: float = field(init=False)
    assembly_yaw: float = field(init=False)
    designed_patch: BlockPatch = field(init=False)

    def __post_init__(self) -> None:
        m = self.model
        self.designed_patch = self.patch
        self.feeder_xy = np.array(self.config.feeder_position, dtype=float)
        self.assembly_xy = np.array(self.config.assembly_position, dtype=float)
        self.feeder_yaw = float(self.config.feeder_yaw)
        self.assembly_yaw = float(self.config.assembly_yaw)
        joints = [m.joint(ROBOT_PREFIX + name) for name in ARM_JOINTS]
        self.arm_qpos = np.array([int(j.qposadr[0]) for j in joints])
        self.arm_dof = np.array([int(j.dofadr[0]) for j in joints])
        self.arm_actuators = np.array(
            [m.actuator(f"{ROBOT_PREFIX}motor{i}").id for i in range(1, 8)]
        )
        finger = m.joint(ROBOT_PREFIX + FINGER_JOINT)
        self.finger_qpos = int(finger.qposadr[0])
        self.finger_dof = int(finger.dofadr[0])
        self.gripper_actuator = m.actuator(ROBOT_PREFIX + GRIPPER_ACTUATOR).id
        self.tcp_site = m.site(ROBOT_PREFIX + TCP_SITE).id
        self.block_bodies = np.array([m.body(f"block_{k}").id for k in range(self.n_blocks)])
        self.block_qpos = np.array(
            [int(m.jnt_qposadr[m.body_jntadr[b]]) for b in self.block_bodies]
        )
        robot_root = m.body(ROBOT_PREFIX + "link0").id
        self.robot_geoms = np.flatnonzero(
            np.isin(m.geom_bodyid, np.flatnonzero(m.body_rootid == m.body_rootid[robot_root]))
        )
        self.pad_geoms = np.array(
            [
                m.geom(ROBOT_PREFIX + GRIPPER_PREFIX + name).id
                for name in ("static_pad_a", "static_pad_b", "movable_pad")
            ]
        )
        self.block_geoms = np.array([m.geom(f"block_{k}").id for k in range(self.n_blocks)])

    @property
    def n_blocks(self) -> int:
        """Number of blocks the robot places."""
        return len(self.patch.targets)

    def target_pose(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """World pose of the slot of the ``k``-th placed block: position (m), quaternion (wxyz)."""
        block = self.patch.blocks[self.patch.targets[k]]
        return slot_pose(block, self.assembly_xy, self.assembly_yaw)

    def feeder_pose(self, slot: int) -> tuple[np.ndarray, np.ndarray]:
        """World pose of a block lying in the feeder (slot 0) or waiting behind it (slot > 0)."""
        x, y = self.feeder_xy
        height = self.patch.blocks[self.patch.targets[0]].height
        position = np.array([x - slot * QUEUE_SPACING, y, TABLE_TOP + height / 2.0])
        return position, yaw_quat(self.feeder_yaw)

    def move_layout(
        self,
        feeder_xy: np.ndarray,
        assembly_xy: np.ndarray,
        feeder_yaw: float | None = None,
        assembly_yaw: float | None = None,
    ) -> None:
        """Move and turn the feeder and the assembly site on the table without recompiling.

        The feeder's yaw turns the blocks lying in it (the next :meth:`reset` puts them there;
        the feeder plate, a visual only, keeps its orientation); the assembly site's yaw turns
        the patch, its fixed cells and every target pose about the patch centre.

        Args:
            feeder_xy: new (x, y) of the feeder (m, world).
            assembly_xy: new (x, y) of the patch centre (m, world).
            feeder_yaw: new yaw (rad, about world z) of the blocks in the feeder; None keeps
                the current one.
            assembly_yaw: new yaw (rad, about world z) of the patch; None keeps the current one.

        Raises:
            SceneSpecError: a position off the table, or a yaw that is not a finite number.
        """
        feeder_xy = check_on_table("feeder position", feeder_xy).copy()
        assembly_xy = check_on_table("assembly position", assembly_xy).copy()
        feeder_yaw = self.feeder_yaw if feeder_yaw is None else check_yaw("feeder yaw", feeder_yaw)
        assembly_yaw = (
            self.assembly_yaw if assembly_yaw is None else check_yaw("assembly yaw", assembly_yaw)
        )
        m = self.model
        feeder_shift = feeder_xy - self.feeder_xy
        m.geom_pos[m.geom("feeder").id, :2] += feeder_shift
        m.site_pos[m.site("feeder").id, :2] += feeder_shift
        site = m.body("assembly_site").id
        m.body_pos[site, :2] = assembly_xy
        m.body_quat[site] = yaw_quat(assembly_yaw)
        self.feeder_xy = feeder_xy
        self.assembly_xy = assembly_xy
        self.feeder_yaw = feeder_yaw
        self.assembly_yaw = assembly_yaw
        for k in range(self.n_blocks):
            m.site_pos[m.site(f"target_{k}").id] = self.target_pose(k)[0]

    def take_grasp(self, k: int, index: int) -> None:
        """Take the ``k``-th placed block with its grasp ``grasps[index]`` (0: the designed
        one; :attr:`hybrid_env.blocks.Block.grasps`) from now on: every grasp pose, fine goal
        and held-block pose reads it from :attr:`patch`.

        Raises:
            BlockSpecError: ``index`` is not one of the block's grasps.
        """
        cell = self.designed_patch.targets[k]
        blocks = list(self.patch.blocks)
        blocks[cell] = self.designed_patch.blocks[cell].with_grasp(index)
        self.patch = replace(self.patch, blocks=tuple(blocks))

    def grasp_index(self, k: int) -> int:
        """Which of its grasps (0: the designed one) the ``k``-th placed block is taken with."""
        block = self.patch.blocks[self.patch.targets[k]]
        yaws = [grasp.yaw for grasp in block.grasps]
        return int(np.argmin([abs(yaw - block.grasp_yaw) for yaw in yaws]))

    def reset(self, data: mujoco.MjData, q: np.ndarray | None = None) -> None:
        """Put the arm at ``q`` (default :data:`HOME_Q`) at rest, the gripper closed, the
        blocks in the feeder and its queue with their designed grasps; then run forward
        kinematics."""
        self.patch = self.designed_patch
        mujoco.mj_resetData(self.model, data)
        data.qpos[self.arm_qpos] = HOME_Q if q is None else q
        data.qpos[self.finger_qpos] = self.model.jnt_range[self.model.dof_jntid[self.finger_dof], 0]
        for k, adr in enumerate(self.block_qpos):
            position, quat = self.feeder_pose(k)
            data.qpos[adr : adr + 3] = position
            data.qpos[adr + 3 : adr + 7] = quat
        mujoco.mj_forward(self.model, data)
