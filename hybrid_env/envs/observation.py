"""The low-level env's observation: its space and how it is built from the simulation state.

The observation table is in :class:`~hybrid_env.envs.assembly.IiwaBlockAssemblyEnv`'s
docstring. Block and slot enter it only through the perception model (an oracle, or the
overhead camera's :class:`~hybrid_env.perception.camera.perception.CameraPerception`, which
looks at every observation); ``achieved_goal`` and ``desired_goal`` are the true block pose and
its true target pose. The ``rgbd`` observation mode adds the overhead camera's image
(:mod:`hybrid_env.envs.images`).

Frames and units: world frame unless a name says otherwise (``*_in_tcp``: the TCP frame);
metres, radians; quaternions (w, x, y, z).
"""

from __future__ import annotations

import mujoco
import numpy as np
from gymnasium import spaces

from hybrid_env.envs.arguments import EnvSpecError
from hybrid_env.envs.images import IMAGE_KEY, ImageObserver
from hybrid_env.perception import CAMERA_MODES, PerceivedPose, Perception, PerceptionSpecError
from hybrid_env.perception.camera.calibration_file import load_camera
from hybrid_env.perception.camera.model import CameraModel
from hybrid_env.perception.camera.perception import CameraPerception
from hybrid_env.scene import Scene
from skills import spatial as quat

OBSERVATION_SIZE = 49
"""Length of the ``observation`` vector."""
GOAL_SIZE = 7
"""Length of a goal: position (3, m) then quaternion (4, w-x-y-z)."""


def observation_space(images: ImageObserver | None = None) -> spaces.Dict:
    """``Dict`` of ``observation`` (49,), ``achieved_goal`` (7,) and ``desired_goal`` (7,),
    plus the image (:data:`~hybrid_env.envs.images.IMAGE_KEY`) of ``images`` when given."""
    entries: dict[str, spaces.Space] = {
        "observation": spaces.Box(-np.inf, np.inf, (OBSERVATION_SIZE,), np.float64),
        "achieved_goal": spaces.Box(-np.inf, np.inf, (GOAL_SIZE,), np.float64),
        "desired_goal": spaces.Box(-np.inf, np.inf, (GOAL_SIZE,), np.float64),
    }
    if images is not None:
        entries[IMAGE_KEY] = images.space()
    return spaces.Dict(entries)


def block_pose(scene: Scene, data: mujoco.MjData, k: int) -> tuple[np.ndarray, np.ndarray]:
    """True world pose of placed block ``k``: position (m) and quaternion (w, x, y, z), copies."""
    body = scene.block_bodies[k]
    return data.xpos[body].copy(), data.xquat[body].copy()


class Observer:
    """Tells the env's agent and skills about the state: the observation, the perceived poses.

    Block and slot poses pass through the perception model with the episode's errors, or, with
    a camera mode, through the overhead camera (the scene's camera moved to its actual mount).

    Args:
        scene: the work cell.
        data: the env's simulation state (after forward kinematics).
        perception: the perception model.
        mount_error: (6,) the camera's actual mount relative to its calibration: translation
            (m, world) then rotation vector (rad, camera frame); camera modes only.
        calibration: a calibration file whose extrinsics the estimator uses instead of the
            nominal mount (:func:`~hybrid_env.perception.camera.calibration_file.load_camera`);
            camera modes only.
        image_size: (height, width) of the ``rgbd`` observation's image (pixels); None for
            the ``state`` observation.

    Raises:
        PerceptionSpecError: a mount error that is not six finite numbers, a mount error or a
            calibration without a camera mode, a calibration of another camera.
        FileFormatError: an invalid calibration file.

    Attributes:
        block_error, slot_error: the episode's perception errors (m) of the block and its slot.
        camera: the camera perception (camera modes), else None.
        images: the camera's images (``rgbd`` mode), else None.
    """

    def __init__(
        self,
        scene: Scene,
        data: mujoco.MjData,
        perception: Perception,
        mount_error: tuple[float, ...] = (0.0,) * 6,
        calibration: str | None = None,
        image_size: tuple[int, int] | None = None,
    ) -> None:
        self._scene = scene
        self._data = data
        self._perception = perception
        self.block_error = np.zeros(3)
        self.slot_error = np.zeros(3)
        self.camera: CameraPerception | None = None
        if perception.mode not in CAMERA_MODES and (
            np.any(np.asarray(mount_error) != 0.0) or calibration is not None
        ):
            raise PerceptionSpecError(
                f"camera_mount_error and camera_calibration apply to the camera perceptions "
                f"({', '.join(CAMERA_MODES)}) only, got perception {perception.mode!r}"
            )
        mount = tuple(np.ravel(np.asarray(mount_error, dtype=float)))
        # the images' camera first: the camera perception then sets the field of view it uses
        self.images = None if image_size is None else ImageObserver(scene.model, image_size, mount)
        if perception.mode in CAMERA_MODES:
            model = CameraModel(mount_error=mount)
            if calibration is not None:
                model = load_camera(calibration, model)
            self.camera = CameraPerception(scene, data, model, perception.mode == "camera_pose")

    def draw_errors(self, rng: np.random.Generator) -> None:
        """Draw the episode's perception errors: the block's first, then the slot's (the
        camera's noise seed with a camera mode, then the image noise seed in ``rgbd`` mode)."""
        self.block_error = self._perception.draw_error(rng)
        self.slot_error = self._perception.draw_error(rng)
        if self.camera is not None:
            self.camera.reset(rng)
        if self.images is not None:
            self.images.reset(rng)

    def perceive(self, target: str, k: int) -> PerceivedPose:
        """What the perception model reports now of placed block ``k`` (``"block"``) or of its
        ``"slot"``.

        Raises:
            EnvSpecError: another target name.
            ObjectNotSeenError: a camera mode, and the camera has not seen it in this episode.
        """
        if target not in ("block", "slot"):
            raise EnvSpecError(f"unknown perception target {target!r}; accepted: block, slot")
        if self.camera is not None:
            return self.camera.perceive(target, k)
        if target == "block":
            return self._oracle(target, block_pose(self._scene, self._data, k))
        return self._oracle(target, self._scene.target_pose(k))

    def _oracle(self, target: str, pose: tuple[np.ndarray, np.ndarray]) -> PerceivedPose:
        """What the perception model reports of the ``"block"`` or ``"slot"`` at its true
        ``pose`` (position m, quaternion w-x-y-z) with the episode's error (no camera)."""
        error = self.block_error if target == "block" else self.slot_error
        return self._perception.observe(*pose, error)

    def after_substep(self) -> None:
        """After each physics step: the camera perception notes a closing of the gripper."""
        if self.camera is not None:
            self.camera.after_substep()

    def close(self) -> None:
        """Release the cameras' renderers."""
        if self.camera is not None:
            self.camera.close()
        if self.images is not None:
            self.images.close()

    def observe(self, k: int) -> dict[str, np.ndarray]:
        """The observation of the state now while placed block ``k`` is being placed."""
        scene, data = self._scene, self._data
        tcp_pos = data.site_xpos[scene.tcp_site].copy()
        tcp_quat = np.empty(4)
        mujoco.mju_mat2Quat(tcp_quat, data.site_xmat[scene.tcp_site])
        tcp_vel = np.empty(6)
        mujoco.mj_objectVelocity(
            scene.model, data, mujoco.mjtObj.mjOBJ_SITE, scene.tcp_site, tcp_vel, 0
        )
        block_pos, block_quat = block = block_pose(scene, data, k)
        slot_pos, slot_quat = slot = scene.target_pose(k)
        if self.camera is None:
            seen_block, seen_slot = self._oracle("block", block), self._oracle("slot", slot)
        else:
            seen_block, seen_slot = self.perceive("block", k), self.perceive("slot", k)
        inverse = quat.conjugate_tuple(quat.quaternion_tuple(tcp_quat))
        block_in_tcp = quat.rotate_tuple(inverse, quat.vector_tuple(seen_block.position - tcp_pos))
        quat_in_tcp = quat.multiply_tuple(inverse, quat.quaternion_tuple(seen_block.quat))
        observation = np.concatenate(
            [
                data.qpos[scene.arm_qpos],
                data.qvel[scene.arm_dof],
                tcp_pos,
                tcp_quat,
                tcp_vel[3:],
                tcp_vel[:3],
                [data.qpos[scene.finger_qpos]],
                block_in_tcp,
                quat_in_tcp,
                seen_block.position,
                seen_block.quat,
                seen_slot.position,
                seen_slot.quat,
            ]
        )
        obs = {
            "observation": observation,
            "achieved_goal": np.concatenate([block_pos, block_quat]),
            "desired_goal": np.concatenate([slot_pos, slot_quat]),
        }
        if self.images is not None:
            obs[IMAGE_KEY] = self.images.observe(data)
        return obs
