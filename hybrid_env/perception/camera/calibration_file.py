"""The camera calibration file: estimated extrinsics, versioned JSON, written atomically.

::

    {"kind": "camera_calibration", "version": 1, "camera": "overhead",
     "width": 848, "height": 480, "hfov": 1.518,
     "position": [x, y, z], "quat": [w, x, y, z], "rms_px": 0.2, "views": 9, "inliers": 9}

``position`` (m, world) and ``quat`` (w, x, y, z) are the MuJoCo camera frame's pose, as in
:class:`~.model.CameraModel`; ``width``, ``height`` (px) and ``hfov`` (rad) the intrinsics the
calibration was solved with, checked against the camera it is loaded for. :func:`load_camera`
turns a file into the calibrated :class:`~.model.CameraModel` (what the envs'
``camera_calibration`` argument loads).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import Field

from hybrid_env.perception.camera.calibration import Calibration, calibrated
from hybrid_env.perception.camera.model import CameraModel
from hybrid_env.perception.errors import PerceptionSpecError
from skills import spatial
from skills.errors import FileFormatError
from skills.fileio import atomic_write_text
from skills.schema import StrictModel, validate

CALIBRATION_KIND = "camera_calibration"
CALIBRATION_VERSION = 1
HFOV_TOLERANCE = 1e-6
"""Largest difference (rad) between a file's field of view and the camera's."""
QUAT_TOLERANCE = 1e-6
"""Largest deviation of a file's quaternion's norm from 1."""

Finite = Annotated[float, Field(allow_inf_nan=False)]


class CalibrationFile(StrictModel, frozen=True):
    """The schema of a calibration file (see the module documentation)."""

    kind: Literal["camera_calibration"]
    version: Literal[1]
    camera: str = Field(min_length=1)
    width: int = Field(ge=16, le=4096)
    height: int = Field(ge=16, le=4096)
    hfov: float = Field(gt=0.1, lt=math.radians(170.0))
    position: list[Finite] = Field(min_length=3, max_length=3)
    quat: list[Finite] = Field(min_length=4, max_length=4)
    rms_px: float = Field(ge=0.0, allow_inf_nan=False)
    views: int = Field(ge=1)
    inliers: int = Field(ge=1)


def write_calibration(
    path: str | os.PathLike[str], calibration: Calibration, camera: CameraModel
) -> None:
    """Write ``calibration`` of ``camera`` (its name and intrinsics) to ``path`` atomically."""
    record = {
        "kind": CALIBRATION_KIND,
        "version": CALIBRATION_VERSION,
        "camera": camera.name,
        "width": camera.width,
        "height": camera.height,
        "hfov": camera.hfov,
        "position": [float(v) for v in calibration.position],
        "quat": [float(v) for v in calibration.quat],
        "rms_px": calibration.rms,
        "views": calibration.n_views,
        "inliers": len(calibration.inliers),
    }
    atomic_write_text(path, json.dumps(record, indent=2) + "\n")


def read_calibration(path: str | os.PathLike[str]) -> CalibrationFile:
    """A calibration file, validated.

    Raises:
        FileFormatError: unreadable, not JSON, or a field missing or out of range (one line
            per problem naming the file and the field).
    """
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise FileFormatError(f"{path}: cannot read it as JSON ({exc})") from exc
    return validate(CalibrationFile, data, path, FileFormatError)


def load_camera(path: str | os.PathLike[str], actual: CameraModel | None = None) -> CameraModel:
    """The calibrated camera of a calibration file: ``actual``'s intrinsics with the file's
    extrinsics as its nominal pose, the simulation still mounting it where ``actual`` is
    (:func:`~.calibration.calibrated`).

    Args:
        path: the calibration file.
        actual: the camera as mounted (default: the overhead camera at its nominal mount).

    Raises:
        FileFormatError: an invalid file (see :func:`read_calibration`), or its quaternion not
            of unit norm.
        PerceptionSpecError: a file of another camera or other intrinsics.
    """
    actual = actual or CameraModel()
    record = read_calibration(path)
    given = (record.camera, record.width, record.height)
    if given != (actual.name, actual.width, actual.height) or (
        abs(record.hfov - actual.hfov) > HFOV_TOLERANCE
    ):
        raise PerceptionSpecError(
            f"{path}: a calibration of camera {record.camera!r} at {record.width} × "
            f"{record.height} px, hfov {record.hfov:.4f} rad; this camera is {actual.name!r} at "
            f"{actual.width} × {actual.height} px, hfov {actual.hfov:.4f} rad"
        )
    quat = np.asarray(record.quat, dtype=float)
    if abs(np.linalg.norm(quat) - 1.0) > QUAT_TOLERANCE:
        raise FileFormatError(
            f"{path}: field 'quat' must be a unit quaternion (w, x, y, z), got {record.quat}"
        )
    return calibrated(actual, np.asarray(record.position, dtype=float), spatial.normalise(quat))
