"""Voronoi blocks: determinism, sizes, interlocking slots, resting on the table."""

import math

import mujoco
import numpy as np
import pytest
from simtools import joint_pd_step

from hybrid_env.blocks import make_patch, polygon_area
from hybrid_env.errors import BlockSpecError
from hybrid_env.scene import HOME_Q, TABLE_TOP, build_scene, yaw_quat


def test_patch_is_deterministic_for_a_seed_and_differs_between_seeds():
    a, b, c = make_patch(11, 3), make_patch(11, 3), make_patch(12, 3)
    for block_a, block_b in zip(a.blocks, b.blocks, strict=True):
        np.testing.assert_array_equal(block_a.polygon, block_b.polygon)
    assert a.targets == b.targets
    assert not np.allclose(a.blocks[0].polygon[:3], c.blocks[0].polygon[:3])


@pytest.mark.parametrize("seed", range(10))
def test_cells_tile_the_patch_and_have_block_sizes(seed):
    patch = make_patch(seed, 4)
    area = sum(block.area for block in patch.blocks)
    perimeter_loss = sum(
        np.sum(np.linalg.norm(np.roll(b.polygon, -1, 0) - b.polygon, axis=1)) * patch.gap
        for b in patch.blocks
    )
    # the shrunken cells cover the patch less a band of width gap along every cell's perimeter
    assert area == pytest.approx(np.prod(patch.size) - perimeter_loss, rel=0.02)
    for block in patch.blocks:
        assert 0.08 <= block.diameter <= 0.16
        assert 0.04 <= block.grasp_width <= 0.12
        # 3-D printed PLA at ~450 kg/m³: about 0.1 to 0.25 kg for these sizes
        assert 0.08 <= block.mass <= 0.3
        assert polygon_area(block.polygon) > 0
    assert patch.targets[0] == 4 and len(set(patch.targets)) == 4


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"seed": -1}, "non-negative integer"),
        ({"seed": 1.5}, "non-negative integer"),
        ({"seed": 0, "n_blocks": 0}, "from 1 to 4"),
        ({"seed": 0, "n_blocks": 5}, "from 1 to 4"),
        ({"seed": 0, "n_blocks": "2"}, "integer from 1 to 4"),
    ],
)
def test_bad_patch_parameters_name_the_accepted_values(kwargs, message):
    with pytest.raises(BlockSpecError, match=message):
        make_patch(**kwargs)


def _place_blocks_at_targets(scene, data, yaw_error=0.0):
    scene.reset(data)
    for k, adr in enumerate(scene.block_qpos):
        position, quat = scene.target_pose(k)
        data.qpos[adr : adr + 3] = position
        if k == 0 and yaw_error:
            quat = yaw_quat(scene.config.assembly_yaw + yaw_error)
        data.qpos[adr + 3 : adr + 7] = quat
    mujoco.mj_forward(scene.model, data)


def _deepest_block_penetration(scene, data) -> float:
    blocks = set(scene.block_geoms.tolist())
    cells = {scene.model.geom(f"cell_{i}").id for i in scene.patch.fixed}
    deepest = 0.0
    for contact in data.contact[: data.ncon]:
        pair = {contact.geom1, contact.geom2}
        if pair & blocks and pair <= blocks | cells:
            deepest = max(deepest, -float(contact.dist))
    return deepest


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4])
def test_blocks_at_their_targets_fit_and_a_rotated_block_does_not(seed):
    scene = build_scene(n_blocks=4, block_seed=seed, assembly_yaw=0.3)
    data = mujoco.MjData(scene.model)
    _place_blocks_at_targets(scene, data)
    assert _deepest_block_penetration(scene, data) < 1e-3
    _place_blocks_at_targets(scene, data, yaw_error=math.radians(15))
    assert _deepest_block_penetration(scene, data) > 3e-3


def test_a_dropped_block_comes_to_rest_and_stays():
    """The arm holds its home configuration meanwhile, out of the block's way."""
    scene = build_scene(block_seed=5)
    model, data = scene.model, mujoco.MjData(scene.model)
    scene.reset(data)
    adr = scene.block_qpos[0]
    data.qpos[adr : adr + 3] = [0.6, 0.0, TABLE_TOP + 0.08]
    tilt = np.empty(4)
    mujoco.mju_axisAngle2Quat(tilt, np.array([1.0, 0.3, 0.0]) / np.linalg.norm([1, 0.3, 0]), 0.2)
    data.qpos[adr + 3 : adr + 7] = tilt
    body = scene.block_bodies[0]
    dof = model.jnt_dofadr[model.body_jntadr[body]]
    for _ in range(1000):
        joint_pd_step(scene, data, HOME_Q)
    speed = np.linalg.norm(data.qvel[dof : dof + 3])
    spin = np.linalg.norm(data.qvel[dof + 3 : dof + 6])
    assert speed < 1e-3 and spin < 1e-2, f"after 1 s: {speed} m/s, {spin} rad/s"
    resting = data.xpos[body].copy()
    for _ in range(2000):
        joint_pd_step(scene, data, HOME_Q)
    assert np.linalg.norm(data.xpos[body] - resting) < 1e-3
    assert data.xpos[body][2] == pytest.approx(
        TABLE_TOP + scene.patch.blocks[4].height / 2, abs=2e-3
    )


def test_moving_the_layout_moves_slots_and_feeder_without_recompiling():
    scene = build_scene(n_blocks=2, block_seed=3)
    data = mujoco.MjData(scene.model)
    before = [scene.target_pose(k)[0] for k in range(2)]
    scene.move_layout(
        scene.feeder_xy + np.array([0.1, -0.05]), scene.assembly_xy + np.array([-0.16, 0.12])
    )
    for k in range(2):
        np.testing.assert_allclose(scene.target_pose(k)[0] - before[k], [-0.16, 0.12, 0.0])
    _place_blocks_at_targets(scene, data)
    assert _deepest_block_penetration(scene, data) < 1e-3
    scene.reset(data)
    np.testing.assert_allclose(data.xpos[scene.block_bodies[0]][:2], scene.feeder_xy, atol=1e-9)
    with pytest.raises(ValueError, match="off the table"):
        scene.move_layout(scene.feeder_xy, [2.0, 0.0])
