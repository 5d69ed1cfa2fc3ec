"""The camera calibration: a mis-mounted camera recovered from marker views, and bad input.

The arm is put at the calibration poses by setting its joints to their IK configurations (the
solver does not care how the arm got there; ``tests/scripts/test_calibrate_camera.py`` moves it
through the controller), the marker seen by the simulated camera mounted 2.5 cm and 2.4° off.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from hybrid_env.envs.assembly import IiwaBlockAssemblyEnv
from hybrid_env.perception.camera.calibration import (
    MARKER_GEOM,
    CalibrationError,
    MarkerNotSeenError,
    MarkerView,
    detect_marker,
    extrinsics_error,
    solve_extrinsics,
)
from hybrid_env.perception.camera.calibration_file import load_camera, write_calibration
from hybrid_env.perception.camera.calibration_poses import (
    CALIBRATION_POSES,
    CalibrationRun,
    tcp_goal,
)
from hybrid_env.perception.camera.estimator import Estimator
from hybrid_env.perception.camera.model import CameraModel
from hybrid_env.perception.camera.sensor import DepthCamera
from hybrid_env.perception.errors import PerceptionSpecError
from hybrid_env.scene import ROBOT_PREFIX
from skills.errors import FileFormatError

MOUNT_ERROR = (0.02, -0.015, 0.0, math.radians(2.0), math.radians(-0.5), math.radians(0.5))
"""The camera's mount error: 2.5 cm, 2.1°."""
POSITION_TOLERANCE = 0.002
"""Largest position error (m) of the calibrated camera."""
ANGLE_TOLERANCE = math.radians(0.2)
"""Largest orientation error (rad) of the calibrated camera."""


@pytest.fixture(scope="module")
def cell() -> tuple[IiwaBlockAssemblyEnv, CalibrationRun, list[MarkerView]]:
    env = IiwaBlockAssemblyEnv()
    env.reset(seed=0)
    run = CalibrationRun(env, DepthCamera(env.model, CameraModel(mount_error=MOUNT_ERROR)))
    rng = np.random.default_rng(0)
    views = []
    for pose in CALIBRATION_POSES:
        env.data.qpos[env.scene.arm_qpos] = run.goal(*tcp_goal(*pose))
        mujoco.mj_forward(env.model, env.data)
        views.append(run.view(rng))
    yield env, run, views
    run.close()
    env.close()


def test_recovers_a_mis_mounted_camera(cell) -> None:
    _, run, views = cell
    actual = run.sensor.camera
    before = extrinsics_error(actual)
    assert before[0] >= 0.02 and before[1] >= math.radians(2.0)
    calibration = solve_extrinsics(actual, views)
    after = extrinsics_error(calibration.mounted_as(actual))
    assert after[0] < POSITION_TOLERANCE and after[1] < ANGLE_TOLERANCE, after
    assert calibration.n_views >= 8 and calibration.rms < 0.5


def test_the_file_round_trip_and_the_estimator(cell, tmp_path) -> None:
    env, run, views = cell
    actual = run.sensor.camera
    path = tmp_path / "overhead.json"
    write_calibration(path, solve_extrinsics(actual, views), actual)
    camera = load_camera(path, actual)
    assert extrinsics_error(camera)[0] < POSITION_TOLERANCE
    env.reset(seed=0)
    depth = run.sensor.capture(env.data, np.random.default_rng(1)).depth
    truth = env.data.xpos[env.scene.block_bodies[0]]
    errors = []
    for model in (actual, camera):
        estimate = Estimator(model, env.scene.config, env.scene.patch).view(depth).block(0)
        errors.append(float(np.linalg.norm(estimate.position[:2] - truth[:2])))
    assert errors[0] > 0.01 and errors[1] < 0.004, errors
    with pytest.raises(PerceptionSpecError, match="848 × 480 px"):
        load_camera(path, CameraModel(width=424, height=240))


def test_a_bad_calibration_file_is_refused(tmp_path) -> None:
    path = tmp_path / "bad.json"
    path.write_text('{"kind": "camera_calibration", "version": 1, "camera": "overhead"}')
    with pytest.raises(FileFormatError, match="missing field 'width'"):
        load_camera(path)


def test_too_few_views_and_a_hidden_marker_are_reported(cell) -> None:
    env, run, views = cell
    with pytest.raises(CalibrationError, match="3 of 3 views show the marker, at least 6"):
        solve_extrinsics(run.sensor.camera, views[:3])
    marker = env.model.geom(ROBOT_PREFIX + MARKER_GEOM).id
    env.data.qpos[env.scene.arm_qpos] = run.goal(*tcp_goal(*CALIBRATION_POSES[0]))
    mujoco.mj_forward(env.model, env.data)
    env.model.geom_rgba[marker, :3] = 0.5
    try:
        hidden = run.view(np.random.default_rng(0))
    finally:
        env.model.geom_rgba[marker, :3] = (1.0, 0.0, 1.0)
    assert hidden.reason.startswith("no marker pixels") and np.isnan(hidden.pixel).all()
    with pytest.raises(CalibrationError, match="view 0: no marker pixels"):
        solve_extrinsics(run.sensor.camera, [hidden, *views[1:6]])


def test_marker_detection_needs_the_whole_marker() -> None:
    image = np.zeros((48, 64, 3), np.uint8)
    with pytest.raises(MarkerNotSeenError, match="no marker pixels"):
        detect_marker(image)
    image[10:20, 30:40] = (255, 0, 255)
    assert detect_marker(image) == pytest.approx([34.5, 14.5])
    with pytest.raises(MarkerNotSeenError, match="50% of the marker"):
        detect_marker(image, expected_pixels=200.0)
    image[0:5, 0:5] = (255, 0, 255)
    image[10:20, 30:40] = 0
    with pytest.raises(MarkerNotSeenError, match="border"):
        detect_marker(image)


def test_views_along_a_line_are_refused(cell) -> None:
    _, run, views = cell
    line = [MarkerView(np.array([0.0, 0.1 * i, 1.0]), views[0].pixel) for i in range(6)]
    with pytest.raises(CalibrationError, match="along a line"):
        solve_extrinsics(run.sensor.camera, line)


def test_the_env_loads_a_calibration(cell, tmp_path) -> None:
    _, run, views = cell
    path = tmp_path / "overhead.json"
    write_calibration(path, solve_extrinsics(run.sensor.camera, views), run.sensor.camera)
    env = IiwaBlockAssemblyEnv(
        perception="camera", camera_mount_error=MOUNT_ERROR, camera_calibration=str(path)
    )
    try:
        env.reset(seed=0)
        seen = env.perceive("block").position
        truth = env.data.xpos[env.scene.block_bodies[0]]
        assert np.linalg.norm(seen[:2] - truth[:2]) < 0.004
    finally:
        env.close()
    with pytest.raises(PerceptionSpecError, match="camera_calibration apply to the camera"):
        IiwaBlockAssemblyEnv(camera_calibration=str(path))
