"""Goal-based success and rewards of the block-assembly env, vectorised for HER relabelling.

A goal is a block pose: position (3, m, world) followed by a quaternion (4, w-x-y-z). Success
needs the block within :data:`POSITION_TOLERANCE` and :data:`ORIENTATION_TOLERANCE` of its
target, at rest and released (not touching the gripper); the last two are facts of the
transition, carried in ``info`` (``block_at_rest``, ``released``), so that
``compute_reward(achieved_goal, desired_goal, info)`` gives exactly the reward of ``step``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

POSITION_TOLERANCE = 0.005
"""Largest position error (m) of a successful placement."""

ORIENTATION_TOLERANCE = np.radians(5.0)
"""Largest orientation error (rad) of a successful placement."""

REWARD_TYPES: tuple[str, ...] = ("sparse", "dense")

DENSE_POSITION_SCALE = 0.1
"""Position error (m) that costs 1 in the dense reward (an orientation error of π costs 1)."""


def pose_errors(achieved: np.ndarray, desired: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position error (m) and orientation error (rad) between goal arrays of shape (..., 7)."""
    achieved = np.asarray(achieved, dtype=float)
    desired = np.asarray(desired, dtype=float)
    if achieved.ndim == 1 and desired.ndim == 1:
        return _pose_errors_one(achieved, desired)
    position = np.linalg.norm(achieved[..., :3] - desired[..., :3], axis=-1)
    dot = np.abs(np.sum(achieved[..., 3:7] * desired[..., 3:7], axis=-1))
    norms = np.linalg.norm(achieved[..., 3:7], axis=-1) * np.linalg.norm(desired[..., 3:7], axis=-1)
    orientation = 2.0 * np.arccos(np.clip(dot / norms, 0.0, 1.0))
    return position, orientation


def _pose_errors_one(achieved: np.ndarray, desired: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`pose_errors` of one pair of goals (7,) on Python floats, for the env's every step:
    the same operations in the same order as numpy's reductions over so few elements, so the
    same numbers to the bit."""
    a = achieved.tolist()
    d = desired.tolist()
    ex, ey, ez = a[0] - d[0], a[1] - d[1], a[2] - d[2]
    position = math.sqrt(ex * ex + ey * ey + ez * ez)
    dot = abs(a[3] * d[3] + a[4] * d[4] + a[5] * d[5] + a[6] * d[6])
    norms = math.sqrt(a[3] * a[3] + a[4] * a[4] + a[5] * a[5] + a[6] * a[6]) * math.sqrt(
        d[3] * d[3] + d[4] * d[4] + d[5] * d[5] + d[6] * d[6]
    )
    orientation = 2.0 * np.arccos(min(max(dot / norms, 0.0), 1.0))
    return np.float64(position), np.float64(orientation)


def _info_flag(
    info: Mapping[str, Any] | Sequence[Mapping[str, Any]] | None, key: str, shape: tuple[int, ...]
) -> np.ndarray:
    """A boolean array of ``info[key]`` for one info dict or a batch of them (default True)."""
    if info is None:
        return np.ones(shape, dtype=bool)
    if isinstance(info, Mapping):
        return np.full(shape, bool(info.get(key, True)))
    return np.array([bool(item.get(key, True)) for item in info], dtype=bool).reshape(shape)


def is_success(
    achieved: np.ndarray,
    desired: np.ndarray,
    info: Mapping[str, Any] | Sequence[Mapping[str, Any]] | None = None,
) -> np.ndarray:
    """Whether each achieved goal is a successful placement of its desired goal."""
    if isinstance(info, Mapping) and np.ndim(achieved) == 1 and np.ndim(desired) == 1:
        position, orientation = pose_errors(achieved, desired)
        flags = bool(info.get("block_at_rest", True)) and bool(info.get("released", True))
        return np.bool_(
            position < POSITION_TOLERANCE and orientation < ORIENTATION_TOLERANCE and flags
        )
    position, orientation = pose_errors(achieved, desired)
    close = (position < POSITION_TOLERANCE) & (orientation < ORIENTATION_TOLERANCE)
    shape = close.shape
    return close & _info_flag(info, "block_at_rest", shape) & _info_flag(info, "released", shape)


def compute_reward(
    achieved: np.ndarray,
    desired: np.ndarray,
    info: Mapping[str, Any] | Sequence[Mapping[str, Any]] | None,
    reward_type: str,
) -> np.ndarray:
    """Reward of reaching ``achieved`` for goal ``desired``.

    ``sparse``: 0 on success, −1 otherwise. ``dense``: −(position error /
    :data:`DENSE_POSITION_SCALE`) − (orientation error / π) plus 1 on success, so it grows
    towards the goal everywhere.
    """
    success = is_success(achieved, desired, info).astype(float)
    if reward_type == "sparse":
        return success - 1.0
    position, orientation = pose_errors(achieved, desired)
    return -position / DENSE_POSITION_SCALE - orientation / np.pi + success


def reward_terms(
    reward_type: str, position_error: float, orientation_error: float, success: bool
) -> tuple[float, float, float]:
    """The position, orientation and success terms of one step's reward; they sum to
    :func:`compute_reward` of the step.

    Args:
        reward_type: ``"sparse"`` or ``"dense"``.
        position_error: the block's position error (m).
        orientation_error: its orientation error (rad).
        success: whether the block is placed.
    """
    if reward_type == "sparse":
        return (0.0, 0.0, float(success) - 1.0)
    return (
        -float(position_error) / DENSE_POSITION_SCALE,
        -float(orientation_error) / np.pi,
        float(success),
    )
