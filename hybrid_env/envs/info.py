"""The low-level env's ``info`` dict: the reward terms and the facts of the step.

The keys are listed in :class:`~hybrid_env.envs.assembly.IiwaBlockAssemblyEnv`'s docstring
("Rewards"); the peak contact forces of the step are ``peak_force_<category>`` per category of
:mod:`hybrid_env.scene.contacts`. Units: m, rad, N.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hybrid_env.envs.monitor import SimulationMonitor
from hybrid_env.envs.rewards import is_success, pose_errors, reward_terms


def step_info(
    monitor: SimulationMonitor,
    k: int,
    obs: dict[str, np.ndarray],
    reward_type: str,
    terms: tuple[float, float, float] | None = None,
    safety_stop: str | None = None,
) -> dict[str, Any]:
    """The ``info`` of a step that observed ``obs`` while block ``k`` is being placed.

    Args:
        monitor: the env's simulation monitor (contacts, rest, peak forces, saturation).
        k: the current block.
        obs: the step's observation (its ``achieved_goal`` and ``desired_goal``).
        reward_type: ``"sparse"`` or ``"dense"``, for the reward terms.
        terms: the reward terms (position, orientation, success) to report instead of those
            of ``reward_type`` (a reset reports zeros).
        safety_stop: why the safety controller stopped the robot (None while it runs).
    """
    at_rest = monitor.at_rest(k)
    released = not monitor.touching_gripper(k)
    position_error, orientation_error = pose_errors(obs["achieved_goal"], obs["desired_goal"])
    flags = {"block_at_rest": at_rest, "released": released}
    success = bool(is_success(obs["achieved_goal"], obs["desired_goal"], flags))
    if terms is None:
        terms = reward_terms(reward_type, position_error, orientation_error, success)
    return {
        "reward_position": terms[0],
        "reward_orientation": terms[1],
        "reward_success": terms[2],
        "position_error": float(position_error),
        "orientation_error": float(orientation_error),
        **monitor.step_forces(),
        "controller_saturated": monitor.saturated,
        "is_success": success,
        "block_at_rest": at_rest,
        "released": released,
        "sim_unstable": False,
        "blocks_placed": k + int(success),
        "safety_stop": safety_stop,
    }


def info_flag(info: dict[str, Any] | Any, key: str) -> bool | np.ndarray:
    """Whether ``info[key]`` is set (False where missing): a bool for one step's info dict, a
    bool array for a sequence of them (one per row, for the vectorised ``compute_*``)."""
    if isinstance(info, dict):
        return bool(info.get(key, False))
    return np.array([bool(item.get(key, False)) for item in info])
