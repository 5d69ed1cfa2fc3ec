"""The camera perception's sensor and estimator on fixed rendered scenes.

The overhead D435 model renders the default work cell (patch seed 0) at seeded layouts (feeder
and assembly site moved within ±16 cm); the estimator, which sees only the depth image and the
nominal calibration, must put the block and its slot within 3 mm and 2° of the truth, also with
the camera mounted 1 cm low and tilted by 0.5° (the table-plane fit corrects height and tilt).
An occluded, missing or out-of-view block raises ObjectNotSeenError naming why. The depth noise
follows the D435's published RMS model ``σ = z² s / (f B)`` within 10 %.
Renders are module-scoped: each scene is drawn once. Units: metres, radians.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import mujoco
import numpy as np
import pytest

from hybrid_env.perception import ObjectNotSeenError
from hybrid_env.perception.camera.estimator import Estimate, Estimator
from hybrid_env.perception.camera.model import CameraModel
from hybrid_env.perception.camera.sensor import DepthCamera, DepthNoise
from hybrid_env.scene import HOME_Q, Scene, build_scene
from skills import spatial
from skills.planning import IKSolver

POSITION_TOLERANCE = 0.003
"""Largest position error (m) of a block or slot estimate on the fixed scenes."""
YAW_TOLERANCE = math.radians(2.0)
"""Largest yaw error (rad) of a block or slot estimate on the fixed scenes."""
LAYOUTS = 4
"""Seeded layouts rendered per camera."""
OFFSET = 0.16
"""Half-width (m) of the uniform feeder and assembly-site offsets."""
MOUNT_ERROR = (0.0, 0.0, -0.01, math.radians(0.5), math.radians(-0.3), 0.0)
"""A camera mounted 1 cm low and tilted (m, rad)."""


def _yaw(quat: np.ndarray) -> float:
    return 2.0 * math.atan2(quat[3], quat[0])


def _angle(a: float, b: float) -> float:
    return abs(math.atan2(math.sin(a - b), math.cos(a - b)))


def _errors(scene: Scene, data: mujoco.MjData, block: Estimate, slot: Estimate) -> list[float]:
    body = scene.block_bodies[0]
    slot_position, slot_quat = scene.target_pose(0)
    return [
        float(np.linalg.norm(block.position - data.xpos[body])),
        _angle(block.yaw, _yaw(data.xquat[body])),
        float(np.linalg.norm(slot.position - slot_position)),
        _angle(slot.yaw, _yaw(slot_quat)),
    ]


def _estimates(mount_error: tuple[float, ...]) -> list[list[float]]:
    """[block position error, block yaw error, slot position error, slot yaw error] per
    seeded layout, from one noisy capture each."""
    scene = build_scene()
    data = mujoco.MjData(scene.model)
    camera = CameraModel(mount_error=mount_error)
    sensor = DepthCamera(scene.model, camera)
    estimator = Estimator(CameraModel(), scene.config, scene.patch)
    rng = np.random.default_rng(0)
    errors = []
    for _ in range(LAYOUTS):
        home_feeder, home_site = np.array((0.0, -0.6)), np.array((0.0, 0.6))
        scene.move_layout(
            home_feeder + rng.uniform(-OFFSET, OFFSET, 2),
            home_site + rng.uniform(-OFFSET, OFFSET, 2),
        )
        scene.reset(data)
        view = estimator.view(sensor.capture(data, rng).depth)
        errors.append(_errors(scene, data, view.block(0, yaw=True), view.slot(0, yaw=True)))
    sensor.close()
    return errors


@pytest.fixture(scope="module")
def nominal() -> list[list[float]]:
    return _estimates((0.0,) * 6)


@pytest.fixture(scope="module")
def mis_mounted() -> list[list[float]]:
    return _estimates(MOUNT_ERROR)


@pytest.mark.parametrize("errors", ["nominal", "mis_mounted"])
def test_block_and_slot_within_3_mm_and_2_degrees(
    errors: str, request: pytest.FixtureRequest
) -> None:
    found = np.array(request.getfixturevalue(errors))
    assert np.all(found[:, [0, 2]] < POSITION_TOLERANCE), found
    assert np.all(found[:, [1, 3]] < YAW_TOLERANCE), found


class Cell:
    """The default work cell with the overhead camera (no mount error), reset at home."""

    def __init__(self, **config: object) -> None:
        self.scene = build_scene(**config)
        self.data = mujoco.MjData(self.scene.model)
        self.scene.reset(self.data)
        camera = CameraModel()
        self.sensor = DepthCamera(self.scene.model, camera)
        self.estimator = Estimator(camera, self.scene.config, self.scene.patch)

    def view(self) -> object:
        depth = self.sensor.capture(self.data, np.random.default_rng(1)).depth
        return self.estimator.view(depth)


@pytest.fixture(scope="module")
def cell() -> Iterator[Cell]:
    made = Cell()
    yield made
    made.sensor.close()


def test_a_missing_block_is_not_seen_and_says_so(cell: Cell) -> None:
    adr = cell.scene.block_qpos[0]
    cell.data.qpos[adr : adr + 3] = (5.0, 0.0, 0.02)
    mujoco.mj_forward(cell.scene.model, cell.data)
    with pytest.raises(ObjectNotSeenError, match=r"block 0: no top face 40 mm above the table"):
        cell.view().block(0)  # type: ignore[attr-defined]
    cell.scene.reset(cell.data)


def test_a_block_under_the_gripper_is_occluded(cell: Cell) -> None:
    """The TCP 12 cm above the block, pointing down (IK): the hand hides the block."""
    scene, data = cell.scene, cell.data
    tcp_quat = spatial.from_matrix(data.site_xmat[scene.tcp_site])
    above = data.xpos[scene.block_bodies[0]] + (0.0, 0.0, 0.12)
    ik = IKSolver(scene.robot.model, scene.robot.tcp_frame, rest=HOME_Q)
    result = ik.solve_pose(above, tcp_quat, HOME_Q)
    assert result.success
    scene.reset(data, result.q)
    try:
        with pytest.raises(ObjectNotSeenError, match=r"block 0: (occluded|only \d+%)"):
            cell.view().block(0)  # type: ignore[attr-defined]
    finally:
        scene.reset(data)


def test_a_feeder_out_of_view_is_reported(cell: Cell) -> None:
    far = Estimator(
        CameraModel(), build_scene(feeder_position=(0.7, -0.85)).config, cell.scene.patch
    )
    view = far.view(cell.sensor.capture(cell.data, np.random.default_rng(2)).depth)
    with pytest.raises(ObjectNotSeenError, match=r"out of the camera's view"):
        view.block(0)


def test_depth_noise_follows_the_d435_rms_model(cell: Cell) -> None:
    """Over the table's pixels the depth error's std is z² s / (f B) within 10 %, depths are
    whole millimetres, and the left band B f / z pixels wide is invalid."""
    truth = cell.sensor.render_depth(cell.data)
    noise = DepthNoise()
    depth = noise.apply(truth, cell.sensor.camera.focal, np.random.default_rng(3))
    table = (np.abs(truth - np.median(truth)) < 0.005) & (depth > 0)
    expected = noise.rms(np.median(truth), cell.sensor.camera.focal)
    measured = float(np.std(depth[table] - truth[table]))
    assert abs(measured - expected) < 0.1 * expected, (measured, expected)
    np.testing.assert_allclose(depth * 1000.0, np.round(depth * 1000.0), atol=1e-3)
    band = math.ceil(cell.sensor.camera.focal * noise.baseline / np.median(truth))
    assert np.all(depth[:, :band] == 0.0) and np.mean(depth[:, band] > 0.0) > 0.5
