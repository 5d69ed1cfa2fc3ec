r"""Collision checking of arm configurations in the work cell, with a clearance margin.

:class:`WorkCellChecker` answers "is joint configuration ``q`` collision free?" for the reach
planner (it implements :class:`skills.planning.MarginValidityChecker`). It places the arm at
``q`` on its own :class:`mujoco.MjData`, runs ``mj_kinematics`` and ``mj_collision`` (no
``mj_forward``: no dynamics are needed) and finds ``q`` valid when MuJoCo reports no contact.
What may touch what:

======================================  =====================================================
pair                                    invalid when its signed distance :math:`d` (m) is
======================================  =====================================================
moving geom vs environment geom         :math:`d < \text{margin}`
moving geom vs moving geom (self)       :math:`d < 0`: must merely not penetrate
environment vs environment              never (blocks resting on the table, in their slots)
held block vs gripper fingers and pads  never (they hold it)
======================================  =====================================================

The *moving* geoms are the arm's links, the gripper and, while one is held, the held block.
The *environment* is every other geom that collides in the scene: the table, the pedestal,
the floor, the fixed Voronoi cells of the assembly site and the blocks that are not held. The
feeder tray and the assembly base plate are visual plates flush with the table top (0.5 mm
above it) without collision geometry, so the table stands for them. Adjacent links never
collide: MuJoCo filters parent-child bodies and the MJCF excludes link0–link1.

How the table above is realised, so that a check is one ``mj_collision`` call and a count:

- Collision bitmasks (``contype``/``conaffinity``) in the checker's model copy: environment
  geoms ``1/0`` (so environment pairs are never even tested), arm and gripper ``2/7``, the
  gripper's fingers and pads ``2/3``, a held block ``4/1``. A pair is tested when one geom's
  contype meets the other's conaffinity, which gives exactly the pairs of the table.
- The margin as MuJoCo geom margins on the **environment** geoms. MuJoCo reports a pair closer
  than the larger margin of its two geoms, so moving/environment pairs are reported below
  ``margin`` and self pairs (both margins 0) only when they penetrate; broad and mid phase still
  discard far pairs. The margins are written only when a call asks for a different margin than
  the previous one (a planning query asks for the same one thousands of times). The alternative,
  ``mj_geomDistance`` for each of the about 200 moving/environment pairs, costs about 0.6 µs per
  pair: over 100 µs per check instead of about 6 µs.
- After every change of those geom values the per-body aggregates that MuJoCo's broad and mid
  phase filter with (``body_contype``, ``body_conaffinity``: the OR of the body's geoms;
  ``body_margin``: their largest ``margin + gap``) are recomputed. The compiler derives them
  once; left stale, a run-time geom margin is silently ignored wherever the mid phase prunes a
  multi-geom body (the world, the gripper) first.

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

import copy
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from hybrid_env.errors import HybridEnvError
from hybrid_env.grasping import block_index, nominal_block_pose_in_tcp
from hybrid_env.robot import GRIPPER_PREFIX
from hybrid_env.scene import ROBOT_PREFIX, TABLE_TOP, TABLE_X, TABLE_Y, Scene
from skills.planning import densify
from skills.spatial import Pose, pose_multiply

_ENVIRONMENT_BIT, _ARM_BIT, _HELD_BIT = 1, 2, 4
HOLDING_GEOMS: tuple[str, ...] = tuple(
    ROBOT_PREFIX + GRIPPER_PREFIX + name
    for name in (
        "static_finger_a",
        "static_finger_b",
        "static_pad_a",
        "static_pad_b",
        "movable_finger",
        "movable_pad",
    )
)
"""The gripper geoms that touch a held block by design; exempt from checks against it."""


class CollisionCheckError(HybridEnvError, ValueError):
    """Invalid input to :class:`WorkCellChecker`."""


class JointInputError(CollisionCheckError):
    """A joint configuration or path of the wrong shape or with a non-finite value."""


class MarginError(CollisionCheckError):
    """A negative or non-finite clearance margin or step."""


class PoseError(CollisionCheckError):
    """A held-block pose that is not a finite position and a non-zero quaternion."""


class FingerOpeningError(CollisionCheckError):
    """A finger opening outside the finger joint's range."""


@dataclass(frozen=True)
class Contact:
    """One offending pair of geoms.

    Attributes:
        first: name of the moving geom (for an environment pair), else of the first geom.
        second: name of the other geom.
        distance: signed distance (m); negative is penetration.
        self_collision: whether both geoms move with the arm (the pair must not penetrate);
            otherwise it is a moving/environment pair that must keep the margin.
    """

    first: str
    second: str
    distance: float
    self_collision: bool

    def __str__(self) -> str:
        kind = "self-collision" if self.self_collision else "collision"
        return f"{kind} {self.first} / {self.second} at {1000.0 * self.distance:+.1f} mm"


@dataclass(frozen=True)
class PathCheck:
    """Result of :meth:`WorkCellChecker.check_path`.

    Attributes:
        collision_free: whether every checked configuration is valid.
        samples: how many configurations were checked.
        waypoint: index of the path row at or before the first invalid configuration, or
            ``None`` when the path is free.
        q: the first invalid configuration (rad), or ``None``.
        contacts: the offending pairs at ``q``, closest first.
    """

    collision_free: bool
    samples: int
    waypoint: int | None
    q: np.ndarray | None
    contacts: tuple[Contact, ...]

    @property
    def reason(self) -> str:
        """The outcome in words."""
        if self.q is None:
            return f"collision free ({self.samples} configurations checked)"
        pairs = "; ".join(str(contact) for contact in self.contacts)
        return f"collision after waypoint {self.waypoint}: {pairs}; q = {self.q.tolist()}"


def _geom_name(model: mujoco.MjModel, geom: int) -> str:
    name = model.geom(geom).name
    return name or f"{model.body(model.geom_bodyid[geom]).name or 'world'}/geom{geom}"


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
        self._model = copy.copy(scene.model)
        self._data = mujoco.MjData(self._model)
        model = self._model
        self._arm = slice(int(scene.arm_qpos[0]), int(scene.arm_qpos[0]) + 7)
        if not np.array_equal(scene.arm_qpos, np.arange(self._arm.start, self._arm.stop)):
            raise CollisionCheckError("the arm's joints are not contiguous in qpos")
        collides = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
        robot = np.zeros(model.ngeom, dtype=bool)
        robot[scene.robot_geoms] = True
        holding = [model.geom(name).id for name in HOLDING_GEOMS]
        self._environment = collides & ~robot
        """Mask of the geoms that get the margin: colliding, neither arm nor held block."""
        self._moving = robot
        model.geom_contype[self._environment] = _ENVIRONMENT_BIT
        model.geom_conaffinity[self._environment] = 0
        model.geom_contype[robot] = _ARM_BIT
        model.geom_conaffinity[robot] = _ENVIRONMENT_BIT | _ARM_BIT | _HELD_BIT
        model.geom_conaffinity[holding] = _ENVIRONMENT_BIT | _ARM_BIT
        model.geom_margin[:] = 0.0
        self._margin_now = 0.0
        self._refresh_bodies()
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
        self._set_held_flags(index, held=True)

    def release(self) -> None:
        """Detach the held block; it stays where the last check put it, as an obstacle."""
        if self._held is not None:
            self._set_held_flags(self._held, held=False)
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
        count = self._collide(vector, _checked_margin(margin))
        moving, model = self._moving, self._model
        closest: dict[tuple[int, int], float] = {}
        for index in range(count):
            contact = self._data.contact[index]
            a, b = (int(g) for g in contact.geom)
            if not moving[a]:
                a, b = b, a
            closest[a, b] = min(float(contact.dist), closest.get((a, b), math.inf))
        found = [
            Contact(_geom_name(model, a), _geom_name(model, b), distance, bool(moving[b]))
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
        margin = _checked_margin(margin)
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
        if margin != self._margin_now:
            model.geom_margin[self._environment] = margin
            self._margin_now = margin
            self._refresh_bodies()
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

    def _set_held_flags(self, block: int, *, held: bool) -> None:
        """Make block ``block``'s geom moving (held) or part of the environment."""
        geom = self._scene.block_geoms[block]
        model = self._model
        model.geom_contype[geom] = _HELD_BIT if held else _ENVIRONMENT_BIT
        model.geom_conaffinity[geom] = _ENVIRONMENT_BIT if held else 0
        model.geom_margin[geom] = 0.0 if held else self._margin_now
        self._environment[geom] = not held
        self._moving[geom] = held
        self._refresh_bodies()

    def _refresh_bodies(self) -> None:
        """Recompute the per-body aggregates that MuJoCo's broad and mid phase filter with.

        The compiler stores, per body, the OR of its geoms' ``contype`` and ``conaffinity`` and
        the largest ``margin + gap``; changing geom values at run time leaves them stale (a
        geom margin would then be ignored wherever the mid phase prunes first).
        """
        model = self._model
        bodies = model.geom_bodyid
        model.body_contype[:] = 0
        model.body_conaffinity[:] = 0
        model.body_margin[:] = 0.0
        np.bitwise_or.at(model.body_contype, bodies, model.geom_contype)
        np.bitwise_or.at(model.body_conaffinity, bodies, model.geom_conaffinity)
        np.maximum.at(model.body_margin, bodies, model.geom_margin + model.geom_gap)

    def _follow_layout(self) -> None:
        """Take over a layout moved by ``scene.move_layout`` since the last check."""
        self._copy_layout()
        if self._at_start_layout:
            self._place_blocks_at_start()

    def _copy_layout(self) -> None:
        source, target = self._scene.model, self._model
        for name in ("body_pos", "body_quat", "geom_pos", "geom_quat"):
            getattr(target, name)[:] = getattr(source, name)
        self._layout_seen = (self._scene.feeder_xy, self._scene.assembly_xy)

    def _place_blocks_at_start(self) -> None:
        qpos = self._data.qpos
        for k, adr in enumerate(self._scene.block_qpos):
            position, quat = self._scene.feeder_pose(k)
            qpos[adr : adr + 3] = position
            qpos[adr + 3 : adr + 7] = quat


def _checked_margin(margin: object) -> float:
    if (
        isinstance(margin, bool)
        or not isinstance(margin, int | float | np.floating)
        or not math.isfinite(margin)
        or margin < 0.0
    ):
        raise MarginError(f"margin is {margin!r} m, expected a finite value >= 0")
    return float(margin)


def sample_free_configurations(
    checker: WorkCellChecker,
    count: int,
    rng: np.random.Generator,
    *,
    margin: float = 0.0,
    min_tcp_height: float = 0.05,
    max_draws: int = 100_000,
) -> np.ndarray:
    """Draw random arm configurations that are valid and hold the TCP above the table.

    Joint positions are drawn uniformly within the limits and kept when the checker finds them
    valid at ``margin`` and the TCP lies over the table top (inside its x-y extent) at least
    ``min_tcp_height`` above it: configurations "near the workspace", for planning queries and
    episode starts.

    Args:
        checker: the work cell's checker, in the state (blocks, held block) to sample for.
        count: how many configurations to return.
        rng: the random generator; the same seed gives the same configurations.
        margin: clearance (m) each configuration keeps from the environment.
        min_tcp_height: least height (m) of the TCP above the table top.
        max_draws: give up after this many draws.

    Returns:
        ``(count, 7)`` joint positions (rad).

    Raises:
        MarginError: ``margin`` or ``min_tcp_height`` negative or not finite.
        CollisionCheckError: fewer than ``count`` found in ``max_draws`` draws.
    """
    margin = _checked_margin(margin)
    _checked_margin(min_tcp_height)
    robot = checker.scene.robot
    found: list[np.ndarray] = []
    for _ in range(max_draws):
        if len(found) == count:
            break
        q = rng.uniform(robot.limits.lower, robot.limits.upper)
        if not checker(q, margin=margin):
            continue
        x, y, z = robot.tcp_pose(q)[0]
        over_table = TABLE_X[0] < x < TABLE_X[1] and TABLE_Y[0] < y < TABLE_Y[1]
        if over_table and z >= TABLE_TOP + min_tcp_height:
            found.append(q)
    if len(found) < count:
        raise CollisionCheckError(
            f"found {len(found)} of {count} valid configurations above the table in "
            f"{max_draws} draws (margin {margin} m)"
        )
    return np.array(found).reshape(count, 7)
