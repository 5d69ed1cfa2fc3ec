"""The work cell, assembled with :class:`mujoco.MjSpec`.

Floor, a table with the robot mounted on a pedestal plate in its middle, a feeder tray on the
robot's right where the next block lies (the blocks still to come wait in a row behind it, along
-x), and on its left an assembly site:
a base plate on which the fixed cells of a Voronoi patch stand, leaving the slots that the
robot's blocks fill. A front and a top camera.

Frames and units: world frame, z up, metres, radians; quaternions (w, x, y, z). The robot base
stands at ``(0, 0, TABLE_TOP)`` with the world's orientation; the table top is the plane
``z = TABLE_TOP``. Feeder and assembly-site positions are (x, y) on the table.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from hybrid_env.blocks import Block, BlockPatch, make_patch, prism_vertices
from hybrid_env.errors import SceneSpecError
from hybrid_env.robot import (
    ARM_JOINTS,
    FINGER_JOINT,
    GRIPPER_ACTUATOR,
    TCP_SITE,
    Robot,
    check_robot_name,
)

TABLE_TOP = 0.75
TABLE_X = (-0.7, 0.8)
TABLE_Y = (-1.0, 1.0)
MIN_BASE_DISTANCE = 0.3
"""Closest (m) a feeder or assembly-site centre may come to the robot base axis."""
ROBOT_PREFIX = "robot/"
HOME_Q = np.array([0.0, 0.6, 0.0, -1.4, 0.0, 1.14, 0.0])
"""Home configuration (rad): TCP about 0.5 m in front of the base, gripper pointing down."""
QUEUE_SPACING = 0.14
"""Distance (m) along -x between the feeder and each block waiting behind it."""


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


def yaw_quat(yaw: float) -> np.ndarray:
    """Quaternion (w, x, y, z) of a rotation by ``yaw`` (rad) about the world z axis."""
    return np.array([math.cos(yaw / 2.0), 0.0, 0.0, math.sin(yaw / 2.0)])


def slot_pose(
    block: Block, assembly_xy: np.ndarray | tuple[float, float], assembly_yaw: float
) -> tuple[np.ndarray, np.ndarray]:
    """World pose of ``block`` in its slot of a patch centred at ``assembly_xy`` (m) with yaw
    ``assembly_yaw`` (rad): position (m) of the block centre, quaternion (w, x, y, z)."""
    c, s = math.cos(assembly_yaw), math.sin(assembly_yaw)
    x, y = assembly_xy
    offset = np.array(
        [c * block.centre[0] - s * block.centre[1], s * block.centre[0] + c * block.centre[1]]
    )
    position = np.array([x + offset[0], y + offset[1], TABLE_TOP + block.height / 2.0])
    return position, yaw_quat(assembly_yaw)


def _on_table(name: str, value: tuple[float, float] | np.ndarray) -> np.ndarray:
    """``value`` as a (2,) array if it is a finite (x, y) at least 0.1 m inside the table edge
    and at least :data:`MIN_BASE_DISTANCE` from the robot base."""
    xy = np.asarray(value, dtype=float)
    if xy.shape != (2,) or not np.all(np.isfinite(xy)):
        raise SceneSpecError(f"{name} must be two finite numbers (x, y) in metres, got {value!r}")
    if not (TABLE_X[0] + 0.1 <= xy[0] <= TABLE_X[1] - 0.1) or not (
        TABLE_Y[0] + 0.1 <= xy[1] <= TABLE_Y[1] - 0.1
    ):
        raise SceneSpecError(
            f"{name} {tuple(xy)} is off the table: x must be in "
            f"[{TABLE_X[0] + 0.1}, {TABLE_X[1] - 0.1}] m and y in "
            f"[{TABLE_Y[0] + 0.1}, {TABLE_Y[1] - 0.1}] m"
        )
    if float(np.hypot(*xy)) < MIN_BASE_DISTANCE:
        raise SceneSpecError(
            f"{name} {tuple(xy)} is {np.hypot(*xy):.3f} m from the robot base; it must be at "
            f"least {MIN_BASE_DISTANCE} m away"
        )
    return xy


@dataclass(frozen=True)
class SceneConfig:
    """Parameters of the work cell.

    Attributes:
        robot: ``"iiwa14"`` or ``"iiwa7"``.
        n_blocks: how many blocks the robot places (see :func:`hybrid_env.blocks.make_patch`).
        block_seed: seed of the Voronoi patch (non-negative integer).
        feeder_position: (x, y) of the feeder centre on the table (m, world).
        assembly_position: (x, y) of the patch centre on the table (m, world).
        feeder_yaw: yaw (rad) of the blocks lying in the feeder.
        assembly_yaw: yaw (rad) of the patch; every target pose has this yaw.
    """

    robot: str = "iiwa14"
    n_blocks: int = 1
    block_seed: int = 0
    feeder_position: tuple[float, float] = (0.0, -0.6)
    assembly_position: tuple[float, float] = (0.0, 0.6)
    feeder_yaw: float = -1.0
    assembly_yaw: float = 0.0

    def __post_init__(self) -> None:
        check_robot_name(self.robot)
        for name in ("feeder_position", "assembly_position"):
            _on_table(name, getattr(self, name))
        for name in ("feeder_yaw", "assembly_yaw"):
            if not math.isfinite(getattr(self, name)):
                raise SceneSpecError(f"{name} must be a finite angle in radians")


@dataclass
class Scene:
    """A compiled work cell and the indices into it.

    Attributes:
        config: the parameters it was built from.
        patch: the Voronoi block patch.
        robot: the robot (its Pinocchio model is expressed in this scene's world frame).
        model: the compiled MuJoCo model.
        arm_qpos, arm_dof: qpos and dof addresses of the seven arm joints.
        arm_actuators: actuator ids of the seven arm motors.
        finger_qpos, finger_dof: qpos and dof address of the gripper's finger joint.
        gripper_actuator: id of the gripper's opening actuator (ctrl 1 opens, 0 closes).
        tcp_site: site id of the TCP.
        block_bodies: body ids of the blocks the robot places, in placement order.
        block_qpos: qpos address of each such block's free joint.
        robot_geoms: geom ids of the arm and the gripper.
        pad_geoms: geom ids of the gripper's foam pads.
        block_geoms: geom id of each placed block (one convex mesh each).
        feeder_xy: current (x, y) of the feeder (m, world); see :meth:`move_layout`.
        assembly_xy: current (x, y) of the patch centre (m, world).
    """

    config: SceneConfig
    patch: BlockPatch
    robot: Robot
    model: mujoco.MjModel
    arm_qpos: np.ndarray = field(init=False)
    arm_dof: np.ndarray = field(init=False)
    arm_actuators: np.ndarray = field(init=False)
    finger_qpos: int = field(init=False)
    finger_dof: int = field(init=False)
    gripper_actuator: int = field(init=False)
    tcp_site: int = field(init=False)
    block_bodies: np.ndarray = field(init=False)
    block_qpos: np.ndarray = field(init=False)
    robot_geoms: np.ndarray = field(init=False)
    pad_geoms: np.ndarray = field(init=False)
    block_geoms: np.ndarray = field(init=False)
    feeder_xy: np.ndarray = field(init=False)
    assembly_xy: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        m = self.model
        self.feeder_xy = np.array(self.config.feeder_position, dtype=float)
        self.assembly_xy = np.array(self.config.assembly_position, dtype=float)
        joints = [m.joint(ROBOT_PREFIX + name) for name in ARM_JOINTS]
        self.arm_qpos = np.array([int(j.qposadr[0]) for j in joints])
        self.arm_dof = np.array([int(j.dofadr[0]) for j in joints])
        self.arm_actuators = np.array(
            [m.actuator(f"{ROBOT_PREFIX}motor{i}").id for i in range(1, 8)]
        )
        finger = m.joint(ROBOT_PREFIX + FINGER_JOINT)
        self.finger_qpos = int(finger.qposadr[0])
        self.finger_dof = int(finger.dofadr[0])
        self.gripper_actuator = m.actuator(ROBOT_PREFIX + GRIPPER_ACTUATOR).id
        self.tcp_site = m.site(ROBOT_PREFIX + TCP_SITE).id
        self.block_bodies = np.array([m.body(f"block_{k}").id for k in range(self.n_blocks)])
        self.block_qpos = np.array(
            [int(m.jnt_qposadr[m.body_jntadr[b]]) for b in self.block_bodies]
        )
        robot_root = m.body(ROBOT_PREFIX + "link0").id
        self.robot_geoms = np.flatnonzero(
            np.isin(m.geom_bodyid, np.flatnonzero(m.body_rootid == m.body_rootid[robot_root]))
        )
        self.pad_geoms = np.array(
            [
                m.geom(ROBOT_PREFIX + "gripper/" + name).id
                for name in ("static_pad_a", "static_pad_b", "movable_pad")
            ]
        )
        self.block_geoms = np.array([m.geom(f"block_{k}").id for k in range(self.n_blocks)])

    @property
    def n_blocks(self) -> int:
        """Number of blocks the robot places."""
        return len(self.patch.targets)

    def target_pose(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """World pose of the slot of the ``k``-th placed block: position (m), quaternion (wxyz)."""
        block = self.patch.blocks[self.patch.targets[k]]
        return slot_pose(block, self.assembly_xy, self.config.assembly_yaw)

    def feeder_pose(self, slot: int) -> tuple[np.ndarray, np.ndarray]:
        """World pose of a block lying in the feeder (slot 0) or waiting behind it (slot > 0)."""
        x, y = self.feeder_xy
        height = self.patch.blocks[self.patch.targets[0]].height
        position = np.array([x - slot * QUEUE_SPACING, y, TABLE_TOP + height / 2.0])
        return position, yaw_quat(self.config.feeder_yaw)

    def move_layout(self, feeder_xy: np.ndarray, assembly_xy: np.ndarray) -> None:
        """Move the feeder and the assembly site on the table without recompiling the model.

        Args:
            feeder_xy: new (x, y) of the feeder (m, world).
            assembly_xy: new (x, y) of the patch centre (m, world).

        Raises:
            SceneSpecError: a position off the table.
        """
        feeder_xy = _on_table("feeder position", feeder_xy)
        assembly_xy = _on_table("assembly position", assembly_xy)
        m = self.model
        feeder_shift = feeder_xy - self.feeder_xy
        m.geom_pos[m.geom("feeder").id, :2] += feeder_shift
        m.site_pos[m.site("feeder").id, :2] += feeder_shift
        m.body_pos[m.body("assembly_site").id, :2] = assembly_xy
        self.feeder_xy = feeder_xy
        self.assembly_xy = assembly_xy
        for k in range(self.n_blocks):
            m.site_pos[m.site(f"target_{k}").id] = self.target_pose(k)[0]

    def reset(self, data: mujoco.MjData, q: np.ndarray | None = None) -> None:
        """Put the arm at ``q`` (default :data:`HOME_Q`) at rest, the gripper closed, and the
        blocks in the feeder and its queue; then run forward kinematics."""
        mujoco.mj_resetData(self.model, data)
        data.qpos[self.arm_qpos] = HOME_Q if q is None else q
        data.qpos[self.finger_qpos] = self.model.jnt_range[self.model.dof_jntid[self.finger_dof], 0]
        for k, adr in enumerate(self.block_qpos):
            position, quat = self.feeder_pose(k)
            data.qpos[adr : adr + 3] = position
            data.qpos[adr + 3 : adr + 7] = quat
        mujoco.mj_forward(self.model, data)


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
    scene = Scene(config=config, patch=patch, robot=robot, model=spec.compile())
    scene.move_layout(scene.feeder_xy, scene.assembly_xy)
    return scene
