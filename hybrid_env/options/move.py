"""The straight-move option: the TCP along a straight line to a pose (minimum jerk).

``move(up)`` lifts the TCP by :data:`~hybrid_env.grasping.APPROACH_HEIGHT`; ``approach(block)``
/ ``approach(slot)`` go straight down to the target pose that ``reach_pose`` planned above (see
:mod:`hybrid_env.options.goals`). Fine options also use it to align over their target.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from hybrid_env.fine import tcp_pose
from hybrid_env.options.base import SimulatedOption, fails_unseen
from hybrid_env.options.conditions import HAND_REACH, perceived_grasp_distance
from hybrid_env.options.library import TARGETS
from skills import spatial as quat
from skills.options import OptionResult, OptionStatus

if TYPE_CHECKING:
    from hybrid_env.options.robot import SimulatedRobot

MOVE_TOLERANCE = 0.003
"""Default largest final position error (m) of a move's success: it covers the sag of an
unmodelled held block at the default stiffness (about 2 mm)."""
MOVE_SPEED = 0.08
"""Average TCP speed (m/s) of a straight move."""
INSERT_SPEED = 0.04
"""Average TCP speed (m/s) of ``approach(slot)``, the straight insertion of a held block into a
slot with 3 mm of clearance a side: at :data:`MOVE_SPEED` the impedance-controlled TCP lags the
line sideways by up to 5-7 mm while it accelerates down (the arm's inertia couples the axes, and
the law has no feed-forward); at half the speed a quarter of the acceleration keeps it within
about 2 mm."""
MIN_MOVE_DURATION = 0.5
"""Shortest duration (s) of a straight move."""
MOVE_SETTLE_TIME = 1.0
"""Time (s) a move may run past its duration to come within its tolerance."""


class MoveOption(SimulatedOption):
    """A straight Cartesian move of the TCP to a pose (minimum jerk).

    The move takes the distance over ``speed``, at least :data:`MIN_MOVE_DURATION`,
    and fails when the TCP is not within the tolerance :data:`MOVE_SETTLE_TIME` after that, or
    when the env's reference guard has held its reference back for the guard's ``hold_time``.

    Args:
        robot: the robot.
        name: the option name.
        target: called at the start: the TCP goal position (m) and orientation (None: keep the
            current one), or None when there is no target.
        tolerance: the largest final position error (m) of a success.
        speed: the average TCP speed (m/s) along the line.
    """

    def __init__(
        self,
        robot: SimulatedRobot,
        name: str,
        target: Callable[[], tuple[np.ndarray, np.ndarray | None] | None],
        tolerance: float = MOVE_TOLERANCE,
        speed: float = MOVE_SPEED,
    ) -> None:
        super().__init__(robot, name)
        self._target_fn = target
        self.tolerance = tolerance
        self.speed = speed
        self.target = np.zeros(3)
        self._start = np.zeros(3)
        self._quat = np.zeros(4)
        self._duration = 0.0
        self._elapsed = 0

    @fails_unseen
    def can_start(self) -> OptionResult:
        """``move(up)`` lifts the block off the table or retreats from it or from the slot: it
        fails at once unless the perceived slot, or the perceived block while not yet lifted,
        is within the hand's reach (:data:`~hybrid_env.options.conditions.HAND_REACH`)."""
        ready = super().can_start()
        if ready.status is OptionStatus.FAILURE or self.name != "move(up)":
            return ready
        robot = self.robot
        targets = ("slot",) if robot.block_grasped() else TARGETS
        distance = min(perceived_grasp_distance(robot, target) for target in targets)
        if distance > HAND_REACH:
            return OptionResult.failure(
                f"{self.name}: no block on the table nor the slot within reach ({distance:.2f} m)"
            )
        return ready

    @fails_unseen
    def start(self) -> OptionResult:
        """Fix the target and the move's duration."""
        goal = self._target_fn()
        if goal is None:
            return OptionResult.failure(f"{self.name}: no target; run the matching reach first")
        self._start, self._quat = tcp_pose(self.robot)
        self.target = goal[0]
        if goal[1] is not None:
            self._quat = goal[1]
        distance = float(np.linalg.norm(self.target - self._start))
        self._duration = max(MIN_MOVE_DURATION, distance / self.speed)
        self._elapsed = 0
        return OptionResult.running()

    def advance(self) -> OptionResult:
        """Move the reference along the line for one tick."""
        robot = self.robot
        total = round((self._duration + MOVE_SETTLE_TIME) / robot.dt)
        for _ in range(self.steps_per_tick):
            s = min(1.0, self._elapsed * robot.dt / self._duration)
            blend = float(quat.minimum_jerk(s))
            robot.set_reference(self._start + blend * (self.target - self._start), self._quat)
            robot.physics_step()
            self._elapsed += 1
            if robot.guard.exceeded:
                return OptionResult.failure(f"{self.name}: {robot.guard.reason}")
        error = float(np.linalg.norm(robot.data.site_xpos[robot.scene.tcp_site] - self.target))
        if self._elapsed * robot.dt >= self._duration and error < self.tolerance:
            return OptionResult.success(f"{self.name}: within {error * 1e3:.1f} mm")
        if self._elapsed >= total:
            return OptionResult.failure(f"{self.name}: stopped {error * 1e3:.1f} mm short")
        return OptionResult.running()
