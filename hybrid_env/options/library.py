"""The option library of a robot and its file format.

A library (``configs/options/<robot>.yaml``) holds what the options of one robot need: its
stored configurations, its fine skills (DMPs and the demonstrations' gripper events), the
planner settings, the tick length and the reference block::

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
    contact: {search_radius: 0.03}    # optional: contact sensing, search and retreat settings

The ``contact`` section is :class:`~hybrid_env.options.contact.ContactSettings` (documented in
:mod:`hybrid_env.options.contact`).

The file's schema is :class:`LibraryFile`. The configurations and the demonstrations were made
with one block, the library's ``reference_block`` (a block of a patch seed, at the default layout);
:mod:`hybrid_env.options.goals` and :mod:`hybrid_env.options.configurations` carry them over to
other blocks.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Literal, get_args

import numpy as np
import yaml
from pydantic import AfterValidator, Field, with_config
from typing_extensions import TypedDict

from hybrid_env.blocks import Block, make_patch
from hybrid_env.errors import HybridEnvError
from hybrid_env.options.conditions import GRIPPER_OPEN_ABOVE
from hybrid_env.options.contact import ContactSettings
from hybrid_env.resources import config_path
from hybrid_env.robot import (
    ARM_JOINTS,
    GRIPPER_CLOSED,
    GRIPPER_OPEN,
    ROBOT_NAMES,
    Robot,
    check_robot_name,
)
from skills.configurations import ConfigurationStore
from skills.demonstrations import Demonstration
from skills.dmp import CartesianDMP
from skills.errors import FileFormatError
from skills.planning import PlannerSettings
from skills.schema import STRICT, PathText, StrictModel, validate
from skills.schema_types import Accepts, listed

LIBRARY_KIND = "option_library"
"""The ``kind`` field of a library file."""
LIBRARY_VERSION = 1
"""The ``version`` field of a library file."""
Target = Literal["block", "slot"]
"""What a fine skill's goal may be relative to."""
TARGETS: tuple[str, ...] = get_args(Target)
"""The values of :data:`Target`."""
DEFAULT_TICK = 0.02
"""Simulated time (s) of one option step when the library names no ``tick``."""


RobotName = Annotated[
    str, AfterValidator(check_robot_name), Accepts(f"one of {listed(ROBOT_NAMES)}")
]
"""The name of a robot of :data:`hybrid_env.robot.ROBOT_NAMES` (another name raises
:class:`~hybrid_env.errors.UnknownRobotError`)."""


class FineEntry(StrictModel, frozen=True):
    """A fine skill of the file: its DMP file, what its goal is relative to, the demonstration
    whose gripper events it replays and whether it aligns first (see :class:`FineSkill`)."""

    dmp: PathText
    target: Target
    demonstration: PathText | None = None
    align: bool = False


@with_config(STRICT)
class PlannerEntry(TypedDict, total=False):
    """The planner settings a file may set, passed on to :class:`PlannerSettings` as given
    (its defaults otherwise); times in seconds, lengths in metres and radians."""

    planner: str
    time_limit: float
    planning_margin: float
    simplify_time: float
    edge_resolution: float
    interpolation_step: float
    dense_check_step: float


def _planner_settings(entry: PlannerEntry) -> PlannerEntry:
    """``entry``, once :class:`PlannerSettings` accepts it (its errors name what is wrong)."""
    PlannerSettings(**entry)
    return entry


class ReferenceBlockEntry(StrictModel, frozen=True):
    """The file's ``reference_block`` (see :class:`ReferenceBlock`); its configurations are
    checked against the library's store once that is read."""

    block_seed: int = Field(0, ge=0)
    block: int = Field(0, ge=0)
    configurations: list[str] = Field(default_factory=list)


class LibraryFile(StrictModel, frozen=True):
    """The schema of a library file (see the module documentation); paths are relative to the
    file, ``tick`` is in simulated seconds."""

    kind: Literal[LIBRARY_KIND]
    version: Literal[LIBRARY_VERSION]
    robot: RobotName
    configurations: PathText
    planner: Annotated[PlannerEntry, AfterValidator(_planner_settings)] = Field(
        default_factory=PlannerEntry
    )
    tick: float = Field(DEFAULT_TICK, gt=0, allow_inf_nan=False)
    reference_block: ReferenceBlockEntry = ReferenceBlockEntry()
    fine: dict[str, FineEntry]
    contact: ContactSettings = ContactSettings()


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
            :class:`~hybrid_env.options.fine.FineOption`).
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
            pointing down (turned for other blocks; see
            :func:`~hybrid_env.options.configurations.block_configuration`).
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
    """Configurations, fine skills, planner settings and the reference block of one robot.

    Attributes:
        robot: the robot's name (``iiwa7`` or ``iiwa14``).
        store: its stored joint configurations (rad).
        fine: its fine skills by name.
        planner: the settings of its joint-space planner.
        tick: simulated time (s) of one option step.
        reference: the block its configurations and demonstrations were made with.
        contact: how its fine skills feel and search, and how far ``retreat(up)`` rises
            (:mod:`hybrid_env.options.contact`).
    """

    robot: str
    store: ConfigurationStore
    fine: dict[str, FineSkill]
    planner: PlannerSettings
    tick: float
    reference: ReferenceBlock = ReferenceBlock()
    contact: ContactSettings = field(default_factory=ContactSettings)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> OptionLibrary:
        """Read a library file (see the module documentation).

        Raises:
            FileFormatError: unreadable, or a wrong kind, version or field.
            UnknownRobotError: a robot that is none of :data:`~hybrid_env.robot.ROBOT_NAMES`.
            PlanningError: planner settings that :class:`PlannerSettings` refuses.
        """
        path = Path(path)
        try:
            spec = yaml.safe_load(path.read_text(encoding="utf-8"))
        except (OSError, yaml.YAMLError) as exc:
            raise FileFormatError(f"{path}: cannot read the option library ({exc})") from exc
        spec = validate(LibraryFile, spec, path, FileFormatError)
        limits = Robot(spec.robot).limits
        base = path.parent
        store = ConfigurationStore(
            base / spec.configurations, spec.robot, ARM_JOINTS, limits.lower, limits.upper
        )
        fine: dict[str, FineSkill] = {}
        for name, entry in spec.fine.items():
            dmp = CartesianDMP.load(base / entry.dmp)
            events: tuple[tuple[float, float], ...] = ()
            if entry.demonstration is not None:
                events = gripper_events(Demonstration.load(base / entry.demonstration))
            fine[name] = FineSkill(name, dmp, entry.target, events, entry.align)
        planner = PlannerSettings(**spec.planner)
        reference = _reference_block(spec.reference_block, path, store)
        return cls(spec.robot, store, fine, planner, spec.tick, reference, spec.contact)


def _reference_block(
    entry: ReferenceBlockEntry, path: Path, store: ConfigurationStore
) -> ReferenceBlock:
    """The ``reference_block`` entry of a library file, checked against its store and patch."""
    for name in entry.configurations:
        if name not in store:
            raise FileFormatError(
                f"{path}: reference_block configuration {name!r} is not stored; "
                f"stored: {', '.join(store.names())}"
            )
    try:
        reference = ReferenceBlock(entry.block_seed, entry.block, tuple(entry.configurations))
        reference.spec  # noqa: B018  (checks that the patch has the block)
    except HybridEnvError as exc:
        raise FileFormatError(f"{path}: field 'reference_block': {exc}") from exc
    return reference


def gripper_events(demo: Demonstration) -> tuple[tuple[float, float], ...]:
    """Times (s from the demonstration's start) where its gripper state changes, and the new
    actuator command (1 open, 0 closed); the demonstration's gripper is 1 when open."""
    if demo.gripper is None:
        return ()
    state = np.asarray(demo.gripper) > GRIPPER_OPEN_ABOVE
    changes = np.flatnonzero(state[1:] != state[:-1]) + 1
    start = float(demo.t[0])
    return tuple(
        (float(demo.t[i]) - start, GRIPPER_OPEN if state[i] else GRIPPER_CLOSED) for i in changes
    )


def default_library_path(robot: str) -> Path:
    """``configs/options/<robot>.yaml`` of the package data (:mod:`hybrid_env.resources`)."""
    return config_path("options", f"{robot}.yaml")
