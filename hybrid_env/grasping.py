"""Grasp geometry of the work cell: where the TCP holds a block, and the heights above it.

A block is grasped from above at its :attr:`~hybrid_env.blocks.Block.grasp_point` (just below
its top face) with the TCP oriented ``Rz(grasp_yaw) · Rx(π)`` in the block frame. The stored
``grasp`` and ``assembly`` configurations hold the TCP :data:`APPROACH_HEIGHT` above that grasp;
a placed block is let go :data:`PLACE_CLEARANCE` above its slot.

Frames and units: world frame unless a name says otherwise (``*_in_tcp``: the TCP frame,
``*_in_block``: the block frame); metres, radians; quaternions (w, x, y, z). The TCP frame is
the gripper's ``tcp`` site (z the approach direction, y the closing direction).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from hybrid_env.blocks import GRASP_CLEARANCE, Block
from hybrid_env.errors import UnknownBlockError
from hybrid_env.scene import Scene
from skills.spatial import Pose, pose_inverse, pose_multiply

APPROACH_HEIGHT = 0.1
"""Height (m) above a grasp (or a perceived target) at which the stored ``grasp`` and
``assembly`` configurations, and ``reach_pose``, hold the TCP."""

PLACE_CLEARANCE = 0.003
"""Height (m) of a held block above its slot when placing ends and the gripper opens."""


def block_index(scene: Scene, block: object) -> int:
    """``block`` as a placed block's index (0 to ``scene.n_blocks - 1``).

    Raises:
        UnknownBlockError: ``block`` is not an integer in that range.
    """
    if (
        isinstance(block, bool)
        or not isinstance(block, int | np.integer)
        or not 0 <= block < scene.n_blocks
    ):
        raise UnknownBlockError(
            f"block {block!r} is not a placed block: expected an integer from 0 to "
            f"{scene.n_blocks - 1}"
        )
    return int(block)


def grasp_tcp_in_block(scene: Scene, block: int) -> Pose:
    """Pose of the TCP in the frame of placed block ``block`` at its grasp, before closing.

    The TCP is at the block's :attr:`~hybrid_env.blocks.Block.grasp_point` (just below its top
    face), oriented ``Rz(grasp_yaw) · Rx(π)`` in the block frame: approach
    from above, static pads :data:`~hybrid_env.blocks.GRASP_CLEARANCE` outside the block. The
    TCP's world pose for a block at world pose ``P`` is ``P ∘ grasp_tcp_in_block``.

    Args:
        scene: the work cell.
        block: index of the placed block (0 to ``scene.n_blocks - 1``).

    Returns:
        Position (m) and quaternion (w, x, y, z) of the TCP frame in the block frame.

    Raises:
        UnknownBlockError: ``block`` is not a placed block's index.
    """
    return grasp_pose(scene.patch.blocks[scene.patch.targets[block_index(scene, block)]])


def grasp_pose(spec: Block) -> Pose:
    """Pose of the TCP in the frame of block ``spec`` at its grasp (see
    :func:`grasp_tcp_in_block`): position (m) and quaternion (w, x, y, z)."""
    c, s = math.cos(spec.grasp_yaw / 2.0), math.sin(spec.grasp_yaw / 2.0)
    # Rz(yaw) · Rx(π) as a quaternion: (c, 0, 0, s) ⊗ (0, 1, 0, 0) = (0, c, s, 0)
    return spec.grasp_point.copy(), np.array([0.0, c, s, 0.0])


def nominal_block_pose_in_tcp(scene: Scene, block: int) -> Pose:
    """Pose of placed block ``block`` in the TCP frame when it is held as planned.

    The inverse of :func:`grasp_tcp_in_block`, with the block then pushed
    :data:`~hybrid_env.blocks.GRASP_CLEARANCE` against the static pads (along the TCP's -y
    axis) by the closing finger.

    Returns:
        Position (m) and quaternion (w, x, y, z) of the block frame in the TCP frame.

    Raises:
        UnknownBlockError: ``block`` is not a placed block's index.
    """
    position, quat = pose_inverse(grasp_tcp_in_block(scene, block))
    position[1] -= GRASP_CLEARANCE
    return position, quat


def block_pose_in_tcp(scene: Scene, data: mujoco.MjData, block: int) -> Pose:
    """Pose of placed block ``block`` in the TCP frame as it is in an env's ``data``.

    ``data`` must hold current kinematics (after ``mj_forward`` or ``mj_step``). Use it to hold
    a block where the simulation actually has it after a grasp.

    Returns:
        Position (m) and quaternion (w, x, y, z) of the block frame in the TCP frame.

    Raises:
        UnknownBlockError: ``block`` is not a placed block's index.
    """
    body = scene.block_bodies[block_index(scene, block)]
    tcp_quat = np.empty(4)
    mujoco.mju_mat2Quat(tcp_quat, data.site_xmat[scene.tcp_site])
    world_in_tcp = pose_inverse((data.site_xpos[scene.tcp_site].copy(), tcp_quat))
    return pose_multiply(world_in_tcp, (data.xpos[body].copy(), data.xquat[body].copy()))
