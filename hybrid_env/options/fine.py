"""The fine option, ``fine(<skill>)``: a skill's DMP from the current TCP pose toward its
perceived target (block or slot), at the goal carried over from the demonstration (see
:mod:`hybrid_env.options.goals`), with the demonstrated goal orientation."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from hybrid_env.fine import DMPFollower, tcp_pose
from hybrid_env.options.base import SimulatedOption, fails_unseen
from hybrid_env.options.conditions import GRIPPER_OPEN_ABOVE, gripper_commanded_open
from hybrid_env.options.contact import CHECK_STEPS, ContactSense
from hybrid_env.options.library import FineSkill
from hybrid_env.options.move import MoveOption
from hybrid_env.options.search import SpiralSearch
from skills.options import OptionResult, OptionStatus

if TYPE_CHECKING:
    from hybrid_env.options.robot import SimulatedRobot

GRASP_CHECK_DELAY = 5.0
"""Time (s of the demonstration) after its gripper closes by which a skill that grasps the block
itself must hold it lifted; a run without the block by then is stopped (the grasp missed)."""
FINE_TOLERANCE = 0.003
"""Position tolerance (m) of a fine skill that leaves the gripper alone."""
RELEASED_TOLERANCE = 0.005
"""Position tolerance (m) of a fine skill that opens the gripper itself: once it has let go of
the block, the open fingers may rest against it a few millimetres off the goal."""
ALIGN_TOLERANCE = 0.01
"""Largest error (m) of a fine option's horizontal alignment; the DMP that follows starts from
wherever the TCP is and corrects the rest."""
FINE_DURATION = 1.5
"""A fine option runs for this many DMP time constants τ, plus :data:`FINE_SETTLE_TIME`."""
FINE_SETTLE_TIME = 5.0
"""Time (s) a fine option may run past :data:`FINE_DURATION` τ of its DMP (phase stopping slows
it down)."""
FINE_START_MARGIN = 0.5
"""How much farther (m) from its goal than its demonstrated start a fine skill may start: the
largest layout offset (40 cm along x; ±16 cm in x and y is 0.23 m) and a margin. A DMP
generalises near the motion it was taught; from farther away (e.g. the home configuration) it
would cross the cell."""
DESCENT_FRACTION = 0.5
"""A fine skill approaches its target from above, as demonstrated: it starts with the TCP at
least this fraction of the demonstrated descent (start height minus goal height) above its
goal."""
MIN_CONTACT_OFFSET = 0.01
"""Least horizontal offset (m) of a felt contact from the TCP that tells the side a grasp
re-centres toward (the pads and the finger are 5 cm or more from it)."""


class FineOption(SimulatedOption):
    """Run a fine skill's DMP toward its perceived target.

    With ``skill.align`` the TCP first moves horizontally, at its height, over the demonstrated
    start shifted by the goal's offset from the demonstrated goal (from the end of the reach that
    comes before, or from wherever a retreat left it before a second place), so the DMP then
    reproduces the demonstrated (vertical) approach into the target: a DMP spreads a goal offset
    over its whole phase, which would bring a held block sideways into a slot whose walls it then
    catches on. Orientation is the demonstrated one either way.

    A skill toward the slot that grasps the block itself (one with gripper events, the whole
    assembly of the DMP-only strategy) moves its goal once, when the block is first seen held:
    by where the block sits in the hand (see
    :meth:`~hybrid_env.options.robot.SimulatedRobot.fine_goal`), the same correction the place
    skill makes at its start. Without the block in the hand :data:`GRASP_CHECK_DELAY` after
    closing, it stops and fails.

    The skills that leave the gripper alone feel their contacts (with the safety controller's
    momentum observer; :mod:`hybrid_env.options.contact`): the place stops where it feels the
    slot floor near its goal, and where it feels a contact higher up runs a spiral search
    (:mod:`hybrid_env.options.search`) until the block drops in or the slot's walls hold it; the
    grasp re-centres when a finger or pad lands on the block. Without an observer (the safety
    controller switched off) they run as plain DMPs, and so does a place with blocks already
    placed beside its slot: it lets go above the slot so that the fingertips clear them
    (:func:`~hybrid_env.options.goals.release_lift`), and its fingers would feel them.

    Args:
        robot: the robot.
        name: the option name.
        skill: the fine skill of the library.
    """

    kind = "dmp"

    def __init__(self, robot: SimulatedRobot, name: str, skill: FineSkill) -> None:
        super().__init__(robot, name)
        self.skill = skill
        self._follower: DMPFollower | None = None
        self._align: MoveOption | None = None
        self._goal = np.zeros(3)
        self._events: list[tuple[float, float]] = []
        self._regoal = skill.target == "slot" and bool(skill.gripper_events)
        self._grasp_deadline = 0.0
        self._sense = ContactSense(robot.safety.estimate, robot.library.contact, robot.dt)
        lets_go_above = skill.target == "slot" and robot.block > 0
        self._feels = (
            skill.target
            if not skill.gripper_events and self._sense.available and not lets_go_above
            else None
        )
        self._search: SpiralSearch | None = None
        self._moves: list[tuple[MoveOption, bool]] = []
        self._recentres = 0

    @fails_unseen
    def can_start(self) -> OptionResult:
        """Fails at once when a skill that leaves the gripper alone (no gripper events) goes to
        the block with the gripper closed or a block held, or to the slot with no block held;
        and for every skill when the TCP is farther from its goal than the demonstrated start
        was plus :data:`FINE_START_MARGIN`, or lower above it than :data:`DESCENT_FRACTION` of
        the demonstrated descent."""
        ready = super().can_start()
        if ready.status is OptionStatus.FAILURE:
            return ready
        robot, skill = self.robot, self.skill
        if not skill.gripper_events:
            grasped = robot.block_grasped()
            if skill.target == "block" and (grasped or not gripper_commanded_open(robot)):
                return OptionResult.failure(f"{self.name}: needs an open, empty gripper")
            if skill.target == "slot" and not grasped:
                return OptionResult.failure(f"{self.name}: needs the block held")
        goal = robot.fine_goal(skill)
        distance = float(np.linalg.norm(tcp_pose(robot)[0] - goal))
        demonstrated = float(np.linalg.norm(skill.dmp.start_position - skill.dmp.goal_position))
        if distance > demonstrated + FINE_START_MARGIN:
            return OptionResult.failure(
                f"{self.name}: the TCP is {distance:.2f} m from the goal, beyond the "
                f"{demonstrated + FINE_START_MARGIN:.2f} m the skill starts from"
            )
        descent = float(skill.dmp.start_position[2] - skill.dmp.goal_position[2])
        height = float(tcp_pose(robot)[0][2] - goal[2])
        if height < DESCENT_FRACTION * descent:
            return OptionResult.failure(
                f"{self.name}: the TCP is {height:.2f} m above the goal; the skill descends from "
                f"{DESCENT_FRACTION * descent:.2f} m or higher"
            )
        return ready

    @fails_unseen
    def start(self) -> OptionResult:
        """Fix the goal; align over the target first if the skill says so."""
        self._goal = self.robot.fine_goal(self.skill)
        if self.skill.align:
            dmp = self.skill.dmp
            above = tcp_pose(self.robot)[0]
            above[:2] = dmp.start_position[:2] + (self._goal - dmp.goal_position)[:2]
            self._align = MoveOption(
                self.robot, self.name, lambda: (above, None), tolerance=ALIGN_TOLERANCE
            )
            return self._align.start()
        return self._begin_dmp()

    def _begin_dmp(self) -> OptionResult:
        self._sense.reset()
        self._follower = DMPFollower(
            self.robot,
            self.skill.dmp,
            self._goal,
            self.robot.fine_orientation(self.skill),
            position_tolerance=RELEASED_TOLERANCE if self.skill.gripper_events else FINE_TOLERANCE,
            timeout=FINE_DURATION * self.skill.dmp.tau + FINE_SETTLE_TIME,
        )
        dmp = self.skill.dmp
        self._events = [
            (math.exp(-dmp.alpha_x * t / dmp.tau), ctrl) for t, ctrl in self.skill.gripper_events
        ]
        closing = [t for t, ctrl in self.skill.gripper_events if ctrl < GRIPPER_OPEN_ABOVE]
        self._grasp_deadline = (
            math.exp(-dmp.alpha_x * (closing[0] + GRASP_CHECK_DELAY) / dmp.tau)
            if self._regoal and closing
            else 0.0
        )
        return OptionResult.running()

    @fails_unseen
    def advance(self) -> OptionResult:
        """Align, or run the DMP for one tick, applying the gripper events it reaches."""
        if self._align is not None:
            aligned = self._align.step()
            if not aligned.done:
                return aligned
            self._align = None
            if aligned.status is OptionStatus.FAILURE:
                return OptionResult.failure(
                    f"{self.name}: aligning over the target: {aligned.reason}"
                )
            return self._begin_dmp()
        if self._moves:
            return self._advance_moves()
        if self._search is not None:
            return self._search.step(self.steps_per_tick)
        assert self._follower is not None
        while self._events and self._follower.state.phase <= self._events[0][0]:
            self.robot.set_gripper(self._events.pop(0)[1])
        if self._regoal and self.robot.block_grasped():
            self._regoal = False
            self._goal = self.robot.fine_goal(self.skill)
            self._follower.state = self._follower.state.with_goal(position=self._goal)
        elif self._regoal and self._follower.state.phase < self._grasp_deadline:
            self.abort()
            return OptionResult.failure(
                f"{self.name}: no block in the hand {GRASP_CHECK_DELAY:.0f} s (demonstration "
                "time) after the gripper closed: the grasp missed"
            )
        outcome = None
        for _ in range(0, self.steps_per_tick, CHECK_STEPS):
            outcome = self._follower.step(CHECK_STEPS)
            if outcome is not None:
                break
            if self._feels is not None and self._sense.update(CHECK_STEPS * self.robot.dt):
                felt = self._on_contact()
                if felt is not None:
                    return felt
        if outcome is None:
            return OptionResult.running()
        for _, ctrl in self._events:
            self.robot.set_gripper(ctrl)
        if outcome.success:
            return OptionResult.success(f"{self.name}: {outcome.reason}")
        return OptionResult.failure(f"{self.name}: {outcome.reason}")

    def _on_contact(self) -> OptionResult | None:
        """What a felt contact means (see the class documentation); None: go on as before."""
        robot, settings = self.robot, self.robot.library.contact
        position, quaternion = tcp_pose(robot)
        above = float(position[2] - self._goal[2])
        if self._feels == "slot" and above <= settings.floor_band:
            robot.hold_here()
            return OptionResult.success(
                f"{self.name}: set down on the slot floor (contact {above * 1e3:+.1f} mm from "
                "the goal)"
            )
        if self._feels == "slot":
            self._search = SpiralSearch(robot, self.name, settings, quaternion, self._goal[2])
            return OptionResult.running()
        if above <= settings.landing_height:
            return None
        return self._recentre(above)

    def _recentre(self, above: float) -> OptionResult:
        """A finger landed on the block ``above`` (m) over the grasp height: rise, move toward
        the contact's side, descend again; or fail once the re-centres are used up."""
        robot, settings = self.robot, self.robot.library.contact
        landed = (
            f"{self.name}: a finger landed on the block {above * 1e3:.0f} mm above the grasp height"
        )
        if self._recentres >= settings.recentre_attempts:
            robot.hold_here()
            return OptionResult.failure(f"{landed}; {self._recentres} re-centres did not clear it")
        offset = self._sense.offset()
        distance = float(np.linalg.norm(offset))
        if distance < MIN_CONTACT_OFFSET:
            robot.hold_here()
            return OptionResult.failure(
                f"{landed}, {distance * 1e3:.0f} mm from the TCP: cannot tell on which side"
            )
        self._recentres += 1
        shift = np.zeros(3)
        shift[:2] = offset / distance * settings.recentre_step
        lift = np.array([0.0, 0.0, settings.recentre_lift])
        self._goal = self._goal + shift
        goal = self._goal.copy()
        self._moves = [
            (MoveOption(robot, self.name, lambda: (tcp_pose(robot)[0] + lift, None)), False),
            (MoveOption(robot, self.name, lambda: (tcp_pose(robot)[0] + shift, None)), False),
            (MoveOption(robot, self.name, lambda: (goal, None), tolerance=FINE_TOLERANCE), True),
        ]
        return self._moves[0][0].start()

    def _advance_moves(self) -> OptionResult:
        """One tick of a re-centre's moves; the last one, down to the shifted goal, feels for
        the block again."""
        move, feels = self._moves[0]
        moved = move.step()
        if feels and not moved.done and self._sense.update(self.steps_per_tick * self.robot.dt):
            felt = self._on_contact()
            if felt is not None:
                return felt
        if not moved.done:
            return OptionResult.running()
        if moved.status is OptionStatus.FAILURE:
            return OptionResult.failure(f"{self.name}: re-centring: {moved.reason}")
        self._moves.pop(0)
        if not self._moves:
            return OptionResult.success(
                f"{self.name}: reached the goal after {self._recentres} re-centre(s)"
            )
        if self._moves[0][1]:
            self._sense.reset()
        return self._moves[0][0].start()

    def abort(self) -> None:
        """Stop now (a search gives the controller its stiffness back first)."""
        if self._search is not None:
            self._search.restore()
        super().abort()
