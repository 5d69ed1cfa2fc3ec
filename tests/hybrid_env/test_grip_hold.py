"""A block held by the pads slides only near their friction capacity μ·N: a pull below
0.8 μ·N leaves it in the hand, one above 1.1 μ·N pulls it out."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from simtools import grasp_frame, joint_pd_step, min_jerk, solve_ik

from hybrid_env.scene import HOME_Q, Scene, build_scene

HELD_BELOW = 0.8
"""Fraction of the friction capacity μ·N under which a pull leaves the block in the hand: the
grasped faces of the Voronoi block are 4.6° from parallel, and the internal tangential forces
of that wedge take up part of the cone (it starts to slide between 0.8 and 0.9 μ·N)."""
SLIDES_ABOVE = 1.1
"""Fraction of the friction capacity μ·N above which a pull slides the block."""


def block_in_tcp(scene: Scene, data: mujoco.MjData) -> np.ndarray:
    """Position (m) of block 0 in the TCP frame."""
    rotation = data.site_xmat[scene.tcp_site].reshape(3, 3)
    return rotation.T @ (data.xpos[scene.block_bodies[0]] - data.site_xpos[scene.tcp_site])


def pad_normal_force(scene: Scene, data: mujoco.MjData) -> float:
    """Sum (N) of the normal forces of the pads' contacts with block 0."""
    force = np.zeros(6)
    total = 0.0
    block = scene.block_geoms[0]
    for k in range(data.ncon):
        geoms = data.contact.geom[k]
        if block in geoms and np.isin(geoms, scene.pad_geoms).any():
            mujoco.mj_contactForce(scene.model, data, k, force)
            total += force[0]
    return total


@pytest.fixture(scope="module")
def held() -> tuple[Scene, mujoco.MjData, np.ndarray]:
    """The iiwa 14 holding block 0 15 cm above the feeder, at rest; and that configuration."""
    scene = build_scene(robot="iiwa14")
    data = mujoco.MjData(scene.model)
    at, rotation = grasp_frame(scene, 0.0)
    q_at = solve_ik(scene, at, rotation, HOME_Q)
    q_above = solve_ik(scene, grasp_frame(scene, 0.15)[0], rotation, q_at)
    scene.reset(data, q_at)
    data.qpos[scene.finger_qpos] = scene.model.jnt_range[scene.model.dof_jntid[scene.finger_dof], 1]
    mujoco.mj_forward(scene.model, data)
    data.ctrl[scene.gripper_actuator] = 0.0
    for _ in range(600):
        joint_pd_step(scene, data, q_at)
    for i in range(900):
        joint_pd_step(scene, data, min_jerk(q_at, q_above, min(1.0, (i + 1) / 600)))
    assert pad_normal_force(scene, data) > 15.0, "the gripper does not squeeze the block"
    return scene, data, q_above


@pytest.mark.parametrize(("factor", "slides"), [(HELD_BELOW, False), (SLIDES_ABOVE, True)])
def test_a_pull_slides_the_block_only_beyond_the_friction_capacity(
    held: tuple[Scene, mujoco.MjData, np.ndarray], factor: float, slides: bool
) -> None:
    """A pull along the approach axis (world down here, with gravity) of
    ``factor`` · μ·N minus the block's weight, for 0.3 s."""
    scene, _, q_above = held
    data = mujoco.MjData(scene.model)
    mujoco.mj_copyData(data, scene.model, held[1])
    model = scene.model
    body = scene.block_bodies[0]
    pads = model.geom_friction[scene.pad_geoms, 0]
    block_friction = model.geom_friction[scene.block_geoms[0], 0]
    assert np.all(pads > block_friction), "the pads' friction is the pair's (the larger one)"
    capacity = float(pads[0]) * pad_normal_force(scene, data)
    weight = float(model.body_subtreemass[body]) * -float(model.opt.gravity[2])
    start = block_in_tcp(scene, data)
    data.xfrc_applied[body, 2] = -(factor * capacity - weight)
    for _ in range(300):
        joint_pd_step(scene, data, q_above)
    shift = float(np.linalg.norm(block_in_tcp(scene, data) - start))
    if slides:
        assert shift > 0.01, f"the block moved only {shift * 1e3:.2f} mm"
    else:
        assert shift < 1e-3, f"the block moved {shift * 1e3:.2f} mm"
