"""The task stage as the options env sees it: the ``stage`` observation, the potential of the
``stage`` reward, and which options are available (the invalid-action mask).

See :class:`~hybrid_env.envs.options_env.IiwaBlockAssemblyOptionsEnv` for the tables.

Frames and units: world frame; metres, seconds.
"""

from __future__ import annotations

import numpy as np

from hybrid_env.envs.rewards import ORIENTATION_TOLERANCE, POSITION_TOLERANCE, pose_errors
from hybrid_env.fine import tcp_pose
from hybrid_env.grasping import grasp_tcp_in_block
from hybrid_env.options import ReachOption, SimulatedRobot
from hybrid_env.options.conditions import gripper_commanded_open
from skills import spatial as quat
from skills.options import OptionStatus

APPROACH_TERMS: tuple[tuple[float, float], ...] = ((0.25, 0.3), (0.5, 0.1))
"""The ``stage`` reward's potential before the grasp: for each (weight, range m), weight ·
max(0, 1 − e / range) for the TCP's distance e to the block's true grasp point; a broad term
that leads the hand to the block and a sharp one that tells how well a grasp is aimed."""
STAGE_CLOSED = 0.75
"""Least potential of the ``stage`` reward while the closed hand touches the block (not lifted
yet): closing on the block keeps the approach's full potential."""
STAGE_GRASPED = 1.0
"""Potential of the ``stage`` reward while the block is grasped."""
STAGE_TRANSPORT = 1.0
"""Largest extra potential of a grasped block, reached at its slot (linear in the distance)."""
TRANSPORT_RANGE = 0.5
"""Distance (m) from its slot beyond which a grasped block earns no transport potential."""
STAGE_IN_SLOT = 2.0
"""Potential of the ``stage`` reward while the block's pose is within 5 mm and 5° of its slot."""
SUCCESS_BONUS = 2.0
"""``stage`` reward of the step that ends the episode with the block placed and at rest."""
TIME_COST = 0.01
"""``stage`` reward per second of simulated time."""
DECISION_COST = 0.02
"""``stage`` reward per option chosen, whether it could start or not."""
STAGE_SIZE = 12
"""Entries of the ``stage`` observation before the option availabilities."""


def stage_potential(robot: SimulatedRobot) -> float:
    """Φ of the ``stage`` reward now, from the simulator's true poses.

    Args:
        robot: the robot over the options env's low-level env.
    """
    low = robot.env
    obs = low.observation()
    distance, angle = pose_errors(obs["achieved_goal"], obs["desired_goal"])
    if distance < POSITION_TOLERANCE and angle < ORIENTATION_TOLERANCE:
        return STAGE_IN_SLOT
    if robot.block_grasped():
        transport = max(0.0, 1.0 - float(distance) / TRANSPORT_RANGE)
        return STAGE_GRASPED + STAGE_TRANSPORT * transport
    block = low.current_block
    grasp, _ = grasp_tcp_in_block(low.scene, block)
    aim = obs["achieved_goal"][:3] + quat.rotate(obs["achieved_goal"][3:], grasp)
    error = float(np.linalg.norm(robot.data.site_xpos[low.scene.tcp_site] - aim))
    approach = sum(weight * max(0.0, 1.0 - error / reach) for weight, reach in APPROACH_TERMS)
    closed_on_block = low.touching_gripper(block) and not gripper_commanded_open(robot)
    return max(approach, STAGE_CLOSED) if closed_on_block else approach


def stage_reward_terms(progress: float, success: bool, duration: float) -> dict[str, float]:
    """The terms of an option step's ``stage`` reward, as ``info`` reports them.

    Args:
        progress: the potential's change over the step, ``Φ(s') − Φ(s)``.
        success: whether the step ends the episode with the block placed and at rest.
        duration: the option's simulated time (s).
    """
    return {
        "reward_progress": progress,
        "reward_success": SUCCESS_BONUS * float(success),
        "reward_time": -TIME_COST * duration,
        "reward_decision": -DECISION_COST,
    }


def stage_vector(robot: SimulatedRobot, available: np.ndarray) -> np.ndarray:
    """The ``stage`` observation (``STAGE_SIZE + len(available)``,) now.

    Args:
        robot: the robot over the options env's low-level env.
        available: whether each option is available (:func:`option_available`).
    """
    low = robot.env
    tcp, _ = tcp_pose(robot)
    return np.concatenate(
        [
            [
                float(gripper_commanded_open(robot)),
                float(robot.data.qpos[low.scene.finger_qpos]),
                float(robot.block_grasped()),
            ],
            tcp,
            low.perceive("block").position - tcp,
            low.perceive("slot").position - tcp,
            available.astype(float),
        ]
    )


def option_available(robot: SimulatedRobot, name: str) -> bool:
    """Whether option ``name`` may start now and would change something: an open gripper
    is not opened again, nor a reach started where it ends."""
    option = robot.option(name)
    if option.can_start().status is not OptionStatus.SUCCESS:
        return False
    if name == "gripper(open)":
        return not gripper_commanded_open(robot)
    if isinstance(option, ReachOption) and option.goal is not None:
        q = robot.data.qpos[robot.scene.arm_qpos]
        return float(np.max(np.abs(q - option.goal))) >= option.tolerance
    return True
