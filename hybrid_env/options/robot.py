"""The simulated robot: the work cell's options and conditions over a low-level env.

:class:`SimulatedRobot` implements :class:`skills.options.OptionProvider` on a low-level env
(:class:`~hybrid_env.envs.assembly.IiwaBlockAssemblyEnv`): options by name and named
conditions, every option stepping the same 1 kHz impedance-controlled physics and the robot
logging the TCP path (:class:`~hybrid_env.options.log.TrajectoryLog`).

Frames and units: world frame; metres, radians, seconds; quaternions (w, x, y, z).
"""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np

from hybrid_env.collision import WorkCellChecker
from hybrid_env.control.guard import GuardedReference
from hybrid_env.control.reference_stream import ReferenceStream
from hybrid_env.envs.assembly import IiwaBlockAssemblyEnv
from hybrid_env.envs.rewards import is_success
from hybrid_env.fine import tcp_pose
from hybrid_env.grasping import (
    APPROACH_HEIGHT,
    block_pose_in_tcp,
    grasp_tcp_in_block,
    nominal_block_pose_in_tcp,
)
from hybrid_env.options.base import SimulatedOption
from hybrid_env.options.conditions import GRASP_LIFT
from hybrid_env.options.configurations import block_configuration, choose_grasp
from hybrid_env.options.errors import OptionSpecError
from hybrid_env.options.fine import FineOption
from hybrid_env.options.goals import (
    carried_goal,
    demonstrated_offsets,
    demonstrated_yaw,
    grasp_target_pose,
    in_hand_shift,
    nominal_yaw,
    place_target_pose,
    release_lift,
    resting_on_table,
    target_yaw,
)
from hybrid_env.options.gripper import GripperOption, Operator
from hybrid_env.options.library import TARGETS, FineSkill, OptionLibrary
from hybrid_env.options.log import TrajectoryLog
from hybrid_env.options.move import INSERT_SPEED, MOVE_SPEED, MoveOption
from hybrid_env.options.reach import ReachOption
from hybrid_env.options.retreat import RetreatOption
from hybrid_env.perception import ObjectNotSeenError, PerceivedPose
from hybrid_env.robot import GRIPPER_CLOSED, GRIPPER_OPEN
from hybrid_env.scene import HOME_Q, TABLE_TOP
from skills import spatial as quat
from skills.options import Option
from skills.planning import IKSolver, JointSpacePlanner
from skills.spatial import Pose

OPTION_NAME = re.compile(r"^(\w+)\((\w+)\)$")
"""An option name: ``kind(argument)``."""


class SimulatedRobot:
    """The work cell's robot as an option provider over a low-level env.

    Option names:

    - ``reach(<configuration>)``: plan (OMPL) to a stored configuration and follow the timed
      path (:class:`~hybrid_env.options.reach.ReachOption`).
    - ``fine(<skill>)``: run a DMP from the current TCP pose toward the perceived target (block
      or slot) shifted by the skill's demonstrated offset, with the demonstrated goal
      orientation (:class:`~hybrid_env.options.fine.FineOption`).
    - ``gripper(open)`` / ``gripper(close)``
      (:class:`~hybrid_env.options.gripper.GripperOption`).
    - ``move(up)``: a straight Cartesian move 10 cm up
      (:class:`~hybrid_env.options.move.MoveOption`).
    - ``retreat(up)``: open unless a block is held, then straight up to a clearance height
      above the perceived target, from wherever the hand is
      (:class:`~hybrid_env.options.retreat.RetreatOption`).
    - ``reach_pose(block)`` / ``reach_pose(slot)``: the planning-only strategy: IK to 10 cm
      above the perceived target (a full pose with exact perception; the position only,
      orientation left to the IK's default, with position-only perception), plan and follow;
      ``approach(block)`` / ``approach(slot)`` then go straight down to it.

    Conditions: ``block_grasped`` (lifted off the table and touching the gripper),
    ``block_in_slot`` (within 5 mm and 5° of its target, released).

    Args:
        env: the unwrapped low-level env, reset to an episode.
        library: the option library of the env's robot.
        on_step: called with the model and data every 10 ms of simulated time (e.g. to record
            video frames).
        operator: a person who actuates the gripper when signalled (``None``: the gripper
            actuates itself).

    Raises:
        OptionSpecError: the library is for another robot.
    """

    def __init__(
        self,
        env: IiwaBlockAssemblyEnv,
        library: OptionLibrary,
        on_step: Callable[[mujoco.MjModel, mujoco.MjData], None] | None = None,
        operator: Operator | None = None,
    ) -> None:
        if library.robot != env.scene.robot.name:
            raise OptionSpecError(
                f"the option library is for {library.robot}, "
                f"the env's robot is {env.scene.robot.name}"
            )
        self.env = env
        self.library = library
        self.scene = env.scene
        self.data = env.data
        self.controller = env.controller
        self.loop = env.loop
        self.guard = env.guard
        self.safety = env.safety
        self.dt = env.model.opt.timestep
        robot = self.scene.robot
        self.checker = WorkCellChecker(self.scene)
        limits = robot.limits
        self.planner = JointSpacePlanner(
            limits.lower, limits.upper, limits.velocity, self.checker, library.planner
        )
        self.ik = IKSolver(robot.model, robot.tcp_frame, rest=HOME_Q)
        self.log = TrajectoryLog()
        self.goal_correction = np.zeros(4)
        """Added to fine goals: dx, dy, dz (m, world) and dyaw (rad about world z)."""
        self._on_step = on_step
        self.operator = operator
        self._kind = "move"
        self._approach: dict[str, np.ndarray] = {}
        self._reference = library.reference.spec
        self._skill_offsets = demonstrated_offsets(self._reference, library.fine)

    # ---------------------------------------------------------------- ArmSimulation
    @property
    def sim_unstable(self) -> bool:
        """Whether the simulation became unstable."""
        return self.env.sim_unstable

    @property
    def safety_stop(self) -> str | None:
        """Why the safety controller stopped the robot, or None while it runs."""
        return self.env.safety.reason

    def set_reference(
        self, position: np.ndarray, quaternion: np.ndarray, twist: np.ndarray | None = None
    ) -> GuardedReference:
        """Set the controller's reference through the env's guard (``env.set_reference``)."""
        return self.env.set_reference(position, quaternion, twist)

    def physics_step(self) -> None:
        """One physics step of the env, logging the TCP every 10 ms."""
        self.env.physics_step()
        self._logged(1)

    def follow_reference(
        self, stream: ReferenceStream, first: int, record: tuple[np.ndarray, np.ndarray]
    ) -> int:
        """Physics steps along ``stream`` in one env call, up to the next log sample."""
        room = self.log.room
        done = self.env.follow_reference(stream, first, (record[0][:room], record[1][:room]))
        self._logged(done)
        return done

    def _logged(self, steps: int) -> None:
        """Log ``steps`` physics steps just run; the step callback with each log sample."""
        if self.log.count(steps, self.data, self.scene.tcp_site, self._kind) and self._on_step:
            self._on_step(self.env.model, self.data)

    def close(self) -> None:
        """Release the planner's OMPL objects."""
        self.planner.close()

    # ---------------------------------------------------------------- OptionProvider
    def option(self, name: str) -> Option:
        """A fresh option for ``name`` (see the class documentation).

        Raises:
            OptionSpecError: an unknown option name.
        """
        match = OPTION_NAME.match(name)
        if match is None:
            raise OptionSpecError(f"option {name!r} is not of the form kind(argument)")
        kind, argument = match.groups()
        option = self._make(kind, argument, name)
        self._kind = option.kind
        return option

    def _make(self, kind: str, argument: str, name: str) -> SimulatedOption:
        if kind == "reach":
            if argument in self.library.reference.configurations and not self.block_grasped():
                unreachable = self._choose_grasp()
                if unreachable:
                    return ReachOption(self, name, None, missing=unreachable)
            goal, missing = block_configuration(
                self.library,
                self._reference.grasp_yaw,
                self.scene,
                self.block,
                argument,
                self._target_turn,
            )
            return ReachOption(self, name, goal, missing=missing)
        if kind == "fine":
            if argument not in self.library.fine:
                raise OptionSpecError(
                    f"unknown fine skill {argument!r}; "
                    f"known: {', '.join(sorted(self.library.fine))}"
                )
            return FineOption(self, name, self.library.fine[argument])
        if kind == "gripper" and argument in ("open", "close"):
            return GripperOption(self, name, GRIPPER_OPEN if argument == "open" else GRIPPER_CLOSED)
        if kind == "move" and argument == "up":
            return MoveOption(self, name, self._above)
        if kind == "retreat" and argument == "up":
            return RetreatOption(self, name)
        if kind == "reach_pose" and argument in TARGETS:
            try:
                return ReachOption(self, name, self._pose_goal(argument))
            except ObjectNotSeenError as error:
                return ReachOption(self, name, None, missing=f"not seen: {error}")
        if kind == "approach" and argument in TARGETS:
            speed = INSERT_SPEED if argument == "slot" else MOVE_SPEED
            return MoveOption(self, name, lambda: self._approach_goal(argument), speed=speed)
        raise OptionSpecError(
            f"unknown option {name!r}; accepted: reach(<configuration>), fine(<skill>), "
            "gripper(open|close), move(up), retreat(up), reach_pose(block|slot), "
            "approach(block|slot)"
        )

    def condition(self, name: str) -> bool:
        """``block_grasped`` or ``block_in_slot``.

        Raises:
            OptionSpecError: another condition name.
        """
        if name == "block_grasped":
            return self.block_grasped()
        if name == "block_in_slot":
            return self.block_in_slot()
        raise OptionSpecError(f"unknown condition {name!r}; accepted: block_grasped, block_in_slot")

    # ---------------------------------------------------------------- world facts
    @property
    def block(self) -> int:
        """The block being placed."""
        return self.env.current_block

    def block_grasped(self) -> bool:
        """The block is off the table (its centre 2 cm above rest) and touches the gripper."""
        body = self.scene.block_bodies[self.block]
        height = self.scene.patch.blocks[self.scene.patch.targets[self.block]].height
        lifted = self.data.xpos[body][2] > TABLE_TOP + height / 2.0 + GRASP_LIFT
        return bool(lifted and self.env.touching_gripper(self.block))

    def perceive(self, target: str) -> PerceivedPose:
        """The perceived ``target`` (``"block"`` or ``"slot"``) as the options take it: at the
        table's height where it stands on the table (the slot; the block unless it is held;
        :func:`~hybrid_env.options.goals.resting_on_table`).

        Raises:
            ObjectNotSeenError: the perception does not see it.
        """
        seen = self.env.perceive(target)
        if target == "block" and self.block_grasped():
            return seen
        height = self.scene.patch.blocks[self.scene.patch.targets[self.block]].height
        return resting_on_table(seen, height)

    def block_in_slot(self) -> bool:
        """The block is within 5 mm and 5° of its target and released."""
        body = self.scene.block_bodies[self.block]
        achieved = np.concatenate([self.data.xpos[body], self.data.xquat[body]])
        desired = np.concatenate(self.scene.target_pose(self.block))
        released = not self.env.touching_gripper(self.block)
        return bool(is_success(achieved, desired, {"released": released, "block_at_rest": True}))

    # ---------------------------------------------------------------- helpers for options
    def set_gripper(self, ctrl: float) -> None:
        """Command the gripper: 1 opens, 0 lets the band close it."""
        self.data.ctrl[self.scene.gripper_actuator] = ctrl

    def hold_here(self) -> None:
        """Make the current TCP pose the reference (the robot stops where it is)."""
        self.set_reference(*tcp_pose(self))

    def plan(self, goal: np.ndarray) -> Any:
        """Plan from the current joints to ``goal`` (rad), holding the block if it is grasped."""
        self.checker.sync(self.data)
        if self.block_grasped():
            self.checker.hold(self.block, block_pose_in_tcp(self.scene, self.data, self.block))
        else:
            self.checker.release()
        return self.planner.plan(self.data.qpos[self.scene.arm_qpos].copy(), goal)

    def _choose_grasp(self) -> str:
        """Take the current block with the first of its grasps (the designed one first) that
        every reference configuration reaches within joint 7's limits for the targets' turns
        now (:func:`~hybrid_env.options.configurations.choose_grasp`); returns "" or why none
        does (the designed grasp then stays)."""
        index, reason = choose_grasp(
            self.library, self._reference.grasp_yaw, self.scene, self.block, self._target_turn
        )
        self.scene.take_grasp(self.block, 0 if index is None else index)
        return reason

    def _target_turn(self, target: str) -> float:
        """How far (rad, about world z) ``target`` is turned from its demonstrated yaw: its
        perceived yaw where the perception measures one, else the layout's nominal yaw."""
        nominal = nominal_yaw(self.scene.config, target)
        try:
            yaw = target_yaw(self.perceive(target), nominal)
        except ObjectNotSeenError:
            yaw = nominal
        return yaw - demonstrated_yaw(target)

    def _fine_pose(self, skill: FineSkill) -> Pose:
        """The TCP goal pose of ``skill`` for the current block at its perceived target, with
        the perceived yaw where the perception measures one (else the layout's nominal yaw),
        before the goal correction and the in-hand correction."""
        seen = self.perceive(skill.target)
        yaw = target_yaw(seen, nominal_yaw(self.scene.config, skill.target))
        grasp = grasp_tcp_in_block(self.scene, self.block)
        offset = self._skill_offsets[skill.name]
        return carried_goal(seen.position, yaw, grasp, offset)

    def fine_goal(self, skill: FineSkill) -> np.ndarray:
        """The goal position (m) of ``skill`` now: the demonstrated goal carried over to the
        current block at its perceived target (see :mod:`hybrid_env.options.goals`), plus the
        goal correction.

        For a skill toward the slot with the block in the hand, the goal also corrects for where
        the block sits in the hand now versus where it sits in a nominal grasp
        (:func:`~hybrid_env.options.goals.in_hand_shift`), and is raised so that the fingertips
        clear the blocks already placed (:func:`~hybrid_env.options.goals.release_lift`). A
        place (a skill that leaves the gripper alone) corrects horizontally only: the block's
        height in the hand is the grasp's, made at the table's height, and a perceived held
        block's height carries the whole perception error; the place feels the slot floor.
        """
        goal, goal_quat = self._fine_pose(skill)
        goal = goal + self.goal_correction[:3]
        if skill.target == "slot" and self.block_grasped():
            tcp = tcp_pose(self)
            held = self.env.perceive("block").position
            nominal, _ = nominal_block_pose_in_tcp(self.scene, self.block)
            shift = in_hand_shift(goal_quat, tcp, held, nominal)
            if not skill.gripper_events:
                shift[2] = 0.0
            goal = goal + shift
            goal[2] += release_lift(self.scene, self.data, self.block, goal[2])
        return goal

    def fine_orientation(self, skill: FineSkill) -> np.ndarray:
        """The goal orientation (w, x, y, z) of ``skill``: the demonstrated one carried over to
        the current block, turned by the correction's dyaw about the world z axis."""
        turn = quat.about_z(float(self.goal_correction[3]))
        return quat.multiply(turn, self._fine_pose(skill)[1])

    def _above(self) -> tuple[np.ndarray, None]:
        return tcp_pose(self)[0] + np.array([0.0, 0.0, APPROACH_HEIGHT]), None

    def _target_pose(self, target: str) -> tuple[np.ndarray, np.ndarray | None]:
        """The TCP pose that grasps the perceived block or puts the held block on its perceived
        slot, for the planning-only strategy (see :mod:`hybrid_env.options.goals`)."""
        seen = self.perceive(target)
        if target == "block":
            return grasp_target_pose(seen, grasp_tcp_in_block(self.scene, self.block))
        return place_target_pose(seen, tcp_pose(self), self.env.perceive("block"))

    def _approach_goal(self, target: str) -> tuple[np.ndarray, np.ndarray | None] | None:
        """The approach's goal, perceived anew (the block may have shifted in the hand)."""
        if target not in self._approach:
            return None
        return self._target_pose(target)

    def _pose_goal(self, target: str) -> np.ndarray | None:
        """Joint goal 10 cm above the perceived target pose (see :meth:`_target_pose`); IK from
        the current joints, then the home and the stored configurations as seeds."""
        goal, goal_quat = self._target_pose(target)
        self._approach[target] = goal
        above = goal + np.array([0.0, 0.0, APPROACH_HEIGHT])
        if goal_quat is None:
            result = self.ik.solve_position(above, HOME_Q)
            return result.q if result.success else None
        store = self.library.store
        seeds = [self.data.qpos[self.scene.arm_qpos].copy(), HOME_Q]
        seeds += [store.get(name) for name in store.names()]
        for seed in seeds:
            result = self.ik.solve_pose(above, goal_quat, seed)
            if result.success:
                return result.q
        return None
