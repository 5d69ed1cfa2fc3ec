"""The robot of the simulated work cell, its stored start configuration, a synthetic demonstration.

Positions in metres (world frame), attitudes unit quaternions w-x-y-z, joint angles in radians.
"""

from __future__ import annotations

import numpy as np

from hybrid_env.robot import ARM_JOINTS, Robot
from hybrid_env.scene import build_scene
from optimisation.physical.task import GraspTask
from skills.configurations import ConfigurationStore
from skills.demonstrations import Demonstration


def work_cell_robot(name: str) -> Robot:
    """The robot ``name`` as mounted in the work cell (its Pinocchio model in world frame)."""
    return build_scene(robot=name).robot


def start_configuration(task: GraspTask, robot: Robot) -> np.ndarray:
    """The stored start configuration (rad) of ``task``."""
    limits = robot.limits
    store = ConfigurationStore(task.store_path, task.robot, ARM_JOINTS, limits.lower, limits.upper)
    return store.get(task.configuration)


def synthetic_grasp_demonstration(
    task: GraspTask, duration: float = 1.0, depth: float = 0.1, rate: float = 100.0
) -> Demonstration:
    """A stand-in grasp demonstration: straight down from the start configuration's TCP.

    The TCP pose at the stored configuration (Pinocchio FK of the work cell's robot), then a
    minimum-jerk descent ``p(t) = p₀ - depth · (10 s³ - 15 s⁴ + 6 s⁵) e_z`` with
    ``s = t / duration`` at a constant attitude; with ``depth = 0.1`` it ends at the feeder
    block's grasp of the default layout.

    Args:
        task: the robot and start configuration.
        duration: seconds (> 0).
        depth: metres (> 0).
        rate: samples per second.
    """
    robot = work_cell_robot(task.robot)
    position, quaternion = robot.tcp_pose(start_configuration(task, robot))
    t = np.linspace(0.0, duration, round(duration * rate) + 1)
    s = t / duration
    profile = 10 * s**3 - 15 * s**4 + 6 * s**5
    positions = position - depth * profile[:, None] * np.array([0.0, 0.0, 1.0])
    return Demonstration(t, positions, np.tile(quaternion, (len(t), 1)))
