"""The work cell assembled with :class:`mujoco.MjSpec`.

Floor, a table with the robot mounted on a pedestal plate in its middle, a feeder tray on the
robot's right where the next block lies (the blocks still to come wait in a row behind it, along
-x), and on its left an assembly site:
a base plate on which the fixed cells of a Voronoi patch stand, leaving the slots that the
robot's blocks fill. A front and a top camera. Optionally a fixed obstacle standing for a
person's body region (:mod:`.person`).

Frames and units: world frame, z up, metres, radians; quaternions (w, x, y, z). The robot base
stands at ``(0, 0, TABLE_TOP)`` with the world's orientation; the table top is the plane
``z = TABLE_TOP``. Feeder and assembly-site positions are (x, y) on the table.
"""

from __future__ import annotations

import mujoco
import numpy as np

from hybrid_env.blocks import BlockPatch, make_patch, prism_vertices
from hybrid_env.errors import SceneSpecError
from hybrid_env.robot import Robot
from hybrid_env.robot_model import apply_robot_model
from hybrid_env.scene.config import SceneConfig
from hybrid_env.scene.layout import QUEUE_SPACING, TABLE_TOP, TABLE_X, TABLE_Y, yaw_quat
from hybrid_env.scene.person import add_person
from hybrid_env.scene.work_cell import ROBOT_PREFIX, Scene


def _look_at(position: np.ndarray, target: np.ndarray, up: np.ndarray) -> np.ndarray:
    """Quaternion (w, x, y, z) of a camera at ``position`` looking at ``target``."""
    z_axis = position - target
    z_axis /= np.linalg.norm(z_axis)
    x_axis = np.cross(up, z_axis)
    x_axis /= np.linalg.norm(x_axis)
    y_axis = np.cross(z_axis, x_axis)
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, np.column_stack([x_axis, y_axis, z_axis]).ravel())
    return quat


def _add_world(spec: mujoco.MjSpec) -> None:
    spec.option.timestep = 0.001
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    # elliptic friction cones with a high impedance ratio: soft-contact creep of a block held by
    # friction drops from about 1 cm/s to well below 1 mm/s (MuJoCo's documented remedy for slip)
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10.0
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 960
    spec.add_texture(
        name="skybox",
        type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
        rgb1=[0.6, 0.7, 0.8],
        rgb2=[0.1, 0.1, 0.15],
        width=256,
        height=256,
    )
    spec.add_texture(
        name="checker",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        rgb1=[0.25, 0.27, 0.3],
        rgb2=[0.33, 0.35, 0.38],
        width=256,
        height=256,
    )
    spec.add_material(name="floor", textures=["", "checker"], texrepeat=[8, 8])
    world = spec.worldbody
    world.add_light(
        pos=[0.5, -0.5, 2.6], dir=[0, 0.2, -1], diffuse=[0.7, 0.7, 0.7], castshadow=True
    )
    world.add_light(
        pos=[1.5, 1.0, 2.0], dir=[-0.6, -0.4, -1], diffuse=[0.3, 0.3, 0.3], castshadow=False
    )
    world.add_geom(
        name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3, 3, 0.1], material="floor"
    )
    sx = (TABLE_X[1] - TABLE_X[0]) / 2.0
    sy = (TABLE_Y[1] - TABLE_Y[0]) / 2.0
    cx, cy = (TABLE_X[0] + TABLE_X[1]) / 2.0, (TABLE_Y[0] + TABLE_Y[1]) / 2.0
    world.add_geom(
        name="table",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[sx, sy, 0.02],
        pos=[cx, cy, TABLE_TOP - 0.02],
        rgba=[0.55, 0.42, 0.3, 1],
        friction=[0.6, 0.005, 0.0001],
    )
    for lx in (TABLE_X[0] + 0.05, TABLE_X[1] - 0.05):
        for ly in (TABLE_Y[0] + 0.05, TABLE_Y[1] - 0.05):
            world.add_geom(
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=[0.03, 0.03, (TABLE_TOP - 0.04) / 2.0],
                pos=[lx, ly, (TABLE_TOP - 0.04) / 2.0],
                rgba=[0.4, 0.3, 0.2, 1],
                contype=0,
                conaffinity=0,
            )
    world.add_geom(
        name="pedestal",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[0.14, 0.0015],
        pos=[0, 0, TABLE_TOP + 0.0015 - 0.003],
        rgba=[0.2, 0.2, 0.22, 1],
        contype=0,
        conaffinity=0,
    )
    target = np.array([0.05, 0.0, TABLE_TOP + 0.15])
    front = np.array([1.45, -0.5, TABLE_TOP + 0.75])
    world.add_camera(
        name="front", pos=front, quat=_look_at(front, target, np.array([0, 0, 1.0])), fovy=50
    )
    top = np.array([0.05, 0.0, TABLE_TOP + 2.0])
    world.add_camera(
        name="top", pos=top, quat=_look_at(top, target, np.array([1.0, 0, 0])), fovy=55
    )


def _add_feeder(spec: mujoco.MjSpec, config: SceneConfig, n_blocks: int) -> None:
    x, y = config.feeder_position
    length = 0.16 + QUEUE_SPACING * (n_blocks - 1)
    spec.worldbody.add_geom(
        name="feeder",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[length / 2.0, 0.09, 0.001],
        pos=[x - QUEUE_SPACING * (n_blocks - 1) / 2.0, y, TABLE_TOP + 0.001 - 0.0015],
        rgba=[0.2, 0.45, 0.75, 1],
        contype=0,
        conaffinity=0,
    )
    spec.worldbody.add_site(
        name="feeder", pos=[x, y, TABLE_TOP], size=[0.01, 0.01, 0.01], rgba=[0.2, 0.45, 0.75, 1]
    )


def _add_blocks(spec: mujoco.MjSpec, config: SceneConfig, patch: BlockPatch) -> None:
    site = spec.worldbody.add_body(
        name="assembly_site",
        pos=[*config.assembly_position, TABLE_TOP],
        quat=yaw_quat(config.assembly_yaw),
    )
    site.add_geom(
        name="assembly_plate",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[patch.size[0] / 2.0 + 0.02, patch.size[1] / 2.0 + 0.02, 0.001],
        pos=[0, 0, 0.001 - 0.0015],
        rgba=[0.3, 0.32, 0.35, 1],
        contype=0,
        conaffinity=0,
    )
    site.add_site(name="assembly_site", size=[0.01, 0.01, 0.01], rgba=[0.9, 0.9, 0.2, 1])
    for index in patch.fixed:
        block = patch.blocks[index]
        spec.add_mesh(
            name=f"cell_{index}", uservert=prism_vertices(block.polygon, patch.slot_depth).ravel()
        )
        site.add_geom(
            name=f"cell_{index}",
            type=mujoco.mjtGeom.mjGEOM_MESH,
            meshname=f"cell_{index}",
            pos=[*block.centre, patch.slot_depth / 2.0],
            rgba=[0.62, 0.6, 0.56, 1],
            friction=[0.6, 0.005, 0.0001],
        )
    for k, index in enumerate(patch.targets):
        block = patch.blocks[index]
        spec.add_mesh(name=f"block_{k}", uservert=block.vertices.ravel())
        body = spec.worldbody.add_body(name=f"block_{k}", pos=[0, 0, 2.0 + k])
        body.add_freejoint(name=f"block_{k}")
        hue = [0.85, 0.33, 0.2, 1] if k == 0 else [0.85, 0.55 + 0.1 * (k % 3), 0.2, 1]
        body.add_geom(
            name=f"block_{k}",
            type=mujoco.mjtGeom.mjGEOM_MESH,
            meshname=f"block_{k}",
            density=block.mass / (block.area * block.height),
            rgba=hue,
            friction=[0.6, 0.005, 0.0001],
            condim=4,
        )
        target = spec.worldbody.add_site(
            name=f"target_{k}",
            size=[0.006, 0.006, 0.006],
            rgba=[0.1, 0.9, 0.1, 0.6],
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
        )
        target.group = 3


def build_scene(config: SceneConfig | None = None, **overrides: object) -> Scene:
    """Build and compile the work cell.

    Args:
        config: the parameters; default :class:`SceneConfig()`.
        **overrides: fields of :class:`SceneConfig` replacing those of ``config``.

    Raises:
        SceneSpecError, UnknownRobotError, BlockSpecError: invalid parameters.
    """
    base = config or SceneConfig()
    unknown = set(overrides) - set(SceneConfig.__dataclass_fields__)
    if unknown:
        raise SceneSpecError(
            f"unknown scene parameter(s) {sorted(unknown)}; accepted: "
            f"{sorted(SceneConfig.__dataclass_fields__)}"
        )
    config = SceneConfig(**{**base.__dict__, **overrides})
    patch = make_patch(config.block_seed, config.n_blocks)
    robot = Robot(config.robot, base_position=(0.0, 0.0, TABLE_TOP))
    spec = mujoco.MjSpec()
    spec.modelname = f"work_cell_{config.robot}"
    _add_world(spec)
    frame = spec.worldbody.add_frame(pos=[0.0, 0.0, TABLE_TOP])
    frame.attach_body(robot.spec().body("link0"), ROBOT_PREFIX, "")
    _add_feeder(spec, config, len(patch.targets))
    _add_blocks(spec, config, patch)
    if config.obstacle is not None:
        add_person(spec, config.obstacle)
    scene = Scene(config=config, patch=patch, robot=robot, model=spec.compile())
    apply_robot_model(
        scene.model, scene.arm_dof, scene.arm_actuators, scene.tcp_site, config.robot_model
    )
    scene.move_layout(scene.feeder_xy, scene.assembly_xy)
    return scene
