"""Camera perception in the envs: when the camera looks, and what the robot is told between
looks.

The overhead camera looks when the robot asks where the block or its slot is (a skill's
``perceive`` at an option's start, its conditions; the low-level env's observation at every env
step), at most once per simulated instant and block: one noisy capture
(:class:`~.sensor.DepthCamera`), one analysis (:class:`~.estimator.Estimator`). What each look
tells the robot:

- an object seen is reported where the estimator puts it, and remembered;
- the block while the gripper holds it (the gripper commanded closed and its fingers stopped
  :data:`HELD_OPENING` or more apart, both signals the robot has) is not looked for (the palm
  hides its top face, and the arm carries it out of view): it moves with the TCP, at the pose
  in the hand fixed when the gripper was commanded closed (:meth:`after_substep` notes the
  TCP pose then): where the camera last saw it relative to that TCP pose, except across the
  pads (TCP y), where the closing finger pushed it against the static pads as the grasp plans
  (:func:`hybrid_env.grasping.nominal_block_pose_in_tcp`); the nominal grasp when the block
  was never seen;
- an object hidden now (:class:`~hybrid_env.perception.errors.ObjectOccludedError`: the arm
  over it) is reported where it was last seen or held;
- an object not there (the table seen where it was expected), and one hidden but never seen
  in this episode, raise :class:`~hybrid_env.perception.errors.ObjectNotSeenError` with the
  estimator's reason.

``camera`` perception reports positions only (the identity quaternion); ``camera_pose`` adds
the yaw from the top face's outline (the held block: the hand's full orientation).
Frames and units: world frame, metres; quaternions (w, x, y, z).
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np

from hybrid_env.grasping import nominal_block_pose_in_tcp
from hybrid_env.perception.camera.estimator import Estimate, Estimator
from hybrid_env.perception.camera.model import CameraModel
from hybrid_env.perception.camera.sensor import DepthCamera
from hybrid_env.perception.errors import ObjectNotSeenError, ObjectOccludedError
from hybrid_env.perception.oracle import IDENTITY_QUAT, PerceivedPose
from hybrid_env.robot import GRIPPER_CLOSED, GRIPPER_OPEN
from hybrid_env.scene import Scene, yaw_quat
from skills import spatial

HELD_OPENING = 0.015
"""Pad-to-pad opening (m) above which a closed gripper holds something."""
TARGETS: tuple[str, ...] = ("block", "slot")
"""The objects the camera is asked about."""


class CameraPerception:
    """What the overhead camera tells the robot of the current block and its slot.

    Args:
        scene: the work cell (its camera is moved to the actual mount).
        data: the env's simulation state, which the camera renders.
        camera: the camera's calibration and mount error.
        with_yaw: estimate the yaw too (``camera_pose``).

    Attributes:
        seed, looks: the episode's noise seed and the number of looks so far (each look's
            noise is drawn from both).
        poses: per target, the last reported pose (x, y, z, qw, qx, qy, qz); NaN when none.
        confidence: per target, the last estimate's confidence.
        reasons: per target, why the last look did not see it ("" when it did).
        grip: the held block's pose in the TCP frame (position, quaternion); NaN when none.
        closing: the TCP pose (position, quaternion) when the gripper was last commanded
            closed; NaN while it is commanded open.
    """

    def __init__(
        self, scene: Scene, data: mujoco.MjData, camera: CameraModel, with_yaw: bool
    ) -> None:
        self._scene = scene
        self._data = data
        self.sensor = DepthCamera(scene.model, camera)
        self.estimator = Estimator(camera, scene.config, scene.patch)
        self.with_yaw = with_yaw
        self.seed = 0
        self.looks = 0
        self.look_time = -1.0
        self.block = -1
        self.poses = {target: np.full(7, np.nan) for target in TARGETS}
        self.confidence = dict.fromkeys(TARGETS, 0.0)
        self.reasons = dict.fromkeys(TARGETS, "")
        self.grip = np.full(7, np.nan)
        self.closing = np.full(7, np.nan)

    def reset(self, rng: np.random.Generator) -> None:
        """Forget the last episode; draw this episode's noise seed from ``rng``."""
        self.seed = int(rng.integers(2**31))
        self.looks = 0
        self.look_time = -1.0
        self._forget(-1)

    def _forget(self, block: int) -> None:
        self.block = block
        self.grip[:] = np.nan
        self.closing[:] = np.nan
        for target in TARGETS:
            self.poses[target][:] = np.nan
            self.confidence[target] = 0.0
            self.reasons[target] = ""

    def _commanded_closed(self) -> bool:
        closing = (GRIPPER_OPEN + GRIPPER_CLOSED) / 2.0
        return bool(self._data.ctrl[self._scene.gripper_actuator] < closing)

    def held(self) -> bool:
        """Whether the gripper holds something: commanded closed, fingers stopped apart."""
        opening = self._data.qpos[self._scene.finger_qpos]
        return self._commanded_closed() and bool(opening > HELD_OPENING)

    def after_substep(self) -> None:
        """Note the TCP pose when the gripper is commanded closed (forget it when open)."""
        if not self._commanded_closed():
            self.closing[:] = np.nan
        elif np.isnan(self.closing[0]):
            self.closing[:] = np.concatenate(self._tcp())

    def _tcp(self) -> tuple[np.ndarray, np.ndarray]:
        scene, data = self._scene, self._data
        return data.site_xpos[scene.tcp_site].copy(), spatial.from_matrix(
            data.site_xmat[scene.tcp_site]
        )

    def look(self, k: int) -> None:
        """Capture and analyse an image for block ``k`` unless one was taken at this instant."""
        if k != self.block:
            self._forget(k)
        elif self.look_time == self._data.time:
            return
        self.look_time = float(self._data.time)
        rng = np.random.default_rng([self.seed, self.looks])
        self.looks += 1
        depth = self.sensor.capture(self._data, rng).depth
        try:
            view = self.estimator.view(depth)
        except ObjectNotSeenError as error:
            self.reasons = dict.fromkeys(TARGETS, str(error))
            return
        self._update("slot", lambda: view.slot(k, yaw=self.with_yaw))
        if self.held():
            self._hold(k)
            return
        self.grip[:] = np.nan
        last = self.poses["block"][:2]
        near = None if np.isnan(last[0]) else last
        self._update("block", lambda: view.block(k, near=near, yaw=self.with_yaw))

    def _update(self, target: str, estimate: Callable[[], Estimate]) -> None:
        try:
            seen = estimate()
        except ObjectNotSeenError as error:
            self.reasons[target] = str(error)
            if not isinstance(error, ObjectOccludedError):
                self.poses[target][:] = np.nan
            return
        quat = yaw_quat(seen.yaw) if self.with_yaw else IDENTITY_QUAT
        self.poses[target][:] = np.concatenate([seen.position, quat])
        self.confidence[target] = seen.confidence
        self.reasons[target] = ""

    def _hold(self, k: int) -> None:
        """Report the held block ``k`` with the TCP, at its pose in the hand (see the module
        documentation)."""
        tcp = self._tcp()
        if np.isnan(self.grip[0]):
            position, quat = nominal_block_pose_in_tcp(self._scene, k)
            seen = self.poses["block"]
            closing = self.closing if not np.isnan(self.closing[0]) else np.concatenate(tcp)
            if not np.isnan(seen[0]):
                at_closing = spatial.pose_inverse((closing[:3], closing[3:]))
                in_hand = spatial.pose_multiply(at_closing, (seen[:3], seen[3:]))
                position[[0, 2]] = in_hand[0][[0, 2]]
                quat = in_hand[1] if self.with_yaw else quat
            self.grip[:] = np.concatenate([position, quat])
        position, quat = spatial.pose_multiply(tcp, (self.grip[:3], self.grip[3:]))
        quat = quat if self.with_yaw else IDENTITY_QUAT
        self.poses["block"][:] = np.concatenate([position, quat])
        self.reasons["block"] = ""

    def perceive(self, target: str, k: int) -> PerceivedPose:
        """What the camera tells now of placed block ``k`` (``"block"``) or its ``"slot"``.

        Raises:
            ObjectNotSeenError: not seen in this episode; the message says why.
        """
        self.look(k)
        pose = self.poses[target]
        if np.isnan(pose[0]):
            raise ObjectNotSeenError(self.reasons[target] or f"{target} {k}: never seen")
        return PerceivedPose(pose[:3].copy(), pose[3:].copy(), self.with_yaw)

    def close(self) -> None:
        """Release the sensor's renderer."""
        self.sensor.close()
