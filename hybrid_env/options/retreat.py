"""The retreat option, ``retreat(up)``: move away from the block or the slot, straight up.

A recovery of the behaviour trees: after a grasp whose fingers landed on the block, a place that
caught on a wall, or at the end of a place. It cannot knock a block: a hand that holds no block
opens first (and waits for the finger to settle), then the TCP rises straight up along world +z
under the impedance controller, keeping its orientation, to the library's
``contact.retreat_clearance`` above the grasp point of the perceived target nearest the TCP
(the slot while a block is held, else the nearer of the block and its slot), which is where the
stored ``grasp`` and ``assembly`` configurations hold the TCP; no lateral motion at all. A hand
that holds the block (the gripper commanded closed with the finger stopped more than
:data:`HOLDING_OPENING` open, on the block: what the gripper itself knows) keeps it and rises with
it (a place can then be tried again). It starts
wherever the robot is, touching the block or not; a TCP already at that height succeeds at once.

Frames and units: world frame; metres, seconds.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from hybrid_env.fine import tcp_pose
from hybrid_env.grasping import grasp_tcp_in_block
from hybrid_env.options.base import SimulatedOption, fails_unseen
from hybrid_env.options.conditions import gripper_commanded_open
from hybrid_env.options.gripper import GripperOption
from hybrid_env.options.move import MOVE_TOLERANCE, MoveOption
from hybrid_env.robot import GRIPPER_OPEN
from skills.options import OptionResult, OptionStatus

if TYPE_CHECKING:
    from hybrid_env.options.robot import SimulatedRobot

HOLDING_OPENING = 0.01
"""Finger opening (m) above which a closed gripper holds something (closed empty, it is 0)."""


def holds_block(robot: SimulatedRobot) -> bool:
    """Whether the gripper is commanded closed and its finger stopped on something, more than
    :data:`HOLDING_OPENING` open."""
    opening = float(robot.data.qpos[robot.scene.finger_qpos])
    return not gripper_commanded_open(robot) and opening > HOLDING_OPENING


class RetreatOption(SimulatedOption):
    """Open (unless a block is held), then rise straight up (see the module documentation).

    Args:
        robot: the robot.
        name: the option name.
    """

    def __init__(self, robot: SimulatedRobot, name: str) -> None:
        super().__init__(robot, name)
        self._gripper: GripperOption | None = None
        self._rise: MoveOption | None = None
        self.height = 0.0
        """The TCP height (m, world) it rises to, fixed at the start."""

    def clearance_height(self) -> float:
        """The TCP height (m, world) of the retreat's end: ``retreat_clearance`` above the grasp
        point of the perceived target nearest the TCP (module documentation)."""
        robot = self.robot
        tcp = tcp_pose(robot)[0]
        grasp_height = grasp_tcp_in_block(robot.scene, robot.block)[0][2]
        targets = ("slot",) if holds_block(robot) else ("block", "slot")
        seen = [robot.perceive(target).position for target in targets]
        nearest = min(seen, key=lambda p: float(np.linalg.norm(p[:2] - tcp[:2])))
        return float(nearest[2] + grasp_height + robot.library.contact.retreat_clearance)

    @fails_unseen
    def start(self) -> OptionResult:
        """Fix the height; open the gripper first unless a block is held."""
        self.height = self.clearance_height()
        if not holds_block(self.robot):
            self._gripper = GripperOption(self.robot, self.name, GRIPPER_OPEN)
            return self._gripper.start()
        return self._begin_rise()

    def _begin_rise(self) -> OptionResult:
        position, _ = tcp_pose(self.robot)
        if position[2] >= self.height - MOVE_TOLERANCE:
            return OptionResult.success(
                f"{self.name}: already clear, {position[2] - self.height + MOVE_TOLERANCE:+.3f} m"
            )
        goal = np.array([position[0], position[1], self.height])
        self._rise = MoveOption(self.robot, self.name, lambda: (goal, None))
        return self._rise.start()

    def advance(self) -> OptionResult:
        """Open (one tick at a time), then rise."""
        if self._gripper is not None:
            opened = self._gripper.step()
            if not opened.done:
                return opened
            self._gripper = None
            if opened.status is OptionStatus.FAILURE:
                return OptionResult.failure(f"{self.name}: opening: {opened.reason}")
            return self._begin_rise()
        assert self._rise is not None
        risen = self._rise.step()
        if risen.status is OptionStatus.SUCCESS:
            return OptionResult.success(f"{risen.reason} at {self.height:.3f} m")
        return risen
