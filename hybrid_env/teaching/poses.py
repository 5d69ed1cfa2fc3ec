"""Where the scripted operator guides the TCP: grasp and placing poses, and via poses around
the robot.

:func:`grasp_pose` and :func:`place_pose` are the TCP poses at which the operator closes and
opens the gripper; :func:`carry_waypoints` are the via poses of a carry around the robot base.

Frames and units: world frame; metres, radians; quaternions (w, x, y, z).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from hybrid_env.grasping import PLACE_CLEARANCE, grasp_tcp_in_block, nominal_block_pose_in_tcp
from hybrid_env.teaching.hand_path import Waypoint
from hybrid_env.teaching.recording import TeachableArm
from skills import spatial as quat
from skills.spatial import FloatArray, slerp

MAX_CARRY_ARC = math.pi / 3.0
"""Largest bearing change (rad) about the robot base between the via points of a carry."""


def grasp_pose(sim: TeachableArm, block: int = 0) -> tuple[FloatArray, FloatArray]:
    """The TCP's world pose (m, w-x-y-z) grasping placed block ``block`` where it lies now."""
    body = sim.scene.block_bodies[block]
    offset, rotation = grasp_tcp_in_block(sim.scene, block)
    position, attitude = np.empty(3), np.empty(4)
    mujoco.mju_mulPose(
        position, attitude, sim.data.xpos[body], sim.data.xquat[body], offset, rotation
    )
    return position, attitude


def place_pose(
    sim: TeachableArm, block: int = 0, clearance: float = PLACE_CLEARANCE
) -> tuple[FloatArray, FloatArray]:
    """The TCP's world pose (m, w-x-y-z) that holds block ``block``, at its nominal in-hand
    pose (:func:`hybrid_env.grasping.nominal_block_pose_in_tcp`), ``clearance`` m above its
    target."""
    target_position, target_quaternion = sim.scene.target_pose(block)
    target_position = target_position + np.array([0.0, 0.0, clearance])
    in_hand_position, in_hand_quaternion = nominal_block_pose_in_tcp(sim.scene, block)
    inverse_position, inverse_quaternion = np.empty(3), np.empty(4)
    mujoco.mju_negPose(inverse_position, inverse_quaternion, in_hand_position, in_hand_quaternion)
    position, attitude = np.empty(3), np.empty(4)
    mujoco.mju_mulPose(
        position,
        attitude,
        target_position,
        target_quaternion,
        inverse_position,
        inverse_quaternion,
    )
    return position, attitude


def carry_waypoints(
    base: ArrayLike,
    start: tuple[FloatArray, FloatArray],
    end: tuple[FloatArray, FloatArray],
    max_arc: float = MAX_CARRY_ARC,
) -> list[Waypoint]:
    """Via poses for carrying around the robot base from ``start`` to ``end`` (both excluded).

    A person carries the arm around its base rather than through it: the via points lie on the
    arc about the base's vertical axis from the start's bearing to the end's, at most
    ``max_arc`` rad apart, with radius and height interpolated linearly. The arc is the shorter
    one, through the front (+x) when both are equally short. The attitude turns with the bearing,
    and the rest of the change from the start attitude to the end's is spread along the arc.

    Args:
        base: a point (3,) on the base's vertical axis (m, world).
        start: the pose (position m, quaternion w-x-y-z) the carry starts from.
        end: the pose the carry ends at.
        max_arc: largest bearing change (rad) between consecutive poses.
    """
    centre = np.asarray(base, dtype=float)
    offsets = [pose[0][:2] - centre[:2] for pose in (start, end)]
    bearings = [math.atan2(float(o[1]), float(o[0])) for o in offsets]
    radii = [float(np.hypot(*o)) for o in offsets]
    sweep = math.remainder(bearings[1] - bearings[0], 2.0 * math.pi)
    if abs(abs(sweep) - math.pi) < 1e-6:
        middle = bearings[0] + sweep / 2.0
        sweep = sweep if math.cos(middle) >= 0.0 else -sweep
    count = max(1, math.ceil(abs(sweep) / max_arc))
    turn = quat.from_rotation_vector(np.array([0.0, 0.0, sweep]))
    residual = quat.multiply(quat.conjugate(turn), end[1])
    vias = []
    for i in range(1, count):
        u = i / count
        bearing = bearings[0] + u * sweep
        radius = radii[0] + u * (radii[1] - radii[0])
        height = float(start[0][2] + u * (end[0][2] - start[0][2]))
        position = centre + np.array(
            [radius * math.cos(bearing), radius * math.sin(bearing), height - centre[2]]
        )
        rotation = quat.from_rotation_vector(np.array([0.0, 0.0, u * sweep]))
        attitude = quat.multiply(rotation, slerp(start[1], residual, np.array([u]))[0])
        vias.append(Waypoint(position, quat.normalise(attitude)))
    return vias
