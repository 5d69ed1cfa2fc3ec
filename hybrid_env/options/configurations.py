"""Stored configurations turned to each block's grasp: the joint goals of ``reach(<name>)``.

The configurations of the library's ``reference_block.configurations`` hold the TCP above the
reference block's grasp, gripper pointing down. For another block, ``reach(<one of them>)``
goes to the configuration with joint 7 turned by the difference of the two blocks' grasp yaws,
so the hand arrives above the new block turned to its grasp (within joint 7's limits, else the
reach fails with the reason).

Units: radians.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from hybrid_env.options.library import OptionLibrary
from hybrid_env.scene import Scene

NO_TURN = 1e-9
"""A turn (rad) of a block configuration below which it is left as stored."""
TOOL_AXIS_RATE = 0.99
"""Least yaw rate of the TCP about the world z axis per unit rate of joint 7 (rad/rad) of a
configuration that holds the tool axis vertical."""
TOOL_AXIS_OFFSET = 1e-3
"""Largest linear TCP rate (m/rad) per unit rate of joint 7 of a configuration that holds the
TCP on joint 7's axis."""


def block_configuration(
    library: OptionLibrary, reference_yaw: float, scene: Scene, block: int, name: str
) -> tuple[np.ndarray | None, str]:
    """The joint goal (rad) of ``reach(name)`` for ``block``, or None and why not.

    A configuration of ``reference_block.configurations`` is turned about the tool axis
    (joint 7) by the block's grasp yaw minus the reference block's, choosing among the turns
    that differ by whole revolutions the smallest one within joint 7's limits; the other stored
    configurations are returned as stored.

    Args:
        library: the option library (stored configurations, reference block).
        reference_yaw: the reference block's grasp yaw (rad).
        scene: the work cell (its robot and patch).
        block: the index of the block to reach.
        name: the configuration's name.

    Returns:
        The joint goal and an empty string, or None and the reason.
    """
    store = library.store
    if name not in store:
        return None, f"configuration {name!r} is not stored; stored: {', '.join(store.names())}"
    q = store.get(name)
    if name not in library.reference.configurations:
        return q, ""
    spec = scene.patch.blocks[scene.patch.targets[block]]
    turn = math.remainder(spec.grasp_yaw - reference_yaw, 2.0 * math.pi)
    if abs(turn) < NO_TURN:
        return q, ""
    robot = scene.robot
    jacobian = pin.computeFrameJacobian(
        robot.model, robot.model.createData(), q, robot.tcp_frame, pin.LOCAL_WORLD_ALIGNED
    )
    yaw_rate = float(jacobian[5, 6])
    if abs(yaw_rate) < TOOL_AXIS_RATE or np.linalg.norm(jacobian[:3, 6]) > TOOL_AXIS_OFFSET:
        return None, f"configuration {name!r} does not hold the tool axis vertical"
    lower, upper = robot.limits.lower[6], robot.limits.upper[6]
    steps = [(turn + 2.0 * math.pi * n) / yaw_rate for n in (-1, 0, 1)]
    inside = [step for step in steps if lower <= q[6] + step <= upper]
    if not inside:
        return None, (
            f"turning {name!r} by {math.degrees(turn):.0f} deg to block {block}'s grasp "
            f"takes joint 7 out of its limits"
        )
    q[6] += min(inside, key=abs)
    return q, ""
