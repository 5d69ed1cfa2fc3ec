"""The low-level env's action: what it does to the impedance reference, the gripper and the gains.

An action moves the controller's desired reference pose by at most :data:`MAX_POSITION_STEP`
and :data:`MAX_ROTATION_STEP` per env step (the env's reference guard then bounds it), commands
the gripper and, in the ``"variable"`` impedance mode, sets the stiffness and damping ratios
(see the action table of :class:`~hybrid_env.envs.assembly.IiwaBlockAssemblyEnv`).

Frames and units: world frame; metres, radians; quaternions (w, x, y, z).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from gymnasium import spaces

from hybrid_env.scene import TABLE_TOP
from skills import spatial as quat

MAX_POSITION_STEP = 0.02
"""Largest change (m) of the reference position per env step (action component 1.0)."""

MAX_ROTATION_STEP = 0.1
"""Largest change (rad) of the reference orientation per env step (axis-angle norm 1.0)."""

ENV_START_STIFFNESS = np.array([800.0, 800.0, 800.0, 60.0, 60.0, 60.0])
"""Default of the env's ``stiffness``: the Cartesian stiffness every episode starts with, kept
throughout in the fixed impedance mode: N/m (x, y, z), N·m/rad (rx, ry, rz)."""

STIFFNESS_LOW = np.array([100.0, 100.0, 100.0, 10.0, 10.0, 10.0])
STIFFNESS_HIGH = np.array([2000.0, 2000.0, 2000.0, 200.0, 200.0, 200.0])
DAMPING_RATIO_LOW, DAMPING_RATIO_HIGH = 0.5, 2.0
"""Bounds of the variable impedance mode (stiffness mapped log-uniformly, damping linearly)."""

FIXED_ACTION_SIZE, VARIABLE_ACTION_SIZE = 7, 19
"""Action sizes of the fixed and the variable impedance mode."""

ACTION_WORKSPACE_LOW = np.array([-0.6, -0.9, TABLE_TOP + 0.015])
ACTION_WORKSPACE_HIGH = np.array([0.7, 0.9, TABLE_TOP + 0.6])
"""Box (m, world) over the table within which an RL action moves the reference position (the
fingertips, 15 mm below the TCP, stay above the table top); the env's reference guard then
bounds it within its own workspace, the cell's."""

_WORKSPACE_LOW = tuple(ACTION_WORKSPACE_LOW.tolist())
_WORKSPACE_HIGH = tuple(ACTION_WORKSPACE_HIGH.tolist())
"""The action workspace's bounds as floats (the reference steps on Python floats: the same
operations as numpy's on three elements, with less overhead)."""

MIN_ROTATION = 1e-12
"""Smallest reference rotation (rad) an action applies; below it the orientation stays."""


def action_space(impedance_mode: str) -> spaces.Box:
    """``Box(-1, 1, (7,))`` for the ``"fixed"`` impedance mode, ``(19,)`` for ``"variable"``."""
    n_action = FIXED_ACTION_SIZE if impedance_mode == "fixed" else VARIABLE_ACTION_SIZE
    return spaces.Box(-1.0, 1.0, (n_action,), np.float32)


def checked_action(action: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """``action`` as a float array clipped to [-1, 1].

    Raises:
        ValueError: ``action`` not of ``shape``, or not finite.
    """
    action = np.asarray(action, dtype=float)
    if action.shape != shape:
        raise ValueError(f"action must have shape {shape}, got {action.shape}")
    if not np.isfinite(action).all():
        raise ValueError(
            f"action contains NaN or infinite values: {action}; actions must be finite"
        )
    return np.minimum(np.maximum(action, -1.0), 1.0)


def stepped_reference(
    ref_pos: np.ndarray, ref_quat: np.ndarray, action: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The desired reference after ``action`` (clipped): position (m) and quaternion (w, x, y, z).

    The position moves by ``MAX_POSITION_STEP · action[:3]`` within the box
    :data:`ACTION_WORKSPACE_LOW`–:data:`ACTION_WORKSPACE_HIGH`, the orientation turns by the
    world-frame rotation vector ``MAX_ROTATION_STEP · action[3:6]``. The env's
    :class:`~hybrid_env.control.guard.ReferenceGuard` then keeps it at most
    :data:`~hybrid_env.control.guard.MAX_REFERENCE_LEAD` ahead of the TCP.
    """
    a = action.tolist()
    position = ref_pos.tolist()
    target = np.array(
        [
            min(max(position[i] + MAX_POSITION_STEP * a[i], _WORKSPACE_LOW[i]), _WORKSPACE_HIGH[i])
            for i in range(3)
        ]
    )
    rx, ry, rz = MAX_ROTATION_STEP * a[3], MAX_ROTATION_STEP * a[4], MAX_ROTATION_STEP * a[5]
    angle = math.sqrt(rx * rx + ry * ry + rz * rz)
    if angle > MIN_ROTATION:
        delta = np.empty(4)
        mujoco.mju_axisAngle2Quat(delta, np.array([rx / angle, ry / angle, rz / angle]), angle)
        w, x, y, z = quat.multiply_tuple(
            quat.quaternion_tuple(delta), quat.quaternion_tuple(ref_quat)
        )
        norm = math.sqrt(w * w + x * x + y * y + z * z)
        ref_quat = np.array([w / norm, x / norm, y / norm, z / norm])
    return target, ref_quat


def gripper_command(action: np.ndarray) -> float:
    """The gripper actuator's control from ``action[6]``: 0 (band closes it) to 1 (open)."""
    return min(max(float(action[6]), 0.0), 1.0)


def commanded_impedance(action: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Stiffness (N/m, N·m/rad) and damping ratios of a variable-mode ``action`` (clipped)."""
    unit = (action[7:13] + 1.0) / 2.0
    stiffness = STIFFNESS_LOW * (STIFFNESS_HIGH / STIFFNESS_LOW) ** unit
    damping = (
        DAMPING_RATIO_LOW + (DAMPING_RATIO_HIGH - DAMPING_RATIO_LOW) * (action[13:19] + 1.0) / 2.0
    )
    return stiffness, damping
