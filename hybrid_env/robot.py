"""The robot: one MJCF per arm, loaded both as a MuJoCo spec and as a Pinocchio model.

The MJCF files in ``hybrid_env/assets`` are the single source of truth. The gripper
(``gripper.xml``) is attached at the arm's ``flange`` site with :class:`mujoco.MjSpec`; the
Pinocchio model is built from the XML of that very spec (``pinocchio.buildModelFromMJCF``), with
the gripper's finger joint locked, so it is the 7-DoF arm carrying the gripper as a rigid payload.
Joint position, velocity and torque limits are read from the compiled model.

Frames: the Pinocchio model is expressed in the world frame of the work cell. The robot base
(``link0``) stands at ``base_position`` with the world's orientation. Quaternions are (w, x, y, z).
"""

from __future__ import annotations

import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin

from hybrid_env.errors import ModelFileError, UnknownRobotError
from hybrid_env.resources import asset_path
from skills import spatial

ROBOT_NAMES: tuple[str, ...] = ("iiwa7", "iiwa14")
ARM_JOINTS: tuple[str, ...] = tuple(f"joint{i}" for i in range(1, 8))
GRIPPER_PREFIX = "gripper/"
FINGER_JOINT = GRIPPER_PREFIX + "finger"
GRIPPER_ACTUATOR = GRIPPER_PREFIX + "open"
GRIPPER_OPEN = 1.0
"""Command (the gripper actuator's ``ctrl``) that opens the gripper fully."""
GRIPPER_CLOSED = 0.0
"""Command (the gripper actuator's ``ctrl``) that lets the elastic band close the gripper."""
TCP_SITE = GRIPPER_PREFIX + "tcp"
FLANGE_SITE = "flange"
VELOCITY_LIMITS_NUMERIC = "velocity_limits"
ASSET_DIR = asset_path()


def check_robot_name(name: str) -> str:
    """Return ``name`` if it is a supported robot, else raise :class:`UnknownRobotError`."""
    if name not in ROBOT_NAMES:
        raise UnknownRobotError(
            f"unknown robot {name!r}; accepted values: {', '.join(ROBOT_NAMES)}"
        )
    return name


def arm_spec(name: str, *, gripper: bool = True) -> mujoco.MjSpec:
    """A fresh MuJoCo spec of the arm ``name``, with the gripper attached at the flange.

    Args:
        name: ``"iiwa7"`` or ``"iiwa14"``.
        gripper: attach ``gripper.xml`` at the ``flange`` site (names prefixed ``gripper/``).
    """
    spec = mujoco.MjSpec.from_file(str(ASSET_DIR / f"{check_robot_name(name)}.xml"))
    if gripper:
        grip = mujoco.MjSpec.from_file(str(ASSET_DIR / "gripper.xml"))
        spec.site(FLANGE_SITE).attach_body(grip.body("gripper"), GRIPPER_PREFIX, "")
    return spec


def inline_frames(xml: str) -> str:
    """Fold every ``<frame>`` element of an MJCF string into the elements it holds.

    Pinocchio's MJCF parser skips ``<frame>`` (which ``MjSpec.attach`` creates). A frame's pose
    is composed into each child's ``pos``/``quat`` and the children replace the frame, so the
    kinematics are unchanged. Only ``pos`` and ``quat`` orientations are supported, which is all
    ``MjSpec.to_xml`` writes.
    """
    root = ET.fromstring(xml)

    def fold(parent: ET.Element) -> None:
        for index, child in enumerate(list(parent)):
            if child.tag != "frame":
                fold(child)
                continue
            f_pos = np.array(child.get("pos", "0 0 0").split(), dtype=float)
            f_quat = np.array(child.get("quat", "1 0 0 0").split(), dtype=float)
            f_quat /= np.linalg.norm(f_quat)
            parent.remove(child)
            for offset, grandchild in enumerate(list(child)):
                c_pos = np.array(grandchild.get("pos", "0 0 0").split(), dtype=float)
                c_quat = np.array(grandchild.get("quat", "1 0 0 0").split(), dtype=float)
                rotated = np.empty(3)
                mujoco.mju_rotVecQuat(rotated, c_pos, f_quat)
                grandchild.set("pos", " ".join(repr(float(v)) for v in f_pos + rotated))
                quat = spatial.multiply(f_quat, c_quat / np.linalg.norm(c_quat))
                grandchild.set("quat", " ".join(repr(float(v)) for v in quat))
                parent.insert(index + offset, grandchild)
            fold(parent)
            return

    fold(root)
    return ET.tostring(root, encoding="unicode")


@dataclass(frozen=True)
class JointLimits:
    """Limits of the seven arm joints, read from the MJCF.

    Attributes:
        lower: lower position limits (rad).
        upper: upper position limits (rad).
        velocity: velocity limits (rad/s).
        torque: torque limits (N·m), the motor actuators' ctrlrange.
    """

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    torque: np.ndarray

    def contains(self, q: np.ndarray) -> bool:
        """Whether joint positions ``q`` (rad) lie within the position limits."""
        q = np.asarray(q, dtype=float)
        return bool(np.all(q >= self.lower) and np.all(q <= self.upper))


def read_limits(model: mujoco.MjModel) -> JointLimits:
    """Read the arm's joint limits from a compiled MuJoCo model that contains the arm."""
    joint_ids = [model.joint(n).id for n in ARM_JOINTS]
    ranges = model.jnt_range[joint_ids]
    torque = np.empty(7)
    for i, joint_id in enumerate(joint_ids):
        motors = np.flatnonzero(
            (model.actuator_trntype == mujoco.mjtTrn.mjTRN_JOINT)
            & (model.actuator_trnid[:, 0] == joint_id)
        )
        if motors.size != 1:
            raise ModelFileError(
                f"joint {ARM_JOINTS[i]} needs exactly one motor, found {motors.size}"
            )
        torque[i] = model.actuator_ctrlrange[motors[0], 1]
    try:
        numeric = model.numeric(VELOCITY_LIMITS_NUMERIC)
    except KeyError as exc:
        raise ModelFileError(
            f"model lacks the custom numeric {VELOCITY_LIMITS_NUMERIC!r} (7 joint velocity limits)"
        ) from exc
    adr, size = int(numeric.adr[0]), int(numeric.size[0])
    if size != 7:
        raise ModelFileError(f"numeric {VELOCITY_LIMITS_NUMERIC!r} has {size} values, expected 7")
    velocity = np.array(model.numeric_data[adr : adr + size])
    return JointLimits(ranges[:, 0].copy(), ranges[:, 1].copy(), velocity, torque)


class Robot:
    """A KUKA LBR iiwa with the block gripper: MuJoCo spec, Pinocchio model and limits.

    Args:
        name: ``"iiwa7"`` or ``"iiwa14"``.
        base_position: world position of the robot base ``link0`` (m).
        finger_opening: the finger opening (m) at which the Pinocchio model locks the gripper's
            finger joint; it sets where the finger's 0.08 kg sit in the controller's model.
            The default is the closed gripper (the lower joint limit).

    Attributes:
        name: the robot name.
        base_position: world position of the base (m).
        limits: :class:`JointLimits` read from the model.
        model: the Pinocchio model (7 arm joints, world frame).
        data: a Pinocchio data object for ``model``.
        tcp_frame: Pinocchio frame id of the TCP (between the finger pads).
        flange_frame: Pinocchio frame id of the flange.
    """

    def __init__(
        self,
        name: str,
        base_position: tuple[float, float, float] | np.ndarray = (0.0, 0.0, 0.0),
        *,
        finger_opening: float = 0.005,
    ) -> None:
        self.name = check_robot_name(name)
        self.base_position = np.asarray(base_position, dtype=float).reshape(3)
        spec = arm_spec(name)
        compiled = spec.compile()
        self.limits = read_limits(compiled)
        self.model = self._pinocchio_model(spec.to_xml(), finger_opening)
        self.data = self.model.createData()
        self.tcp_frame = self.model.getFrameId(TCP_SITE)
        self.flange_frame = self.model.getFrameId(FLANGE_SITE)

    def spec(self) -> mujoco.MjSpec:
        """A fresh MuJoCo spec of this arm with its gripper, base at the origin."""
        return arm_spec(self.name)

    def _pinocchio_model(self, xml: str, finger_opening: float) -> pin.Model:
        with tempfile.NamedTemporaryFile("w", suffix=".xml", delete=True) as handle:
            handle.write(inline_frames(xml))
            handle.flush()
            full = pin.buildModelFromMJCF(handle.name)
        finger_id = full.getJointId(FINGER_JOINT)
        if finger_id >= full.njoints:
            raise ModelFileError(f"the Pinocchio model lacks the finger joint {FINGER_JOINT!r}")
        q_ref = pin.neutral(full)
        q_ref[full.joints[finger_id].idx_q] = finger_opening
        model = pin.buildReducedModel(full, [finger_id], q_ref)
        base = pin.SE3(np.eye(3), self.base_position)
        model.jointPlacements[1] = base * model.jointPlacements[1]
        for frame in model.frames:
            if frame.parentJoint == 0 and frame.name != "universe":
                frame.placement = base * frame.placement
        model.lowerPositionLimit = self.limits.lower.copy()
        model.upperPositionLimit = self.limits.upper.copy()
        model.velocityLimit = self.limits.velocity.copy()
        model.effortLimit = self.limits.torque.copy()
        model.name = self.name
        return model

    def tcp_pose(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World position (m) and orientation quaternion (w, x, y, z) of the TCP at ``q`` (rad)."""
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        placement = self.data.oMf[self.tcp_frame]
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, np.ascontiguousarray(placement.rotation).ravel())
        return placement.translation.copy(), quat
