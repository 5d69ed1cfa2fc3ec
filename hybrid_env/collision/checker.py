"""Collision checking of arm configurations in the work cell, with a clearance margin.

:class:`WorkCellChecker` answers "is joint configuration ``q`` collision free?" for the reach
planner (it implements :class:`skills.planning.MarginValidityChecker`). It places the arm at
``q`` on its own :class:`mujoco.MjData`, runs ``mj_kinematics`` and ``mj_collision`` (no
``mj_forward``: no dynamics are needed) and finds ``q`` valid when MuJoCo reports no contact.
Which pairs count and how the margin is applied: :mod:`hybrid_env.collision.model`.

Model and data: the checker works on its **own copy** of the scene's :class:`mujoco.MjModel`
(its collision bits and margins differ from the simulation's, which they must not disturb)
and its own :class:`mujoco.MjData`, never the env's. The copy follows
:meth:`hybrid_env.scene.Scene.move_layout`: every check notices a new ``scene.feeder_xy`` or
``scene.assembly_xy`` and copies the body and geom poses of the scene's model (where the fixed
cells are); blocks that are at the start layout are moved to the new feeder. The blocks' and the
finger's positions live in the checker's data: :meth:`WorkCellChecker.sync` puts them at the
scene's start layout (blocks in the feeder and the queue behind it, gripper closed) or copies
them from an env's :class:`mujoco.MjData`; call it whenever blocks have moved.

Held block: :meth:`WorkCellChecker.hold` fixes a block's pose relative to the TCP; every check
then sets that block's free-joint qpos from the TCP's forward kinematics (a second
``mj_kinematics`` pass) before ``mj_collision``.

Frames and units: world frame, metres, radians; quaternions (w, x, y, z). The TCP frame is the
gripper's ``tcp`` site (z the approach direction, y the closing direction).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from hybrid_env.collision.errors import (
    CollisionCheckError,
    FingerOpeningError,
    JointInputError,
    MarginError,
    PoseError,
    checked_margin,
)
from hybrid_env.collision.model import CheckerModel
from hybrid_env.collision.results import Contact, PathCheck
from hybrid_env.grasping import block_index, nominal_block_pose_in_tcp
from hybrid_env.scene import Scene
from skills.planning import densify
from skills.spatial import Pose, pose_multiply


class WorkCellChecker:
    """Collision checker of the arm (and a held block) in the work cell.

    Args:
        scene: the work cell (the checker copies its model; see the module docstring).
        held_block: index of a placed block held at its nominal grasp
            (:func:`nominal_block_pose_in_tcp`), or ``None``.

    Raises:
        UnknownBlockError: ``held_block`` is not a placed block's index.

    Calling the checker, ``checker(q, margin=m)``, tells whether the arm at ``q`` keeps at least
    ``m`` metres from the environment and does not penetrate itself. ``q`` must be a ``(7,)``
    float array of joint positions (rad) in :data:`hybrid_env.robot.ARM_JOINTS` order and
    ``m >= 0``; neither is validated there, for speed (the planner validates its inputs;
    :meth:`contacts` and :meth:`check_path` validate theirs). A check takes about 6 µs on the
    development machine, about 11 µs with a held block (``benchmarks.planning`` measures it).
    """

    def __init__(self, scene: Scene, *, held_block: int | None = None) -> None:
        self._scene = scene
        self._arm = slice(int(scene.arm_qpos[0]), int(scene.arm_qpos[0]) + 7)
        if not np.array_equal(scene.arm_qpos, np.arange(self._arm.start, self._arm.stop)):
            raise CollisionCheckError("the arm's joints are not contiguous in qpos")
        self._cell = CheckerModel(scene.model, scene.robot_geoms)
        self._model = model = self._cell.model
        self._data = mujoco.MjData(model)
        self._tcp_body = int(model.site_bodyid[scene.tcp_site])
        self._tcp_in_body = (
            model.site_pos[scene.tcp_site].copy(),
            model.site_quat[scene.tcp_site].copy(),
        )
        self._held: int | None = None
        self._held_in_body: Pose = (np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))
        self._block_position, self._block_quat = np.empty(3), np.empty(4)
        self._at_start_layout = True
        self._layout_seen: tuple[np.ndarray, np.ndarray] = (scene.feeder_xy, scene.assembly_xy)
        self.sync()
        if held_block is not None:
            self.hold(held_block)

    @property
    def scene(self) -> Scene:
        """The work cell checked against."""
        return self._scene

    @property
    def data(self) -> mujoco.MjData:
        """The checker's own data: the state of the last check (arm, blocks, finger), e.g. to
        inspect or render what it saw. Do not modify it."""
        return self._data

    @property
    def held_block(self) -> int | None:
        """Index of the held placed block, or ``None``."""
        return self._held

    def sync(self, data: mujoco.MjData | None = None) -> None:
        """Set the layout, the blocks' poses and the finger opening that the checks assume.

        Args:
            data: an env's data to copy the blocks' free-joint positions and the finger opening
                from; ``None`` puts the blocks at the scene's start layout (in the feeder and
                the queue behind it, at the scene's current feeder position) and closes the
                gripper, as :meth:`hybrid_env.scene.Scene.reset` does. The held block, if any,
                stays attached to the TCP.
        """
        scene, qpos = self._scene, self._data.qpos
        self._copy_layout()
        if data is None:
            finger = scene.model.dof_jntid[scene.finger_dof]
            qpos[scene.finger_qpos] = scene.model.jnt_range[finger, 0]
            self._place_blocks_at_start()
        else:
            qpos[scene.finger_qpos] = data.qpos[scene.finger_qpos]
            for adr in scene.block_qpos:
                qpos[adr : adr + 7] = data.qpos[adr : adr + 7]
        self._at_start_layout = data is None

    def hold(self, block: int, block_pose_in_tcp: Pose | None = None) -> None:
        """Attach placed block ``block`` to the TCP; it then moves with the arm in every check.

        Its geom counts as moving: it must keep the margin from the environment and not
        penetrate the arm; the gripper's fingers and pads are exempt. A block held before is
        released first. The finger opening is left as it is (see :meth:`sync` and
        :meth:`set_finger_opening`).

        Args:
            block: index of the placed block (0 to ``scene.n_blocks - 1``).
            block_pose_in_tcp: position (m) and quaternion (w, x, y, z) of the block frame in the
                TCP frame; default :func:`nominal_block_pose_in_tcp`.

        Raises:
            UnknownBlockError: ``block`` is not a placed block's index.
            PoseError: a non-finite position or a quaternion of norm 0.
        """
        index = block_index(self._scene, block)
        if block_pose_in_tcp is None:
            block_pose_in_tcp = nominal_block_pose_in_tcp(self._scene, index)
        position = np.array(block_pose_in_tcp[0], dtype=float)
        quat = np.array(block_pose_in_tcp[1], dtype=float)
        norm = float(np.linalg.norm(quat)) if quat.shape == (4,) else 0.0
        finite = position.shape == (3,) and bool(np.all(np.isfinite(position)))
        if not (finite and math.isfinite(norm) and norm > 1e-9):
            raise PoseError(
                "a block pose in the TCP frame is a finite position (3,) in m and a non-zero "
                f"quaternion (4,) (w, x, y, z); got {position.tolist()}, {quat.tolist()}"
            )
        self.release()
        self._held = index
        self._held_in_body = pose_multiply(self._tcp_in_body, (position, quat / norm))
        self._cell.set_held(self._scene.block_geoms[index], held=True)

    def release(self) -> None:
        """Detach the held block; it stays where the last check put it, as an obstacle."""
        if self._held is not None:
            self._cell.set_held(self._scene.block_geoms[self._held], held=False)
            self._held = None

    def set_finger_opening(self, opening: float) -> None:
        """Set the gripper's pad-to-pad opening (m) that the checks assume.

        Raises:
            FingerOpeningError: ``opening`` outside the finger joint's range.
        """
        scene = self._scene
        low, high = scene.model.jnt_range[scene.model.dof_jntid[scene.finger_dof]]
        if not low <= opening <= high:
            raise FingerOpeningError(
                f"finger opening {opening!r} m is outside the finger's range [{low}, {high}] m"
            )
        self._data.qpos[scene.finger_qpos] = opening

    def __call__(self, q: np.ndarray, *, margin: float = 0.0) -> bool:
        """Whether the arm at ``q`` (rad) keeps ``margin`` (m) from the environment and does
        not penetrate itself."""
        return self._collide(q, margin) == 0

    def contacts(self, q: np.ndarray, *, margin: float = 0.0) -> list[Contact]:
        """The pairs that make ``q`` invalid at ``margin``, closest first; empty if valid.

        Args:
            q: joint positions (rad), shape ``(7,)``.
            margin: clearance (m) asked of moving/environment pairs.

        Raises:
            JointInputError: ``q`` of the wrong shape or not finite.
            MarginError: ``margin`` negative or not finite.
        """
        vector = np.array(q, dtype=float)
        if vector.shape != (7,) or not np.all(np.isfinite(vector)):
            raise JointInputError(f"q must be 7 finite joint positions (rad), got {q!r}")
        count = self._collide(vector, checked_margin(margin))
        moving, cell = self._cell.moving, self._cell
        closest: dict[tuple[int, int], float] = {}
        for index in range(count):
            contact = self._data.contact[index]
            a, b = (int(g) for g in contact.geom)
            if not moving[a]:
                a, b = b, a
            closest[a, b] = min(float(contact.dist), closest.get((a, b), math.inf))
        found = [
            Contact(cell.geom_name(a), cell.geom_name(b), distance, bool(moving[b]))
            for (a, b), distance in closest.items()
        ]
        return sorted(found, key=lambda contact: contact.distance)

    def check_path(
        self, path: np.ndarray, *, max_step: float = 0.005, margin: float = 0.0
    ) -> PathCheck:
        """Check a joint path densely, e.g. one the robot executed.

        Consecutive rows are joined by straight joint-space segments, split so that no joint
        moves more than ``max_step`` between checked configurations (a path sampled at 1 kHz
        usually needs no extra points).

        Args:
            path: ``(N, 7)`` joint positions (rad), ``N >= 1``.
            max_step: the largest joint change (rad) between checked configurations.
            margin: clearance (m) asked of moving/environment pairs; 0 for the plain re-check.

        Raises:
            JointInputError: ``path`` of the wrong shape or not finite.
            MarginError: ``margin`` negative or not finite, or ``max_step`` not positive.
        """
        points = np.array(path, dtype=float)
        if points.ndim != 2 or points.shape[0] < 1 or points.shape[1] != 7:
            raise JointInputError(f"path has shape {points.shape}, expected (N >= 1, 7)")
        if not np.all(np.isfinite(points)):
            raise JointInputError("path has a NaN or infinite entry")
        margin = checked_margin(margin)
        if not (math.isfinite(max_step) and max_step > 0.0):
            raise MarginError(f"max_step is {max_step!r} rad, expected a finite value > 0")
        samples = densify(points, max_step)
        steps = np.max(np.abs(np.diff(points, axis=0)), axis=1, initial=0.0)
        row_sample = np.cumsum(np.maximum(1, np.ceil(steps / max_step)))
        for index, q in enumerate(samples):
            if self._collide(q, margin):
                waypoint = int(np.searchsorted(row_sample, index, side="right"))
                offending = tuple(self.contacts(q, margin=margin))
                return PathCheck(False, index + 1, waypoint, q.copy(), offending)
        return PathCheck(True, len(samples), None, None, ())

    def _collide(self, q: np.ndarray, margin: float) -> int:
        """Place the arm (and a held block), run the collision detection; the contact count."""
        model, data, scene = self._model, self._data, self._scene
        if scene.feeder_xy is not self._layout_seen[0] or (
            scene.assembly_xy is not self._layout_seen[1]
        ):
            self._follow_layout()
        if margin != self._cell.margin:
            self._cell.set_margin(margin)
        data.qpos[self._arm] = q
        mujoco.mj_kinematics(model, data)
        if self._held is not None:
            body = self._tcp_body
            position, quat = self._block_position, self._block_quat
            mujoco.mju_mulPose(
                position, quat, data.xpos[body], data.xquat[body], *self._held_in_body
            )
            adr = int(scene.block_qpos[self._held])
            data.qpos[adr : adr + 3] = position
            data.qpos[adr + 3 : adr + 7] = quat
            mujoco.mj_kinematics(model, data)
        mujoco.mj_collision(model, data)
        return int(data.ncon)

    def _follow_layout(self) -> None:
        """Take over a layout moved by ``scene.move_layout`` since the last check."""
        self._copy_layout()
        if self._at_start_layout:
            self._place_blocks_at_start()

    def _copy_layout(self) -> None:
        self._cell.copy_poses(self._scene.model)
        self._layout_seen = (self._scene.feeder_xy, self._scene.assembly_xy)

    def _place_blocks_at_start(self) -> None:
        qpos = self._data.qpos
        for k, adr in enumerate(self._scene.block_qpos):
            position, quat = self._scene.feeder_pose(k)
            qpos[adr : adr + 3] = position
            qpos[adr + 3 : adr + 7] = quat
