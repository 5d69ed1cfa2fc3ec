"""The scripted demonstrations of the published experiments, by a simulated operator.

The published experiments (thesis, Sec. III; Fig. 13 compares the last with the first):

- :func:`grasp_demonstration`: from the stored ``grasp`` configuration (TCP 10 cm above the
  feeder block's grasp) down to the grasp, the gripper open (opened before the recording starts);
  the operator closes it at the end.
- :func:`place_demonstration`: from the stored ``assembly`` configuration down to the placing
  pose, :data:`~hybrid_env.grasping.PLACE_CLEARANCE` above the slot (recorded without a block);
  the gripper opens at the end.
- :func:`assembly_demonstration`: the DMP-only strategy's single long demonstration from
  ``home`` over the feeder (gripper opens), down to the grasp (it closes on the block), up,
  around the robot to the assembly site and down to the placing pose (it opens), by an operator
  in an awkward position (:data:`~hybrid_env.teaching.human.AWKWARD`).

:func:`demonstrate` records one of them by name (:data:`KINDS`), seeded.

Frames and units: world frame; metres, radians, seconds; quaternions (w, x, y, z).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np
from numpy.typing import ArrayLike

from hybrid_env.fine import tcp_pose
from hybrid_env.grasping import APPROACH_HEIGHT
from hybrid_env.robot import GRIPPER_CLOSED, GRIPPER_OPEN
from hybrid_env.teaching.errors import TeachingSpecError, UnknownDemonstrationError
from hybrid_env.teaching.hand import SimulatedHand
from hybrid_env.teaching.hand_path import Waypoint, plan_hand_path
from hybrid_env.teaching.human import AWKWARD, AWKWARD_APPROACH, FOCUSED, HumanStyle
from hybrid_env.teaching.poses import carry_waypoints, grasp_pose, place_pose
from hybrid_env.teaching.recording import (
    DEFAULT_SAMPLE_RATE,
    TeachableArm,
    TeachingResult,
    start_at,
    teach,
)
from skills.spatial import FloatArray

KINDS: tuple[str, ...] = ("grasp", "place", "assembly")
"""The demonstrations of the published experiments."""

START_CONFIGURATIONS: Mapping[str, str] = {
    "grasp": "grasp",
    "place": "assembly",
    "assembly": "home",
}
"""The stored configuration each demonstration starts from."""

CARRY_HEIGHT = 0.15
"""Height (m) above the grasp and placing poses at which the whole-assembly operator carries
the block across."""

GRIPPER_DWELL = 0.8
"""Time (s) the operator holds still while the gripper opens or closes."""


def _above(pose: tuple[FloatArray, FloatArray], height: float) -> tuple[FloatArray, FloatArray]:
    return pose[0] + np.array([0.0, 0.0, height]), pose[1]


def _demonstrate(
    sim: TeachableArm,
    start: ArrayLike,
    waypoints: Callable[[], list[Waypoint]],
    style: HumanStyle,
    rng: np.random.Generator,
    hand: SimulatedHand | None,
    sample_rate: float,
    gripper: float = GRIPPER_CLOSED,
) -> TeachingResult:
    """Start at ``start`` with the gripper at ``gripper`` (given time to get there while the
    impedance controller holds the arm), then teach the path through ``waypoints()``."""
    start_at(sim, start)
    sim.data.ctrl[sim.scene.gripper_actuator] = gripper
    for _ in range(round(GRIPPER_DWELL / float(sim.model.opt.timestep))):
        sim.physics_step()
    position, attitude = tcp_pose(sim)
    path = plan_hand_path(
        position,
        attitude,
        waypoints(),
        style,
        rng,
        dt=float(sim.model.opt.timestep),
        gripper=gripper,
    )
    return teach(sim, path, hand, sample_rate=sample_rate)


def grasp_demonstration(
    sim: TeachableArm,
    configurations: Mapping[str, ArrayLike],
    rng: np.random.Generator,
    *,
    style: HumanStyle = FOCUSED,
    hand: SimulatedHand | None = None,
    sample_rate: float = DEFAULT_SAMPLE_RATE,
) -> TeachingResult:
    """The focused grasp demonstration: from the ``grasp`` configuration down to the grasp.

    With the gripper already open, the operator guides the TCP about 10 cm down to the grasp
    pose of the block lying in the feeder (:func:`grasp_pose`) and closes the gripper on it.

    Args:
        sim: the simulated work cell (a reset low-level env).
        configurations: stored joint configurations (rad) by name; needs ``grasp``.
        rng: the operator's randomness.
        style: how the operator moves.
        hand: the operator's grip.
        sample_rate: recording rate (Hz).
    """

    def waypoints() -> list[Waypoint]:
        return [Waypoint(*grasp_pose(sim), gripper=GRIPPER_CLOSED, dwell=GRIPPER_DWELL)]

    return _demonstrate(
        sim,
        configurations["grasp"],
        waypoints,
        style,
        rng,
        hand,
        sample_rate,
        gripper=GRIPPER_OPEN,
    )


def place_demonstration(
    sim: TeachableArm,
    configurations: Mapping[str, ArrayLike],
    rng: np.random.Generator,
    *,
    style: HumanStyle = FOCUSED,
    hand: SimulatedHand | None = None,
    sample_rate: float = DEFAULT_SAMPLE_RATE,
) -> TeachingResult:
    """The focused place demonstration: from the ``assembly`` configuration to the placing pose.

    The operator guides the TCP down to :func:`place_pose` (recorded without a block: only the
    TCP path matters) and opens the gripper there.

    Args:
        sim: the simulated work cell (a reset low-level env).
        configurations: stored joint configurations (rad) by name; needs ``assembly``.
        rng: the operator's randomness.
        style: how the operator moves.
        hand: the operator's grip.
        sample_rate: recording rate (Hz).
    """

    def waypoints() -> list[Waypoint]:
        return [Waypoint(*place_pose(sim), gripper=GRIPPER_OPEN, dwell=GRIPPER_DWELL)]

    return _demonstrate(sim, configurations["assembly"], waypoints, style, rng, hand, sample_rate)


def assembly_demonstration(
    sim: TeachableArm,
    configurations: Mapping[str, ArrayLike],
    rng: np.random.Generator,
    *,
    style: HumanStyle = AWKWARD,
    approach_style: HumanStyle = AWKWARD_APPROACH,
    hand: SimulatedHand | None = None,
    sample_rate: float = DEFAULT_SAMPLE_RATE,
) -> TeachingResult:
    """The whole assembly in one demonstration (for the DMP-only strategy).

    From ``home``: over the feeder (:data:`APPROACH_HEIGHT` above the grasp; the gripper
    opens), down to the grasp (it closes on the block), up to :data:`CARRY_HEIGHT`, around the
    robot (:func:`carry_waypoints`) to the same height over the slot and down to the placing
    pose (it opens). The two descents are made with ``approach_style``.

    Args:
        sim: the simulated work cell (a reset low-level env).
        configurations: stored joint configurations (rad) by name; needs ``home``.
        rng: the operator's randomness.
        style: how the operator moves.
        approach_style: how the operator moves down to the grasp and to the placing pose.
        hand: the operator's grip.
        sample_rate: recording rate (Hz).
    """

    def waypoints() -> list[Waypoint]:
        base = sim.scene.robot.base_position
        home = tcp_pose(sim)
        grasp = grasp_pose(sim)
        place = place_pose(sim)
        over_feeder = _above(grasp, APPROACH_HEIGHT)
        lifted = _above(grasp, CARRY_HEIGHT)
        over_slot = _above(place, CARRY_HEIGHT)
        return [
            *carry_waypoints(base, home, over_feeder),
            Waypoint(*over_feeder, gripper=GRIPPER_OPEN, dwell=GRIPPER_DWELL),
            Waypoint(*grasp, gripper=GRIPPER_CLOSED, dwell=GRIPPER_DWELL, style=approach_style),
            Waypoint(*lifted),
            *carry_waypoints(base, lifted, over_slot),
            Waypoint(*over_slot),
            Waypoint(*place, gripper=GRIPPER_OPEN, dwell=GRIPPER_DWELL, style=approach_style),
        ]

    return _demonstrate(sim, configurations["home"], waypoints, style, rng, hand, sample_rate)


DemonstrationFunction = Callable[..., TeachingResult]

DEMONSTRATIONS: Mapping[str, DemonstrationFunction] = {
    "grasp": grasp_demonstration,
    "place": place_demonstration,
    "assembly": assembly_demonstration,
}
"""The demonstration of each kind in :data:`KINDS`."""


def demonstrate(
    kind: str,
    sim: TeachableArm,
    configurations: Mapping[str, ArrayLike],
    seed: int,
    *,
    sample_rate: float = DEFAULT_SAMPLE_RATE,
) -> TeachingResult:
    """Record the demonstration ``kind`` with the operator's randomness seeded by ``seed``.

    Raises:
        UnknownDemonstrationError: ``kind`` is not one of :data:`KINDS`.
        TeachingSpecError: a configuration the demonstration starts from is missing.
    """
    if kind not in DEMONSTRATIONS:
        raise UnknownDemonstrationError(
            f"unknown demonstration {kind!r}; accepted: {', '.join(KINDS)}"
        )
    needed = START_CONFIGURATIONS[kind]
    if needed not in configurations:
        raise TeachingSpecError(f"demonstration {kind!r} needs the configuration {needed!r}")
    rng = np.random.default_rng(seed)
    return DEMONSTRATIONS[kind](sim, configurations, rng, sample_rate=sample_rate)
