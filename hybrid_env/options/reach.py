"""The reach option: plan (OMPL) to a joint configuration and follow the timed path.

``reach(<configuration>)`` goes to a stored configuration (turned to the current block's grasp;
see :func:`~hybrid_env.options.configurations.block_configuration`), and
``reach_pose(block)`` / ``reach_pose(slot)`` to the IK solution above the perceived target; the
path is followed through the impedance controller (reference = FK of the path, nullspace = the
path).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from hybrid_env.options.base import SimulatedOption
from hybrid_env.options.conditions import reach_site
from hybrid_env.reach import TrajectoryFollower
from skills.options import OptionResult, OptionStatus

if TYPE_CHECKING:
    from hybrid_env.options.robot import SimulatedRobot

REACH_TOLERANCE = 0.01
"""Largest joint error (rad) of a reach's success, and within which the arm is already there."""


class ReachOption(SimulatedOption):
    """Plan to a joint configuration and follow the timed path.

    Args:
        robot: the robot.
        name: the option name.
        goal: the joint goal (rad), or None when there is none.
        tolerance: the largest joint error (rad) of a success.
        missing: why there is no goal (the reason of the failure at the start).
    """

    kind = "plan"

    def __init__(
        self,
        robot: SimulatedRobot,
        name: str,
        goal: np.ndarray | None,
        tolerance: float = REACH_TOLERANCE,
        missing: str = "no goal configuration",
    ) -> None:
        super().__init__(robot, name)
        self.goal = goal
        self.tolerance = tolerance
        self.missing = missing
        self._follower: TrajectoryFollower | None = None

    def can_start(self) -> OptionResult:
        """Fails at once when the goal is at the feeder and a block is held, or at the
        assembly site and none is held
        (see :func:`~hybrid_env.options.conditions.reach_site`), or when the hand touches the
        block without holding it (the planner knows of no contact)."""
        ready = super().can_start()
        if ready.status is OptionStatus.FAILURE or self.goal is None:
            return ready
        robot = self.robot
        site = reach_site(robot, self.goal)
        grasped = robot.block_grasped()
        if not grasped and robot.env.touching_gripper(robot.block):
            return OptionResult.failure(f"{self.name}: the hand touches the block; move away first")
        if site == "feeder" and grasped:
            return OptionResult.failure(f"{self.name}: a block is held; the feeder needs it free")
        if site == "assembly" and not grasped:
            return OptionResult.failure(f"{self.name}: no block is held to take to the assembly")
        return ready

    def start(self) -> OptionResult:
        """Plan to the goal; succeeds at once when the arm is already there."""
        if self.goal is None:
            return OptionResult.failure(f"{self.name}: {self.missing}")
        q = self.robot.data.qpos[self.robot.scene.arm_qpos]
        if float(np.max(np.abs(q - self.goal))) < self.tolerance:
            return OptionResult.success(f"{self.name}: already at the goal")
        result = self.robot.plan(self.goal)
        if not result.success or result.trajectory is None:
            return OptionResult.failure(f"{self.name}: {result.status.value}: {result.reason}")
        self._follower = TrajectoryFollower(self.robot, result.trajectory, tolerance=self.tolerance)
        return OptionResult.running()

    def advance(self) -> OptionResult:
        """Follow the path for one tick."""
        assert self._follower is not None
        outcome = self._follower.step(self.steps_per_tick)
        if outcome is None:
            return OptionResult.running()
        if outcome.success:
            return OptionResult.success(f"{self.name}: {outcome.reason}")
        return OptionResult.failure(f"{self.name}: {outcome.reason}")
