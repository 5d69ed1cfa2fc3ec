"""The table plane in a depth image, and what it corrects of the camera's nominal pose.

The points of the sensor's depth image near the table plane that the nominal pose predicts
are fitted with a plane by least squares (the smallest singular vector of the centred points),
twice: the second fit keeps the points within three robust standard deviations (1.4826 MAD) of
the first, so the fixed cells, blocks and the arm drop out. The fitted plane gives the camera's
true height and tilt over the table: the corrected pose turns the nominal one by the smallest
rotation that makes the plane's normal the world z axis and sets its height, leaving the
unobservable x, y and yaw of the mount nominal.

Frames and units: OpenCV camera frame (x right, y down, z forward) and world frame; metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hybrid_env.perception.camera.model import CameraModel
from hybrid_env.perception.errors import ObjectNotSeenError
from hybrid_env.scene.layout import TABLE_TOP
from skills import spatial
from skills.spatial import Pose

FIT_STRIDE = 8
"""The plane is fitted to every this-many-th pixel along rows and columns."""
PLANE_WINDOW = 0.03
"""Points within this distance (m) of the nominal table plane enter the first fit."""
INLIER_SIGMAS = 3.0
"""The second fit keeps the points within this many robust standard deviations."""
MIN_PLANE_POINTS = 300
"""Fewest points (after subsampling) of a plane fit."""


@dataclass(frozen=True)
class TablePlane:
    """The table plane seen by a camera: ``normal · p + offset = height`` of a point p (m,
    OpenCV camera frame) at ``height`` above the table.

    Attributes:
        normal: (3,) unit normal, pointing from the table to the camera (camera frame).
        offset: the camera's height (m) above the table.
        pose: the corrected pose of the OpenCV camera frame in the world: position (m), quat.
        rms: RMS distance (m) of the inliers to the plane.
        rotation: (3, 3) rotation matrix of ``pose`` (camera to world).
    """

    normal: np.ndarray
    offset: float
    pose: Pose
    rms: float
    rotation: np.ndarray

    def heights(self, depth: np.ndarray, rays: np.ndarray) -> np.ndarray:
        """Height (m) above the table of each pixel of ``depth`` (m, 0 invalid: NaN) with the
        rays ``rays`` (..., 2) (x/z, y/z) of the same pixels."""
        normal = self.normal.astype(np.float32)
        slope = rays[..., 0] * normal[0] + rays[..., 1] * normal[1] + normal[2]
        heights = depth * slope + np.float32(self.offset)
        heights[depth <= 0.0] = np.nan
        return heights

    def to_world(self, rays: np.ndarray, height: np.ndarray | float) -> np.ndarray:
        """World points (..., 3) (m) where the pixel rays (..., 2) meet the plane ``height``
        (m) above the table."""
        ray = np.concatenate([rays, np.ones((*rays.shape[:-1], 1))], axis=-1)
        local = ray * ((height - self.offset) / (ray @ self.normal))[..., None]
        return self.pose[0] + local @ self.rotation.T


def fit_table_plane(depth: np.ndarray, camera: CameraModel) -> TablePlane:
    """The table plane in the sensor's ``depth`` image (m, 0 invalid) of ``camera``.

    Raises:
        ObjectNotSeenError: fewer than :data:`MIN_PLANE_POINTS` points near the table plane.
    """
    position, quat = camera.nominal_pose()
    rays = camera.rays[::FIT_STRIDE, ::FIT_STRIDE].reshape(-1, 2)
    z = depth[::FIT_STRIDE, ::FIT_STRIDE].reshape(-1).astype(float)
    points = np.column_stack([rays * z[:, None], z])[z > 0.0]
    world_z = position[2] + points @ camera.nominal_rotation[2]
    points = points[np.abs(world_z - TABLE_TOP) < PLANE_WINDOW]
    for _ in range(2):
        if len(points) < MIN_PLANE_POINTS:
            raise ObjectNotSeenError(
                f"the table: {len(points)} depth points near its plane, fewer than "
                f"{MIN_PLANE_POINTS} (the camera does not see the table)"
            )
        centre = points.mean(axis=0)
        normal = np.linalg.svd(points - centre, full_matrices=False)[2][2]
        normal = -normal if normal @ centre > 0.0 else normal
        residual = (points - centre) @ normal
        spread = 1.4826 * float(np.median(np.abs(residual - np.median(residual))))
        inliers = points[np.abs(residual) < INLIER_SIGMAS * max(spread, 1e-4)]
        points, last = inliers, (normal, float(-(centre @ normal)), residual)
    normal, offset, residual = last
    up_seen = spatial.rotate(quat, normal)
    axis = np.cross(up_seen, [0.0, 0.0, 1.0])
    angle = np.arctan2(np.linalg.norm(axis), up_seen[2])
    turn = spatial.from_rotation_vector(axis / max(np.linalg.norm(axis), 1e-12) * angle)
    corrected = spatial.normalise(spatial.multiply(turn, quat))
    pose = (np.array([position[0], position[1], TABLE_TOP + offset]), corrected)
    rms = float(np.sqrt(np.mean(residual**2)))
    return TablePlane(normal, offset, pose, rms, spatial.to_matrix(corrected))
