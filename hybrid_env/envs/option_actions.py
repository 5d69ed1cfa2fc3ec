"""The options env's action: which option runs, and the correction of the fine goals.

See the action space of :class:`~hybrid_env.envs.options_env.IiwaBlockAssemblyOptionsEnv`: an
option index, or (parameterised) one score per option then the goal correction dx, dy, dz (m,
world) and dyaw (rad about world z), each in [-1, 1] and scaled by ``correction_scale``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

from hybrid_env.envs.arguments import EnvSpecError

CORRECTION_SIZE = 4
"""Entries of the goal correction: dx, dy, dz (m) and dyaw (rad)."""


def check_correction_scale(scale: Any) -> np.ndarray:
    """``scale`` as a (4,) array of the largest correction (dx, dy, dz in m, dyaw in rad).

    Raises:
        EnvSpecError: not four finite numbers >= 0.
    """
    array = np.asarray(scale, dtype=float)
    if array.shape != (CORRECTION_SIZE,) or not np.all(np.isfinite(array)) or np.any(array < 0.0):
        raise EnvSpecError(
            f"correction_scale must be four finite numbers >= 0 (dx, dy, dz in m, dyaw in "
            f"rad), got {scale!r}"
        )
    return array


def option_action_space(n_options: int, parameterised: bool) -> spaces.Space[Any]:
    """``Discrete(n_options)``, or ``Box(-1, 1, (n_options + 4,))`` when ``parameterised``."""
    if parameterised:
        return spaces.Box(-1.0, 1.0, (n_options + CORRECTION_SIZE,), np.float32)
    return spaces.Discrete(n_options)


def decode_option_action(
    action: Any,
    n_options: int,
    parameterised: bool,
    correction_scale: np.ndarray,
    available: np.ndarray | None,
) -> tuple[int, np.ndarray]:
    """The option to run and the goal correction (dx, dy, dz m, dyaw rad) of ``action``.

    Args:
        action: an option index, or (``parameterised``) the scores and the correction.
        n_options: the number of options.
        parameterised: whether actions are scores and a correction.
        correction_scale: the largest correction (4,).
        available: where given, the highest score among the ``True`` options wins (unless none
            is available).

    Raises:
        ValueError: an index out of range, or a vector of the wrong shape or not finite.
    """
    if not parameterised:
        index = np.asarray(action)
        valid = index.shape == () and index.dtype.kind in "iu"
        if not valid or not 0 <= int(index) < n_options:
            raise ValueError(
                f"action must be an option index in [0, {n_options - 1}], got {action!r}"
            )
        return int(index), np.zeros(CORRECTION_SIZE)
    vector = np.asarray(action, dtype=float)
    shape = (n_options + CORRECTION_SIZE,)
    if vector.shape != shape:
        raise ValueError(f"action must have shape {shape}, got {vector.shape}")
    if not np.all(np.isfinite(vector)):
        raise ValueError(f"action contains NaN or infinite values: {vector}")
    vector = np.clip(vector, -1.0, 1.0)
    scores = vector[:n_options]
    if available is not None and available.any():
        scores = np.where(available, scores, -np.inf)
    return int(np.argmax(scores)), vector[n_options:] * correction_scale
