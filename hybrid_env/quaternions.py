"""Quaternion and pose helpers of the simulator side (w, x, y, z), on MuJoCo's own routines."""

from __future__ import annotations

import mujoco
import numpy as np


def multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The product ``a ⊗ b`` (apply ``b``, then ``a``)."""
    out = np.empty(4)
    mujoco.mju_mulQuat(out, np.asarray(a, dtype=float), np.asarray(b, dtype=float))
    return out


def conjugate(q: np.ndarray) -> np.ndarray:
    """The conjugate, the inverse of a unit quaternion."""
    return np.array([q[0], -q[1], -q[2], -q[3]], dtype=float)


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The vector ``v`` (3,) rotated by the unit quaternion ``q``."""
    out = np.empty(3)
    mujoco.mju_rotVecQuat(out, np.asarray(v, dtype=float), np.asarray(q, dtype=float))
    return out


def from_matrix(rotation: np.ndarray) -> np.ndarray:
    """The unit quaternion of a rotation matrix (3, 3)."""
    out = np.empty(4)
    mujoco.mju_mat2Quat(out, np.ascontiguousarray(rotation, dtype=float).ravel())
    return out


def about_z(angle: float) -> np.ndarray:
    """The rotation by ``angle`` (rad) about the z axis."""
    return np.array([np.cos(angle / 2.0), 0.0, 0.0, np.sin(angle / 2.0)])


Pose = tuple[np.ndarray, np.ndarray]
"""A position (3,) in m and a unit quaternion (4,) (w, x, y, z)."""


def pose_inverse(pose: Pose) -> Pose:
    """The inverse of a rigid pose."""
    quat = np.empty(4)
    mujoco.mju_negQuat(quat, np.asarray(pose[1], dtype=float))
    position = np.empty(3)
    mujoco.mju_rotVecQuat(position, -np.asarray(pose[0], dtype=float), quat)
    return position, quat


def pose_multiply(a: Pose, b: Pose) -> Pose:
    """The pose ``a ∘ b`` (``b`` expressed in frame ``a``)."""
    position, quat = np.empty(3), np.empty(4)
    mujoco.mju_mulPose(
        position,
        quat,
        np.asarray(a[0], dtype=float),
        np.asarray(a[1], dtype=float),
        np.asarray(b[0], dtype=float),
        np.asarray(b[1], dtype=float),
    )
    return position, quat
