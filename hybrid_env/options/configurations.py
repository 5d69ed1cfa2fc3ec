"""Stored configurations turned to each block's grasp: the joint goals of ``reach(<name>)``.

The configurations of the library's ``reference_block.configurations`` hold the TCP above the
reference block's grasp, gripper pointing down, in the layout of the demonstrations. For
another block, or a feeder or an assembly site turned from that layout, ``reach(<one of
them>)`` goes to the configuration with joint 7 turned by the difference of the two blocks'
grasp yaws plus the turn of the configuration's target (the feeder for a configuration above
it, the site for one above the site: whichever the TCP is nearer), so the hand arrives above the
block turned to its grasp. Joint 7 turns ±175°, so some turns end near a limit, where the fine
skills that start there (the place turned the wrist 0.13 rad past its reach's goal on patch seed 15)
run the arm into the safety controller's axis range monitoring. A turn is therefore taken first
where joint 7 stays :data:`JOINT7_MARGIN` inside its limits: directly, or with the wrist flipped —
the iiwa's last three axes meet in one point, so ``(q5 ± π, −q6, q7 ± π)`` holds the flange in the
same pose — where joint 5 stays within its limits less :data:`JOINT5_MARGIN`; only where neither
fits, the direct turn nearest the middle of joint 7's range within its limits; else the reach fails
with the reason.

Units: radians.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from hybrid_env.options.goals import DEMONSTRATION_LAYOUT
from hybrid_env.options.library import OptionLibrary
from hybrid_env.scene import Scene, SceneConfig

NO_TURN = 1e-9
"""A turn (rad) of a block configuration below which it is left as stored."""
TOOL_AXIS_RATE = 0.99
"""Least yaw rate of the TCP about the world z axis per unit rate of joint 7 (rad/rad) of a
configuration that holds the tool axis vertical."""
TOOL_AXIS_OFFSET = 1e-3
"""Largest linear TCP rate (m/rad) per unit rate of joint 7 of a configuration that holds the
TCP on joint 7's axis."""
JOINT7_MARGIN = 0.25
"""Distance (rad) from joint 7's limits within which a turned configuration is taken only when
no other fits: the place turned the wrist by 0.13 rad past its reach's goal on patch seed 15."""
JOINT5_MARGIN = 0.05
"""Distance (rad) from joint 5's limits that a configuration with the wrist flipped keeps."""


def configuration_target(
    scene: Scene, q: np.ndarray, layout: SceneConfig = DEMONSTRATION_LAYOUT
) -> str:
    """``"block"`` if the TCP at ``q`` (rad) is nearer (in x, y) to the feeder than to the
    assembly site of ``layout`` (the demonstrations' layout), else ``"slot"``."""
    robot = scene.robot
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    xy = data.oMf[robot.tcp_frame].translation[:2]
    to_feeder = float(np.linalg.norm(xy - np.asarray(layout.feeder_position)))
    to_site = float(np.linalg.norm(xy - np.asarray(layout.assembly_position)))
    return "block" if to_feeder <= to_site else "slot"


def _turned(
    library: OptionLibrary,
    scene: Scene,
    name: str,
    turn: float,
    block: int,
    margin: float,
) -> tuple[np.ndarray | None, str]:
    """Stored configuration ``name`` turned about the tool axis by ``turn`` (rad, wrapped to
    (-π, π]) with joint 7 at least ``margin`` (rad) inside its limits: directly (the smallest of
    the turns that differ by whole revolutions), else with the wrist flipped (module
    documentation); with ``margin`` 0 the direct turn nearest the middle of joint 7's range.
    None and why not where none fits."""
    q = library.store.get(name)
    if abs(turn) < NO_TURN:
        return q, ""
    robot = scene.robot
    jacobian = pin.computeFrameJacobian(
        robot.model, robot.model.createData(), q, robot.tcp_frame, pin.LOCAL_WORLD_ALIGNED
    )
    yaw_rate = float(jacobian[5, 6])
    if abs(yaw_rate) < TOOL_AXIS_RATE or np.linalg.norm(jacobian[:3, 6]) > TOOL_AXIS_OFFSET:
        return None, f"configuration {name!r} does not hold the tool axis vertical"
    lower, upper = robot.limits.lower, robot.limits.upper
    steps = sorted(((turn + 2.0 * math.pi * n) / yaw_rate for n in (-1, 0, 1)), key=abs)
    direct = [step for step in steps if lower[6] + margin <= q[6] + step <= upper[6] - margin]
    if direct:
        q[6] += direct[0] if margin > 0.0 else min(direct, key=lambda step: abs(q[6] + step))
        return q, ""
    if margin > 0.0:
        for sign in (1.0, -1.0):
            flipped = q.copy()
            flipped[4] += sign * math.pi
            flipped[5] = -q[5]
            if not lower[4] + JOINT5_MARGIN <= flipped[4] <= upper[4] - JOINT5_MARGIN:
                continue
            for step in steps:
                for half in (math.pi, -math.pi):
                    if lower[6] + margin <= q[6] + step + half <= upper[6] - margin:
                        flipped[6] = q[6] + step + half
                        return flipped, ""
    return None, (
        f"turning {name!r} by {math.degrees(turn):.0f} deg to block {block}'s grasp "
        f"takes joint 7 {f'within {margin} rad of' if margin > 0.0 else 'out of'} its limits"
    )


def _turn(
    library: OptionLibrary,
    reference_yaw: float,
    scene: Scene,
    name: str,
    grasp_yaw: float,
    target_turn: Callable[[str], float] | None,
) -> float:
    """The turn (rad, in (-π, π]) of reference configuration ``name`` for a block grasped at
    ``grasp_yaw``: the grasp yaw minus the reference block's plus the turn of its target."""
    q = library.store.get(name)
    layout_turn = 0.0 if target_turn is None else target_turn(configuration_target(scene, q))
    return math.remainder(grasp_yaw - reference_yaw + layout_turn, 2.0 * math.pi)


def block_configuration(
    library: OptionLibrary,
    reference_yaw: float,
    scene: Scene,
    block: int,
    name: str,
    target_turn: Callable[[str], float] | None = None,
) -> tuple[np.ndarray | None, str]:
    """The joint goal (rad) of ``reach(name)`` for ``block``, or None and why not.

    A configuration of ``reference_block.configurations`` is turned about the tool axis
    (joint 7) by the grasp yaw the block is taken with (its current grasp, see
    :func:`choose_grasp`) minus the reference block's plus the turn of its target
    (:func:`configuration_target`): the smallest of the turns that differ by whole revolutions
    that keeps joint 7 :data:`JOINT7_MARGIN` inside its limits, else that turn with the wrist
    flipped, else the one nearest the middle of joint 7's range (module documentation); the
    other stored configurations are returned as stored.

    Args:
        library: the option library (stored configurations, reference block).
        reference_yaw: the reference block's grasp yaw (rad).
        scene: the work cell (its robot and patch).
        block: the index of the block to reach.
        name: the configuration's name.
        target_turn: how far (rad, about world z) a target (``"block"`` or ``"slot"``) is
            turned from the demonstrations' layout, as far as the strategy knows; None: not
            turned.

    Returns:
        The joint goal and an empty string, or None and the reason.
    """
    store = library.store
    if name not in store:
        return None, f"configuration {name!r} is not stored; stored: {', '.join(store.names())}"
    if name not in library.reference.configurations:
        return store.get(name), ""
    spec = scene.patch.blocks[scene.patch.targets[block]]
    turn = _turn(library, reference_yaw, scene, name, spec.grasp_yaw, target_turn)
    q, reason = _turned(library, scene, name, turn, block, JOINT7_MARGIN)
    return (q, reason) if q is not None else _turned(library, scene, name, turn, block, 0.0)


def choose_grasp(
    library: OptionLibrary,
    reference_yaw: float,
    scene: Scene,
    block: int,
    target_turn: Callable[[str], float] | None = None,
) -> tuple[int | None, str]:
    """The first of ``block``'s grasps (designed first, then its alternatives,
    :attr:`hybrid_env.blocks.Block.grasps`) for which every configuration of
    ``reference_block.configurations`` turns with joint 7 :data:`JOINT7_MARGIN` inside its
    limits (directly or with the wrist flipped, see :func:`block_configuration`), else the first
    for which they turn within its limits, or None and why none does.

    Args:
        library, reference_yaw, scene, block, target_turn: as for :func:`block_configuration`.

    Returns:
        The grasp's index and an empty string, or None and the reasons, grasp by grasp.
    """
    spec = scene.designed_patch.blocks[scene.designed_patch.targets[block]]
    reasons: list[str] = []
    for margin in (JOINT7_MARGIN, 0.0):
        reasons = []
        for index, grasp in enumerate(spec.grasps):
            failures = []
            for name in library.reference.configurations:
                turn = _turn(library, reference_yaw, scene, name, grasp.yaw, target_turn)
                q, reason = _turned(library, scene, name, turn, block, margin)
                if q is None:
                    failures.append(reason)
            if not failures:
                return index, ""
            reasons.append(f"grasp {index}: {'; '.join(failures)}")
    return None, (
        f"none of block {block}'s {len(spec.grasps)} grasps is reachable: {' | '.join(reasons)}"
    )
