"""The gripper option, ``gripper(open)`` / ``gripper(close)``, and the human operator who
actuated the published gripper by hand."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from hybrid_env.options.base import SimulatedOption, fails_unseen
from hybrid_env.options.conditions import (
    GRIPPER_OPEN_ABOVE,
    HAND_REACH,
    gripper_commanded_open,
    perceived_grasp_distance,
)
from skills.options import OptionResult, OptionStatus

if TYPE_CHECKING:
    from hybrid_env.options.robot import SimulatedRobot

FINGER_MOVE_TIME = 0.4
"""Least time (s) the finger moves before the gripper option checks whether it has settled."""
FINGER_REST_SPEED = 1e-3
"""Finger speed (m/s) below which it has settled."""
GRIPPER_TIMEOUT = 1.5
"""Time (s) after which the gripper option ends even if the finger still moves."""
OPERATOR_REACTION = (0.5, 2.0)
"""Default (least, largest) time (s) from the robot's request to the operator's action."""


class GripperOption(SimulatedOption):
    """Open or close the gripper and wait until the finger has settled.

    With a human operator (the published gripper was actuated by hand), the command waits for
    the operator's signal: the robot holds its pose until the operator's reaction time has
    passed, then the gripper moves.

    Args:
        robot: the robot.
        name: the option name.
        ctrl: the gripper command (1 opens, 0 closes).
    """

    kind = "gripper"

    def __init__(self, robot: SimulatedRobot, name: str, ctrl: float) -> None:
        super().__init__(robot, name)
        self.ctrl = ctrl
        self._elapsed = 0
        self._wait = 0

    @fails_unseen
    def can_start(self) -> OptionResult:
        """Closing fails at once when the gripper is already commanded closed or the perceived
        block is out of the hand's reach (:data:`~hybrid_env.options.conditions.HAND_REACH`).
        Opening fails at once when it would drop a grasped block away from its slot (the
        perceived slot out of reach); an open gripper may be opened again (the hybrid tree
        does so when it retries a grasp)."""
        ready = super().can_start()
        if ready.status is OptionStatus.FAILURE:
            return ready
        if self.ctrl >= GRIPPER_OPEN_ABOVE:
            robot = self.robot
            if robot.block_grasped() and perceived_grasp_distance(robot, "slot") > HAND_REACH:
                return OptionResult.failure(
                    f"{self.name}: it would drop the block away from its slot"
                )
            return ready
        if not gripper_commanded_open(self.robot):
            return OptionResult.failure(f"{self.name}: the gripper is already closed")
        distance = perceived_grasp_distance(self.robot, "block")
        if distance > HAND_REACH:
            return OptionResult.failure(
                f"{self.name}: the perceived block is {distance:.2f} m from the TCP, out of reach"
            )
        return ready

    def start(self) -> OptionResult:
        """Command the gripper, or ask the operator to."""
        operator = self.robot.operator
        self._wait = 0 if operator is None else round(operator.reaction_time() / self.robot.dt)
        self._elapsed = 0
        if self._wait == 0:
            self.robot.set_gripper(self.ctrl)
        return OptionResult.running()

    def advance(self) -> OptionResult:
        """Step the physics for one tick; succeeds once the finger has settled."""
        robot = self.robot
        for _ in range(self.steps_per_tick):
            if self._elapsed == self._wait:
                robot.set_gripper(self.ctrl)
            robot.physics_step()
            self._elapsed += 1
        moving = self._elapsed - self._wait
        finger_speed = abs(float(robot.data.qvel[robot.scene.finger_dof]))
        seconds = moving * robot.dt
        if (
            seconds >= FINGER_MOVE_TIME and finger_speed < FINGER_REST_SPEED
        ) or seconds >= GRIPPER_TIMEOUT:
            opening = float(robot.data.qpos[robot.scene.finger_qpos])
            waited = (
                f" after the operator's signal at {self._wait * robot.dt:.2f} s"
                if self._wait
                else ""
            )
            return OptionResult.success(f"{self.name}: finger at {opening * 1e3:.1f} mm{waited}")
        return OptionResult.running()


@dataclass
class Operator:
    """The person who actuates the gripper by hand, as in the published setup.

    Attributes:
        rng: the source of the reaction times.
        reaction: (least, largest) time (s) from the robot's request to the operator's action,
            drawn uniformly for every gripper command.
    """

    rng: np.random.Generator
    reaction: tuple[float, float] = OPERATOR_REACTION

    def reaction_time(self) -> float:
        """How long (s) the operator takes to act on this request."""
        return float(self.rng.uniform(*self.reaction))
