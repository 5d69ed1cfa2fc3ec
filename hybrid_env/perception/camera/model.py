"""A depth camera's calibration: intrinsics, the nominal mounting pose and the mounting error.

:class:`CameraModel` is what a user of a real cell knows of the camera after calibration (its
intrinsics and nominal extrinsics), plus the error of the actual mount that the simulation
applies and the estimator never sees. The pinhole maths (rays, projection) follow OpenCV's
camera frame: x right, y down, z forward along the optical axis; pixel (0, 0) is the centre of
the top-left pixel.

Frames and units: world frame, metres, radians; quaternions (w, x, y, z). The MuJoCo camera
frame (x right, y up, looking along -z) is the OpenCV frame turned by π about x.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hybrid_env.perception.errors import PerceptionSpecError
from hybrid_env.scene.cameras import (
    DEPTH_HEIGHT,
    DEPTH_HFOV,
    DEPTH_WIDTH,
    OVERHEAD_CAMERA,
    OVERHEAD_HEIGHT,
    overhead_pose,
)
from skills import spatial
from skills.spatial import Pose

MUJOCO_TO_OPENCV = np.diag([1.0, -1.0, -1.0])
"""Rotation of the OpenCV camera frame in the MuJoCo camera frame."""


@dataclass(frozen=True)
class CameraModel:
    """A calibrated depth camera of the work cell.

    Args:
        name: the camera's name in the work cell's model.
        width, height: image size (pixels).
        hfov: horizontal field of view (rad); pixels are square.
        position: (3,) nominal position (m, world) of the optical centre.
        quat: (4,) nominal orientation (w, x, y, z) of the MuJoCo camera frame.
        mount_error: (6,) the actual mount relative to the nominal one: a translation (m,
            world) then a rotation vector (rad, camera frame). Only the simulation applies it.
    """

    name: str = OVERHEAD_CAMERA
    width: int = DEPTH_WIDTH
    height: int = DEPTH_HEIGHT
    hfov: float = DEPTH_HFOV
    position: tuple[float, float, float] = tuple(overhead_pose()[0])  # type: ignore[assignment]
    quat: tuple[float, float, float, float] = tuple(overhead_pose()[1])  # type: ignore[assignment]
    mount_error: tuple[float, ...] = (0.0,) * 6
    _rays: np.ndarray = field(init=False, repr=False, compare=False)
    _rotation: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not all(isinstance(n, int) and 16 <= n <= 4096 for n in (self.width, self.height)):
            raise PerceptionSpecError(
                f"camera width and height must be integers in [16, 4096] pixels, got "
                f"{self.width!r}, {self.height!r}"
            )
        if not 0.1 < self.hfov < math.radians(170.0):
            raise PerceptionSpecError(f"hfov must be in (0.1, 170°) rad, got {self.hfov!r}")
        for name, size in (("position", 3), ("quat", 4), ("mount_error", 6)):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (size,) or not np.all(np.isfinite(value)):
                raise PerceptionSpecError(
                    f"camera {name} must be {size} finite numbers, got {getattr(self, name)!r}"
                )
        u, v = np.meshgrid(np.arange(self.width), np.arange(self.height))
        rays = np.stack([(u - self.cx) / self.focal, (v - self.cy) / self.focal], axis=-1)
        object.__setattr__(self, "_rays", rays.astype(np.float32))
        object.__setattr__(self, "_rotation", spatial.to_matrix(self.nominal_pose()[1]))

    @classmethod
    def overhead(cls, height: float = OVERHEAD_HEIGHT, **kwargs: object) -> CameraModel:
        """The overhead camera mounted ``height`` (m) above the table (see
        :func:`hybrid_env.scene.cameras.overhead_pose`); ``kwargs`` set the other fields."""
        position, quat = overhead_pose(height)
        return cls(position=tuple(position), quat=tuple(quat), **kwargs)  # type: ignore[arg-type]

    @property
    def focal(self) -> float:
        """Focal length (pixels), the same along x and y."""
        return self.width / 2.0 / math.tan(self.hfov / 2.0)

    @property
    def cx(self) -> float:
        """Principal point's column (pixels)."""
        return (self.width - 1) / 2.0

    @property
    def cy(self) -> float:
        """Principal point's row (pixels)."""
        return (self.height - 1) / 2.0

    @property
    def fovy(self) -> float:
        """Vertical field of view (degrees), as MuJoCo's camera ``fovy``."""
        return math.degrees(2.0 * math.atan(self.height / 2.0 / self.focal))

    @property
    def intrinsic_matrix(self) -> np.ndarray:
        """The 3 × 3 camera matrix K (pixels), OpenCV convention."""
        return np.array([[self.focal, 0.0, self.cx], [0.0, self.focal, self.cy], [0.0, 0.0, 1.0]])

    @property
    def rays(self) -> np.ndarray:
        """(height, width, 2) float32: x/z and y/z of each pixel's ray, OpenCV camera frame."""
        return self._rays

    @property
    def nominal_rotation(self) -> np.ndarray:
        """(3, 3) rotation matrix of the nominal OpenCV camera frame in the world."""
        return self._rotation

    def nominal_pose(self) -> Pose:
        """Nominal pose of the OpenCV camera frame in the world: position (m), quaternion."""
        opencv = spatial.from_matrix(MUJOCO_TO_OPENCV)
        return np.array(self.position), spatial.multiply(self.quat, opencv)

    def mounted_pose(self) -> Pose:
        """Actual pose of the MuJoCo camera frame (the nominal one with the mount error):
        position (m, world), quaternion (w, x, y, z)."""
        error = np.asarray(self.mount_error, dtype=float)
        quat = spatial.multiply(self.quat, spatial.from_rotation_vector(error[3:]))
        return np.asarray(self.position) + error[:3], spatial.normalise(quat)

    def project(self, points: np.ndarray, pose: Pose | None = None) -> np.ndarray:
        """Pixel coordinates (..., 2) (column, row) of world points (..., 3) (m) seen from
        ``pose`` (the OpenCV camera frame's pose; default the nominal one); points behind
        the camera come out as NaN."""
        position, quat = self.nominal_pose() if pose is None else pose
        local = spatial.rotate(spatial.conjugate(quat), np.asarray(points) - position)
        z = np.where(local[..., 2] > 0.0, local[..., 2], np.nan)
        return np.stack(
            [self.focal * local[..., 0] / z + self.cx, self.focal * local[..., 1] / z + self.cy],
            axis=-1,
        )
