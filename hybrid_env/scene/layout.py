"""Where things stand on the work cell's table, and the poses of blocks lying on it.

The table top is the plane ``z = TABLE_TOP``; the robot base stands at ``(0, 0, TABLE_TOP)``
with the world's orientation. Feeder and assembly-site positions are (x, y) on the table.

Frames and units: world frame, z up, metres, radians; quaternions (w, x, y, z).
"""

from __future__ import annotations

import math

import numpy as np

from hybrid_env.blocks import Block
from hybrid_env.errors import SceneSpecError

TABLE_TOP = 0.75
"""Height (m) of the table top above the floor."""
TABLE_X = (-0.7, 0.8)
TABLE_Y = (-1.0, 1.0)
"""Extent (m, world) of the table top along x and y."""
TABLE_EDGE_MARGIN = 0.1
"""Closest (m) a feeder or assembly-site centre may come to the table's edge."""
MIN_BASE_DISTANCE = 0.3
"""Closest (m) a feeder or assembly-site centre may come to the robot base axis."""
QUEUE_SPACING = 0.14
"""Distance (m) along -x between the feeder and each block waiting behind it."""


def yaw_quat(yaw: float) -> np.ndarray:
    """Quaternion (w, x, y, z) of a rotation by ``yaw`` (rad) about the world z axis."""
    return np.array([math.cos(yaw / 2.0), 0.0, 0.0, math.sin(yaw / 2.0)])


def slot_pose(
    block: Block, assembly_xy: np.ndarray | tuple[float, float], assembly_yaw: float
) -> tuple[np.ndarray, np.ndarray]:
    """World pose of ``block`` in its slot of a patch centred at ``assembly_xy`` (m) with yaw
    ``assembly_yaw`` (rad): position (m) of the block centre, quaternion (w, x, y, z)."""
    c, s = math.cos(assembly_yaw), math.sin(assembly_yaw)
    x, y = (float(value) for value in assembly_xy)
    cx, cy = block.centre.tolist()
    position = np.array(
        [x + (c * cx - s * cy), y + (s * cx + c * cy), TABLE_TOP + block.height / 2.0]
    )
    return position, yaw_quat(assembly_yaw)


def check_yaw(name: str, value: float) -> float:
    """``value`` as a float if it is a finite angle (rad).

    Raises:
        SceneSpecError: not a finite real number.
    """
    try:
        yaw = float(value)
    except (TypeError, ValueError) as error:
        raise SceneSpecError(f"{name} must be a finite angle in radians, got {value!r}") from error
    if not math.isfinite(yaw):
        raise SceneSpecError(f"{name} must be a finite angle in radians, got {value!r}")
    return yaw


def check_on_table(name: str, value: tuple[float, float] | np.ndarray) -> np.ndarray:
    """``value`` as a (2,) array if it is a finite (x, y) at least :data:`TABLE_EDGE_MARGIN`
    inside the table edge and at least :data:`MIN_BASE_DISTANCE` from the robot base.

    Raises:
        SceneSpecError: not two finite numbers, off the table, or too close to the base.
    """
    xy = np.asarray(value, dtype=float)
    if xy.shape != (2,) or not np.all(np.isfinite(xy)):
        raise SceneSpecError(f"{name} must be two finite numbers (x, y) in metres, got {value!r}")
    if not (TABLE_X[0] + TABLE_EDGE_MARGIN <= xy[0] <= TABLE_X[1] - TABLE_EDGE_MARGIN) or not (
        TABLE_Y[0] + TABLE_EDGE_MARGIN <= xy[1] <= TABLE_Y[1] - TABLE_EDGE_MARGIN
    ):
        raise SceneSpecError(
            f"{name} {tuple(xy)} is off the table: x must be in "
            f"[{TABLE_X[0] + TABLE_EDGE_MARGIN}, {TABLE_X[1] - TABLE_EDGE_MARGIN}] m and y in "
            f"[{TABLE_Y[0] + TABLE_EDGE_MARGIN}, {TABLE_Y[1] - TABLE_EDGE_MARGIN}] m"
        )
    if float(np.hypot(*xy)) < MIN_BASE_DISTANCE:
        raise SceneSpecError(
            f"{name} {tuple(xy)} is {np.hypot(*xy):.3f} m from the robot base; it must be at "
            f"least {MIN_BASE_DISTANCE} m away"
        )
    return xy
