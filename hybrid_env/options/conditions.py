"""What the options' initiation conditions read of the work cell, and their thresholds.

Conditions read what a real robot knows: its gripper command, its TCP, and the perceived block
and slot (positions only, so they read the same under exact and position-only perception). The
two named conditions of the behaviour trees, ``block_grasped`` and ``block_in_slot``, are
:meth:`~hybrid_env.options.robot.SimulatedRobot.block_grasped` and
:meth:`~hybrid_env.options.robot.SimulatedRobot.block_in_slot`.

Frames and units: world frame; metres.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from hybrid_env.grasping import grasp_tcp_in_block

if TYPE_CHECKING:
    from hybrid_env.options.robot import SimulatedRobot

GRIPPER_OPEN_ABOVE = 0.5
"""A gripper command (or a demonstration's gripper state) above this opens, below it closes."""
GRASP_LIFT = 0.02
"""Height (m) of a block's centre above its rest on the table from which it counts as lifted."""
SITE_RADIUS = 0.35
"""A reach goal whose TCP lies within this horizontal distance (m) of the feeder or of the
assembly site, where it is now or at its home (where the configurations were stored), goes
there (the stored ``grasp`` and ``assembly`` configurations lie within 1 cm of their homes;
the home configuration is 0.85 m from both sites)."""
HAND_REACH = 0.08
"""The perceived block or slot is within the hand's reach when its grasp point lies within this
distance (m) of the TCP (the open hand spans 13 cm; perception errors of a few cm are
tolerated). The stored grasp and assembly configurations hold the TCP 10 cm above it."""


def gripper_commanded_open(robot: SimulatedRobot) -> bool:
    """Whether the gripper's last command was to open (actuator ctrl > 0.5)."""
    return bool(robot.data.ctrl[robot.scene.gripper_actuator] > GRIPPER_OPEN_ABOVE)


def perceived_grasp_distance(robot: SimulatedRobot, target: str) -> float:
    """Distance (m) from the TCP to the grasp point of the perceived ``"block"`` or ``"slot"``:
    its perceived position raised by the grasp's height in the block (positions only, as
    position-only perception reports)."""
    grasp, _ = grasp_tcp_in_block(robot.scene, robot.block)
    aim = robot.perceive(target).position + np.array([0.0, 0.0, grasp[2]])
    return float(np.linalg.norm(robot.data.site_xpos[robot.scene.tcp_site] - aim))


def reach_site(robot: SimulatedRobot, goal: np.ndarray) -> str | None:
    """``"feeder"`` or ``"assembly"`` when the TCP at the joint goal ``goal`` (rad) lies within
    :data:`SITE_RADIUS` of that site horizontally, where the site is now or at its home (the
    scene's configured layout, where the stored configurations were taught: a feeder moved by
    40 cm leaves its stored configuration 0.4 m away, still the feeder's), else None."""
    position, _ = robot.scene.robot.tcp_pose(goal)
    scene, config = robot.scene, robot.scene.config
    sites = (
        ("feeder", (scene.feeder_xy, config.feeder_position)),
        ("assembly", (scene.assembly_xy, config.assembly_position)),
    )
    for site, places in sites:
        if any(np.linalg.norm(position[:2] - np.asarray(xy)) < SITE_RADIUS for xy in places):
            return site
    return None
