"""The figures of one episode: errors, times, TCP path length and jerk, contact forces."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from hybrid_env.strategies import EpisodeResult

SAMPLE_PERIOD = 0.01
"""Sampling period (s) of the TCP path an episode of the low-level env logs (10 ms)."""


def path_length(positions: np.ndarray) -> float:
    """Length (m) of a path of positions of shape (T, 3)."""
    if len(positions) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(positions, axis=0), axis=1).sum())


def mean_squared_jerk(positions: np.ndarray, dt: float = SAMPLE_PERIOD) -> float:
    """Mean squared jerk (m²/s⁶) of positions (T, 3) sampled every ``dt`` s (3rd differences)."""
    if len(positions) < 4:
        return 0.0
    jerk = np.diff(positions, n=3, axis=0) / dt**3
    return float(np.mean(np.sum(jerk * jerk, axis=1)))


def episode_metrics(result: EpisodeResult, period: float = SAMPLE_PERIOD) -> dict[str, Any]:
    """The figures of one episode as plain data.

    Args:
        result: the episode.
        period: the sampling period (s) of its TCP path (world frame, m).

    Returns:
        ``success``, ``position_error`` (m), ``orientation_error`` (rad), ``duration``
        (simulated s), ``compute_time`` (wall-clock s), ``peak_force_environment``,
        ``peak_force_block``, ``peak_force_person``, ``peak_force_self`` (N), ``path_length``
        (m), ``mean_squared_jerk`` (m²/s⁶), ``decisions`` (leaf results), ``tree_status``,
        ``tree_reason``, ``ticks``, ``blocks_placed``, ``peak_speed_ratio`` (largest |q̇| /
        speed limit) and ``environment_over_limit`` (s, the longest stretch of
        robot–environment force above 150 N), in this order.
    """
    positions = np.asarray(result.trajectory.positions, dtype=float).reshape(-1, 3)
    return {
        "success": bool(result.success),
        "position_error": result.position_error,
        "orientation_error": result.orientation_error,
        "duration": result.duration,
        "compute_time": result.compute_time,
        **{key: float(value) for key, value in result.peak_forces.items()},
        "path_length": path_length(positions),
        "mean_squared_jerk": mean_squared_jerk(positions, period),
        "decisions": len(result.run.log),
        "tree_status": result.run.status,
        "tree_reason": result.run.reason,
        "ticks": result.run.ticks,
        "blocks_placed": result.blocks_placed,
        "peak_speed_ratio": result.limit_audit.peak_speed_ratio,
        "environment_over_limit": result.limit_audit.environment_over_limit,
    }
