"""The options of the work cell: reach, fine, gripper, straight moves and reach-to-pose.

:class:`SimulatedRobot` implements :class:`skills.options.OptionProvider` on a low-level env
(:class:`~hybrid_env.envs.assembly.IiwaBlockAssemblyEnv`): options by name and named
conditions, every option stepping the same 1 kHz impedance-controlled physics.

Option names:

- ``reach(<configuration>)``: plan (OMPL) to a stored configuration and follow the timed path
  through the impedance controller (reference = FK of the path, nullspace = the path).
- ``fine(<skill>)``: run a DMP from the current TCP pose toward the perceived target (block or
  slot) shifted by the skill's demonstrated offset, with the demonstrated goal orientation.
- ``gripper(open)`` / ``gripper(close)``.
- ``move(up)``: a straight Cartesian move 10 cm up.
- ``reach_pose(block)`` / ``reach_pose(slot)``: the planning-only strategy: IK to 10 cm above
  the perceived target (a full pose with exact perception; the position only, orientation left
  to the IK's default, with position-only perception), plan and follow; ``approach(block)`` /
  ``approach(slot)`` then go straight down to it.

Conditions: ``block_grasped`` (lifted off the table and touching the gripper), ``block_in_slot``
(within 5 mm and 5° of its target, released).

The option library (``configs/options/<robot>.yaml``)::

    version: 1
    kind: option_library
    robot: iiwa14
    configurations: ../configurations/iiwa14.yaml   # paths relative to the library file
    planner: {planner: RRTConnect, planning_margin: 0.015, time_limit: 2.0}
    tick: 0.02                                      # simulated seconds per option step
    reference_block: {block_seed: 0, block: 0, configurations: [grasp, assembly]}
    fine:
      grasp: {dmp: ../dmps/iiwa14/grasp.npz, target: block}
      place: {dmp: ../dmps/iiwa14/place.npz, target: slot}
      assembly: {dmp: ../dmps/iiwa14/assembly.npz, target: slot,
                 demonstration: ../demonstrations/iiwa14/assembly.npz}  # gripper events

Several blocks: the configurations and the demonstrations were made with one block, the
library's ``reference_block`` (a block of a patch seed, at the default layout). A fine skill's
goal is the TCP pose relative to its target's grasp as it was demonstrated, carried over to the
current block: ``target ∘ grasp(block) ∘ (target_ref ∘ grasp(reference))⁻¹ ∘ demonstrated goal``,
the target's orientation being its nominal one (the feeder's or the patch's yaw; position-only
perception measures positions only). The reference block's configurations
(``reference_block.configurations``) hold the TCP above that block's grasp, gripper pointing
down; ``reach(<one of them>)`` for another block goes to the configuration with joint 7 turned by
the difference of the two blocks' grasp yaws, so the hand arrives above the new block turned to
its grasp (within joint 7's limits, else the reach fails with the reason).

Frames and units: world frame; metres, radians, seconds; quaternions (w, x, y, z).
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pinocchio as pin
import yaml

from hybrid_env.blocks import Block, make_patch
from hybrid_env.collision import WorkCellChecker
from hybrid_env.envs.assembly import IiwaBlockAssemblyEnv
from hybrid_env.envs.rewards import is_success
from hybrid_env.errors import HybridEnvError
from hybrid_env.fine import DMPFollower, tcp_pose
from hybrid_env.grasping import (
    APPROACH_HEIGHT,
    PLACE_CLEARANCE,
    block_pose_in_tcp,
    grasp_pose,
    grasp_tcp_in_block,
    nominal_block_pose_in_tcp,
)
from hybrid_env.reach import TrajectoryFollower
from hybrid_env.scene import HOME_Q, TABLE_TOP, slot_pose, yaw_quat
from skills import spatial as quat
from skills.configurations import ConfigurationStore
from skills.demonstrations import Demonstration
from skills.dmp import CartesianDMP
from skills.errors import FileFormatError
from skills.fileio import check_version, require_field
from skills.options import Option, OptionResult, OptionStatus
from skills.planning import IKSolver, JointSpacePlanner, PlannerSettings
from skills.spatial import Pose, pose_inverse, pose_multiply

LIBRARY_KIND = "option_library"
LIBRARY_VERSION = 1
TARGETS = ("block", "slot")
GRASP_CHECK_DELAY = 5.0
"""Time (s of the demonstration) after its gripper closes by which a skill that grasps the block
itself must hold it lifted; a run without the block by then is stopped (the grasp missed)."""
RELEASED_TOLERANCE = 0.005
"""Position tolerance (m) of a fine skill that opens the gripper itself: once it has let go of
the block, the open fingers may rest against it a few millimetres off the goal."""
ALIGN_TOLERANCE = 0.01
"""Largest error (m) of a fine option's horizontal alignment; the DMP that follows starts from
wherever the TCP is and corrects the rest."""
FINGERTIP_DEPTH = 0.015
"""How far (m) the fingertips reach below the TCP (``gripper.xml``: pad bottoms at 0.125 m from
the flange, the TCP at 0.11 m)."""
FINGERTIP_CLEARANCE = 0.004
"""Height (m) of the fingertips above the tops of blocks already placed when placing ends."""
FINE_SETTLE_TIME = 5.0
"""Time (s) a fine option may run past 1.5 τ of its DMP (phase stopping slows it down)."""
_NAME = re.compile(r"^(\w+)\((\w+)\)$")


class OptionSpecError(HybridEnvError, ValueError):
    """An unknown option or condition name, or a bad option library."""


@dataclass(frozen=True)
class FineSkill:
    """A fine skill of the library.

    Attributes:
        name: the skill's name (``fine(<name>)``).
        dmp: the DMP.
        target: ``"block"`` or ``"slot"``: what its goal is relative to.
        gripper_events: (time s, ctrl) pairs from the demonstration, applied during the run
            when the DMP's phase reaches the demonstration's phase at that time (so they slow
            down with phase stopping); empty for skills without gripper actions.
        align: move horizontally over the target before the DMP runs (see
            :class:`FineOption`).
    """

    name: str
    dmp: CartesianDMP
    target: str
    gripper_events: tuple[tuple[float, float], ...] = ()
    align: bool = False


@dataclass(frozen=True)
class ReferenceBlock:
    """The block that a library's block configurations and demonstrations were made with.

    Attributes:
        block_seed: seed of its patch (:func:`hybrid_env.blocks.make_patch`).
        block: its index among the patch's placed blocks.
        configurations: the stored configurations that hold the TCP above its grasp, gripper
            pointing down (turned for other blocks; see the module documentation).
    """

    block_seed: int = 0
    block: int = 0
    configurations: tuple[str, ...] = ()

    @property
    def spec(self) -> Block:
        """The block's geometry and grasp."""
        patch = make_patch(self.block_seed, self.block + 1)
        return patch.blocks[patch.targets[self.block]]


@dataclass(frozen=True)
class OptionLibrary:
    """Configurations, fine skills, planner settings and the reference block of one robot."""

    robot: str
    store: ConfigurationStore
    fine: dict[str, FineSkill]
    planner: PlannerSettings
    tick: float
    reference: ReferenceBlock = ReferenceBlock()

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> OptionLibrary:
        """Read a library file (see the module documentation).

        Raises:
            FileFormatError: unreadable, or a wrong kind, version or field.
        """
        path = Path(path)
        try:
            spec = yaml.safe_load(path.read_text(encoding="utf-8"))
        except (OSError, yaml.YAMLError) as exc:
            raise FileFormatError(f"{path}: cannot read the option library ({exc})") from exc
        check_version(spec, path, LIBRARY_VERSION, LIBRARY_KIND)
        robot = require_field(spec, "robot", path, "iiwa7 or iiwa14")
        from hybrid_env.robot import ARM_JOINTS, Robot

        limits = Robot(robot).limits
        base = path.parent
        store = ConfigurationStore(
            base / require_field(spec, "configurations", path, "a configurations file"),
            robot,
            ARM_JOINTS,
            limits.lower,
            limits.upper,
        )
        fine: dict[str, FineSkill] = {}
        for name, entry in dict(require_field(spec, "fine", path, "a mapping of skills")).items():
            target = require_field(entry, "target", path, "block or slot")
            if target not in TARGETS:
                raise FileFormatError(
                    f"{path}: field 'fine.{name}.target' is {target!r}, expected block or slot"
                )
            dmp = CartesianDMP.load(base / require_field(entry, "dmp", path, "a DMP file"))
            events: tuple[tuple[float, float], ...] = ()
            if "demonstration" in entry:
                events = gripper_events(Demonstration.load(base / entry["demonstration"]))
            align = entry.get("align", False)
            if not isinstance(align, bool):
                raise FileFormatError(
                    f"{path}: field 'fine.{name}.align' is {align!r}, expected true or false"
                )
            fine[name] = FineSkill(name, dmp, target, events, align)
        planner = PlannerSettings(**dict(spec.get("planner", {})))
        tick = float(spec.get("tick", 0.02))
        reference = _reference_block(spec.get("reference_block", {}), path, store)
        return cls(robot, store, fine, planner, tick, reference)


def _reference_block(entry: Any, path: Path, store: ConfigurationStore) -> ReferenceBlock:
    """The ``reference_block`` entry of a library file, checked."""
    expected = "{block_seed: N, block: K, configurations: [names]}"
    if not isinstance(entry, dict) or set(entry) - {"block_seed", "block", "configurations"}:
        raise FileFormatError(f"{path}: field 'reference_block' is {entry!r}, expected {expected}")
    seed, block = entry.get("block_seed", 0), entry.get("block", 0)
    names = entry.get("configurations", [])
    integers = all(isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in (seed, block))
    if not integers or not isinstance(names, list):
        raise FileFormatError(f"{path}: field 'reference_block' is {entry!r}, expected {expected}")
    for name in names:
        if name not in store:
            raise FileFormatError(
                f"{path}: reference_block configuration {name!r} is not stored; "
                f"stored: {', '.join(store.names())}"
            )
    try:
        reference = ReferenceBlock(seed, block, tuple(names))
        reference.spec  # noqa: B018  (checks that the patch has the block)
    except HybridEnvError as exc:
        raise FileFormatError(f"{path}: field 'reference_block': {exc}") from exc
    return reference


def gripper_events(demo: Demonstration) -> tuple[tuple[float, float], ...]:
    """Times (s from the demonstration's start) where its gripper state changes, and the new
    actuator command (1 open, 0 closed); the demonstration's gripper is 1 when open."""
    if demo.gripper is None:
        return ()
    state = np.asarray(demo.gripper) > 0.5
    changes = np.flatnonzero(state[1:] != state[:-1]) + 1
    start = float(demo.t[0])
    return tuple((float(demo.t[i]) - start, 1.0 if state[i] else 0.0) for i in changes)


def default_library_path(robot: str) -> Path:
    """``configs/options/<robot>.yaml`` of the repository."""
    return Path(__file__).resolve().parents[2] / "configs" / "options" / f"{robot}.yaml"


@dataclass
class TrajectoryLog:
    """The TCP path of a run, sampled every 10 ms, with the kind of option that drove it.

    Attributes:
        positions: TCP positions (m, world).
        kinds: ``"plan"``, ``"dmp"``, ``"move"`` or ``"gripper"`` for each position.
        quaternions: TCP orientations (w, x, y, z, world) for each position.
    """

    positions: list[np.ndarray] = field(default_factory=list)
    kinds: list[str] = field(default_factory=list)
    quaternions: list[np.ndarray] = field(default_factory=list)


FINE_START_MARGIN = 0.5
"""How much farther (m) from its goal than its demonstrated start a fine skill may start: the
largest layout offset (40 cm along x; ±16 cm in x and y is 0.23 m) and a margin. A DMP
generalises near the motion it was taught; from farther away (e.g. the home configuration) it
would cross the cell."""
DESCENT_FRACTION = 0.5
"""A fine skill approaches its target from above, as demonstrated: it starts with the TCP at
least this fraction of the demonstrated descent (start height minus goal height) above its
goal."""
SITE_RADIUS = 0.35
"""A reach goal whose TCP lies within this horizontal distance (m) of the feeder or of the
assembly site goes there (the stored ``grasp`` and ``assembly`` configurations stay within
0.23 m of them under ±16 cm layout offsets; the home configuration is 0.85 m from both)."""


def gripper_commanded_open(robot: SimulatedRobot) -> bool:
    """Whether the gripper's last command was to open (actuator ctrl > 0.5)."""
    return bool(robot.data.ctrl[robot.scene.gripper_actuator] > 0.5)


HAND_REACH = 0.08
"""The perceived block or slot is within the hand's reach when its grasp point lies within this
distance (m) of the TCP (the open hand spans 13 cm; perception errors of a few cm are
tolerated). The stored grasp and assembly configurations hold the TCP 10 cm above it."""


def perceived_grasp_distance(robot: SimulatedRobot, target: str) -> float:
    """Distance (m) from the TCP to the grasp point of the perceived ``"block"`` or ``"slot"``:
    its perceived position raised by the grasp's height in the block (positions only, as
    position-only perception reports)."""
    grasp, _ = grasp_tcp_in_block(robot.scene, robot.block)
    aim = robot.env.perceive(target).position + np.array([0.0, 0.0, grasp[2]])
    return float(np.linalg.norm(robot.data.site_xpos[robot.scene.tcp_site] - aim))


def reach_site(robot: SimulatedRobot, goal: np.ndarray) -> str | None:
    """``"feeder"`` or ``"assembly"`` when the TCP at the joint goal ``goal`` (rad) lies within
    :data:`SITE_RADIUS` of that site horizontally, else None."""
    position, _ = robot.scene.robot.tcp_pose(goal)
    scene = robot.scene
    for site, xy in (("feeder", scene.feeder_xy), ("assembly", scene.assembly_xy)):
        if np.linalg.norm(position[:2] - xy) < SITE_RADIUS:
            return site
    return None


class _Base:
    """What every option shares: its robot, its name, the tick length."""

    kind = "move"

    def __init__(self, robot: SimulatedRobot, name: str) -> None:
        self.robot = robot
        self.name = name
        self.steps_per_tick = max(1, round(robot.library.tick / robot.dt))

    def can_start(self) -> OptionResult:
        if self.robot.sim_unstable:
            return OptionResult.failure("the simulation is unstable")
        return OptionResult.success("ready")

    def abort(self) -> None:
        self.robot.hold_here()


class ReachOption(_Base):
    """Plan to a joint configuration and follow the timed path."""

    kind = "plan"

    def __init__(
        self,
        robot: SimulatedRobot,
        name: str,
        goal: np.ndarray | None,
        tolerance: float = 0.01,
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
        (see :func:`reach_site`), or when the hand touches the block without holding it (the
        planner knows of no contact)."""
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

    def step(self) -> OptionResult:
        assert self._follower is not None
        outcome = self._follower.step(self.steps_per_tick)
        if outcome is None:
            return OptionResult.running()
        if outcome.success:
            return OptionResult.success(f"{self.name}: {outcome.reason}")
        return OptionResult.failure(f"{self.name}: {outcome.reason}")


class FineOption(_Base):
    """Run a fine skill's DMP toward its perceived target.

    With ``skill.align`` the TCP first moves horizontally by the goal's offset from the
    demonstrated goal, so the DMP then reproduces the demonstrated (vertical) approach into the
    target: a DMP spreads a goal offset over its whole phase, which would bring a held block
    sideways into a slot whose walls it then catches on. Orientation is the demonstrated one
    either way.

    A skill toward the slot that grasps the block itself (one with gripper events, the whole
    assembly of the DMP-only strategy) moves its goal once, when the block is first seen held:
    by where the block sits in the hand (see :meth:`SimulatedRobot.fine_goal`), the same
    correction the place skill makes at its start. Without the block in the hand
    :data:`GRASP_CHECK_DELAY` after closing, it stops and fails.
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

    def start(self) -> OptionResult:
        self._goal = self.robot.fine_goal(self.skill)
        if self.skill.align:
            shift = self._goal - self.skill.dmp.goal_position
            shift[2] = 0.0
            start, _ = tcp_pose(self.robot)
            self._align = MoveOption(
                self.robot, self.name, lambda: (start + shift, None), tolerance=ALIGN_TOLERANCE
            )
            return self._align.start()
        return self._begin_dmp()

    def _begin_dmp(self) -> OptionResult:
        self._follower = DMPFollower(
            self.robot,
            self.skill.dmp,
            self._goal,
            self.robot.fine_orientation(self.skill),
            position_tolerance=RELEASED_TOLERANCE if self.skill.gripper_events else 0.003,
            timeout=1.5 * self.skill.dmp.tau + FINE_SETTLE_TIME,
        )
        dmp = self.skill.dmp
        self._events = [
            (math.exp(-dmp.alpha_x * t / dmp.tau), ctrl) for t, ctrl in self.skill.gripper_events
        ]
        closing = [t for t, ctrl in self.skill.gripper_events if ctrl < 0.5]
        self._grasp_deadline = (
            math.exp(-dmp.alpha_x * (closing[0] + GRASP_CHECK_DELAY) / dmp.tau)
            if self._regoal and closing
            else 0.0
        )
        return OptionResult.running()

    def step(self) -> OptionResult:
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
        outcome = self._follower.step(self.steps_per_tick)
        if outcome is None:
            return OptionResult.running()
        for _, ctrl in self._events:
            self.robot.set_gripper(ctrl)
        if outcome.success:
            return OptionResult.success(f"{self.name}: {outcome.reason}")
        return OptionResult.failure(f"{self.name}: {outcome.reason}")


class GripperOption(_Base):
    """Open or close the gripper and wait until the finger has settled.

    With a human operator (the published gripper was actuated by hand), the command waits for
    the operator's signal: the robot holds its pose until the operator's reaction time has
    passed, then the gripper moves.
    """

    kind = "gripper"

    def __init__(self, robot: SimulatedRobot, name: str, ctrl: float) -> None:
        super().__init__(robot, name)
        self.ctrl = ctrl
        self._elapsed = 0
        self._wait = 0

    def can_start(self) -> OptionResult:
        """Closing fails at once when the gripper is already commanded closed or the perceived
        block is out of the hand's reach (:data:`HAND_REACH`). Opening fails at once when it
        would drop a grasped block away from its slot (the perceived slot out of reach); an
        open gripper may be opened again (the hybrid tree does so when it retries a grasp)."""
        ready = super().can_start()
        if ready.status is OptionStatus.FAILURE:
            return ready
        if self.ctrl >= 0.5:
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
        operator = self.robot.operator
        self._wait = 0 if operator is None else round(operator.reaction_time() / self.robot.dt)
        self._elapsed = 0
        if self._wait == 0:
            self.robot.set_gripper(self.ctrl)
        return OptionResult.running()

    def step(self) -> OptionResult:
        robot = self.robot
        for _ in range(self.steps_per_tick):
            if self._elapsed == self._wait:
                robot.set_gripper(self.ctrl)
            robot.physics_step()
            self._elapsed += 1
        moving = self._elapsed - self._wait
        finger_speed = abs(float(robot.data.qvel[robot.scene.finger_dof]))
        seconds = moving * robot.dt
        if (seconds >= 0.4 and finger_speed < 1e-3) or seconds >= 1.5:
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
    reaction: tuple[float, float] = (0.5, 2.0)

    def reaction_time(self) -> float:
        """How long (s) the operator takes to act on this request."""
        return float(self.rng.uniform(*self.reaction))


class MoveOption(_Base):
    """A straight Cartesian move of the TCP to a pose (minimum jerk).

    Args:
        robot: the robot.
        name: the option name.
        target: called at the start: the TCP goal position (m) and orientation (None: keep the
            current one), or None when there is no target.
        tolerance: the largest final position error (m) of a success; the default 3 mm covers
            the sag of an unmodelled held block at the default stiffness (about 2 mm).
    """

    def __init__(
        self,
        robot: SimulatedRobot,
        name: str,
        target: Callable[[], tuple[np.ndarray, np.ndarray | None] | None],
        tolerance: float = 0.003,
    ) -> None:
        super().__init__(robot, name)
        self._target_fn = target
        self.tolerance = tolerance
        self.target = np.zeros(3)
        self._start = np.zeros(3)
        self._quat = np.zeros(4)
        self._duration = 0.0
        self._elapsed = 0

    def can_start(self) -> OptionResult:
        """``move(up)`` lifts the block off the table or retreats from it or from the slot: it
        fails at once unless the perceived slot, or the perceived block while not yet lifted,
        is within the hand's reach (:data:`HAND_REACH`)."""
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

    def start(self) -> OptionResult:
        goal = self._target_fn()
        if goal is None:
            return OptionResult.failure(f"{self.name}: no target; run the matching reach first")
        self._start, self._quat = tcp_pose(self.robot)
        self.target = goal[0]
        if goal[1] is not None:
            self._quat = goal[1]
        distance = float(np.linalg.norm(self.target - self._start))
        self._duration = max(0.5, distance / 0.08)
        self._elapsed = 0
        return OptionResult.running()

    def step(self) -> OptionResult:
        robot = self.robot
        total = round((self._duration + 1.0) / robot.dt)
        for _ in range(self.steps_per_tick):
            s = min(1.0, self._elapsed * robot.dt / self._duration)
            blend = float(quat.minimum_jerk(s))
            robot.controller.set_reference(
                self._start + blend * (self.target - self._start), self._quat
            )
            robot.physics_step()
            self._elapsed += 1
        error = float(np.linalg.norm(robot.data.site_xpos[robot.scene.tcp_site] - self.target))
        if self._elapsed * robot.dt >= self._duration and error < self.tolerance:
            return OptionResult.success(f"{self.name}: within {error * 1e3:.1f} mm")
        if self._elapsed >= total:
            return OptionResult.failure(f"{self.name}: stopped {error * 1e3:.1f} mm short")
        return OptionResult.running()


class SimulatedRobot:
    """The work cell's robot as an option provider over a low-level env.

    Args:
        env: the unwrapped low-level env, reset to an episode.
        library: the option library of the env's robot.
        on_step: called with the model and data every 10 ms of simulated time (e.g. to record
            video frames).
        operator: a person who actuates the gripper when signalled (``None``: the gripper
            actuates itself).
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
        self._steps = 0
        self._approach: dict[str, np.ndarray] = {}
        self._reference = library.reference.spec
        self._skill_offsets = self._demonstrated_offsets()

    # ---------------------------------------------------------------- ArmSimulation
    @property
    def sim_unstable(self) -> bool:
        """Whether the simulation became unstable."""
        return self.env.sim_unstable

    def physics_step(self) -> None:
        """One physics step of the env, logging the TCP every 10 ms."""
        self.env.physics_step()
        self._steps += 1
        if self._steps % 10 == 0:
            self.log.positions.append(self.data.site_xpos[self.scene.tcp_site].copy())
            self.log.kinds.append(self._kind)
            self.log.quaternions.append(quat.from_matrix(self.data.site_xmat[self.scene.tcp_site]))
            if self._on_step is not None:
                self._on_step(self.env.model, self.data)

    def close(self) -> None:
        """Release the planner's OMPL objects."""
        self.planner.close()

    # ---------------------------------------------------------------- OptionProvider
    def option(self, name: str) -> Option:
        """A fresh option for ``name`` (see the module documentation)."""
        match = _NAME.match(name)
        if match is None:
            raise OptionSpecError(f"option {name!r} is not of the form kind(argument)")
        kind, argument = match.groups()
        option = self._make(kind, argument, name)
        self._kind = option.kind
        return option

    def _make(self, kind: str, argument: str, name: str) -> _Base:
        if kind == "reach":
            goal, missing = self.block_configuration(argument)
            return ReachOption(self, name, goal, missing=missing)
        if kind == "fine":
            if argument not in self.library.fine:
                raise OptionSpecError(
                    f"unknown fine skill {argument!r}; "
                    f"known: {', '.join(sorted(self.library.fine))}"
                )
            return FineOption(self, name, self.library.fine[argument])
        if kind == "gripper" and argument in ("open", "close"):
            return GripperOption(self, name, 1.0 if argument == "open" else 0.0)
        if kind == "move" and argument == "up":
            return MoveOption(self, name, self._above)
        if kind == "reach_pose" and argument in TARGETS:
            return ReachOption(self, name, self._pose_goal(argument))
        if kind == "approach" and argument in TARGETS:
            return MoveOption(self, name, lambda: self._approach_goal(argument))
        raise OptionSpecError(
            f"unknown option {name!r}; accepted: reach(<configuration>), fine(<skill>), "
            "gripper(open|close), move(up), reach_pose(block|slot), approach(block|slot)"
        )

    def condition(self, name: str) -> bool:
        """``block_grasped`` or ``block_in_slot``."""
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
        lifted = self.data.xpos[body][2] > TABLE_TOP + height / 2.0 + 0.02
        return bool(lifted and self.env.touching_gripper(self.block))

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
        self.controller.set_reference(*tcp_pose(self))

    def plan(self, goal: np.ndarray) -> Any:
        """Plan from the current joints to ``goal`` in the current scene (holding the block if
        it is grasped)."""
        self.checker.sync(self.data)
        if self.block_grasped():
            self.checker.hold(self.block, block_pose_in_tcp(self.scene, self.data, self.block))
        else:
            self.checker.release()
        return self.planner.plan(self.data.qpos[self.scene.arm_qpos].copy(), goal)

    def _demonstrated_offsets(self) -> dict[str, Pose]:
        """Each fine skill's demonstrated goal in the frame of its target's grasp, both of the
        reference block at the default layout (see the module documentation)."""
        config = self.scene.config
        spec = self._reference
        targets = {
            "block": (
                np.array([*config.feeder_position, TABLE_TOP + spec.height / 2.0]),
                yaw_quat(config.feeder_yaw),
            ),
            "slot": slot_pose(spec, config.assembly_position, config.assembly_yaw),
        }
        grasp_inverse = pose_inverse(grasp_pose(spec))
        offsets = {}
        for name, skill in self.library.fine.items():
            goal = (skill.dmp.goal_position, skill.dmp.goal_quaternion)
            in_target = pose_multiply(pose_inverse(targets[skill.target]), goal)
            offsets[name] = pose_multiply(grasp_inverse, in_target)
        return offsets

    def _fine_pose(self, skill: FineSkill) -> Pose:
        """The TCP goal pose of ``skill`` for the current block at its perceived target, before
        the goal correction and the in-hand correction."""
        config = self.scene.config
        yaw = config.feeder_yaw if skill.target == "block" else config.assembly_yaw
        target = (self.env.perceive(skill.target).position, yaw_quat(yaw))
        grasp = grasp_tcp_in_block(self.scene, self.block)
        return pose_multiply(pose_multiply(target, grasp), self._skill_offsets[skill.name])

    def fine_goal(self, skill: FineSkill) -> np.ndarray:
        """The goal position (m) of ``skill`` now: the demonstrated goal carried over to the
        current block at its perceived target (see the module documentation), plus the goal
        correction.

        For a skill toward the slot with the block in the hand, the goal also corrects for where
        the block sits in the hand now versus where it sits in a nominal grasp: both are
        positions, so a position-only perception of the held block suffices.
        """
        goal, goal_quat = self._fine_pose(skill)
        goal = goal + self.goal_correction[:3]
        if skill.target == "slot" and self.block_grasped():
            tcp_position, tcp_quat = tcp_pose(self)
            held = self.env.perceive("block").position
            in_hand = quat.rotate(quat.conjugate(tcp_quat), held - tcp_position)
            nominal, _ = nominal_block_pose_in_tcp(self.scene, self.block)
            goal = goal + quat.rotate(goal_quat, nominal - in_hand)
            goal[2] += self._release_lift(goal[2])
        return goal

    def _release_lift(self, tcp_height: float) -> float:
        """How much (m) higher than ``tcp_height`` the hand must let go of the block so that
        its fingertips stay :data:`FINGERTIP_CLEARANCE` above the blocks already placed.

        The fingers that squeeze a block reach below its top, and a neighbour placed before is
        as tall as the block: lowering the block fully would drive a finger onto it. The hand
        then releases the block above its slot and the block drops the rest of the way, guided
        by the slot's walls.
        """
        tops = [
            self.data.xpos[self.scene.block_bodies[j]][2]
            + self.scene.patch.blocks[self.scene.patch.targets[j]].height / 2.0
            for j in range(self.block)
        ]
        if not tops:
            return 0.0
        return max(0.0, max(tops) + FINGERTIP_CLEARANCE - (tcp_height - FINGERTIP_DEPTH))

    def fine_orientation(self, skill: FineSkill) -> np.ndarray:
        """The goal orientation (w, x, y, z) of ``skill``: the demonstrated one carried over to
        the current block, turned by the correction's dyaw about the world z axis."""
        turn = quat.about_z(float(self.goal_correction[3]))
        return quat.multiply(turn, self._fine_pose(skill)[1])

    def block_configuration(self, name: str) -> tuple[np.ndarray | None, str]:
        """The joint goal (rad) of ``reach(name)`` for the current block, or None and why not.

        A configuration of ``reference_block.configurations`` is turned about the tool axis
        (joint 7) by the current block's grasp yaw minus the reference block's, choosing among
        the turns that differ by whole revolutions the smallest one within joint 7's limits.
        """
        store = self.library.store
        if name not in store:
            return None, f"configuration {name!r} is not stored; stored: {', '.join(store.names())}"
        q = store.get(name)
        if name not in self.library.reference.configurations:
            return q, ""
        spec = self.scene.patch.blocks[self.scene.patch.targets[self.block]]
        turn = math.remainder(spec.grasp_yaw - self._reference.grasp_yaw, 2.0 * math.pi)
        if abs(turn) < 1e-9:
            return q, ""
        robot = self.scene.robot
        jacobian = pin.computeFrameJacobian(
            robot.model, robot.model.createData(), q, robot.tcp_frame, pin.LOCAL_WORLD_ALIGNED
        )
        yaw_rate = float(jacobian[5, 6])
        if abs(yaw_rate) < 0.99 or np.linalg.norm(jacobian[:3, 6]) > 1e-3:
            return None, f"configuration {name!r} does not hold the tool axis vertical"
        lower, upper = robot.limits.lower[6], robot.limits.upper[6]
        steps = [(turn + 2.0 * math.pi * n) / yaw_rate for n in (-1, 0, 1)]
        inside = [step for step in steps if lower <= q[6] + step <= upper]
        if not inside:
            return None, (
                f"turning {name!r} by {math.degrees(turn):.0f} deg to block {self.block}'s grasp "
                f"takes joint 7 out of its limits"
            )
        q[6] += min(inside, key=abs)
        return q, ""

    def _above(self) -> tuple[np.ndarray, None]:
        position, _ = tcp_pose(self)
        return position + np.array([0.0, 0.0, APPROACH_HEIGHT]), None

    def _target_pose(self, target: str) -> tuple[np.ndarray, np.ndarray | None]:
        """The TCP pose that grasps the perceived block or puts the held block on its perceived
        slot (``PLACE_CLEARANCE`` above it), for the planning-only strategy.

        With exact perception it is a full pose. With position-only perception the orientation is
        unknown (None): the block's grasp point is taken at its perceived position, and the held
        block is assumed to keep its current offset from the TCP in world axes.
        """
        seen = self.env.perceive(target)
        if target == "block":
            grasp_position, grasp_quat = grasp_tcp_in_block(self.scene, self.block)
            if seen.has_orientation:
                return seen.position + quat.rotate(seen.quat, grasp_position), quat.multiply(
                    seen.quat, grasp_quat
                )
            return seen.position + np.array([0.0, 0.0, grasp_position[2]]), None
        tcp_position, tcp_quat = tcp_pose(self)
        held = self.env.perceive("block")
        lift = np.array([0.0, 0.0, PLACE_CLEARANCE])
        if seen.has_orientation and held.has_orientation:
            block_in_tcp = quat.multiply(quat.conjugate(tcp_quat), held.quat)
            goal_quat = quat.multiply(seen.quat, quat.conjugate(block_in_tcp))
            in_hand = quat.rotate(quat.conjugate(tcp_quat), tcp_position - held.position)
            return seen.position + quat.rotate(goal_quat, in_hand) + lift, goal_quat
        return seen.position + (tcp_position - held.position) + lift, None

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
