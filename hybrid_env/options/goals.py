"""Where the options aim: fine goals carried over from the demonstrated block, and the target
poses of the planning-only strategy.

Fine goals: the configurations and the demonstrations were made with one block, the library's
``reference_block`` (a block of a patch seed, at the default layout). A fine skill's goal is the
TCP pose relative to its target's grasp as it was demonstrated, carried over to the current
block: ``target ∘ grasp(block) ∘ (target_ref ∘ grasp(reference))⁻¹ ∘ demonstrated goal``.
``target_ref`` is the target in the layout the skills were demonstrated in
(:data:`DEMONSTRATION_LAYOUT`), whatever the current layout is; ``target`` is the perceived
target with the perceived yaw where the perception measures one (exact or camera-pose
perception) and the nominal yaw of the work cell's layout where it does not (position-only
perception), so a strategy told the orientation puts the block down at the site's yaw.
With the block in the hand, a goal toward the slot also
corrects for where the block sits in the hand versus a nominal grasp, and lets go high enough
that the fingertips clear the blocks already placed.

Planning-only targets: the TCP pose that grasps the perceived block, or puts the held block
:data:`~hybrid_env.grasping.PLACE_CLEARANCE` above its perceived slot.

Frames and units: world frame unless named; metres, radians; quaternions (w, x, y, z).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace

import mujoco
import numpy as np

from hybrid_env.blocks import Block
from hybrid_env.grasping import PLACE_CLEARANCE, grasp_pose
from hybrid_env.options.library import FineSkill
from hybrid_env.perception import PerceivedPose
from hybrid_env.scene import TABLE_TOP, Scene, SceneConfig, slot_pose, yaw_quat
from skills import spatial as quat
from skills.spatial import Pose, pose_inverse, pose_multiply

DEMONSTRATION_LAYOUT = SceneConfig()
"""The layout the configurations and demonstrations were made in: the default one (feeder and
assembly positions and yaws of :class:`~hybrid_env.scene.SceneConfig`)."""
FINGERTIP_DEPTH = 0.015
"""How far (m) the fingertips reach below the TCP (``gripper.xml``: pad bottoms at 0.125 m from
the flange, the TCP at 0.11 m)."""
FINGERTIP_CLEARANCE = 0.004
"""Height (m) of the fingertips above the tops of blocks already placed when placing ends."""


def demonstrated_offsets(
    reference: Block,
    skills: Mapping[str, FineSkill],
    layout: SceneConfig = DEMONSTRATION_LAYOUT,
) -> dict[str, Pose]:
    """Each fine skill's demonstrated goal in the frame of its target's grasp, both of the
    reference block in the layout the skills were demonstrated in.

    Args:
        reference: the block the skills were demonstrated with.
        skills: the fine skills by name.
        layout: the layout of the demonstrations (feeder and assembly positions and yaws);
            not the current one, which would cancel a turned site's or feeder's yaw.

    Returns:
        ``(target_ref ∘ grasp(reference))⁻¹ ∘ demonstrated goal`` by skill name: positions (m)
        and quaternions (w, x, y, z) in the grasp frame.
    """
    targets = {
        "block": (
            np.array([*layout.feeder_position, TABLE_TOP + reference.height / 2.0]),
            yaw_quat(layout.feeder_yaw),
        ),
        "slot": slot_pose(reference, layout.assembly_position, layout.assembly_yaw),
    }
    grasp_inverse = pose_inverse(grasp_pose(reference))
    offsets = {}
    for name, skill in skills.items():
        goal = (skill.dmp.goal_position, skill.dmp.goal_quaternion)
        in_target = pose_multiply(pose_inverse(targets[skill.target]), goal)
        offsets[name] = pose_multiply(grasp_inverse, in_target)
    return offsets


def resting_on_table(seen: PerceivedPose, height: float) -> PerceivedPose:
    """``seen`` at the height of an object of ``height`` (m) that stands on the table top.

    A block on the feeder and a slot of the patch rest on the table, whose height is a fact of
    the work cell (measured once, as an integrator touches the table with the robot), so the
    strategies take their height from it and the perception's horizontal position only: a
    vertical perception error (a camera's depth bias, noise) then moves no grasp and no place.
    The held block is off the table; its perception stays as it is.

    Args:
        seen: the perceived pose (position m, world).
        height: the block's height (m); its frame is at half height.
    """
    position = np.array(seen.position, dtype=float)
    position[2] = TABLE_TOP + height / 2.0
    return replace(seen, position=position)


def yaw_of(quaternion: np.ndarray) -> float:
    """Yaw (rad, in (-π, π]) about world z of a rotation (w, x, y, z): the heading of its
    rotated x axis projected on the horizontal plane."""
    w, x, y, z = (float(c) for c in quaternion)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def target_yaw(seen: PerceivedPose, nominal_yaw: float) -> float:
    """The yaw (rad, about world z) a strategy takes for a perceived target: the perceived one
    when the perception measures orientation, else ``nominal_yaw`` (the layout's)."""
    return yaw_of(seen.quat) if seen.has_orientation else float(nominal_yaw)


def nominal_yaw(config: SceneConfig, target: str) -> float:
    """The yaw (rad) of ``target`` (``"block"``: the feeder's, ``"slot"``: the patch's) in the
    layout ``config`` the work cell was built with, which a strategy that is not told the
    orientation assumes."""
    return config.feeder_yaw if target == "block" else config.assembly_yaw


def demonstrated_yaw(target: str, layout: SceneConfig = DEMONSTRATION_LAYOUT) -> float:
    """The yaw (rad) of ``target`` in the layout of the demonstrations."""
    return nominal_yaw(layout, target)


def carried_goal(position: np.ndarray, yaw: float, grasp: Pose, offset: Pose) -> Pose:
    """A fine skill's TCP goal pose for the current block: ``target ∘ grasp ∘ offset``.

    Args:
        position: the target's perceived position (m, world).
        yaw: the target's yaw (rad, about world z; :func:`target_yaw`): the block lies flat
            and the patch is level, so the target's orientation is this yaw.
        grasp: the TCP's pose in the current block's frame at its grasp.
        offset: the skill's demonstrated offset (:func:`demonstrated_offsets`).

    Returns:
        The TCP goal position (m) and quaternion (w, x, y, z), world frame.
    """
    return pose_multiply(pose_multiply((position, yaw_quat(yaw)), grasp), offset)


def in_hand_shift(
    goal_quat: np.ndarray, tcp: Pose, held: np.ndarray, nominal: np.ndarray
) -> np.ndarray:
    """How far (m, world) to move a goal toward the slot for where the block sits in the hand.

    Both the held block's offset from the TCP and its nominal offset are positions, so a
    position-only perception of the held block suffices.

    Args:
        goal_quat: the TCP goal orientation (w, x, y, z, world).
        tcp: the TCP's current position (m) and quaternion (w, x, y, z), world frame.
        held: the perceived position (m, world) of the held block.
        nominal: the block's position (m) in the TCP frame in a nominal grasp.
    """
    tcp_position, tcp_quat = tcp
    in_hand = quat.rotate(quat.conjugate(tcp_quat), held - tcp_position)
    return quat.rotate(goal_quat, nominal - in_hand)


def release_lift(scene: Scene, data: mujoco.MjData, block: int, tcp_height: float) -> float:
    """How much (m) higher than ``tcp_height`` the hand must let go of ``block`` so that its
    fingertips stay :data:`FINGERTIP_CLEARANCE` above the blocks already placed.

    The fingers that squeeze a block reach below its top, and a neighbour placed before is
    as tall as the block: lowering the block fully would drive a finger onto it. The hand
    then releases the block above its slot and the block drops the rest of the way, guided
    by the slot's walls.

    Args:
        scene: the work cell.
        data: the simulation state (block positions, m, world).
        block: the index of the block being placed; blocks ``0 .. block - 1`` are placed.
        tcp_height: the TCP's height (m, world) at the goal.
    """
    tops = [
        data.xpos[scene.block_bodies[j]][2]
        + scene.patch.blocks[scene.patch.targets[j]].height / 2.0
        for j in range(block)
    ]
    if not tops:
        return 0.0
    return max(0.0, max(tops) + FINGERTIP_CLEARANCE - (tcp_height - FINGERTIP_DEPTH))


def grasp_target_pose(seen: PerceivedPose, grasp: Pose) -> tuple[np.ndarray, np.ndarray | None]:
    """The TCP pose that grasps the perceived block, for the planning-only strategy.

    Args:
        seen: the perceived block.
        grasp: the TCP's pose in the block's frame at its grasp.

    Returns:
        The TCP position (m, world) and, with exact perception, its quaternion (w, x, y, z);
        with position-only perception the orientation is unknown (None) and the grasp point is
        taken at the perceived position, raised by the grasp's height.
    """
    grasp_position, grasp_quat = grasp
    if seen.has_orientation:
        return seen.position + quat.rotate(seen.quat, grasp_position), quat.multiply(
            seen.quat, grasp_quat
        )
    return seen.position + np.array([0.0, 0.0, grasp_position[2]]), None


def place_target_pose(
    seen: PerceivedPose, tcp: Pose, held: PerceivedPose
) -> tuple[np.ndarray, np.ndarray | None]:
    """The TCP pose that puts the held block :data:`~hybrid_env.grasping.PLACE_CLEARANCE`
    above its perceived slot, for the planning-only strategy.

    Args:
        seen: the perceived slot.
        tcp: the TCP's current position (m) and quaternion (w, x, y, z), world frame.
        held: the perceived held block.

    Returns:
        The TCP position (m, world) and, with exact perception, its quaternion (w, x, y, z)
        that keeps the block's pose in the hand; with position-only perception the orientation
        is unknown (None) and the block keeps its current offset from the TCP in world axes.
    """
    tcp_position, tcp_quat = tcp
    lift = np.array([0.0, 0.0, PLACE_CLEARANCE])
    if seen.has_orientation and held.has_orientation:
        block_in_tcp = quat.multiply(quat.conjugate(tcp_quat), held.quat)
        goal_quat = quat.multiply(seen.quat, quat.conjugate(block_in_tcp))
        in_hand = quat.rotate(quat.conjugate(tcp_quat), tcp_position - held.position)
        return seen.position + quat.rotate(goal_quat, in_hand) + lift, goal_quat
    return seen.position + (tcp_position - held.position) + lift, None
