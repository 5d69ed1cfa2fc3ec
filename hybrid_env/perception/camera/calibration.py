"""Hand-eye calibration of the overhead camera's extrinsics from a marker on the TCP.

As on a real cell: the arm holds its TCP still at a few poses over the table; at each, the
robot's forward kinematics of its measured joint positions gives the marker's world position
(:func:`marker_in_tcp` is the marker's place on the gripper, from its drawing), and the
camera's colour image gives the marker's pixel (:func:`detect_marker`). From these
3-D/2-D pairs and the camera's known intrinsics, :func:`solve_extrinsics` estimates the
camera's pose with OpenCV: ``solvePnPRansac`` (the iterative solver, started at the nominal
mount, which rejects a bad detection) then ``solvePnPRefineLM`` (Levenberg-Marquardt on the
reprojection error of the inliers).

Why PnP on the colour image rather than a 3-D/3-D fit with the depth: the marker's centroid
is located to a small fraction of a pixel (about 0.1 mm at 0.6 m) from some 150 pixels, while
the depth image is noisy (σ ≈ 1 mm at 0.6 m, growing with z², quantised to 1 mm) and its
surface point is not the marker's centre; the intrinsics are the factory calibration, known.

Frames and units: world frame, metres, radians; quaternions (w, x, y, z); pixels (column,
row). The poses stored are those of the MuJoCo camera frame, as :class:`~.model.CameraModel`'s.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import cv2
import mujoco
import numpy as np

from hybrid_env.perception.camera.model import MUJOCO_TO_OPENCV, CameraModel
from hybrid_env.perception.errors import PerceptionError
from hybrid_env.robot import GRIPPER_PREFIX, TCP_SITE
from skills import spatial

MARKER_GEOM = GRIPPER_PREFIX + "marker"
"""Name of the calibration marker (a magenta disc on the palm) in the robot's model."""
MARKER_HUE = (140, 160)
"""OpenCV hue range (0-180) of the marker's magenta."""
MARKER_MIN_SATURATION = 150
"""Smallest saturation (0-255) of a marker pixel."""
MARKER_MIN_VALUE = 60
"""Smallest brightness (0-255) of a marker pixel."""
MIN_MARKER_PIXELS = 30
"""Fewest pixels of a marker seen whole."""
MIN_MARKER_FRACTION = 0.8
"""Smallest seen area of the marker as a fraction of its expected area (a partly hidden marker
has a shifted centroid)."""
MIN_VIEWS = 6
"""Fewest views with the marker seen that a calibration accepts."""
MIN_SPREAD = 0.05
"""Smallest spread (m, the second singular value of the centred points over √n) of the
marker positions: points along a line do not fix the camera's roll about it."""
RANSAC_THRESHOLD = 2.0
"""Reprojection error (px) beyond which RANSAC counts a view an outlier."""


class CalibrationError(PerceptionError, ValueError):
    """A calibration that cannot be solved as asked: too few views, a degenerate pose set, no
    consistent solution; the message says what is needed."""


class MarkerNotSeenError(CalibrationError):
    """The marker is not in the image, or not whole (hidden by the arm, out of view)."""


@dataclass(frozen=True)
class MarkerView:
    """One calibration view: where the robot's kinematics put the marker, where the image did.

    Attributes:
        world: (3,) the marker's position (m, world) from the forward kinematics.
        pixel: (2,) its centroid in the image (column, row; px), NaN when not seen.
        reason: why it was not seen ("" when it was).
    """

    world: np.ndarray
    pixel: np.ndarray
    reason: str = ""


@dataclass(frozen=True)
class Calibration:
    """Estimated extrinsics of a camera.

    Attributes:
        position: (3,) the optical centre (m, world).
        quat: (4,) the MuJoCo camera frame's orientation (w, x, y, z), as in
            :class:`~.model.CameraModel`.
        rms: RMS reprojection error (px) of the inlier views.
        inliers: indices (into the views given) of the views used in the final fit.
        n_views: views with the marker seen.
    """

    position: np.ndarray
    quat: np.ndarray
    rms: float
    inliers: tuple[int, ...]
    n_views: int

    def mounted_as(self, actual: CameraModel) -> CameraModel:
        """The calibrated camera simulated at ``actual``'s mount (see :func:`calibrated`)."""
        return calibrated(actual, self.position, self.quat)


def calibrated(actual: CameraModel, position: np.ndarray, quat: np.ndarray) -> CameraModel:
    """``actual`` with the calibrated pose ``position`` (m, world), ``quat`` (MuJoCo camera
    frame) as its nominal one, and the mount error that keeps the simulated camera where
    ``actual`` mounts it (:meth:`~.model.CameraModel.mounted_pose`): the estimator uses the
    calibration, the simulation renders from the true mount, and the mount error is the
    calibration's residual error."""
    mounted, mounted_quat = actual.mounted_pose()
    rotation = spatial.rotation_vector(spatial.multiply(spatial.conjugate(quat), mounted_quat))
    error = np.concatenate([mounted - np.asarray(position), rotation])
    return dataclasses.replace(
        actual, position=tuple(position), quat=tuple(quat), mount_error=tuple(error)
    )


def extrinsics_error(camera: CameraModel) -> tuple[float, float]:
    """How far ``camera``'s nominal pose is from its actual mount: distance (m) and angle
    (rad) of the mount error."""
    error = np.asarray(camera.mount_error, dtype=float)
    return float(np.linalg.norm(error[:3])), float(np.linalg.norm(error[3:]))


def marker_in_tcp(model: mujoco.MjModel, prefix: str = "") -> np.ndarray:
    """The marker's centre (its top face, towards the flange) in the TCP frame (m): the
    gripper drawing's figure, read from the robot's model (not its state).

    Args:
        model: a compiled model with the gripper.
        prefix: the robot's name prefix in ``model``.

    Raises:
        CalibrationError: the model has no marker.
    """
    marker = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, prefix + MARKER_GEOM)
    if marker < 0:
        raise CalibrationError(f"the model has no calibration marker {prefix + MARKER_GEOM!r}")
    tcp = model.site(prefix + TCP_SITE)
    top = model.geom_pos[marker] - [0.0, 0.0, model.geom_size[marker, 1]]
    return spatial.rotate(spatial.conjugate(tcp.quat), top - tcp.pos)


def detect_marker(rgb: np.ndarray, expected_pixels: float | None = None) -> np.ndarray:
    """The marker's centroid (column, row; px) in a colour image.

    Args:
        rgb: (height, width, 3) uint8 image.
        expected_pixels: the marker's expected area (px) when seen whole; None skips the check.

    Raises:
        MarkerNotSeenError: no marker, one at the image's border, or one smaller than
            :data:`MIN_MARKER_PIXELS` or :data:`MIN_MARKER_FRACTION` of ``expected_pixels``.
    """
    hsv = cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2HSV)
    low = (MARKER_HUE[0], MARKER_MIN_SATURATION, MARKER_MIN_VALUE)
    mask = cv2.inRange(hsv, low, (MARKER_HUE[1], 255, 255))
    count, _, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8)
    if count < 2:
        raise MarkerNotSeenError("no marker pixels in the image (hidden or out of view)")
    label = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    area = int(stats[label, cv2.CC_STAT_AREA])
    x, y, w, h = (int(stats[label, i]) for i in range(4))
    height, width = mask.shape
    if x == 0 or y == 0 or x + w == width or y + h == height:
        raise MarkerNotSeenError("the marker touches the image's border (partly out of view)")
    if area < MIN_MARKER_PIXELS:
        raise MarkerNotSeenError(
            f"only {area} marker pixels (at least {MIN_MARKER_PIXELS} needed): mostly hidden"
        )
    if expected_pixels is not None and area < MIN_MARKER_FRACTION * expected_pixels:
        raise MarkerNotSeenError(
            f"only {area / expected_pixels:.0%} of the marker is seen (at least "
            f"{MIN_MARKER_FRACTION:.0%} needed): partly hidden"
        )
    return np.asarray(centroids[label], dtype=float)


def _opencv_extrinsics(position: np.ndarray, quat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """OpenCV's (rvec, tvec) of world → camera for the MuJoCo camera frame's pose."""
    rotation = spatial.to_matrix(quat) @ MUJOCO_TO_OPENCV
    with np.errstate(divide="ignore"):  # spatial.log's unused branch at a half turn (w = 0)
        rvec = spatial.rotation_vector(spatial.from_matrix(rotation.T))
    return rvec.reshape(3, 1), (-rotation.T @ position).reshape(3, 1)


def _pose(rvec: np.ndarray, tvec: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The MuJoCo camera frame's pose (position, quaternion) of OpenCV's world → camera."""
    to_camera = spatial.to_matrix(spatial.from_rotation_vector(rvec.ravel()))
    position = -to_camera.T @ tvec.ravel()
    return position, spatial.from_matrix(to_camera.T @ MUJOCO_TO_OPENCV)


def solve_extrinsics(camera: CameraModel, views: list[MarkerView]) -> Calibration:
    """The camera's extrinsics from marker views (OpenCV PnP, see the module documentation).

    Args:
        camera: the camera's intrinsics and nominal pose (the solver's starting point).
        views: the views; those whose marker was not seen are left out.

    Raises:
        CalibrationError: fewer than :data:`MIN_VIEWS` views seen (the message lists why the
            others were not), marker positions spread too little, or no consistent solution.
    """
    index = [i for i, view in enumerate(views) if not view.reason]
    seen = [views[i] for i in index]
    if len(seen) < MIN_VIEWS:
        missing = "; ".join(f"view {i}: {v.reason}" for i, v in enumerate(views) if v.reason)
        raise CalibrationError(
            f"{len(seen)} of {len(views)} views show the marker, at least {MIN_VIEWS} needed"
            + (f" ({missing})" if missing else "")
        )
    world = np.array([view.world for view in seen], dtype=np.float64)
    pixels = np.array([view.pixel for view in seen], dtype=np.float64)
    spread = np.linalg.svd(world - world.mean(axis=0), compute_uv=False) / np.sqrt(len(world))
    if spread[1] < MIN_SPREAD:
        raise CalibrationError(
            f"the marker positions lie along a line (spread {spread[1] * 1e3:.0f} mm across it, "
            f"at least {MIN_SPREAD * 1e3:.0f} mm needed): spread the poses over the table"
        )
    matrix = camera.intrinsic_matrix
    rvec, tvec = _opencv_extrinsics(np.array(camera.position), np.array(camera.quat))
    found, rvec, tvec, inliers = cv2.solvePnPRansac(
        world,
        pixels,
        matrix,
        None,
        rvec,
        tvec,
        useExtrinsicGuess=True,
        reprojectionError=RANSAC_THRESHOLD,
        flags=cv2.SOLVEPNP_ITERATIVE,
    )
    if not found or inliers is None or len(inliers) < MIN_VIEWS:
        count = 0 if inliers is None else len(inliers)
        raise CalibrationError(
            f"no camera pose reprojects {MIN_VIEWS} or more marker views within "
            f"{RANSAC_THRESHOLD} px ({count} do): wrong intrinsics or wrong detections"
        )
    inliers = np.sort(inliers.ravel())
    rvec, tvec = cv2.solvePnPRefineLM(world[inliers], pixels[inliers], matrix, None, rvec, tvec)
    projected, _ = cv2.projectPoints(world[inliers], rvec, tvec, matrix, None)
    rms = float(np.sqrt(np.mean(np.sum((projected[:, 0] - pixels[inliers]) ** 2, axis=1))))
    position, quat = _pose(rvec, tvec)
    return Calibration(position, quat, rms, tuple(index[i] for i in inliers), len(seen))
