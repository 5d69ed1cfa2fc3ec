"""Quaternion helpers of the simulator side (w, x, y, z), on MuJoCo's own routines."""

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


def about_z(angle: float) -> np.ndarray:
    """The rotation by ``angle`` (rad) about the z axis."""
    return np.array([np.cos(angle / 2.0), 0.0, 0.0, np.sin(angle / 2.0)])
