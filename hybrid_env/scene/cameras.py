"""The work cell's depth camera: where it is mounted and the optics of its depth stream.

The camera is an Intel RealSense D435 (datasheet, revision 2023: depth field of view
87° × 58° (H × V, ±3°), depth resolution up to 1280 × 720, 848 × 480 the resolution Intel
recommends for the best depth quality). It is mounted on a fixed stand
:data:`OVERHEAD_HEIGHT` above the table over the robot base, looking straight down, its image
x axis along the world y axis, so that one image holds the feeder and the assembly site.

The model's ``overhead`` camera is this nominal mount; a sensor mounted with an error moves it
(:mod:`hybrid_env.perception.camera.sensor`), while the estimator only knows the nominal pose.

Frames and units: world frame, z up, metres, radians; quaternions (w, x, y, z). A MuJoCo camera
looks along its -z axis with its y axis up in the image.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from hybrid_env.scene.layout import TABLE_TOP
from skills import spatial

OVERHEAD_CAMERA = "overhead"
"""Name of the fixed depth camera over the table."""
DEPTH_WIDTH, DEPTH_HEIGHT = 848, 480
"""Resolution (pixels) of the depth stream (the D435's recommended depth mode)."""
DEPTH_HFOV = math.radians(87.0)
"""Horizontal field of view (rad) of the D435's depth stream."""
OVERHEAD_HEIGHT = 1.0
"""Height (m) of the overhead camera's optical centre above the table top."""
OVERHEAD_XY = (0.0, 0.0)
"""(x, y) (m, world) of the overhead camera: over the robot base, between feeder and site."""


def depth_fovy(width: int = DEPTH_WIDTH, height: int = DEPTH_HEIGHT) -> float:
    """Vertical field of view (degrees, MuJoCo's ``fovy``) of square pixels spanning
    :data:`DEPTH_HFOV` across ``width`` pixels in an image ``height`` pixels high."""
    return math.degrees(2.0 * math.atan(math.tan(DEPTH_HFOV / 2.0) * height / width))


def overhead_pose(height: float = OVERHEAD_HEIGHT) -> tuple[np.ndarray, np.ndarray]:
    """Nominal pose of the overhead camera ``height`` (m) above the table: position (m, world)
    and quaternion (w, x, y, z) of the MuJoCo camera frame (looking down, image x along world
    y, image up along world -x)."""
    position = np.array([*OVERHEAD_XY, TABLE_TOP + height])
    # camera axes in the world: x = world y, y = world -x, z (backwards) = world z
    axes = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    return position, spatial.from_matrix(axes)


def add_cameras(world: mujoco.MjsBody) -> None:
    """Add the overhead depth camera at its nominal mount to the work cell's world body."""
    position, quat = overhead_pose()
    world.add_camera(name=OVERHEAD_CAMERA, pos=position, quat=quat, fovy=depth_fovy())
